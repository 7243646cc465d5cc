"""Closest points on a face's surface: vectorised Newton from a uv guess or a sampled seed.

:func:`project` minimises ``|S(u, v) - P|^2 / 2`` over the untrimmed surface of a
:class:`~wrinkle_cq.geometry.surface.FaceSurface` for many points at once, then classifies the
foot points against the trim. Checked against ``GeomAPI_ProjectPointOnSurf`` in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import differential as dg


@dataclass
class Projection:
    """Closest points on a face: uv (n, 2), point (n, 3), distance (n,) mm, inside the trim (n,)."""

    uv: np.ndarray
    point: np.ndarray
    distance: np.ndarray
    inside: np.ndarray
    converged: np.ndarray


class SeedGrid:
    """An n x n grid over a face's uv box and a KD-tree of its points: the start of Newton for a
    point without a uv guess."""

    def __init__(self, fs, n: int = 48):
        from scipy.spatial import cKDTree  # (loaded when first needed)

        u0, u1, v0, v1 = fs.uv_bounds
        uu, vv = np.meshgrid(np.linspace(u0, u1, n), np.linspace(v0, v1, n), indexing="ij")
        self.uv = np.column_stack([uu.ravel(), vv.ravel()])
        self.tree = cKDTree(fs.point(self.uv[:, 0], self.uv[:, 1]))

    def nearest(self, P) -> np.ndarray:
        """The grid uv (n, 2) nearest each point."""
        _, idx = self.tree.query(P)
        return self.uv[idx].copy()


def project(
    fs,
    points,
    uv_guess=None,
    *,
    tol: float = 1e-10,
    max_iter: int = 60,
    classify: bool = True,
    seeds: SeedGrid | None = None,
) -> Projection:
    """Closest points on the (untrimmed) face surface to 3D ``points`` (n, 3) mm.

    Newton's method on ``f(u, v) = |S(u, v) - P|^2 / 2`` from ``uv_guess``
    (n, 2), or from the nearest point of a sampled uv grid when no guess is
    given; the parameters are kept inside the face's uv box (periodic
    directions excepted). ``inside`` tells whether the foot point lies inside
    the trim (all True with ``classify=False``, which skips that test); ``converged``
    whether Newton met ``tol`` (in uv) in ``max_iter``. ``seeds``: the face's :class:`SeedGrid`
    (made here when not given).
    """
    P = np.atleast_2d(np.asarray(points, dtype=float))
    if uv_guess is None:
        uv = (seeds or SeedGrid(fs)).nearest(P)
    else:
        uv = np.atleast_2d(np.asarray(uv_guess, dtype=float)).copy()
    u0, u1, v0, v1 = fs.uv_bounds
    lo = np.array([-np.inf if fs.u_period else u0, -np.inf if fs.v_period else v0])
    hi = np.array([np.inf if fs.u_period else u1, np.inf if fs.v_period else v1])
    uv = np.clip(uv, lo, hi)
    conv = np.zeros(len(P), dtype=bool)
    active = np.arange(len(P))
    for _ in range(max_iter):
        if active.size == 0:
            break
        D = fs.derivatives(uv[active, 0], uv[active, 1], 2)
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
    foot = fs.point(uv[:, 0], uv[:, 1])
    dist = np.linalg.norm(foot - P, axis=1)
    inside = fs.inside(uv[:, 0], uv[:, 1]) if classify else np.ones(len(P), dtype=bool)
    return Projection(uv, foot, dist, inside, conv)
