"""The forme's report of a registered half: its centre-line polylines and outline parts'
lengths (3D and flat), where its largest length error lies, its distance from the mean forme;
and the mean forme's own figures. Units: mm and mm².
"""

from __future__ import annotations

import numpy as np

from .centre_line import CentreLine, on_polylines
from .export import Pattern
from .registration import distance


def largest_distortion(P, T, lerr, back, toe, up) -> dict:
    """Where the largest length error lies: its 3D point, its fraction of the length from the
    back to the toe, of the height from the feather line to the top line, and a word."""
    worst = int(np.argmax(lerr))
    p = P[T[worst]].mean(axis=0)
    axis = toe - back
    f_len = float(np.clip((p - back) @ axis / (axis @ axis), 0.0, 1.0))
    z = P @ up
    f_h = float((p @ up - z.min()) / max(np.ptp(z), 1e-12))
    word = "toe" if f_len > 0.75 else "heel" if f_len < 0.25 else "waist"
    if f_h > 0.8:
        word += ", near the top line"
    elif f_h < 0.2:
        word += ", near the feather line"
    return {
        "point": p.tolist(),
        "length_fraction": f_len,
        "height_fraction": f_h,
        "region": word,
        "length_error": float(lerr[worst]),
    }


def outline_parts(pat: Pattern, point, normal, up, lines=None):
    """The flat centre-line polylines of a half, and the lengths (3D mesh, flat; mm) of its
    outline's parts: ``centre`` (on the plane, or on the polylines ``lines`` of a centre curve),
    ``top`` and ``feather`` (the rest, above and below the middle height along ``up``)."""
    import igl

    loop = np.asarray(igl.boundary_loop(np.ascontiguousarray(pat.triangles, dtype=np.int64)), dtype=np.int64)
    P, U = pat.points3d[loop], pat.flat[loop]
    size = max(float(np.ptp(pat.points3d, axis=0).max()), 1.0)
    tol = max(1e-4 * size, 2.0 * pat.report.get("deflection", 0.0))
    on = np.abs((P - point) @ normal) <= tol if lines is None else on_polylines(P, lines, tol)
    h = P @ up
    mid = 0.5 * (h.min() + h.max())
    nxt = np.roll(np.arange(len(loop)), -1)
    seg_on = on & on[nxt]
    kinds = np.where(seg_on, "centre", np.where(0.5 * (h + h[nxt]) > mid, "top", "feather"))
    d3 = np.linalg.norm(P[nxt] - P, axis=1)
    d2 = np.linalg.norm(U[nxt] - U, axis=1)
    lengths = {k: [float(d3[kinds == k].sum()), float(d2[kinds == k].sum())] for k in ("centre", "top", "feather")}
    lines, cur = [], []
    for i in range(len(loop)):
        if seg_on[i]:
            cur = cur or [U[i]]
            cur.append(U[nxt[i]])
        elif cur:
            lines.append(np.array(cur))
            cur = []
    if cur:
        if lines and seg_on[0]:  # the run through the loop's start
            lines[0] = np.vstack([np.array(cur), lines[0][1:]])
        else:
            lines.append(np.array(cur))
    return lines, lengths


def half_report(
    pat: Pattern, n_faces: int, plain: dict, mean: np.ndarray, cl: CentreLine, toe3, back3, up
) -> tuple[list, dict]:
    """A registered half's flat centre-line polylines and its report: areas and errors (``plain``:
    the plain pattern's errors), outline parts' lengths against 3D, the largest distortion, the
    distance (mm) of the ``mean`` forme from its outline."""
    flat_lines, lengths = outline_parts(pat, cl.point, cl.normal, up, cl.lines)
    P, T = pat.points3d, pat.triangles
    lerr = np.max(np.abs(pat.stretch() - 1.0), axis=1)
    dist = distance(mean, pat.outline[0])
    r = pat.report
    return flat_lines, {
        "faces": n_faces,
        "area": r["area"],
        "length_error": r["length_error"],
        "area_error": r["area_error"],
        "plain": plain,
        "spread": r.get("spread"),
        "outline": {
            k: {"3d": v[0], "flat": v[1], "error": (v[1] / v[0] - 1.0) if v[0] else None} for k, v in lengths.items()
        },
        "largest_distortion": largest_distortion(P, T, lerr, back3, toe3, up),
        "mean_distance": {"max": float(dist.max()), "mean": float(dist.mean())},
    }


def mean_report(mean: np.ndarray, inside_arcs: np.ndarray, outside: Pattern) -> dict:
    """The mean forme's area (mm²) and the halves' spread: the distance (mm) of the inside's
    resampled outline from the registered outside's."""
    spread = distance(inside_arcs, outside.outline[0])
    return {
        "area": float(0.5 * abs(np.sum(mean[:, 0] * np.roll(mean[:, 1], -1) - np.roll(mean[:, 0], -1) * mean[:, 1]))),
        "halves_spread": {"max": float(spread.max()), "mean": float(spread.mean())},
    }
