"""Flat cutting patterns from a set of faces (smooth or wrinkled), with a distortion report.

The faces are tessellated (``BRepMesh_IncrementalMesh``), their nodes merged along shared
edges, and the mesh is flattened by **as-rigid-as-possible** parameterisation (Liu et al.
2008) started from the **least-squares conformal map** (Lévy et al. 2002), both from libigl's
Python bindings (``igl.lscm``, ``igl.arap_precomputation`` / ``igl.arap_solve``). A set of faces
that is not a topological disc (an annulus such as a whole shoe upper, with a top line and a
bottom line) cannot be flattened without a cut: say where (``cut=[edge indices]``) or let
``cut="auto"`` choose one (``igl.cut_to_disk``).

Distortion (per triangle): the singular values σ1 ≥ σ2 of the 2x2 map from the 3D triangle
(in its own plane) to its flat image. Length error ``max |σ - 1|``, area error ``σ1 σ2 - 1``.
Units: mm and mm²; the flat pattern lies in the xy plane, its outer outline counter-clockwise.
The result is a :class:`~wrinkle_cq.pattern.export.Pattern` (DXF, SVG and PNG out).

Size: the tessellation, the cut, the flattening and its report are one pipeline (about 500 lines
under ``ruff format``); issue 27 lists it to split (the cut and the report as their own modules).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.TopAbs import TopAbs_REVERSED

from ..errors import IndexOutOfRangeError, ParameterError, ShapeError
from ..geometry.shell import Shell
from ..geometry.tessellation import face_triangulation
from ..geometry.topology import edges_of, faces_of, make_compound
from ..wrinkle.report import WrinkleResult
from .export import Pattern, triangle_stretch


def _face_mesh(face):
    mesh = face_triangulation(face)
    if mesh is None:
        raise ShapeError("a face could not be tessellated")
    nodes, tris, tri, loc = mesh
    if face.Orientation() == TopAbs_REVERSED:
        tris = tris[:, [0, 2, 1]]
    return nodes, tris, tri, loc


def _tessellate(shell, faces, deflection, angle):
    """Mesh the faces (a copy) and merge nodes along shared edges. Returns points, triangles,
    the triangle's face index, and per B-rep edge of the set its ordered global node ids."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    copy = BRepBuilderAPI_Copy(make_compound([shell.faces[fi] for fi in faces])).Shape()
    BRepMesh_IncrementalMesh(copy, float(deflection), False, float(angle), True)
    pts, tris, polys = [], [], []
    base = 0
    for f in faces_of(copy):
        nodes, t, tri, loc = _face_mesh(f)
        pts.append(nodes)
        tris.append(t + base)
        polys.append((tri, loc, base))
        base += len(nodes)
    P = np.vstack(pts)
    T = np.vstack(tris)
    # merge coincident nodes (shared edges are meshed once, so their nodes coincide), and the
    # nodes of a shared edge's polygon on each of its faces (which differ by up to the edge's
    # tolerance on sewn files): each group becomes its lowest-numbered member
    tol = 1e-7 * max(1.0, float(np.ptp(P, axis=0).max()))
    pairs = [cKDTree(P).query_pairs(tol, output_type="ndarray").reshape(-1, 2)]
    for e in edges_of(copy):
        on = []
        for tri, loc, b in polys:
            poly = BRep_Tool.PolygonOnTriangulation_s(e, tri, loc)
            if poly is not None:
                on.append(np.array([poly.Node(i) for i in range(1, poly.NbNodes() + 1)], dtype=np.int64) - 1 + b)
        for other in on[1:]:
            if len(other) == len(on[0]):
                pairs.append(np.column_stack([on[0], other]))
    pairs = np.concatenate(pairs)
    n = len(P)
    _, label = connected_components(
        coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)), directed=False
    )
    _, keep, gid = np.unique(label, return_index=True, return_inverse=True)
    P, T = P[keep], gid[T]
    # triangles collapsed by the merge (a degenerate edge, e.g. a sphere's pole, meshed as
    # several nodes at one point) are dropped
    T = T[(T[:, 0] != T[:, 1]) & (T[:, 1] != T[:, 2]) & (T[:, 0] != T[:, 2])]
    # B-rep edges of the copy -> their node chains (via the first face carrying each)
    chains = {}
    for ei, e in enumerate(edges_of(copy)):
        for tri, loc, b in polys:
            poly = BRep_Tool.PolygonOnTriangulation_s(e, tri, loc)
            if poly is not None:
                ids = np.array([poly.Node(i) for i in range(1, poly.NbNodes() + 1)], dtype=np.int64) - 1 + b
                chains[ei] = gid[ids]
                break
    return P, T, chains, copy


def _cut_mask(T, cut_pairs):
    C = np.zeros(T.shape, dtype=bool)
    for k in range(3):
        a, b = T[:, k], T[:, (k + 1) % 3]
        key = np.minimum(a, b) * (1 << 32) + np.maximum(a, b)
        C[:, k] = np.isin(key, cut_pairs)
    return C


