"""Exact vectorised evaluation of a 3D curve (mm): lines, circles, ellipses, B-splines.

:class:`CurveEvaluator` gives the derivatives ``D[k]`` (k = 0..nder) of a curve adaptor over an
array of parameters: closed forms for lines and conics, the curve's own poles, knots and weights
for B-spline and Bezier curves (:mod:`wrinkle_cq.geometry.nurbs`), and the per-point OCP path for
any other kind (also the reference the tests compare with). It evaluates the edges of C
(:mod:`wrinkle_cq.geometry.boundary`) and the basis curves of surfaces of revolution and of
extrusion (:mod:`wrinkle_cq.geometry.surface`). The small closed-form helpers (:func:`xyz`,
:func:`axes`, :func:`trig_derivs`) are shared with the surfaces.
"""

from __future__ import annotations

import numpy as np
from OCP.Geom import Geom_BSplineCurve
from OCP.GeomAbs import GeomAbs_CurveType as CT
from OCP.GeomConvert import GeomConvert
from OCP.gp import gp_Pnt, gp_Vec

from .nurbs import BSplineCurveData


def xyz(p) -> np.ndarray:
    """A ``gp_Pnt``/``gp_Vec``/``gp_Dir`` as an array (3,)."""
    return np.array([p.X(), p.Y(), p.Z()], dtype=float)


def axes(ax3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Origin, X, Y, Z (main direction) of a ``gp_Ax3``/``gp_Ax2`` as arrays."""
    return xyz(ax3.Location()), xyz(ax3.XDirection()), xyz(ax3.YDirection()), xyz(ax3.Direction())


def trig_derivs(t: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """``d^k/dt^k cos t`` and ``d^k/dt^k sin t`` for k = 0..order, shape (order+1, n)."""
    c, s = np.cos(t), np.sin(t)
    cyc_c = [c, -s, -c, s]
    cyc_s = [s, c, -s, -c]
    return np.array([cyc_c[k % 4] for k in range(order + 1)]), np.array([cyc_s[k % 4] for k in range(order + 1)])


def bspline_curve_data(curve: Geom_BSplineCurve) -> BSplineCurveData:
    """numpy form of a ``Geom_BSplineCurve`` (periodic ones made non-periodic, same parametrisation)."""
    period = None
    first = curve.FirstParameter()
    if curve.IsPeriodic():
        period = curve.Period()
        curve = curve.Copy()
        curve.SetNotPeriodic()
        first = curve.FirstParameter()
    ks = curve.KnotSequence()
    knots = np.array([ks.Value(i) for i in range(ks.Lower(), ks.Upper() + 1)])
    n = curve.NbPoles()
    pw = np.empty((n, 4))
    for i in range(n):
        p = curve.Pole(i + 1)
        w = curve.Weight(i + 1)
        pw[i] = (p.X() * w, p.Y() * w, p.Z() * w, w)
    return BSplineCurveData(knots, curve.Degree(), pw, bool(curve.IsRational()), period, first)


def _line_derivs(o, d, s, k):
    """``O + s D``."""
    out = np.zeros((k + 1, s.size, 3))
    out[0] = o + s[:, None] * d
    if k >= 1:
        out[1] = d
    return out


def _conic_derivs(o, ax, by, s, k):
    """``O + cos s A + sin s B`` (a circle: |A| = |B| = r; an ellipse: the two radii)."""
    c, sn = trig_derivs(s, k)
    out = c[..., None] * ax + sn[..., None] * by
    out[0] += o
    return out


def _line(adaptor):
    lin = adaptor.Line()
    o, d = xyz(lin.Location()), xyz(lin.Direction())
    return lambda s, k: _line_derivs(o, d, s, k)


def _circle(adaptor):
    c = adaptor.Circle()
    o, x, y, _ = axes(c.Position())
    return lambda s, k: _conic_derivs(o, c.Radius() * x, c.Radius() * y, s, k)


def _ellipse(adaptor):
    c = adaptor.Ellipse()
    o, x, y, _ = axes(c.Position())
    return lambda s, k: _conic_derivs(o, c.MajorRadius() * x, c.MinorRadius() * y, s, k)


def _bspline(adaptor):
    data = bspline_curve_data(adaptor.BSpline())
    return lambda s, k: data.derivatives(s, k)


def _bezier(adaptor):
    data = bspline_curve_data(GeomConvert.CurveToBSplineCurve_s(adaptor.Bezier()))
    return lambda s, k: data.derivatives(s, k)


#: curve kind -> builder of its vectorised ``f(s, nder) -> D``; other kinds: the per-point OCP path
CURVE_KINDS = {
    CT.GeomAbs_Line: _line,
    CT.GeomAbs_Circle: _circle,
    CT.GeomAbs_Ellipse: _ellipse,
    CT.GeomAbs_BSplineCurve: _bspline,
    CT.GeomAbs_BezierCurve: _bezier,
}


class CurveEvaluator:
    """Exact vectorised derivatives ``D[k]`` (k = 0..nder) of a 3D curve adaptor, shape
    (nder+1, n, 3) mm; the kinds in :data:`CURVE_KINDS` in closed form."""

    def __init__(self, adaptor):
        self.adaptor = adaptor
        t = adaptor.GetType()
        self.kind = str(t).split("_")[-1]
        build = CURVE_KINDS.get(t)
        self._f = None if build is None else build(adaptor)

    @property
    def closed_form(self) -> bool:
        """True for lines, conics and B-spline/Bezier curves (vectorised); False for the kinds
        evaluated by the per-point OCP fallback."""
        return self._f is not None

    def derivatives(self, s: np.ndarray, nder: int) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if self._f is not None:
            return self._f(s, nder)
        return self._reference(s, nder)

    def _reference(self, s, nder):
        """Per-point OCP fallback (curve kinds without a closed form here)."""
        out = np.zeros((nder + 1, s.size, 3))
        p, v1, v2, v3 = gp_Pnt(), gp_Vec(), gp_Vec(), gp_Vec()
        for i, t in enumerate(s):
            self.adaptor.D3(float(t), p, v1, v2, v3)
            vals = [xyz(p), xyz(v1), xyz(v2), xyz(v3)]
            for k in range(min(nder, 3) + 1):
                out[k, i] = vals[k]
        return out
