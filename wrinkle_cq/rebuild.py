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
from OCP.GeomAbs import GeomAbs_Shape
from OCP.GeomAPI import GeomAPI_PointsToBSplineSurface, GeomAPI_ProjectPointOnSurf
from OCP.Extrema import Extrema_ExtAlgo
from OCP.gp import gp_Pnt
from OCP.TColgp import TColgp_Array2OfPnt

from .errors import GeometryError, ParameterError


def fit_patch(grid: np.ndarray, tolerance: float = 0.01, closed: bool = False, max_degree: int = 8,
              method: str = "interpolate"):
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
        approx.Init(arr, Approx_ParametrizationType.Approx_ChordLength, 3, max_degree, GeomAbs_Shape.GeomAbs_C2,
                    float(tolerance), bool(closed))
    else:
        raise ParameterError(f"method must be 'interpolate' or 'approximate', got {method!r}")
    if not approx.IsDone():
        raise GeometryError(f"no B-spline surface fits the grid within {tolerance} mm")
    return approx.Surface()


def _fit_closed(grid: np.ndarray, pad: int = 4):
    """Closed in U: interpolate the grid padded with ``pad`` rows from each end of the loop,
    then keep the segment from row 0 to its repetition one period later (exactly closed;
    C2 up to the padding's effect at the seam)."""
    N = grid.shape[0]
    pad = min(pad, N - 1)
    ext = np.concatenate([grid[N - pad:], grid, grid[:pad + 1]], axis=0)
    surf = fit_patch(ext, closed=False)
    if surf.NbUKnots() != ext.shape[0]:
        raise GeometryError("unexpected knot layout in the closed-loop interpolation")
    ua, ub = surf.UKnot(pad + 1), surf.UKnot(pad + N + 1)
    v0, v1 = surf.Bounds()[2:]
    surf.Segment(ua, ub, v0, v1)
    return surf


def max_deviation(surface, points: np.ndarray) -> float:
    """Largest distance (mm) from ``points`` (n, 3) to ``surface`` (orthogonal projection,
    ``GeomAPI_ProjectPointOnSurf`` initialised once, tree algorithm)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    u0, u1, v0, v1 = surface.Bounds()
    proj = GeomAPI_ProjectPointOnSurf()
    proj.Init(surface, u0, u1, v0, v1, 1e-9, Extrema_ExtAlgo.Extrema_ExtAlgo_Tree)
    worst = 0.0
    for p in pts:
        proj.Perform(gp_Pnt(*map(float, p)))
        if proj.NbPoints() == 0:
            raise GeometryError("a check point does not project onto the fitted surface")
        worst = max(worst, proj.LowerDistance())
    return worst
