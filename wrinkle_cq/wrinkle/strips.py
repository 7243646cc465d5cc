"""Strips of a wrinkle region and their total Gaussian curvature (paper §4.1, Figs. 10-11).

``strips + 1`` geodesics of length e leave C orthogonally at equispaced arc lengths; strip k is
the four-sided patch between geodesics k and k+1, C and the geodesic offset curve (which joins
the geodesics' end points). Each strip gets

* ``LG`` (mm), its length on C, and ``LO`` (mm), its length on the offset curve;
* ``K`` = ∬ K dA by **Gauss-Bonnet**, the paper's method (dimensionless):

      ∬_R K dA = 2π - Σ_i ε_i      (R a geodesic polygon, ε_i its signed exterior angles),

  the discrete form of ``∬K = π - θ2 - θ3 - ∫_C κg ds - ∫_O κg ds`` (paper eq. of Fig. 10):
  C and the offset curve are polylines of points on the surface, and the turning at each
  vertex ``π - φ(P_i)`` (paper Fig. 11: the angle of the neighbours' projections onto the
  tangent plane at P_i) is taken with its sign from the surface normal; the two geodesic sides
  have κg = 0 and enter through their exact tangents at the four corners (right angles on C
  by construction, θ2 and θ3 by vector arithmetic at the offset curve). The error is O(h²) in
  the spacing h of the polylines;
* ``K_quadrature`` = ∬ K dA and ``K_abs`` = ∬ |K| dA by direct quadrature over the strip's
  (s, t) grid (cells as two triangles, K averaged over the corners; O(h²)), an independent
  cross-check.

Conventions: the strip is traversed C forward, out along geodesic k+1, back along the offset
curve, in along geodesic k; it is positively oriented about the face normal N when the
geodesics leave C to its left (``N x T``), and the sign is corrected for the right side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError, ParameterError
from .region import region_from_fan


@dataclass
class Strips:
    """Per-strip measures of a region cut by geodesics (arrays of length ``n`` strips).

    Attributes
    ----------
    K : ∬ K dA by Gauss-Bonnet (signed, dimensionless)
    K_quadrature : ∬ K dA by quadrature; K_abs : ∬ |K| dA by quadrature
    LG, LO : lengths on C and on the offset curve (mm); area : strip areas (mm², quadrature)
    s : (n + 1,) arc lengths on C of the strip sides (mm); closed: C is a loop (side n = side 0)
    """

    K: np.ndarray
    K_quadrature: np.ndarray
    K_abs: np.ndarray
    LG: np.ndarray
    LO: np.ndarray
    area: np.ndarray
    s: np.ndarray
    closed: bool

    def __len__(self) -> int:
        return len(self.K)


def signed_angle(a: np.ndarray, b: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Signed angle (rad, in (-π, π]) from ``a`` to ``b`` about the unit normal ``n``, after
    projecting both onto the plane normal to ``n`` (arrays (k, 3))."""
    a = a - np.sum(a * n, axis=1)[:, None] * n
    b = b - np.sum(b * n, axis=1)[:, None] * n
    return np.arctan2(np.sum(np.cross(a, b) * n, axis=1), np.sum(a * b, axis=1))


