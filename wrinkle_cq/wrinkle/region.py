"""The wrinkle region as an (s, t) grid: N points along C times M along each geodesic.

``s`` is arc length on C (mm), ``t`` the geodesic distance from C (mm, 0..extent). Every grid
point lies exactly on the shell: the fan's geodesics are sampled at the t values (cubic
Hermite between their steps) and projected back onto the face they are on with Newton, so
points and normals are the surface's own. No operator formula lives here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError


@dataclass
class Region:
    """Grid of the wrinkle region.

    Attributes
    ----------
    s : (N,) arc length on C of each geodesic (mm); L the length of C; closed: C is a loop
    t : (M,) geodesic distance from C (mm), t[0] = 0, t[-1] = extent
    tt : (N, M) the geodesic distance of each grid point: ``t``, except on a geodesic that met a
        free boundary before the extent, whose samples are spread over its reach
    points, normals : (N, M, 3) on the shell (normals oriented by the faces)
    uv : (N, M, 2) and faces : (N, M) where each point lies
    reach : (N,) how far each geodesic got (< extent where it met a free boundary)
    """

    s: np.ndarray
    t: np.ndarray
    tt: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    uv: np.ndarray
    faces: np.ndarray
    reach: np.ndarray
    extent: float
    L: float
    closed: bool


def region_from_fan(fan, extent: float, samples_t: int) -> Region:
    """Sample a :class:`~wrinkle_cq.geodesics.fan.Fan` at ``samples_t`` equispaced geodesic
    distances from 0 to ``extent``. A geodesic that met a free boundary before the extent is
    sampled equispaced over its reach instead (:attr:`Region.tt` holds the true distances, and
    :attr:`Region.reach` how far each got), so the grid stays rectangular."""
    if samples_t < 2:
        raise ParameterError(f"need at least 2 samples along the geodesics, got {samples_t}")
    shell = fan.boundary.shell
    t = np.linspace(0.0, float(extent), samples_t)
    N = len(fan)
    pts = np.empty((N, samples_t, 3))
    nrm = np.empty((N, samples_t, 3))
    uv = np.empty((N, samples_t, 2))
    faces = np.empty((N, samples_t), dtype=int)
    reach = np.array([g.length for g in fan])
    tt = t[None, :] * np.minimum(reach / float(extent), 1.0)[:, None]
    # Hermite samples of every geodesic, then one Newton projection per face for all of them
    uvg = np.empty((N, samples_t, 2))
    for i, g in enumerate(fan):
        pts[i], _ = g.at(tt[i])
        k = np.clip(np.searchsorted(g.arclength, tt[i], side="right") - 1, 0, len(g.arclength) - 1)
        faces[i], uvg[i] = g.faces[k], g.uv[k]  # the logged step at or before each sample
    for f in np.unique(faces):
        m = faces == f
        surf = shell.surface(int(f))
        pr = surf.project(pts[m], uvg[m], classify=False)
        pts[m], uv[m] = pr.point, pr.uv
        nrm[m] = surf.normal(pr.uv[:, 0], pr.uv[:, 1])
    return Region(
        np.asarray(fan.s, dtype=float),
        t,
        tt,
        pts,
        nrm,
        uv,
        faces,
        reach,
        float(extent),
        float(fan.boundary.length),
        bool(fan.boundary.closed),
    )
