"""The checks both wrinkle operators make before and while they build (one-line errors).

A manifold shell near the origin (:func:`check_shell`), a grid that fits in memory
(:func:`check_memory`), a fan that neither folds nor runs out of the surface before the extent
(:func:`checked_fan`), an amplitude below the smallest radius of curvature (:func:`check_amplitude`)
and a common displacement direction on an interior C (:func:`crease_bisectors`).
"""

from __future__ import annotations

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib

from ..errors import GeometryError, ParameterError, ShapeError
from ..geodesics.fan import Fan, fold_distance
from ..validation import memory_room


def check_shell(shell) -> None:
    """The wrinkle operators need a manifold shell near the origin (one connected component)."""
    box = Bnd_Box()
    BRepBndLib.Add_s(shell.shape, box)
    x0, y0, z0, x1, y1, z1 = box.Get()
    size = float(np.sqrt(box.SquareExtent()))
    far = float(np.linalg.norm([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)]))
    if size > 0 and far > 1e3 * size:
        raise GeometryError(
            f"the model ({size:.3g} mm across) lies {far:.3g} mm from the origin, over 1000 times its "
            "size: the fit check loses precision there (a 100 mm cap 1.7e6 mm away misses 0.01 mm by "
            "2.5 mm); move it near the origin first"
        )
    nm = shell.non_manifold_edges()
    if nm:
        raise ShapeError(
            f"edge {nm[0]} is shared by {len(shell.edge_faces[nm[0]])} faces (non-manifold): the "
            "wrinkle operators need a manifold shell; split the model into manifold shells"
        )


def check_memory(N: int, M: int, sides: int) -> None:
    """Refuse, before allocating, a grid that would not fit in the memory this process may use
    (:func:`wrinkle_cq.validation.memory_room`: the machine's, or ``ulimit``'s soft limits; an
    estimate: the region and check grids with their points, normals, uv and faces, ~2 KB a
    sample all told, counting the geodesics' logs)."""
    need = float(N) * float(M) * 3.0 * sides * 2048.0
    have, what = memory_room()
    if have is None:
        return
    if need > 0.8 * have:
        raise ParameterError(
            f"the wrinkle grid ({N} x {M} samples per side) would need about {need / 2**30:.1f} GiB, "
            f"more than {what}; use fewer samples (samples_t, samples_per_wave) or a shorter "
            "boundary"
        )


def checked_fan(geos, s, sd, b, e, patch_only, warnings):
    """A fan with its fold distance; refuses an extent past the fold, and (unless
    ``patch_only``) geodesics that meet a free boundary before the extent."""
    fan = Fan(geos, s=s, side=sd, boundary=b)
    fan.fold_distance, fan.fold_pair = fold_distance(fan, closed=b.closed)
    if fan.fold_distance is not None and fan.fold_distance < e:
        limit = np.floor(fan.fold_distance * 10) / 10
        i, j = fan.fold_pair
        if limit <= 0:
            raise GeometryError(
                f"the geodesics from C cross right at C ({fan.fold_distance:.3g} mm from it, between "
                f"s = {fan.s[i]:.1f} and {fan.s[j]:.1f} mm): C bends too sharply there for any extent; "
                "smooth C or wrinkle the other side"
            )
        raise GeometryError(
            f"extent {e:g} mm folds at {fan.fold_distance:.1f} mm on this surface "
            f"(neighbouring geodesics from s = {fan.s[i]:.1f} and {fan.s[j]:.1f} mm cross); "
            f"use <= {limit:g} mm"
        )
    short = [(si, g) for si, g in zip(s, fan) if g.length < e - 1e-9]
    if short:
        si, g = min(short, key=lambda x: x[1].length)
        msg = (
            f"{len(short)} geodesic(s) from C reach a free boundary before the extent {e:g} mm (the shortest, "
            f"from s = {si:.1f} mm, at {g.length:.2f} mm)"
        )
        limit = np.floor(g.length * 10) / 10
        if not patch_only and limit <= 0:
            raise GeometryError(
                f"{msg}: it runs out of the surface at once, where C meets the free boundary (an end "
                "of C on a corner of the boundary: the next free edge turns away from the geodesic); "
                "use a C whose ends meet the boundary at right angles, or patch_only (--patch-only)"
            )
        if not patch_only:
            raise GeometryError(
                f"{msg}: the region cannot be cut out of the shell there; use extent <= "
                f"{limit:g} mm, or patch_only (--patch-only)"
            )
        warnings.append(f"{msg}; the decay is kept as (1 - t/e), so the patch does not meet zero there")
    return fan


def curvature_limit(shell, reg) -> float:
    """The smallest radius of curvature (mm) over the region ``reg``'s grid points (inf where
    the region is flat): the largest amplitude that keeps the wrinkled surface from
    intersecting itself."""
    kmax = 0.0
    for fv in np.unique(reg.faces):
        m = reg.faces == fv
        smp = shell.surface(int(fv)).sample(reg.uv[m][:, 0], reg.uv[m][:, 1])
        kmax = max(kmax, float(np.max(np.abs(smp.H) + np.sqrt(np.maximum(smp.H**2 - smp.K, 0.0)))))
    return 1.0 / kmax if kmax > 0 else float("inf")


def check_amplitude(shell, reg, a_max: float) -> None:
    """Refuse an amplitude ``a_max`` (mm) at or above the smallest radius of curvature in the
    region ``reg`` (a larger bulge would make the wrinkled surface intersect itself)."""
    r = curvature_limit(shell, reg)
    if a_max >= r:
        raise GeometryError(
            f"amplitude {a_max:g} mm exceeds the smallest radius of curvature in the region "
            f"({r:.2f} mm): the wrinkled surface would intersect itself"
        )


def crease_bisectors(b, sides, stations: dict) -> dict:
    """For C wrinkled on both sides: per key of ``stations`` (arc lengths on C, mm), the unit
    bisector of the two sides' normals there, the one direction C itself moves along; {} for one
    side. Refuses a crease of 90 deg or more (no common direction)."""
    if len(sides) != 2:
        return {}
    out = {}
    for key, sv in stations.items():
        nl, nr = (b.start_frames(sv, sd).normal for sd in sides)
        if np.min(np.sum(nl * nr, axis=1)) <= 0.05:
            raise GeometryError(
                "the faces on the two sides of C meet at a crease of 90 deg or more: there is no "
                "common wrinkle direction along C; wrinkle one side with patch_only"
            )
        out[key] = (nl + nr) / np.linalg.norm(nl + nr, axis=1)[:, None]
    return out
