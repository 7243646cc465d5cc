"""Flat cutting patterns from a set of faces (smooth or wrinkled), with a distortion report.

The faces are tessellated and their nodes merged along shared edges (:mod:`~wrinkle_cq.pattern.mesh`),
the mesh cut to a disc where it is not one (:mod:`~wrinkle_cq.pattern.cut`: ``cut=[edge indices]``
or ``cut="auto"``), and flattened by **as-rigid-as-possible** parameterisation (Liu et al.
2008) started from the **least-squares conformal map** (Lévy et al. 2002), both from libigl's
Python bindings (``igl.lscm``, ``igl.arap_precomputation`` / ``igl.arap_solve``); the
distortion report is :mod:`~wrinkle_cq.pattern.distortion`'s.

Units: mm and mm²; the flat pattern lies in the xy plane, its outer outline counter-clockwise.
The result is a :class:`~wrinkle_cq.pattern.export.Pattern` (DXF, SVG and PNG out).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import IndexOutOfRangeError, ParameterError, ShapeError
from ..geometry.shell import Shell
from ..wrinkle.report import WrinkleResult
from .cut import cut_to_disc
from .distortion import distortion_report
from .export import Pattern, triangle_stretch
from .mesh import FaceSetMesh, copy_edge_index, tessellate

MIN_DEFLECTION = 1e-5  # the finest deflection, relative to the faces' bounding-box diagonal


def flatten(
    shape: Any,
    faces: Sequence[int] | None = None,
    *,
    deflection: float | None = None,
    angle: float = 0.2,
    cut: Any = None,
    reference: Sequence[np.ndarray] = (),
    smooth: Any = None,
    iterations: int = 30,
) -> Pattern:
    """Flatten a connected set of faces to a cutting pattern.

    Parameters
    ----------
    shape : shape (CadQuery/build123d/OCP) or a :class:`~wrinkle_cq.wrinkle.report.WrinkleResult` (then
        the wrinkled shape, the wrinkle region's boundary and strip geodesics as reference lines,
        and the smooth source shape for the extra-material comparison)
    faces : face indices (``wrinkle-cq inspect``); default all faces
    deflection : tessellation chord deflection (mm); default 2e-4 x the bounding-box diagonal,
        at least :data:`MIN_DEFLECTION` times it
    angle : angular deflection (rad)
    cut : where to cut a set that is not a disc: B-rep edge indices (interior edges), or ``"auto"``
    reference : 3D polylines (mm) on the faces to map onto the pattern (layer ``REFERENCE``)
    smooth : ``(shape, faces)`` of the same piece before wrinkling (or a shape: all faces), to
        report the extra material of this pattern against it
    iterations : ARAP local-global iterations after the LSCM start

    Returns
    -------
    Pattern ; ``report`` holds the 3D areas (exact B-rep and mesh), the flat area, per-edge
    lengths (exact, mesh, flat), the max and mean length and area errors, flipped triangles,
    and ``extra_material`` {mm2, percent} when ``smooth`` is given.
    """
    if isinstance(shape, WrinkleResult):
        shape, reference, smooth = _result_inputs(shape, faces, reference, smooth)
    shell = Shell.of(shape)
    faces = _face_set(shell, faces)
    deflection = _checked_deflection(shell, faces, deflection)
    mesh = tessellate(shell, faces, deflection, angle)
    P, T, loop = cut_to_disc(shell, faces, mesh, cut)
    U, U_lscm = _lscm_arap(P, T, loop, iterations)
    U = _orient(U, P, T)
    sv = triangle_stretch(P, U, T)
    pattern = Pattern(outlines(U, T), {}, [], P, U, T)
    bchains = _boundary_chains(shell, faces, mesh)
    pattern.edges.update({ei: map_points(P[ch], P, U, T) for ei, ch in bchains.items()})
    pattern.reference = [
        piece
        for r in reference
        if len(r) > 1
        for piece in _split_at_cuts(np.asarray(r, dtype=float), map_points(np.asarray(r, dtype=float), P, U, T))
    ]
    pattern.report = distortion_report(shell, faces, bchains, P, U, T, sv, U_lscm, deflection)
    for row in pattern.report["boundary_edges"]:
        fl = pattern.edges.get(row["edge"])
        row["flat"] = None if fl is None else float(np.sum(np.linalg.norm(np.diff(fl, axis=0), axis=1)))
    if smooth is not None:
        pattern.report["extra_material"] = _extra_material(pattern, smooth, deflection, angle, cut, iterations)
    pattern.view_ready()  # its parts made again, now that it is complete
    return pattern


def _result_inputs(res: WrinkleResult, faces, reference, smooth):
    """A wrinkle result's shape, the reference lines with its own, and the smooth shape to compare
    with (its source, when flattening all of a whole shell: not a patch, no faces given)."""
    shape = res.topods_shape
    reference = list(reference) + _result_references(res)
    patch_only = bool(res.report.get("parameters", {}).get("patch_only"))
    if smooth is None and getattr(res, "source", None) is not None and faces is None and not patch_only:
        smooth = res.topods_source  # the whole wrinkled shell against the whole smooth one
    return shape, reference, smooth


def _face_set(shell: Shell, faces) -> list[int]:
    """The face indices to flatten (default all, of one body), checked: existing, distinct, connected."""
    if faces is None and len(shell.components) > 1:
        bodies = "; ".join(
            f"{c[0]}..{c[-1]}" if c == list(range(c[0], c[-1] + 1)) else ",".join(map(str, c))
            for c in shell.components[:6]
        )
        raise ShapeError(
            f"the shape holds {len(shell.components)} bodies (unconnected shells: faces {bodies}): "
            "flatten the faces of one (faces=[...] / --faces I,J)"
        )
    faces = list(range(shell.n_faces)) if faces is None else [int(f) for f in faces]
    for f in faces:
        if not 0 <= f < shell.n_faces:
            raise IndexOutOfRangeError(f"face {f} does not exist (the shape has faces 0..{shell.n_faces - 1})")
    if len(set(faces)) != len(faces) or not faces:
        raise ParameterError("faces must be distinct face indices")
    _check_connected(shell, faces)
    return faces


def _checked_deflection(shell: Shell, faces, deflection) -> float:
    """The chord deflection (mm): default 2e-4 of the faces' bounding-box diagonal, at least
    :data:`MIN_DEFLECTION` times it (and 1e-6 mm)."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    for f in faces:
        BRepBndLib.Add_s(shell.faces[f], box)
    size = float(np.sqrt(box.SquareExtent()))
    if deflection is None:
        deflection = 2e-4 * size
    least = max(MIN_DEFLECTION * size, 1e-6)
    if not np.isfinite(deflection) or not deflection >= least:
        raise ParameterError(
            f"deflection must be >= {least:.3g} mm ({MIN_DEFLECTION:g} times the size of these "
            f"faces, {size:.4g} mm), got {deflection}"
        )
    return deflection


