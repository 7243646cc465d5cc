"""Rebuilding displaced grids as OCCT B-spline surfaces and measuring how well they fit.

``fit_patch`` approximates an (N, M) grid of points (N along C, M along the geodesics) by one
B-spline surface with ``GeomAPI_PointsToBSplineSurface`` (degree 3..8, C2, chord-length
parameters, periodic in the first direction for a closed C) within ``tolerance`` mm at the
grid points. ``max_deviation`` measures the distance from other points (check points not used
for fitting) to the surface: the fit tolerance is measured, not assumed.
"""

from __future__ import annotations

import numpy as np
from OCP.Approx import Approx_ParametrizationType
from OCP.Extrema import Extrema_ExtAlgo
from OCP.Geom import Geom_BSplineSurface
from OCP.GeomAbs import GeomAbs_Shape
from OCP.GeomAPI import GeomAPI_PointsToBSplineSurface, GeomAPI_ProjectPointOnSurf
from OCP.gp import gp_Pnt
from OCP.TColgp import TColgp_Array2OfPnt

from ..errors import GeometryError, ParameterError
from ..geometry.surface import FaceSurface


def fit_patch(
    grid: np.ndarray, tolerance: float = 0.01, closed: bool = False, max_degree: int = 8, method: str = "interpolate"
):
    """One ``Geom_BSplineSurface`` through an (N, M, 3) grid (mm).

    ``method="interpolate"`` (default): bicubic C2 interpolation through every grid point
    (``GeomAPI_PointsToBSplineSurface.Interpolate``): exact at the grid, and between grid
    points as good as the sampling (measure it with :func:`max_deviation` at check points).
    ``method="approximate"``: degree 3..``max_degree`` C2 approximation within ``tolerance``
    mm at the grid points only (fewer poles; may wander between them).
    U runs along the first index (along C; periodic when ``closed``), V along the second.
    """
    grid = np.asarray(grid, dtype=float)
    if grid.ndim != 3 or grid.shape[2] != 3 or min(grid.shape[:2]) < 2:
        raise ParameterError(f"expected an (N, M, 3) grid with N, M >= 2, got shape {grid.shape}")
    if not np.all(np.isfinite(grid)):
        raise GeometryError("the displaced grid has non-finite points")
    if not np.isfinite(tolerance) or tolerance <= 0:
        raise ParameterError(f"tolerance must be > 0 mm, got {tolerance}")
    if closed and method == "interpolate":
        return _fit_closed(grid)
    N, M = grid.shape[:2]
    arr = TColgp_Array2OfPnt(1, N, 1, M)
    for i in range(N):
        for j in range(M):
            x, y, z = grid[i, j]
            arr.SetValue(i + 1, j + 1, gp_Pnt(float(x), float(y), float(z)))
    approx = GeomAPI_PointsToBSplineSurface()
    if method == "interpolate":
        approx.Interpolate(arr, Approx_ParametrizationType.Approx_ChordLength, bool(closed))
    elif method == "approximate":
        approx.Init(
            arr,
            Approx_ParametrizationType.Approx_ChordLength,
            3,
            max_degree,
            GeomAbs_Shape.GeomAbs_C2,
            float(tolerance),
            bool(closed),
        )
    else:
        raise ParameterError(f"method must be 'interpolate' or 'approximate', got {method!r}")
    if not approx.IsDone():
        raise GeometryError(f"no B-spline surface fits the grid within {tolerance} mm: raise the tolerance")
    return approx.Surface()


def _fit_closed(grid: np.ndarray, pad: int = 4):
    """Closed in U: interpolate the grid padded with ``pad`` rows from each end of the loop,
    then keep the segment from row 0 to its repetition one period later (exactly closed;
    C2 up to the padding's effect at the seam)."""
    N = grid.shape[0]
    pad = min(pad, N - 1)
    ext = np.concatenate([grid[N - pad :], grid, grid[: pad + 1]], axis=0)
    surf = fit_patch(ext, closed=False)
    if surf.NbUKnots() != ext.shape[0]:
        raise GeometryError("unexpected knot layout in the closed-loop interpolation")
    ua, ub = surf.UKnot(pad + 1), surf.UKnot(pad + N + 1)
    v0, v1 = surf.Bounds()[2:]
    surf.Segment(ua, ub, v0, v1)
    return surf


def max_deviation(surface, points: np.ndarray, uv_guess=None, recheck_above: float = 1e-3) -> float:
    """Largest distance (mm) from ``points`` (n, 3) to ``surface``: vectorised Newton
    projection (:meth:`~wrinkle_cq.geometry.surface.FaceSurface.project`) from ``uv_guess`` (n, 2) or
    from the nearest point of a sampled grid. Every foot point lies on the surface, so the
    result is never below the true distance (a stalled Newton can only over-report); points
    farther than ``recheck_above`` mm are rechecked with the reference.
    :func:`max_deviation_reference` is the per-point OCCT path it is checked against."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace

    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if not len(pts):
        return 0.0
    fs = FaceSurface(BRepBuilderAPI_MakeFace(surface, 1e-7).Face())
    pr = fs.project(pts, uv_guess, classify=False)
    d = np.linalg.norm(pr.point - pts, axis=1)
    # Newton can stall across a closed surface's seam: recheck the far ones one by one (both
    # results are distances to points on the surface, so the smaller is still an upper bound)
    far = np.flatnonzero(d > recheck_above)
    if far.size:
        d[far] = np.minimum(d[far], distances_reference(surface, pts[far]))
    return float(np.max(d))


def distances_reference(surface, points: np.ndarray) -> np.ndarray:
    """Distances (mm) from ``points`` (n, 3) to ``surface`` by OCCT's orthogonal projection
    (``GeomAPI_ProjectPointOnSurf`` initialised once, tree algorithm; ~50 µs a point)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    u0, u1, v0, v1 = surface.Bounds()
    proj = GeomAPI_ProjectPointOnSurf()
    proj.Init(surface, u0, u1, v0, v1, 1e-9, Extrema_ExtAlgo.Extrema_ExtAlgo_Tree)
    out = np.empty(len(pts))
    for i, p in enumerate(pts):
        proj.Perform(gp_Pnt(*map(float, p)))
        if proj.NbPoints() == 0:
            raise GeometryError("a check point does not project onto the fitted surface")
        out[i] = proj.LowerDistance()
    return out