def polyline_turning(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Turning angles ``π - φ(P_i)`` (signed about N) at the interior vertices of a polyline on
    a surface (paper Fig. 11): their sum approximates ∫ κg ds between the end vertices."""
    if len(points) < 3:
        return np.zeros(0)
    return signed_angle(points[1:-1] - points[:-2], points[2:] - points[1:-1], normals[1:-1])


def gauss_bonnet(c_pts, c_nrm, o_pts, o_nrm, d_start, t_end) -> float:
    """∬ K dA of one strip by Gauss-Bonnet.

    Parameters
    ----------
    c_pts, c_nrm : (p, 3) points and unit normals on C from side k to side k+1 (p >= 2)
    o_pts, o_nrm : (p', 3) points and normals on the offset curve from side k to side k+1
    d_start : (2, 3) unit start tangents of geodesics k and k+1 (orthogonal to C)
    t_end : (2, 3) unit tangents of geodesics k and k+1 at their end points (on the offset)

    Returns
    -------
    float : 2π - Σ exterior angles of the positively oriented (left-side) strip polygon.
    """
    ext = [polyline_turning(c_pts, c_nrm).sum(), polyline_turning(o_pts[::-1], o_nrm[::-1]).sum()]
    one = lambda v: np.asarray(v, dtype=float)[None, :]  # noqa: E731
    # corner C(s_{k+1}): C's last chord -> geodesic k+1 out
    ext.append(signed_angle(one(c_pts[-1] - c_pts[-2]), one(d_start[1]), one(c_nrm[-1]))[0])
    # corner at the end of geodesic k+1: its tangent -> the offset's chord back towards k
    ext.append(signed_angle(one(t_end[1]), one(o_pts[-2] - o_pts[-1]), one(o_nrm[-1]))[0])
    # corner at the end of geodesic k: the offset's last chord -> geodesic k back (reversed)
    ext.append(signed_angle(one(o_pts[0] - o_pts[1]), one(-t_end[0]), one(o_nrm[0]))[0])
    # corner C(s_k): geodesic k arriving (reversed) -> C's first chord
    ext.append(signed_angle(one(-d_start[0]), one(c_pts[1] - c_pts[0]), one(c_nrm[0]))[0])
    return float(2.0 * np.pi - np.sum(ext))


def cell_areas(P: np.ndarray) -> np.ndarray:
    """Areas (mm²) of the (a-1, b-1) cells of an (a, b, 3) grid of points, each cell split
    into two triangles."""
    p00, p10, p01, p11 = P[:-1, :-1], P[1:, :-1], P[:-1, 1:], P[1:, 1:]
    return 0.5 * (
        np.linalg.norm(np.cross(p10 - p00, p11 - p00), axis=-1)
        + np.linalg.norm(np.cross(p11 - p00, p01 - p00), axis=-1)
    )


def _grid_quadrature(P: np.ndarray, K: np.ndarray):
    """∬ K dA, ∬ |K| dA and the area over a (a, b, 3) grid of surface points with K (a, b):
    each cell split into two triangles, K averaged over its four corners (O(h²))."""
    area = cell_areas(P)
    km = 0.25 * (K[:-1, :-1] + K[1:, :-1] + K[:-1, 1:] + K[1:, 1:])
    ka = 0.25 * (np.abs(K[:-1, :-1]) + np.abs(K[1:, :-1]) + np.abs(K[:-1, 1:]) + np.abs(K[1:, 1:]))
    return float(np.sum(area * km)), float(np.sum(area * ka)), float(np.sum(area))


def strips_from_fan(fan, frames, strips: int, sub: int, extent: float, samples_t: int) -> Strips:
    """Measure ``strips`` strips from a fan of ``strips * sub (+1 on an open C)`` geodesics
    traced from the start ``frames`` (a :class:`~wrinkle_cq.geometry.boundary.StartFrame`); geodesic
    ``k * sub`` is side k of the strips, the others refine the polylines and the quadrature."""
    b = fan.boundary
    closed = bool(b.closed)
    nside = strips * sub + (0 if closed else 1)
    if sub < 2 or sub % 2 or samples_t < 3 or samples_t % 2 == 0:
        raise ParameterError(
            f"need an even sub >= 2 and an odd samples_t >= 3 (Richardson halving), got {sub}, {samples_t}"
        )
    if len(fan) != nside:
        raise ParameterError(f"the fan has {len(fan)} geodesics, expected {nside}")
    short = [g.length for g in fan if g.length < extent - 1e-9]
    if short:
        raise GeometryError(
            f"{len(short)} geodesic(s) of the strips reach a free boundary before the extent "
            f"{extent:g} mm (the shortest at {min(short):.2f} mm): the strips are not four-sided; "
            f"use extent <= {np.floor(min(short) * 10) / 10:g} mm"
        )
    # orientation: +1 when the geodesics leave C to its left (N . (T x d) > 0)
    sigma = np.sign(np.sum(np.sum(np.cross(frames.tangent, frames.direction) * frames.normal, axis=1)))
    ends = np.array([g.points[-1] for g in fan])
    end_n = np.array([g.normals[-1] for g in fan])
    end_t = np.array([g.tangents[-1] for g in fan])
    reg = region_from_fan(fan, extent, samples_t)
    Kpt = np.empty(reg.faces.shape)
    for fv in np.unique(reg.faces):
        m = reg.faces == fv
        Kpt[m] = fan.boundary.shell.surface(int(fv)).sample(reg.uv[m][:, 0], reg.uv[m][:, 1]).K
    idx_all = np.arange(strips * sub + 1) % nside if closed else np.arange(nside)
    out = {k: np.empty(strips) for k in ("K", "Kq", "Ka", "LG", "LO", "A")}
    for k in range(strips):
        idx = idx_all[k * sub : (k + 1) * sub + 1]
        cp, cn = frames.point[idx], frames.normal[idx]
        op, on = ends[idx], end_n[idx]
        d0 = frames.direction[idx[[0, -1]]]
        te = end_t[idx[[0, -1]]]
        if sigma < 0:  # right side: traverse the mirror way so the polygon is positively oriented
            cn, on = -cn, -on
        # every measure on the full polylines/grid (h) and on every other point (2h): the
        # O(h^2) errors cancel in the Richardson combination (4 f_h - f_2h) / 3 -> O(h^4)
        fine = gauss_bonnet(cp, cn, op, on, d0, te)
        coarse = gauss_bonnet(cp[::2], cn[::2], op[::2], on[::2], d0, te)
        out["K"][k] = (4.0 * fine - coarse) / 3.0
        q1 = np.array(_grid_quadrature(reg.points[idx], Kpt[idx]))
        q2 = np.array(_grid_quadrature(reg.points[idx][::2, ::2], Kpt[idx][::2, ::2]))
        out["Kq"][k], out["Ka"][k], out["A"][k] = (4.0 * q1 - q2) / 3.0
        out["LG"][k] = b.length / strips
        lo1, lo2 = (float(np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1))) for q in (op, op[::2]))
        out["LO"][k] = (4.0 * lo1 - lo2) / 3.0
    s = np.linspace(0.0, b.length, strips + 1)
    return Strips(out["K"], out["Kq"], out["Ka"], out["LG"], out["LO"], out["A"], s, closed)
