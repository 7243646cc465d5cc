"""One trimmed face: exact, vectorised evaluation over numpy arrays of (u, v).

:class:`FaceSurface` wraps a ``TopoDS_Face`` of any kind OCCT has: plane,
cylinder, cone, sphere, torus (closed forms in OCCT's own parametrisation),
B-spline and rational NURBS (evaluated from the face's own poles, knots and
weights, :mod:`wrinkle_cq.nurbs`), Bezier (converted exactly to B-spline),
surfaces of revolution and of linear extrusion (closed form around the basis
curve's exact evaluation) and offset surfaces (basis surface + d * unit normal,
differentiated exactly from the basis's third derivatives). Anything else falls
back to the per-point OCP path, which is also kept as the reference
(:meth:`FaceSurface.reference_derivatives`) that the tests compare against.

Conventions (see also :mod:`wrinkle_cq.differential`)
------------------------------------------------------
* Units mm; ``(u, v)`` are the face surface's own parameters (angles in radians
  for analytic surfaces), with the face location applied.
* The unit normal is ``Su x Sv`` normalised and negated for a ``TopAbs_REVERSED``
  face, so it points to the B-rep's outside.
* At a C0 knot line (double knot of a converted analytic surface) ``uside`` /
  ``vside`` = +1 (default) take the derivative from the right, -1 from the left.
* Degenerate points (sphere poles, collapsed edges, ``|Su x Sv| = 0``) never give
  NaN: the normal, the curvatures and the Christoffel symbols are their limits,
  taken a tiny step into the face, and :attr:`SurfaceSample.singular` marks them.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepTools import BRepTools, BRepTools_WireExplorer
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.Geom import Geom_BSplineCurve, Geom_BSplineSurface
from OCP.GeomAbs import GeomAbs_CurveType as CT
from OCP.GeomAbs import GeomAbs_SurfaceType as ST
from OCP.GeomAdaptor import GeomAdaptor_Surface
from OCP.GeomConvert import GeomConvert
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec
from OCP.TopAbs import TopAbs_IN, TopAbs_ON, TopAbs_REVERSED, TopAbs_WIRE
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Face

from . import differential as dg
from ..errors import GeometryError, ShapeError
from .nurbs import BSplineCurveData, BSplineSurfaceData

# ============================================================================ helpers

#: Short, user-facing names of OCCT surface kinds (``FaceSurface.type_name``).
SURFACE_TYPE_NAMES = {
    "Plane": "plane", "Cylinder": "cylinder", "Cone": "cone", "Sphere": "sphere", "Torus": "torus",
    "BezierSurface": "bezier", "BSplineSurface": "bspline", "SurfaceOfRevolution": "revolution",
    "SurfaceOfExtrusion": "extrusion", "OffsetSurface": "offset", "OtherSurface": "other",
}


def _xyz(p) -> np.ndarray:
    return np.array([p.X(), p.Y(), p.Z()], dtype=float)


def _axes(ax3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Origin, X, Y, Z (main direction) of a ``gp_Ax3``/``gp_Ax2`` as arrays."""
    return _xyz(ax3.Location()), _xyz(ax3.XDirection()), _xyz(ax3.YDirection()), _xyz(ax3.Direction())