def max_deviation_reference(surface, points: np.ndarray) -> float:
    """Largest distance (mm) from ``points`` to ``surface``, per point by OCCT (the reference
    :func:`max_deviation` is checked against)."""
    d = distances_reference(surface, points)
    return float(d.max()) if len(d) else 0.0


def _knots_mults(t: np.ndarray):
    vals, mults = [], []
    for x in t:
        if vals and abs(x - vals[-1]) <= 1e-12 * max(1.0, abs(x)):
            mults[-1] += 1
        else:
            vals.append(float(x))
            mults.append(1)
    return vals, mults


def break_spline(grid: np.ndarray, u: np.ndarray, v: np.ndarray, breaks):
    """The bicubic tensor spline of :func:`fit_patch_breaks` as arrays: knots ``tu``, ``tv``
    (with repeats) and coefficients ``c`` (nu, nv, 3) mm. Linear in ``grid``: the spline of a
    sum of grids is the sum of their splines (the material-exact amplitudes rely on it)."""
    from scipy.interpolate import make_interp_spline

    grid = np.asarray(grid, dtype=float)
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    if grid.shape[:2] != (len(u), len(v)) or len(v) < 4:
        raise ParameterError(f"grid {grid.shape} does not match u ({len(u)}) x v ({len(v)}, >= 4)")
    if not np.all(np.isfinite(grid)):
        raise GeometryError("the displaced grid has non-finite points")
    sv = make_interp_spline(v, grid, k=3, axis=1)
    cv, tv = np.moveaxis(sv.c, 0, 1), sv.t  # coefficients (N, nv, 3)
    idx = [int(np.argmin(np.abs(u - bk))) for bk in breaks]
    if idx[0] != 0 or idx[-1] != len(u) - 1 or np.any(np.diff(idx) < 3):
        raise ParameterError("breaks must include both ends and leave >= 4 rows per piece")
    tu, cu = [], []
    for a, b in zip(idx[:-1], idx[1:]):
        sp = make_interp_spline(u[a : b + 1], cv[a : b + 1], k=3, axis=0)
        if not tu:
            tu, cu = list(sp.t[:-1]), [sp.c]
        else:
            tu += list(sp.t[4:-1])  # the shared break knot keeps multiplicity 3
            cu.append(sp.c[1:])
    tu.append(float(u[-1]))
    return np.array(tu), np.asarray(tv, dtype=float), np.concatenate(cu, axis=0)


def spline_surface(tu: np.ndarray, tv: np.ndarray, c: np.ndarray) -> Geom_BSplineSurface:
    """The bicubic ``Geom_BSplineSurface`` of knots ``tu``, ``tv`` (with repeats) and poles ``c``
    (nu, nv, 3) mm, as :func:`break_spline` gives them."""
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal

    nu, nv = c.shape[:2]
    poles = TColgp_Array2OfPnt(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            poles.SetValue(i + 1, j + 1, gp_Pnt(*map(float, c[i, j])))

    def arrays(t):
        vals, mults = _knots_mults(t)
        K, Mu = TColStd_Array1OfReal(1, len(vals)), TColStd_Array1OfInteger(1, len(vals))
        for i, (x, m) in enumerate(zip(vals, mults)):
            K.SetValue(i + 1, x)
            Mu.SetValue(i + 1, m)
        return K, Mu

    uk, um = arrays(tu)
    vk, vm = arrays(tv)
    return Geom_BSplineSurface(poles, uk, vk, um, vm, 3, 3)


def fit_patch_breaks(grid: np.ndarray, u: np.ndarray, v: np.ndarray, breaks) -> Geom_BSplineSurface:
    """Bicubic interpolation of an (N, M, 3) grid at parameters ``u`` (N,) and ``v`` (M,) that is
    C2 everywhere except C0 across the rows at the parameters ``breaks`` (each one of ``u``,
    including both ends): knots of multiplicity 3 there, so a kink in the data (neighbouring
    half-waves of different length or amplitude) is represented exactly instead of overshooting.

    Between breaks each row interval is a not-a-knot cubic interpolant (``scipy.interpolate.
    make_interp_spline``), likewise along v; the pieces share their break rows. A closed C is
    passed with its first row repeated at the end (the surface is closed, C0 at that seam)."""
    return spline_surface(*break_spline(grid, u, v, breaks))


def split_at_breaks(surface, breaks) -> list:
    """The pieces of a surface from :func:`fit_patch_breaks` between consecutive ``breaks``
    (u values): each piece is C2, the same geometry (``Geom_BSplineSurface.Segment`` of a copy)."""
    u0, u1, v0, v1 = surface.Bounds()
    pieces = []
    for a, b in zip(breaks[:-1], breaks[1:]):
        piece = surface.Copy()
        piece.Segment(max(float(a), u0), min(float(b), u1), v0, v1)
        pieces.append(piece)
    return pieces
