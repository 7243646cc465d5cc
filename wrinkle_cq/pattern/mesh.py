"""The mesh a face set is flattened on: its faces tessellated (``BRepMesh_IncrementalMesh``, on a
copy), their nodes merged along shared edges into one mesh, and each B-rep edge's chain of mesh
nodes (:func:`tessellate`); :func:`copy_edge_index` finds a shell's edge in that copy.

Units: mm. Triangles are oriented as their faces (a reversed face's triangles turned).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.TopAbs import TopAbs_REVERSED

from ..errors import ShapeError
from ..geometry.tessellation import face_triangulation
from ..geometry.topology import edges_of, faces_of, make_compound


class FaceSetMesh(NamedTuple):
    """The merged mesh of a face set: ``points`` (n, 3) mm, ``triangles`` (m, 3) node ids,
    ``chains`` {edge index in ``copy``: its ordered node ids}, ``copy`` the meshed copy of the faces."""

    points: np.ndarray
    triangles: np.ndarray
    chains: dict
    copy: object


def _face_mesh(face):
    mesh = face_triangulation(face)
    if mesh is None:
        raise ShapeError("a face could not be tessellated")
    nodes, tris, tri, loc = mesh
    if face.Orientation() == TopAbs_REVERSED:
        tris = tris[:, [0, 2, 1]]
    return nodes, tris, tri, loc


def _polygon_nodes(e, tri, loc, b):
    """The node ids (offset by ``b``) of the edge ``e``'s polygon on a face's triangulation, or None."""
    poly = BRep_Tool.PolygonOnTriangulation_s(e, tri, loc)
    if poly is None:
        return None
    return np.array([poly.Node(i) for i in range(1, poly.NbNodes() + 1)], dtype=np.int64) - 1 + b


def _merge_labels(P, copy, polys):
    """A group label per node: coincident nodes (shared edges are meshed once, so their nodes
    coincide), and the nodes of a shared edge's polygon on each of its faces (which differ by up
    to the edge's tolerance on sewn files), share one."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    tol = 1e-7 * max(1.0, float(np.ptp(P, axis=0).max()))
    pairs = [cKDTree(P).query_pairs(tol, output_type="ndarray").reshape(-1, 2)]
    for e in edges_of(copy):
        on = []
        for tri, loc, b in polys:
            ids = _polygon_nodes(e, tri, loc, b)
            if ids is not None:
                on.append(ids)
        for other in on[1:]:
            if len(other) == len(on[0]):
                pairs.append(np.column_stack([on[0], other]))
    pairs = np.concatenate(pairs)
    n = len(P)
    _, label = connected_components(
        coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)), directed=False
    )
    return label


def tessellate(shell, faces, deflection: float, angle: float) -> FaceSetMesh:
    """Mesh the faces ``faces`` of ``shell`` (a copy; chord ``deflection`` mm, ``angle`` rad) and
    merge nodes along shared edges: each group of merged nodes becomes its lowest-numbered member."""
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
    label = _merge_labels(P, copy, polys)
    _, keep, gid = np.unique(label, return_index=True, return_inverse=True)
    P, T = P[keep], gid[T]
    # triangles collapsed by the merge (a degenerate edge, e.g. a sphere's pole, meshed as
    # several nodes at one point) are dropped
    T = T[(T[:, 0] != T[:, 1]) & (T[:, 1] != T[:, 2]) & (T[:, 0] != T[:, 2])]
    # B-rep edges of the copy -> their node chains (via the first face carrying each)
    chains = {}
    for ei, e in enumerate(edges_of(copy)):
        for tri, loc, b in polys:
            ids = _polygon_nodes(e, tri, loc, b)
            if ids is not None:
                chains[ei] = gid[ids]
                break
    return FaceSetMesh(P, T, chains, copy)


def copy_edge_index(shell, copy, ei: int) -> int | None:
    """The index in the copy of the shell's edge ``ei`` (matched by its midpoint, within 1e-6 mm)."""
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