def _edge_keys(chain):
    a, b = chain[:-1], chain[1:]
    return np.minimum(a, b) * (1 << 32) + np.maximum(a, b)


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
    import igl

    if isinstance(shape, WrinkleResult):
        res = shape
        shape = res.topods_shape
        reference = list(reference) + _result_references(res)
        patch_only = bool(res.report.get("parameters", {}).get("patch_only"))
        if smooth is None and getattr(res, "source", None) is not None and faces is None and not patch_only:
            smooth = res.topods_source  # the whole wrinkled shell against the whole smooth one
    shell = Shell.of(shape)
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
    P, T, chains, copy = _tessellate(shell, faces, deflection, angle)
    # one orientation for all faces' triangles (IGES patches often disagree): a shared edge must
    # run opposite ways in its two triangles, or it counts as boundary
    T, _ = igl.bfs_orient(np.ascontiguousarray(T, dtype=np.int64))
    loops = igl.boundary_loop_all(T)
    chi = igl.euler_characteristic(T)
    if not loops:
        raise ShapeError("the faces form a closed surface: there is no boundary to cut along; choose a subset of faces")
    if chi != 1 or len(loops) != 1:
        interior = [ei for ei in _interior_edges(shell, faces)]
        if cut is None:
            raise ShapeError(
                f"the faces are not a topological disc ({len(loops)} boundary loops, Euler characteristic "
                f"{chi}): they cannot be flattened without a cut; cut along an interior edge joining the "
                f"loops, one of {interior[:8]} (cut=[I] / --cut I), or let it choose (cut='auto')"
            )
        if isinstance(cut, str) and cut == "auto":
            inner = _copy_interior(copy)
            path = _seam_path(P, T, loops, [chains[c] for c in chains if c in inner])
            if path is not None:
                pairs = _edge_keys(path)
            else:  # no chain of B-rep edges joins the loops: any cut to a disc (mesh edges)
                paths = igl.cut_to_disk(T)
                pairs = np.concatenate([_edge_keys(np.asarray(p, dtype=np.int64)) for p in paths if len(p) > 1])
        else:
            try:
                cut_edges = [int(ei) for ei in cut]
            except (TypeError, ValueError):
                raise ParameterError(f"cut must be 'auto' or a list of edge indices, got {cut!r}") from None
            if not cut_edges:
                raise ParameterError(f"cut is empty: give interior edges (of {interior[:8]}) or 'auto'")
            pairs = []
            for ei in cut_edges:
                if ei not in interior:
                    raise ParameterError(f"edge {ei} is not an interior edge of these faces (interior: {interior[:8]})")
                ci = _copy_edge_index(shell, copy, ei)
                if ci not in chains:
                    raise ParameterError(f"edge {ei} has no mesh on these faces to cut along")
                pairs.append(_edge_keys(chains[ci]))
            pairs = np.concatenate(pairs)
        P, T, _ = igl.cut_mesh(P, T, _cut_mask(T, pairs))
        loops = igl.boundary_loop_all(T)
        if igl.euler_characteristic(T) != 1 or len(loops) != 1:
            raise ShapeError("the cut does not make the faces a disc; cut along edges that join the boundary loops")
    P = np.ascontiguousarray(P, dtype=float)
    T = np.ascontiguousarray(T, dtype=np.int64)
    loop = np.asarray(loops[0], dtype=np.int64)
    # LSCM with two far-apart boundary points pinned at their 3D distance, then ARAP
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
    U = _orient(U, P, T)
    sv = triangle_stretch(P, U, T)
    pattern = Pattern(outlines(U, T), {}, [], P, U, T)
    # the boundary B-rep edges' node chains, by the shell's edge index
    bchains = {}
    for ei in _boundary_edges(shell, faces):
        ci = _copy_edge_index(shell, copy, ei)
        if ci in chains:
            bchains[ei] = chains[ci]
            pattern.edges[ei] = map_points(P[chains[ci]], P, U, T)
    pattern.reference = [
        piece
        for r in reference
        if len(r) > 1
        for piece in _split_at_cuts(np.asarray(r, dtype=float), map_points(np.asarray(r, dtype=float), P, U, T))
    ]
    pattern.report = _report(shell, faces, bchains, P, U, T, sv, U_lscm, deflection)
    for row in pattern.report["boundary_edges"]:
        fl = pattern.edges.get(row["edge"])
        row["flat"] = None if fl is None else float(np.sum(np.linalg.norm(np.diff(fl, axis=0), axis=1)))
    if smooth is not None:
        s_shape, s_faces = smooth if isinstance(smooth, tuple) else (smooth, None)
        # the smooth piece is cut automatically when this one needed a cut (edge indices differ)
        sp = flatten(
            s_shape,
            s_faces,
            deflection=deflection,
            angle=angle,
            cut=None if cut is None else "auto",
            iterations=iterations,
        )
        extra = pattern.report["area"]["flat"] - sp.report["area"]["flat"]
        pattern.report["extra_material"] = {
            "mm2": extra,
            "percent": 100.0 * extra / sp.report["area"]["flat"],
            "smooth_flat_area": sp.report["area"]["flat"],
            "smooth_exact_area": sp.report["area"]["exact"],
            "exact_area_increase": pattern.report["area"]["exact"] - sp.report["area"]["exact"],
        }
    pattern.view_ready()  # its parts made again, now that it is complete
    return pattern


