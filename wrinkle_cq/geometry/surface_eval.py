"""Exact, vectorised partial derivatives of an untrimmed surface over numpy arrays of (u, v).

:class:`SurfaceEvaluator` evaluates a ``GeomAdaptor_Surface`` of any kind OCCT has: plane,
cylinder, cone, sphere, torus (closed forms in OCCT's own parametrisation), B-spline and rational
NURBS (from the surface's own poles, knots and weights, :mod:`wrinkle_cq.geometry.nurbs`), Bezier
(converted exactly to B-spline), surfaces of revolution and of linear extrusion (closed form around
the basis curve's exact evaluation, :mod:`wrinkle_cq.geometry.curve_eval`) and offset surfaces
(basis surface + d * unit normal, differentiated exactly from the basis's third derivatives): one
builder per kind in :data:`SURFACE_KINDS`. Anything else falls back to the per-point OCP path,
which is also kept as the reference (:meth:`SurfaceEvaluator.reference`) that the tests compare
against. The trimmed face built on it is :class:`~wrinkle_cq.geometry.surface.FaceSurface`.

Units mm; ``(u, v)`` are the surface's own parameters (angles in radians for analytic
surfaces); at a C0 knot line ``uside`` / ``vside`` = +1 take the derivative from the right, -1
from the left.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np
from OCP.Geom import Geom_BSplineSurface
from OCP.GeomAbs import GeomAbs_SurfaceType as ST
from OCP.GeomConvert import GeomConvert
from OCP.gp import gp_Pnt, gp_Vec

from . import differential as dg
from .curve_eval import CurveEvaluator, axes, trig_derivs, xyz
from .nurbs import BSplineSurfaceData


def _empty(nder: int, n: int) -> np.ndarray:
    return np.zeros((nder + 1, nder + 1, n, 3))


# ============================================================================ B-spline data


def bspline_surface_data(surf: Geom_BSplineSurface) -> BSplineSurfaceData:
    """numpy form of a ``Geom_BSplineSurface`` (periodic ones made non-periodic over one period,
    same parametrisation; ``uperiodic_poles``/``vperiodic_poles`` keep the period's pole count).

    OCCT's ``SetUNotPeriodic``/``SetVNotPeriodic`` leave the weights of a *non-rational* surface
    undefined (``Weight`` returns 0 on 7.9): the weights are read only for rational surfaces, so
    a u-periodic loft (``BRepOffsetAPI_ThruSections``) evaluates to its points, not to (0, 0, 0).
    """
    uper = surf.UPeriod() if surf.IsUPeriodic() else None
    vper = surf.VPeriod() if surf.IsVPeriodic() else None
    unp, vnp = surf.NbUPoles(), surf.NbVPoles()
    rational = bool(surf.IsURational() or surf.IsVRational())
    if uper is not None or vper is not None:
        surf = surf.Copy()
        if uper is not None:
            surf.SetUNotPeriodic()
        if vper is not None:
            surf.SetVNotPeriodic()
    u0, u1, v0, v1 = surf.Bounds()
    uks, vks = surf.UKnotSequence(), surf.VKnotSequence()
    uknots = np.array([uks.Value(i) for i in range(uks.Lower(), uks.Upper() + 1)])
    vknots = np.array([vks.Value(i) for i in range(vks.Lower(), vks.Upper() + 1)])
    nu, nv = surf.NbUPoles(), surf.NbVPoles()
    pw = np.ones((nu, nv, 4))
    for i in range(nu):
        for j in range(nv):
            p = surf.Pole(i + 1, j + 1)
            pw[i, j, :3] = p.X(), p.Y(), p.Z()
    if rational:
        for i in range(nu):
            for j in range(nv):
                pw[i, j, 3] = surf.Weight(i + 1, j + 1)
        pw[..., :3] *= pw[..., 3:]
    return BSplineSurfaceData(
        uknots,
        vknots,
        surf.UDegree(),
        surf.VDegree(),
        pw,
        rational,
        uper,
        vper,
        u0,
        v0,
        unp if uper is not None else None,
        vnp if vper is not None else None,
    )


# ============================================================================ closed forms


def _plane_derivs(o, x, y, u, v, k):
    D = _empty(k, u.size)
    D[0, 0] = o + u[:, None] * x + v[:, None] * y
    if k >= 1:
        D[1, 0] = x
        D[0, 1] = y
    return D


def _revolved_line_derivs(o, x, y, z, r, sa, ca, u, v, k):
    """Cylinder (sa=0, ca=1) and cone: ``O + (r + v sa)(cos u X + sin u Y) + v ca Z``."""
    c, s = trig_derivs(u, k)
    radial = c[..., None] * x + s[..., None] * y  # (k+1, n, 3): d^i/du^i of (cos u X + sin u Y)
    D = _empty(k, u.size)
    rho = (r + v * sa)[:, None]
    for i in range(k + 1):
        D[i, 0] = rho * radial[i]
        if i + 1 <= k:
            D[i, 1] = sa * radial[i]
    D[0, 0] += o + (v * ca)[:, None] * z
    if k >= 1:
        D[0, 1] += ca * z
    return D


def _torus_derivs(o, x, y, z, R, r, u, v, k):
    """Torus (sphere: R=0): ``O + (R + r cos v)(cos u X + sin u Y) + r sin v Z``."""
    cu, su = trig_derivs(u, k)
    cv, sv = trig_derivs(v, k)
    radial = cu[..., None] * x + su[..., None] * y
    D = _empty(k, u.size)
    for i in range(k + 1):
        for j in range(k + 1 - i):
            rho = (R if j == 0 else 0.0) + r * cv[j]
            D[i, j] = rho[:, None] * radial[i]
            if i == 0:
                D[i, j] += (r * sv[j])[:, None] * z
    D[0, 0] += o
    return D


def _revolution_derivs(curve, o, z, u, v, k):
    """``O + R_u (C(v) - O)``: rotation of the basis curve by angle u about (O, Z)."""
    C = curve.derivatives(v, k)  # (k+1, n, 3)
    w = C.copy()
    w[0] = w[0] - o
    par = np.einsum("jnc,c->jn", w, z)[..., None] * z  # axial part of each derivative
    perp = w - par
    zx = np.cross(z, perp)  # z x perp
    cu, su = trig_derivs(u, k)
    D = _empty(k, u.size)
    for i in range(k + 1):
        for j in range(k + 1 - i):
            D[i, j] = cu[i][:, None] * perp[j] + su[i][:, None] * zx[j]
            if i == 0:
                D[i, j] += par[j]
    D[0, 0] += o
    return D


def _extrusion_derivs(curve, d, u, v, k):
    """``C(u) + v D``."""
    C = curve.derivatives(u, k)
    D = _empty(k, u.size)
    for i in range(k + 1):
        D[i, 0] = C[i]
    D[0, 0] += v[:, None] * d
    if k >= 1:
        D[0, 1] = d
    return D


def _offset_derivs(basis, dist, u, v, k, us, vs):
    """``B + d n_B`` with ``n_B = (Bu x Bv)/|Bu x Bv|`` of the basis; exact to order k <= 2."""
    if k > 2:
        raise NotImplementedError("offset surfaces are evaluated to second derivatives")
    B = basis.derivatives(u, v, k + 1, us, vs)
    # W = Bu x Bv and its derivatives W[i, j] = d^(i+j)W/du^i dv^j (Leibniz rule)
    W = {}
    for i in range(k + 1):
        for j in range(k + 1 - i):
            acc = np.zeros((u.size, 3))
            for a in range(i + 1):
                for b in range(j + 1):
                    acc += comb(i, a) * comb(j, b) * np.cross(B[a + 1, b], B[i - a, j - b + 1])
            W[i, j] = acc
    w = np.linalg.norm(W[0, 0], axis=-1)
    w = np.where(w > 0, w, np.finfo(float).tiny)
    n = W[0, 0] / w[:, None]
    N = {(0, 0): n}
    if k >= 1:
        for a in ((1, 0), (0, 1)):
            N[a] = (W[a] - n * dg.dot(n, W[a])[:, None]) / w[:, None]
    if k >= 2:
        for a, b, ab in (((1, 0), (1, 0), (2, 0)), ((1, 0), (0, 1), (1, 1)), ((0, 1), (0, 1), (0, 2))):
            wa = dg.dot(n, W[a])
            wb = dg.dot(n, W[b])
            wab = dg.dot(N[b], W[a]) + dg.dot(n, W[ab])
            N[ab] = (W[ab] - wab[:, None] * n - wa[:, None] * N[b] - wb[:, None] * N[a]) / w[:, None]
    D = _empty(k, u.size)
    for (i, j), nij in N.items():
        D[i, j] = B[i, j] + dist * nij
    return D


# ============================================================================ one builder per kind
# Each takes the surface adaptor and returns a ``Kind``: ``f(u, v, nder, uside, vside) -> D``,
# whether f is exact numpy (no per-point OCP call), and the B-spline data (B-spline faces only).


@dataclass(frozen=True)
class Kind:
    """How one surface is evaluated: ``f(u, v, nder, uside, vside) -> D``; ``exact_numpy``: f
    makes no per-point OCP call; ``bspline``: the face's own B-spline data (B-spline and Bezier);
    ``basis``: the basis surface's evaluator (offset surfaces)."""

    f: object
    exact_numpy: bool = True
    bspline: BSplineSurfaceData | None = None
    basis: SurfaceEvaluator | None = None


def _plane(a) -> Kind:
    o, x, y, _ = axes(a.Plane().Position())
    return Kind(lambda u, v, k, us, vs: _plane_derivs(o, x, y, u, v, k))


def _cylinder(a) -> Kind:
    cyl = a.Cylinder()
    o, x, y, z = axes(cyl.Position())
    r = cyl.Radius()
    return Kind(lambda u, v, k, us, vs: _revolved_line_derivs(o, x, y, z, r, 0.0, 1.0, u, v, k))


def _cone(a) -> Kind:
    cone = a.Cone()
    o, x, y, z = axes(cone.Position())
    s, c, r = np.sin(cone.SemiAngle()), np.cos(cone.SemiAngle()), cone.RefRadius()
    return Kind(lambda u, v, k, us, vs: _revolved_line_derivs(o, x, y, z, r, s, c, u, v, k))


def _sphere(a) -> Kind:
    sph = a.Sphere()
    o, x, y, z = axes(sph.Position())
    R = sph.Radius()
    return Kind(lambda u, v, k, us, vs: _torus_derivs(o, x, y, z, 0.0, R, u, v, k))


def _torus(a) -> Kind:
    tor = a.Torus()
    o, x, y, z = axes(tor.Position())
    R, r = tor.MajorRadius(), tor.MinorRadius()
    return Kind(lambda u, v, k, us, vs: _torus_derivs(o, x, y, z, R, r, u, v, k))


def _bspline_kind(bs) -> Kind:
    data = bspline_surface_data(bs)
    return Kind(lambda u, v, k, us, vs, **kw: data.derivatives(u, v, k, us, vs, **kw), bspline=data)


def _bspline(a) -> Kind:
    return _bspline_kind(a.BSpline())


def _bezier(a) -> Kind:
    return _bspline_kind(GeomConvert.SurfaceToBSplineSurface_s(a.Bezier()))


def _revolution(a) -> Kind:
    curve = CurveEvaluator(a.BasisCurve())
    ax = a.AxeOfRevolution()
    o, z = xyz(ax.Location()), xyz(ax.Direction())
    return Kind(lambda u, v, k, us, vs: _revolution_derivs(curve, o, z, u, v, k), curve.closed_form)


def _extrusion(a) -> Kind:
    curve = CurveEvaluator(a.BasisCurve())
    d = xyz(a.Direction())
    return Kind(lambda u, v, k, us, vs: _extrusion_derivs(curve, d, u, v, k), curve.closed_form)


def _offset(a) -> Kind:
    basis = SurfaceEvaluator(a.BasisSurface())
    dist = a.OffsetValue()
    return Kind(lambda u, v, k, us, vs: _offset_derivs(basis, dist, u, v, k, us, vs), basis.exact_numpy, basis=basis)


def _other(a) -> Kind:
    return Kind(lambda u, v, k, us, vs: SurfaceEvaluator.reference(a, u, v, k), False)


#: surface kind -> its builder; a kind not here is evaluated by the per-point OCP path
SURFACE_KINDS = {
    ST.GeomAbs_Plane: _plane,
    ST.GeomAbs_Cylinder: _cylinder,
    ST.GeomAbs_Cone: _cone,
    ST.GeomAbs_Sphere: _sphere,
    ST.GeomAbs_Torus: _torus,
    ST.GeomAbs_BSplineSurface: _bspline,
    ST.GeomAbs_BezierSurface: _bezier,
    ST.GeomAbs_SurfaceOfRevolution: _revolution,
    ST.GeomAbs_SurfaceOfExtrusion: _extrusion,
    ST.GeomAbs_OffsetSurface: _offset,
}


class SurfaceEvaluator:
    """Exact vectorised partial derivatives of a ``GeomAdaptor_Surface``.

    ``derivatives(u, v, nder)`` returns ``D`` of shape (nder+1, nder+1, n, 3),
    ``D[i, j] = d^(i+j) S / du^i dv^j`` for ``i + j <= nder`` (``nder`` <= 3).
    """

    def __init__(self, adaptor):
        self.adaptor = adaptor
        t = adaptor.GetType()
        self.kind = str(t).split("_")[-1]  # "Plane", "BSplineSurface", ...
        k = SURFACE_KINDS.get(t, _other)(adaptor)
        self._f, self.exact_numpy, self.bspline, self.basis = k.f, k.exact_numpy, k.bspline, k.basis

    def derivatives(self, u, v, nder: int = 2, uside=1, vside=1, uspan=None, vspan=None) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
        v = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        if self.bspline is not None and (uspan is not None or vspan is not None):
            return self.bspline.derivatives(u, v, nder, uside, vside, uspan=uspan, vspan=vspan)
        return self._f(u, v, nder, uside, vside)

    @staticmethod
    def reference(adaptor, u, v, nder: int = 2) -> np.ndarray:
        """Per-point OCP evaluation of a surface adaptor (``D2``/``D3``): slow, the reference."""
        u = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
        v = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        D = _empty(nder, u.size)
        p = gp_Pnt()
        vs = [gp_Vec() for _ in range(9)]
        for i in range(u.size):
            if nder <= 2:
                adaptor.D2(float(u[i]), float(v[i]), p, *vs[:5])
                keys = [(1, 0), (0, 1), (2, 0), (0, 2), (1, 1)]
            else:
                adaptor.D3(float(u[i]), float(v[i]), p, *vs[:9])
                keys = [(1, 0), (0, 1), (2, 0), (0, 2), (1, 1), (3, 0), (0, 3), (2, 1), (1, 2)]
            D[0, 0, i] = xyz(p)
            for key, vec in zip(keys, vs):
                if sum(key) <= nder:
                    D[key[0], key[1], i] = xyz(vec)
        return D