def _lscm_arap(P, T, loop, iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """The flat map (n, 2) mm of the disc mesh, and its LSCM start: LSCM with two far-apart
    boundary points pinned at their 3D distance, then ``iterations`` ARAP steps."""
    import igl

    i0 = loop[0]
    i1 = loop[int(np.argmax(np.linalg.norm(P[loop] - P[i0], axis=1)))]
    d = float(np.linalg.norm(P[i1] - P[i0]))
    U, _ = igl.lscm(P, T, np.array([i0, i1], dtype=np.int64), np.array([[0.0, 0.0], [d, 0.0]]))
    U_lscm = U.copy()
    if iterations > 0:
        data = igl.ARAPData()
        data.max_iter = int(iterations)
        # one vertex pinned where LSCM put it (the global step's Laplacian is then regular)
        igl.arap_precomputation(P, T, 2, np.array([i0], dtype=np.int32), data)
        U = igl.arap_solve(U[[i0]], data, U)
    return U, U_lscm


def _boundary_chains(shell: Shell, faces, mesh: FaceSetMesh) -> dict:
    """The boundary B-rep edges' node chains, by the shell's edge index (those meshed)."""
    bchains = {}
    for ei in _boundary_edges(shell, faces):
        ci = copy_edge_index(shell, mesh.copy, ei)
        if ci in mesh.chains:
            bchains[ei] = mesh.chains[ci]
    return bchains


def _extra_material(pattern: Pattern, smooth, deflection, angle, cut, iterations) -> dict:
    """The pattern's extra material (mm², %) against the smooth piece's, flattened alike; the
    smooth piece is cut automatically when this one needed a cut (edge indices differ)."""
    s_shape, s_faces = smooth if isinstance(smooth, tuple) else (smooth, None)
    sp = flatten(
        s_shape,
        s_faces,
        deflection=deflection,
        angle=angle,
        cut=None if cut is None else "auto",
        iterations=iterations,
    )
    extra = pattern.report["area"]["flat"] - sp.report["area"]["flat"]
    return {
        "mm2": extra,
        "percent": 100.0 * extra / sp.report["area"]["flat"],
        "smooth_flat_area": sp.report["area"]["flat"],
        "smooth_exact_area": sp.report["area"]["exact"],
        "exact_area_increase": pattern.report["area"]["exact"] - sp.report["area"]["exact"],
    }


def _boundary_edges(shell, faces):
    fs = set(faces)
    return [
        ei
        for ei in range(shell.n_edges)
        if sum(1 for f in shell.edge_faces[ei] if f in fs) == 1 and not shell.is_degenerated(ei)
    ]


def _check_connected(shell, faces):
    fs = set(faces)
    seen, todo = {faces[0]}, [faces[0]]
    while todo:
        f = todo.pop()
        for ei in shell.face_edges[f]:
            for g in shell.edge_faces[ei]:
                if g in fs and g not in seen:
                    seen.add(g)
                    todo.append(g)
    if len(seen) != len(fs):
        rest = sorted(fs - seen)
        raise ShapeError(f"faces {sorted(seen)} and {rest} are not connected: flatten each piece on its own")


def _orient(U, P, T):
    """Mirror the flat map if most triangles came out clockwise (the pattern seen from the
    faces' normal side is counter-clockwise)."""
    a = U[T[:, 1]] - U[T[:, 0]]
    b = U[T[:, 2]] - U[T[:, 0]]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    if np.sum(cross < 0) > np.sum(cross > 0):
        U = U * np.array([1.0, -1.0])
    return U - U.min(axis=0)


def outlines(U, T):
    import igl

    loops = [U[np.asarray(lp)] for lp in igl.boundary_loop_all(T)]
    area = [0.5 * np.sum(lp[:, 0] * np.roll(lp[:, 1], -1) - np.roll(lp[:, 0], -1) * lp[:, 1]) for lp in loops]
    order = np.argsort(-np.abs(area))
    out = []
    for i in order:
        lp = loops[i]
        out.append(lp if (area[i] > 0) == (i == order[0]) else lp[::-1])
    return out


def _split_at_cuts(Q, flat):
    """Split a mapped polyline where it jumps across a cut (flat step far longer than in 3D)."""
    d3 = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    d2 = np.linalg.norm(np.diff(flat, axis=0), axis=1)
    breaks = np.flatnonzero(d2 > 3.0 * d3 + 1.0) + 1
    return [p for p in np.split(flat, breaks) if len(p) > 1]


def map_points(Q, P, U, T):
    """Flat images of 3D points on the mesh: the nearest of a few candidate triangles (by
    centroid), barycentric coordinates of the projection into its plane."""
    from scipy.spatial import cKDTree

    cen = P[T].mean(axis=1)
    k = min(12, len(T))
    _, cand = cKDTree(cen).query(Q, k=k)
    cand = np.atleast_2d(cand)
    out = np.empty((len(Q), 2))
    for i, q in enumerate(Q):
        best, img = np.inf, None
        for t in cand[i]:
            a, b, c = P[T[t]]
            v0, v1, v2 = b - a, c - a, q - a
            d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
            d20, d21 = v2 @ v0, v2 @ v1
            den = d00 * d11 - d01 * d01
            if den <= 0:
                continue
            y = (d11 * d20 - d01 * d21) / den
            z = (d00 * d21 - d01 * d20) / den
            bc = np.clip(np.array([1 - y - z, y, z]), 0.0, 1.0)
            bc /= bc.sum()
            dist = np.linalg.norm(bc @ P[T[t]] - q)
            if dist < best:
                best, img = dist, bc @ U[T[t]]
        out[i] = img
    return out


def _result_references(res) -> list:
    """Reference lines of a wrinkle result: the strip geodesics (every side of a strip for the
    energy operator, at most 32 evenly chosen for the parametric one)."""
    geos = res.report.get("geodesics", [])
    if not geos:
        return []
    if res.report.get("operator") == "energy":
        n = res.report["parameters"]["strips"]
        per_side = {}
        for g in geos:
            per_side.setdefault(g.get("side"), []).append(g)
        out = []
        for lst in per_side.values():
            q = max(1, (len(lst) - (0 if res.report["boundary"]["closed"] else 1)) // n)
            out += [np.asarray(g["points"]) for g in lst[::q]]
        return out
    step = max(1, len(geos) // 32)
    return [np.asarray(g["points"]) for g in geos[::step]]
