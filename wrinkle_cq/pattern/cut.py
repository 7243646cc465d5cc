"""Cutting a face set's mesh to a topological disc, the one shape that flattens.

A set of faces that is not a disc (an annulus such as a whole shoe upper, with a top line and a
bottom line) cannot be flattened without a cut: along the B-rep edges given (``cut=[edge
indices]``, interior edges of the set), or ``cut="auto"``: the shortest chain of interior B-rep
edges (seams, face boundaries) from one boundary loop to the other, as a pattern maker cuts
along a seam rather than across a face, else any cut to a disc along mesh edges
(``igl.cut_to_disk``). :func:`cut_to_disc` orients the triangles, checks and cuts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError, ShapeError
from ..geometry.topology import edges_of
from .mesh import FaceSetMesh, copy_edge_index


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


def _interior_edges(shell, faces):
    fs = set(faces)
    return [
        ei
        for ei in range(shell.n_edges)
        if sum(1 for f in shell.edge_faces[ei] if f in fs) == 2 and not shell.is_seam(ei)
    ]


def _auto_cut(P, T, loops, mesh: FaceSetMesh) -> np.ndarray:
    """The mesh edges (keys) of ``cut="auto"``: a seam path joining the loops, else ``igl.cut_to_disk``'s."""
    import igl

    inner = _copy_interior(mesh.copy)
    path = _seam_path(P, T, loops, [mesh.chains[c] for c in mesh.chains if c in inner])
    if path is not None:
        return _edge_keys(path)
    # no chain of B-rep edges joins the loops: any cut to a disc (mesh edges)
    paths = igl.cut_to_disk(T)
    return np.concatenate([_edge_keys(np.asarray(p, dtype=np.int64)) for p in paths if len(p) > 1])


def _given_cut(shell, mesh: FaceSetMesh, cut, interior) -> np.ndarray:
    """The mesh edges (keys) of the shell's B-rep edges ``cut``, each checked to be an interior edge."""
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
        ci = copy_edge_index(shell, mesh.copy, ei)
        if ci not in mesh.chains:
            raise ParameterError(f"edge {ei} has no mesh on these faces to cut along")
        pairs.append(_edge_keys(mesh.chains[ci]))
    return np.concatenate(pairs)


def cut_to_disc(shell, faces, mesh: FaceSetMesh, cut: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mesh of ``faces`` as a disc: its triangles given one orientation (IGES patches often
    disagree: a shared edge must run opposite ways in its two triangles, or it counts as
    boundary), cut along ``cut`` (module docstring) when it is not a disc. Returns points (n, 3)
    mm, triangles (m, 3) and the boundary loop's vertex ids."""
    import igl

    P = mesh.points
    T, _ = igl.bfs_orient(np.ascontiguousarray(mesh.triangles, dtype=np.int64))
    loops = igl.boundary_loop_all(T)
    chi = igl.euler_characteristic(T)
    if not loops:
        raise ShapeError("the faces form a closed surface: there is no boundary to cut along; choose a subset of faces")
    if chi != 1 or len(loops) != 1:
        interior = _interior_edges(shell, faces)
        if cut is None:
            raise ShapeError(
                f"the faces are not a topological disc ({len(loops)} boundary loops, Euler characteristic "
                f"{chi}): they cannot be flattened without a cut; cut along an interior edge joining the "
                f"loops, one of {interior[:8]} (cut=[I] / --cut I), or let it choose (cut='auto')"
            )
        if isinstance(cut, str) and cut == "auto":
            pairs = _auto_cut(P, T, loops, mesh)
        else:
            pairs = _given_cut(shell, mesh, cut, interior)
        P, T, _ = igl.cut_mesh(P, T, _cut_mask(T, pairs))
        loops = igl.boundary_loop_all(T)
        if igl.euler_characteristic(T) != 1 or len(loops) != 1:
            raise ShapeError("the cut does not make the faces a disc; cut along edges that join the boundary loops")
    P = np.ascontiguousarray(P, dtype=float)
    T = np.ascontiguousarray(T, dtype=np.int64)
    return P, T, np.asarray(loops[0], dtype=np.int64)