def _trig_derivs(t: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """``d^k/dt^k cos t`` and ``d^k/dt^k sin t`` for k = 0..order, shape (order+1, n)."""
    c, s = np.cos(t), np.sin(t)
    cyc_c = [c, -s, -c, s]
    cyc_s = [s, c, -s, -c]
    return np.array([cyc_c[k % 4] for k in range(order + 1)]), np.array([cyc_s[k % 4] for k in range(order + 1)])


def _empty(nder: int, n: int) -> np.ndarray:
    return np.zeros((nder + 1, nder + 1, n, 3))


# ============================================================================ curves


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


class CurveEvaluator:
    """Exact vectorised derivatives ``D[k]`` (k = 0..nder) of a 3D curve adaptor."""

    def __init__(self, adaptor):
        self.adaptor = adaptor
        t = adaptor.GetType()
        self.kind = str(t).split("_")[-1]
        self._f = None
        if t == CT.GeomAbs_Line:
            lin = adaptor.Line()
            o, d = _xyz(lin.Location()), _xyz(lin.Direction())
            self._f = lambda s, k: self._poly_line(o, d, s, k)
        elif t in (CT.GeomAbs_Circle, CT.GeomAbs_Ellipse):
            if t == CT.GeomAbs_Circle:
                c = adaptor.Circle()
                a = b = c.Radius()
            else:
                c = adaptor.Ellipse()
                a, b = c.MajorRadius(), c.MinorRadius()
            o, x, y, _ = _axes(c.Position())
            self._f = lambda s, k: self._conic(o, a * x, b * y, s, k)
        elif t in (CT.GeomAbs_BSplineCurve, CT.GeomAbs_BezierCurve):
            if t == CT.GeomAbs_BSplineCurve:
                bs = adaptor.BSpline()
            else:
                bs = GeomConvert.CurveToBSplineCurve_s(adaptor.Bezier())
            data = bspline_curve_data(bs)
            self._f = lambda s, k: data.derivatives(s, k)

    @staticmethod
    def _poly_line(o, d, s, k):
        out = np.zeros((k + 1, s.size, 3))
        out[0] = o + s[:, None] * d
        if k >= 1:
            out[1] = d
        return out

    @staticmethod
    def _conic(o, ax, by, s, k):
        c, sn = _trig_derivs(s, k)
        out = c[..., None] * ax + sn[..., None] * by
        out[0] += o
        return out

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
            vals = [_xyz(p), _xyz(v1), _xyz(v2), _xyz(v3)]
            for k in range(min(nder, 3) + 1):
                out[k, i] = vals[k]
        return out


# ============================================================================ surfaces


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
    return BSplineSurfaceData(uknots, vknots, surf.UDegree(), surf.VDegree(), pw, rational, uper, vper, u0, v0,
                              unp if uper is not None else None, vnp if vper is not None else None)


class SurfaceEvaluator:
    """Exact vectorised partial derivatives of a ``GeomAdaptor_Surface``.

    ``derivatives(u, v, nder)`` returns ``D`` of shape (nder+1, nder+1, n, 3),
    ``D[i, j] = d^(i+j) S / du^i dv^j`` for ``i + j <= nder`` (``nder`` <= 3).
    """

    def __init__(self, adaptor):
        self.adaptor = adaptor
        t = adaptor.GetType()
        self.kind = str(t).split("_")[-1]  # "Plane", "BSplineSurface", ...
        self.exact_numpy = True
        self.bspline: BSplineSurfaceData | None = None
        if t == ST.GeomAbs_Plane:
            o, x, y, _ = _axes(adaptor.Plane().Position())
            self._f = lambda u, v, k, us, vs: self._plane(o, x, y, u, v, k)
        elif t == ST.GeomAbs_Cylinder:
            cyl = adaptor.Cylinder()
            o, x, y, z = _axes(cyl.Position())
            r = cyl.Radius()
            self._f = lambda u, v, k, us, vs: self._revolved_line(o, x, y, z, r, 0.0, 1.0, u, v, k)
        elif t == ST.GeomAbs_Cone:
            cone = adaptor.Cone()
            o, x, y, z = _axes(cone.Position())
            a = cone.SemiAngle()
            r = cone.RefRadius()
            self._f = lambda u, v, k, us, vs: self._revolved_line(o, x, y, z, r, np.sin(a), np.cos(a), u, v, k)
        elif t == ST.GeomAbs_Sphere:
            sph = adaptor.Sphere()
            o, x, y, z = _axes(sph.Position())
            R = sph.Radius()
            self._f = lambda u, v, k, us, vs: self._torus(o, x, y, z, 0.0, R, u, v, k)
        elif t == ST.GeomAbs_Torus:
            tor = adaptor.Torus()
            o, x, y, z = _axes(tor.Position())
            self._f = lambda u, v, k, us, vs: self._torus(o, x, y, z, tor.MajorRadius(), tor.MinorRadius(), u, v, k)
        elif t in (ST.GeomAbs_BSplineSurface, ST.GeomAbs_BezierSurface):
            if t == ST.GeomAbs_BSplineSurface:
                bs = adaptor.BSpline()
            else:
                bs = GeomConvert.SurfaceToBSplineSurface_s(adaptor.Bezier())
            self.bspline = bspline_surface_data(bs)
            self._f = lambda u, v, k, us, vs, **kw: self.bspline.derivatives(u, v, k, us, vs, **kw)
        elif t == ST.GeomAbs_SurfaceOfRevolution:
            curve = CurveEvaluator(adaptor.BasisCurve())
            ax = adaptor.AxeOfRevolution()
            o, z = _xyz(ax.Location()), _xyz(ax.Direction())
            self.exact_numpy = curve.closed_form
            self._f = lambda u, v, k, us, vs: self._revolution(curve, o, z, u, v, k)
        elif t == ST.GeomAbs_SurfaceOfExtrusion:
            curve = CurveEvaluator(adaptor.BasisCurve())
            d = _xyz(adaptor.Direction())
            self.exact_numpy = curve.closed_form
            self._f = lambda u, v, k, us, vs: self._extrusion(curve, d, u, v, k)
        elif t == ST.GeomAbs_OffsetSurface:
            basis = SurfaceEvaluator(adaptor.BasisSurface())
            dist = adaptor.OffsetValue()
            self.exact_numpy = basis.exact_numpy
            self.basis = basis
            self._f = lambda u, v, k, us, vs: self._offset(basis, dist, u, v, k, us, vs)
        else:
            self.exact_numpy = False
            self._f = lambda u, v, k, us, vs: self.reference(self.adaptor, u, v, k)

    # -- closed forms -------------------------------------------------------------

    @staticmethod
    def _plane(o, x, y, u, v, k):
        D = _empty(k, u.size)
        D[0, 0] = o + u[:, None] * x + v[:, None] * y
        if k >= 1:
            D[1, 0] = x
            D[0, 1] = y
        return D

    @staticmethod
    def _revolved_line(o, x, y, z, r, sa, ca, u, v, k):
        """Cylinder (sa=0, ca=1) and cone: ``O + (r + v sa)(cos u X + sin u Y) + v ca Z``."""
        c, s = _trig_derivs(u, k)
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

    @staticmethod
    def _torus(o, x, y, z, R, r, u, v, k):
        """Torus (sphere: R=0): ``O + (R + r cos v)(cos u X + sin u Y) + r sin v Z``."""
        cu, su = _trig_derivs(u, k)
        cv, sv = _trig_derivs(v, k)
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

    @staticmethod
    def _revolution(curve, o, z, u, v, k):
        """``O + R_u (C(v) - O)``: rotation of the basis curve by angle u about (O, Z)."""
        C = curve.derivatives(v, k)  # (k+1, n, 3)
        w = C.copy()
        w[0] = w[0] - o
        par = np.einsum("jnc,c->jn", w, z)[..., None] * z  # axial part of each derivative
        perp = w - par
        zx = np.cross(z, perp)  # z x perp
        cu, su = _trig_derivs(u, k)
        D = _empty(k, u.size)
        for i in range(k + 1):
            for j in range(k + 1 - i):
                D[i, j] = cu[i][:, None] * perp[j] + su[i][:, None] * zx[j]
                if i == 0:
                    D[i, j] += par[j]
        D[0, 0] += o
        return D

    @staticmethod
    def _extrusion(curve, d, u, v, k):
        """``C(u) + v D``."""
        C = curve.derivatives(u, k)
        D = _empty(k, u.size)
        for i in range(k + 1):
            D[i, 0] = C[i]
        D[0, 0] += v[:, None] * d
        if k >= 1:
            D[0, 1] = d
        return D

    @staticmethod
    def _offset(basis, dist, u, v, k, us, vs):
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
            for (a, b, ab) in (((1, 0), (1, 0), (2, 0)), ((1, 0), (0, 1), (1, 1)), ((0, 1), (0, 1), (0, 2))):
                wa = dg.dot(n, W[a])
                wb = dg.dot(n, W[b])
                wab = dg.dot(N[b], W[a]) + dg.dot(n, W[ab])
                N[ab] = (W[ab] - wab[:, None] * n - wa[:, None] * N[b] - wb[:, None] * N[a]) / w[:, None]
        D = _empty(k, u.size)
        for (i, j), nij in N.items():
            D[i, j] = B[i, j] + dist * nij
        return D

    # -- entry points -------------------------------------------------------------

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
            D[0, 0, i] = _xyz(p)
            for key, vec in zip(keys, vs):
                if sum(key) <= nder:
                    D[key[0], key[1], i] = _xyz(vec)
        return D


# ============================================================================ the face


@dataclass
class SurfaceSample:
    """Differential geometry of a face at n parameter points (mm, 1/mm).

    ``christoffel[:, k, i, j]`` is ``Gamma^k_ij`` (see :mod:`wrinkle_cq.differential`).
    ``singular`` marks degenerate points whose normal/curvatures are one-sided limits.
    """

    point: np.ndarray
    su: np.ndarray
    sv: np.ndarray
    suu: np.ndarray
    suv: np.ndarray
    svv: np.ndarray
    normal: np.ndarray
    E: np.ndarray
    F: np.ndarray
    G: np.ndarray
    L: np.ndarray
    M: np.ndarray
    N: np.ndarray
    K: np.ndarray
    H: np.ndarray
    christoffel: np.ndarray
    singular: np.ndarray


@dataclass
class Projection:
    """Closest points on a face: uv (n, 2), point (n, 3), distance (n,) mm, inside the trim (n,)."""

    uv: np.ndarray
    point: np.ndarray
    distance: np.ndarray
    inside: np.ndarray
    converged: np.ndarray


class FaceSurface:
    """Vectorised evaluation of one trimmed face (see the module docstring).

    Parameters
    ----------
    face : TopoDS_Face (or anything with ``.wrapped`` holding one)
    """

    def __init__(self, face):
        face = getattr(face, "wrapped", face)
        if not isinstance(face, TopoDS_Face):
            try:
                face = TopoDS.Face_s(face)
            except Exception:  # noqa: BLE001 - any failure means "not a face"
                raise ShapeError(f"not a face: {type(face).__name__}") from None
        self.face: TopoDS_Face = face
        self.reversed: bool = face.Orientation() == TopAbs_REVERSED
        surf = BRep_Tool.Surface_s(face)  # face location applied
        if surf is None:
            raise ShapeError("the face has no surface")
        self.geom = surf
        self.evaluator = SurfaceEvaluator(GeomAdaptor_Surface(surf))
        self.kind: str = self.evaluator.kind
        self.type_name: str = SURFACE_TYPE_NAMES.get(self.kind, self.kind.lower())
        if self.type_name == "bspline" and self.evaluator.bspline.rational:
            self.type_name = "nurbs"
        self.uv_bounds: tuple[float, float, float, float] = tuple(BRepTools.UVBounds_s(face))
        self.u_period = surf.UPeriod() if surf.IsUPeriodic() else None
        self.v_period = surf.VPeriod() if surf.IsVPeriodic() else None
        self._classifier = None
        self._polygons: dict = {}
        self.boundary_band: dict[int, float] = {}
        self._grid = None

    # -- raw derivatives ---------------------------------------------------------

    def derivatives(self, u, v, nder: int = 2, uside=1, vside=1, uspan=None, vspan=None) -> np.ndarray:
        """``D[i, j] = d^(i+j)S/du^i dv^j`` (i + j <= nder), shape (nder+1, nder+1, n, 3), mm.

        For B-spline faces ``uspan``/``vspan`` may force the knot span (see
        :meth:`wrinkle_cq.nurbs.BSplineSurfaceData.derivatives`)."""
        return self.evaluator.derivatives(u, v, nder, uside, vside, uspan, vspan)

    def reference_derivatives(self, u, v, nder: int = 2) -> np.ndarray:
        """Same as :meth:`derivatives` by the per-point ``BRepAdaptor_Surface.D2`` path."""
        return SurfaceEvaluator.reference(BRepAdaptor_Surface(self.face), u, v, nder)

    def point(self, u, v) -> np.ndarray:
        """Points S(u, v), shape (n, 3) mm."""
        return self.derivatives(u, v, 0)[0, 0]

    # -- differential geometry --------------------------------------------------------

    def _nudge(self, u, v, rel: float = 1e-5):
        """Move uv a small step (``rel`` of the uv box) towards the middle of the face's uv box."""
        u0, u1, v0, v1 = self.uv_bounds
        du, dv = rel * max(u1 - u0, 1e-12), rel * max(v1 - v0, 1e-12)
        um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
        return u + np.where(um >= u, du, -du), v + np.where(vm >= v, dv, -dv)

    def sample(self, u, v, uside=1, vside=1) -> SurfaceSample:
        """All first- and second-order quantities at (u, v); see :class:`SurfaceSample`.

        At degenerate points (``|Su x Sv| = 0``: poles, collapsed edges) the
        normal is the exact limit ``+-(Suv x Sv)`` (or ``+-(Su x Suv)``) with the
        sign of the normal just inside the face; ``K``, ``H``, the second
        fundamental form and the Christoffel symbols are taken 1e-5 of the uv box
        inside the face (``K`` and ``H`` are then accurate to about 1e-6
        relative; the Christoffel symbols of a pole are large, as they truly
        diverge there). ``singular`` marks these points.
        """
        u = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
        v = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        D = self.derivatives(u, v, 2, uside, vside)
        out = self._geometry(D)
        sing = out.singular
        if np.any(sing):
            pick = (lambda side: side if np.ndim(side) == 0 else np.asarray(side)[sing])
            un, vn = self._nudge(u[sing], v[sing])
            lim = self._geometry(self.derivatives(un, vn, 2, pick(uside), pick(vside)))
            if np.any(lim.singular):
                raise GeometryError(f"face ({self.kind}) is degenerate over a whole neighbourhood of uv "
                                    f"{u[sing][lim.singular][0]:.6g}, {v[sing][lim.singular][0]:.6g}")
            for name in ("L", "M", "N", "K", "H", "christoffel"):
                getattr(out, name)[sing] = getattr(lim, name)
            su, sv, suv = out.su[sing], out.sv[sing], out.suv[sing]
            cand = np.where((dg.dot(su, su) <= dg.dot(sv, sv))[:, None], np.cross(suv, sv), np.cross(su, suv))
            cn = np.linalg.norm(cand, axis=1)
            good = cn > 1e-12 * np.maximum(dg.dot(sv, sv) + dg.dot(su, su), 1e-300)
            cand = cand / np.where(good, cn, 1.0)[:, None]
            cand *= np.sign(dg.dot(cand, lim.normal) + 1e-300)[:, None]
            out.normal[sing] = np.where(good[:, None], cand, lim.normal)
        return out

    def _geometry(self, D) -> SurfaceSample:
        P, su, sv, suu, suv, svv = D[0, 0], D[1, 0], D[0, 1], D[2, 0], D[1, 1], D[0, 2]
        n, area = dg.unit_normal(su, sv, self.reversed)
        E, F, G = dg.first_fundamental_form(su, sv)
        scale = np.maximum(E + G, np.finfo(float).tiny)
        singular = area * area <= 1e-24 * scale * scale
        detg = np.where(singular, 1.0, area * area)  # = E G - F^2, without its cancellation
        L, M, N = dg.second_fundamental_form(suu, suv, svv, n)
        K = (L * N - M * M) / detg
        H = (E * N - 2.0 * F * M + G * L) / (2.0 * detg)
        # Christoffel symbols need an invertible metric: give singular rows a dummy one.
        su_s = np.where(singular[:, None], np.array([1.0, 0, 0]), su)
        sv_s = np.where(singular[:, None], np.array([0, 1.0, 0]), sv)
        gam = dg.christoffel(su_s, sv_s, suu, suv, svv)
        return SurfaceSample(P, su, sv, suu, suv, svv, n, E, F, G, L, M, N, K, H, gam, singular)

    def normal(self, u, v) -> np.ndarray:
        """Unit normals (n, 3), oriented by the face (see module docstring)."""
        return self.sample(u, v).normal

    def gaussian_curvature(self, u, v) -> np.ndarray:
        """Gaussian curvature K (n,), 1/mm^2."""
        return self.sample(u, v).K

    def mean_curvature(self, u, v) -> np.ndarray:
        """Mean curvature H (n,), 1/mm, positive where the face bends towards its normal."""
        return self.sample(u, v).H

    # -- trim ------------------------------------------------------------------------------

    def wrap_uv(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Bring u, v of periodic surfaces into the face's own period (starting at its uv bounds)."""
        u = np.asarray(u, dtype=float)
        v = np.asarray(v, dtype=float)
        u0, _, v0, _ = self.uv_bounds
        if self.u_period:
            u = u0 + np.mod(u - u0 + 1e-12, self.u_period) - 1e-12
        if self.v_period:
            v = v0 + np.mod(v - v0 + 1e-12, self.v_period) - 1e-12
        return u, v

    def boundary_polygons(self, samples_per_edge: int = 64) -> list[np.ndarray]:
        """The face's wires as closed uv polygons (each (m, 2)), from the edges' pcurves.

        Also records ``boundary_band[samples_per_edge]``, twice the largest
        distance between a polygon chord and its pcurve (measured at chord
        midpoints): points farther than that from every polygon are classified by
        the polygon alone.
        """
        if samples_per_edge not in self._polygons:
            polys, sag = [], 0.0
            for wire in self._wire_samples(samples_per_edge):
                pts = []
                for edge, c2, ts, q in wire:
                    mids = np.array([(c.X(), c.Y()) for c in map(c2.Value, map(float, 0.5 * (ts[1:] + ts[:-1])))])
                    sag = max(sag, float(np.max(np.linalg.norm(mids - 0.5 * (q[1:] + q[:-1]), axis=1))))
                    pts.extend(q[::-1][:-1] if edge.Orientation() == TopAbs_REVERSED else q[:-1])
                if len(pts) >= 3:
                    polys.append(np.array(pts))
            self._polygons[samples_per_edge] = polys
            u0, u1, v0, v1 = self.uv_bounds
            self.boundary_band[samples_per_edge] = 2.0 * sag + 1e-9 * max(u1 - u0, v1 - v0, 1e-12)
        return self._polygons[samples_per_edge]

    def _wire_samples(self, samples_per_edge: int):
        """Per wire, per edge (wire order): the oriented edge, its pcurve, ``samples_per_edge``
        edge parameters from first to last and the pcurve points there (m, 2)."""
        wires = []
        exp = TopExp_Explorer(self.face, TopAbs_WIRE)
        while exp.More():
            wexp = BRepTools_WireExplorer(TopoDS.Wire_s(exp.Current()), self.face)
            wire = []
            while wexp.More():
                edge = wexp.Current()
                c2 = BRep_Tool.CurveOnSurface_s(edge, self.face, 0.0, 0.0)
                if c2 is not None:
                    f, l = BRep_Tool.Range_s(edge, self.face)
                    ts = np.linspace(f, l, samples_per_edge)
                    wire.append((edge, c2, ts, np.array([(c.X(), c.Y()) for c in map(c2.Value, map(float, ts))])))
                wexp.Next()
            wires.append(wire)
            exp.Next()
        return wires

    def boundary_segments(self, samples_per_edge: int = 64):
        """The face boundary as uv chords tagged with their edge.

        Returns ``(a, b, edges, ta, tb)``: chord ends ``a``, ``b`` (m, 2) in uv,
        the index into ``edges`` (the face's oriented ``TopoDS_Edge`` list, wire
        order) of each chord and the edge parameters ``ta``, ``tb`` of its ends.
        Degenerated edges are included (they have pcurves).
        """
        key = ("seg", samples_per_edge)
        if key not in self._polygons:
            A, B, E, TA, TB, edges = [], [], [], [], [], []
            for wire in self._wire_samples(samples_per_edge):
                for edge, _, ts, q in wire:
                    A.append(q[:-1]); B.append(q[1:]); TA.append(ts[:-1]); TB.append(ts[1:])
                    E.append(np.full(len(ts) - 1, len(edges)))
                    edges.append(edge)
            self._polygons[key] = (np.concatenate(A), np.concatenate(B), np.concatenate(E),
                                   np.concatenate(TA), np.concatenate(TB), edges)
        return self._polygons[key]

    def inside(self, u, v, tol: float = 1e-9, wrap: bool = True) -> np.ndarray:
        """True where (u, v) lies inside the face's trim (boundary included).

        ``wrap=False`` skips bringing periodic parameters into the face's period.
        Vectorised even-odd test against the boundary polygons; points close to
        the boundary (where the polygon may differ from the exact pcurves) are
        decided by OCCT's exact ``BRepTopAdaptor_FClass2d``.
        """
        if wrap:
            u, v = self.wrap_uv(np.atleast_1d(u), np.atleast_1d(v))
        u, v = np.atleast_1d(np.asarray(u, dtype=float)).ravel(), np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        pts = np.column_stack([u, v])
        polys = self.boundary_polygons()
        u0, u1, v0, v1 = self.uv_bounds
        inbox = (u >= u0 - tol) & (u <= u1 + tol) & (v >= v0 - tol) & (v <= v1 + tol)
        if self.is_rectangle:
            return inbox
        res = np.zeros(u.size, dtype=bool)
        near = np.zeros(u.size, dtype=bool)
        band = self.boundary_band[64] + tol
        for poly, (path, tree, half) in zip(polys, self._poly_index()):
            res ^= path.contains_points(pts)
            # candidates within reach of a vertex, then the exact chord distance for those
            cand = np.flatnonzero(np.isfinite(tree.query(pts, distance_upper_bound=band + half)[0]))
            if cand.size:
                near[cand] |= _distance_to_polygon(pts[cand], poly) <= band
        res &= inbox
        check = near & inbox
        if np.any(check):
            cls = self._fclass()
            for i in np.flatnonzero(check):
                st = cls.Perform(gp_Pnt2d(float(u[i]), float(v[i])))
                res[i] = st in (TopAbs_IN, TopAbs_ON)
        return res

    def boundary_distance(self, u, v) -> np.ndarray:
        """Distance in uv from (u, v) to the nearest boundary polygon chord (after wrapping)."""
        u, v = self.wrap_uv(np.atleast_1d(u), np.atleast_1d(v))
        pts = np.column_stack([np.ravel(u), np.ravel(v)])
        return np.min([_distance_to_polygon(pts, poly) for poly in self.boundary_polygons()], axis=0)

    @property
    def is_rectangle(self) -> bool:
        """True when the face's boundary is just the border of its uv box (no curved or
        partial trim): then the trim test is the box test."""
        if "rect" not in self._polygons:
            u0, u1, v0, v1 = self.uv_bounds
            tu, tv = 1e-9 * max(u1 - u0, 1.0), 1e-9 * max(v1 - v0, 1.0)
            polys = self.boundary_polygons(samples_per_edge=9)
            ok = len(polys) == 1
            for poly in polys:
                u, v = poly[:, 0], poly[:, 1]
                ok &= bool(np.all((np.abs(u - u0) <= tu) | (np.abs(u - u1) <= tu) | (np.abs(v - v0) <= tv) | (np.abs(v - v1) <= tv)))
            self._polygons["rect"] = ok
        return self._polygons["rect"]

    def _poly_index(self):
        """Per boundary polygon: matplotlib Path, KD-tree of its vertices, half its longest chord."""
        if "index" not in self._polygons:
            from matplotlib.path import Path as MplPath
            from scipy.spatial import cKDTree

            out = []
            for poly in self.boundary_polygons():
                seg = np.roll(poly, -1, axis=0) - poly
                out.append((MplPath(poly), cKDTree(poly), 0.5 * float(np.max(np.linalg.norm(seg, axis=1)))))
            self._polygons["index"] = out
        return self._polygons["index"]

    def _fclass(self):
        if self._classifier is None:
            self._classifier = BRepTopAdaptor_FClass2d(self.face, 1e-9)
        return self._classifier

    # -- projection ------------------------------------------------------------------------

    def _seed_grid(self, n: int = 48):
        if self._grid is None:
            u0, u1, v0, v1 = self.uv_bounds
            uu, vv = np.meshgrid(np.linspace(u0, u1, n), np.linspace(v0, v1, n), indexing="ij")
            uv = np.column_stack([uu.ravel(), vv.ravel()])
            from scipy.spatial import cKDTree

            self._grid = (uv, cKDTree(self.point(uv[:, 0], uv[:, 1])))
        return self._grid

    def project(self, points, uv_guess=None, *, tol: float = 1e-10, max_iter: int = 60,
                classify: bool = True) -> Projection:
        """Closest points on the (untrimmed) face surface to 3D ``points`` (n, 3) mm.

        Newton's method on ``f(u, v) = |S(u, v) - P|^2 / 2`` from ``uv_guess``
        (n, 2), or from the nearest point of a sampled uv grid when no guess is
        given; the parameters are kept inside the face's uv box (periodic
        directions excepted). ``inside`` tells whether the foot point lies inside
        the trim (all True with ``classify=False``, which skips that test); ``converged``
        whether Newton met ``tol`` (in uv) in ``max_iter``.
        """
        P = np.atleast_2d(np.asarray(points, dtype=float))
        if uv_guess is None:
            grid_uv, tree = self._seed_grid()
            _, idx = tree.query(P)
            uv = grid_uv[idx].copy()
        else:
            uv = np.atleast_2d(np.asarray(uv_guess, dtype=float)).copy()
        u0, u1, v0, v1 = self.uv_bounds
        lo = np.array([-np.inf if self.u_period else u0, -np.inf if self.v_period else v0])
        hi = np.array([np.inf if self.u_period else u1, np.inf if self.v_period else v1])
        uv = np.clip(uv, lo, hi)
        conv = np.zeros(len(P), dtype=bool)
        active = np.arange(len(P))
        for _ in range(max_iter):
            if active.size == 0:
                break
            D = self.derivatives(uv[active, 0], uv[active, 1], 2)
            r = D[0, 0] - P[active]
            su, sv = D[1, 0], D[0, 1]
            g = np.column_stack([dg.dot(r, su), dg.dot(r, sv)])
            a = dg.dot(su, su) + dg.dot(r, D[2, 0])
            b = dg.dot(su, sv) + dg.dot(r, D[1, 1])
            c = dg.dot(sv, sv) + dg.dot(r, D[0, 2])
            det = a * c - b * b
            bad = (det <= 1e-14 * (a * a + c * c + 1e-300)) | (a <= 0) | (c <= 0)
            # Gauss-Newton where the Hessian is not positive definite
            a = np.where(bad, dg.dot(su, su) + 1e-12, a)
            b = np.where(bad, dg.dot(su, sv), b)
            c = np.where(bad, dg.dot(sv, sv) + 1e-12, c)
            det = a * c - b * b
            det = np.where(np.abs(det) > 0, det, 1e-300)
            step = -np.column_stack([(c * g[:, 0] - b * g[:, 1]) / det, (a * g[:, 1] - b * g[:, 0]) / det])
            # limit the step to a quarter of the face's uv box
            lim = 0.25 * np.array([max(u1 - u0, 1e-12), max(v1 - v0, 1e-12)])
            step = np.clip(step, -lim, lim)
            new = np.clip(uv[active] + step, lo, hi)
            moved = np.abs(new - uv[active]).max(axis=1)
            uv[active] = new
            done = moved <= tol * max(1.0, np.abs(new).max())
            conv[active[done]] = True
            active = active[~done]
        foot = self.point(uv[:, 0], uv[:, 1])
        dist = np.linalg.norm(foot - P, axis=1)
        inside = self.inside(uv[:, 0], uv[:, 1]) if classify else np.ones(len(P), dtype=bool)
        return Projection(uv, foot, dist, inside, conv)


def _distance_to_polygon(pts: np.ndarray, poly: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Distance from each 2D point (n, 2) to the closed polygon (m, 2)."""
    a = poly
    ab = np.roll(poly, -1, axis=0) - poly
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    out = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        p = pts[s:s + chunk, None, :]  # (c, 1, 2)
        t = np.clip(np.einsum("cmk,mk->cm", p - a[None], ab) / ab2, 0.0, 1.0)
        d = p - (a[None] + t[..., None] * ab[None])
        out[s:s + chunk] = np.sqrt(np.einsum("cmk,cmk->cm", d, d).min(axis=1))
    return out