def _copy_interior(copy) -> set:
    """Edges of the meshed copy with two faces (or a seam: one face twice): where a cut may run."""
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

    emap = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(copy, TopAbs_EDGE, TopAbs_FACE, emap)
    return {i for i, e in enumerate(edges_of(copy)) if emap.FindFromKey(e).Size() >= 2}


def _seam_path(P, T, loops, chains):
    """For two boundary loops: the shortest chain of mesh edges lying on interior B-rep edges
    (seams, face boundaries) from one loop to the other, as vertex ids; None if there is none.
    A pattern maker cuts along a seam rather than across a face."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    if len(loops) != 2 or not chains:
        return None
    a = np.concatenate([c[:-1] for c in chains])
    b = np.concatenate([c[1:] for c in chains])
    w = np.linalg.norm(P[a] - P[b], axis=1) + 1e-12
    n = len(P)
    G = coo_matrix((np.concatenate([w, w]), (np.concatenate([a, b]), np.concatenate([b, a]))), shape=(n, n)).tocsr()
    src, dst = np.asarray(loops[0]), np.asarray(loops[1])
    dist, pred, sources = dijkstra(G, directed=False, indices=src, min_only=True, return_predecessors=True)
    reach = dst[np.isfinite(dist[dst])]
    if reach.size == 0:
        return None
    v = int(reach[np.argmin(dist[reach])])
    path = [v]
    while pred[v] >= 0:
        v = int(pred[v])
        path.append(v)
    return np.array(path[::-1], dtype=np.int64)


def _copy_edge_index(shell, copy, ei: int) -> int | None:
    """The index in the copy of the shell's edge ``ei`` (matched by its midpoint)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve

    c = BRepAdaptor_Curve(shell.edges[ei])
    m = c.Value(0.5 * (c.FirstParameter() + c.LastParameter()))
    best, arg = np.inf, None
    for ci, e in enumerate(edges_of(copy)):
        cc = BRepAdaptor_Curve(e)
        q = cc.Value(0.5 * (cc.FirstParameter() + cc.LastParameter()))
        dd = m.Distance(q)
        if dd < best:
            best, arg = dd, ci
    return arg if best < 1e-6 else None


def _interior_edges(shell, faces):
    fs = set(faces)
    return [
        ei
        for ei in range(shell.n_edges)
        if sum(1 for f in shell.edge_faces[ei] if f in fs) == 2 and not shell.is_seam(ei)
    ]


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


def _report(shell, faces, bchains, P, U, T, sv, U_lscm, deflection) -> dict:
    def tri_area(X):
        if X.shape[1] == 2:
            a, b = X[T[:, 1]] - X[T[:, 0]], X[T[:, 2]] - X[T[:, 0]]
            return 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        return 0.5 * np.linalg.norm(np.cross(X[T[:, 1]] - X[T[:, 0]], X[T[:, 2]] - X[T[:, 0]]), axis=1)

    a3 = tri_area(P)
    a_flat = float(tri_area(U).sum())
    exact = float(sum(shell.face_area(f) for f in faces))
    lerr = np.max(np.abs(sv - 1.0), axis=1)
    aerr = sv[:, 0] * sv[:, 1] - 1.0
    sv_l = triangle_stretch(P, U_lscm, T)
    edges = [
        {
            "edge": ei,
            "exact": shell.edge_info(ei).length,
            "mesh": float(np.sum(np.linalg.norm(np.diff(P[ch], axis=0), axis=1))),
            "flat": None,
        }
        for ei, ch in bchains.items()
    ]
    a = U[T[:, 1]] - U[T[:, 0]]
    b = U[T[:, 2]] - U[T[:, 0]]
    flipped = int(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] <= 0))
    return {
        "faces": list(faces),
        "triangles": int(len(T)),
        "vertices": int(len(P)),
        "deflection": float(deflection),
        "area": {
            "exact": exact,
            "mesh": float(a3.sum()),
            "flat": a_flat,
            "flat_vs_exact": a_flat / exact - 1.0,
            "flat_vs_mesh": a_flat / float(a3.sum()) - 1.0,
        },
        "length_error": {"max": float(lerr.max()), "mean": float(np.sum(lerr * a3) / a3.sum())},
        "area_error": {"max": float(np.max(np.abs(aerr))), "mean": float(np.sum(aerr * a3) / a3.sum())},
        "stretch": {"sigma_max": float(sv[:, 0].max()), "sigma_min": float(sv[:, 1].min())},
        "lscm_start": {"length_error_max": float(np.max(np.abs(sv_l - 1.0)))},
        "flipped_triangles": flipped,
        "boundary_edges": edges,
    }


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
