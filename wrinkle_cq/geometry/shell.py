"""Topology of a shell: faces, edges, which faces share each edge, pcurves,
free (boundary) edges and ordered chains of connected edges.

Indices are those of :func:`wrinkle_cq.geometry.topology.faces_of` / :func:`wrinkle_cq.geometry.topology.edges_of`
(``TopExp.MapShapes_s`` order, from 0), the same in every command.

Vocabulary
----------
* A **free** edge belongs to one face only and is neither a seam (an edge that
  closes a periodic face on itself, used twice by that face) nor degenerated (a
  collapsed edge such as a sphere pole).
* A **chain** is an ordered list of edges, each traversed ``forward`` (from the
  edge's first vertex to its last) or reversed, consecutive edges sharing a
  vertex; ``closed`` when the last edge ends where the first starts.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepGProp import BRepGProp
from OCP.GCPnts import GCPnts_AbscissaPoint
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_FORWARD, TopAbs_VERTEX
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Edge, TopoDS_Face
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_IndexedMapOfShape

from ..errors import IndexOutOfRangeError, ShapeError
from .surface import FaceSurface
from .topology import as_topods, list_items, make_compound

if TYPE_CHECKING:
    from OCP.Geom2d import Geom2d_Curve
    from OCP.TopAbs import TopAbs_Orientation


def _xyz(p) -> np.ndarray:
    return np.array([p.X(), p.Y(), p.Z()], dtype=float)


@dataclass(frozen=True)
class EdgeChain:
    """An ordered chain of edges (indices), each with its traversal direction."""

    edges: tuple[int, ...]
    forward: tuple[bool, ...]
    closed: bool

    def __len__(self) -> int:
        return len(self.edges)


@dataclass
class EdgeInfo:
    """What ``inspect`` shows of one edge (lengths in mm)."""

    index: int
    length: float
    faces: list[int]
    free: bool
    seam: bool
    degenerated: bool
    start: np.ndarray
    end: np.ndarray
    midpoint: np.ndarray


class Shell:
    """Faces and edges of a shape with their adjacency (any shape with faces).

    Parameters
    ----------
    shape : CadQuery/build123d/OCP shape (a shell, a solid, a compound of faces, ...)
    """

    @classmethod
    def of(cls, shape: Any) -> Shell:
        """``shape`` as a Shell: itself when it is one, else a new one of its faces."""
        return shape if isinstance(shape, Shell) else cls(shape)

    def __init__(self, shape: Any):
        self.shape = as_topods(shape)
        self._fmap = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(self.shape, TopAbs_FACE, self._fmap)
        self._emap = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(self.shape, TopAbs_EDGE, self._emap)
        self._vmap = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(self.shape, TopAbs_VERTEX, self._vmap)
        self.faces: list[TopoDS_Face] = [
            TopoDS.Face_s(self._fmap.FindKey(i)) for i in range(1, self._fmap.Extent() + 1)
        ]
        self.edges: list[TopoDS_Edge] = [
            TopoDS.Edge_s(self._emap.FindKey(i)) for i in range(1, self._emap.Extent() + 1)
        ]
        anc = TopTools_IndexedDataMapOfShapeListOfShape()
        TopExp.MapShapesAndAncestors_s(self.shape, TopAbs_EDGE, TopAbs_FACE, anc)
        self.edge_faces: list[list[int]] = []
        for e in self.edges:
            idx = anc.FindIndex(e)
            found = set()
            if idx:
                for f in list_items(anc.FindFromIndex(idx)):
                    found.add(self._fmap.FindIndex(f) - 1)
            self.edge_faces.append(sorted(found))
        self.face_edges: list[list[int]] = [[] for _ in self.faces]
        for ei, fl in enumerate(self.edge_faces):
            for fi in fl:
                self.face_edges[fi].append(ei)
        self._surfaces: dict = {}  # face index -> FaceSurface

    # -- lookup ----------------------------------------------------------------------

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    def face_index(self, face: Any) -> int:
        """Index of a face of this shell (raises :class:`ShapeError` for a foreign face)."""
        i = self._fmap.FindIndex(getattr(face, "wrapped", face))
        if i == 0:
            raise ShapeError("the face does not belong to this shape")
        return i - 1

    def edge_index(self, edge: Any) -> int:
        """Index of an edge of this shell (raises :class:`ShapeError` for a foreign edge)."""
        i = self.find_edge(edge)
        if i is None:
            raise ShapeError("the edge does not belong to this shape")
        return i

    def find_edge(self, edge: Any) -> int | None:
        """Index of an edge of this shell, or None for an edge that is not one of them."""
        i = self._emap.FindIndex(getattr(edge, "wrapped", edge))
        return i - 1 if i else None

    def check_face(self, i: int) -> int:
        if not isinstance(i, (int, np.integer)) or not 0 <= i < self.n_faces:
            raise IndexOutOfRangeError(
                f"face index {i} out of range (the shape has {self.n_faces} faces: 0..{self.n_faces - 1})"
            )
        return int(i)

    def check_edge(self, i: int) -> int:
        if not isinstance(i, (int, np.integer)) or not 0 <= i < self.n_edges:
            raise IndexOutOfRangeError(
                f"edge index {i} out of range (the shape has {self.n_edges} edges: 0..{self.n_edges - 1})"
            )
        return int(i)

    def surface(self, face_index: int) -> FaceSurface:
        """The cached :class:`~wrinkle_cq.geometry.surface.FaceSurface` of a face."""
        fi = self.check_face(face_index)
        if fi not in self._surfaces:
            self._surfaces[fi] = FaceSurface(self.faces[fi])
        return self._surfaces[fi]

    # -- edge properties ---------------------------------------------------------------

    def is_degenerated(self, ei: int) -> bool:
        return bool(BRep_Tool.Degenerated_s(self.edges[self.check_edge(ei)]))

    def is_seam(self, ei: int, fi: int | None = None) -> bool:
        """True if the edge closes a face on itself (used twice by it)."""
        e = self.edges[self.check_edge(ei)]
        faces = self.edge_faces[ei] if fi is None else [self.check_face(fi)]
        return any(BRep_Tool.IsClosed_s(e, self.faces[f]) for f in faces)

    def is_free(self, ei: int) -> bool:
        """True for a boundary edge: one face, not a seam, not degenerated."""
        return len(self.edge_faces[ei]) == 1 and not self.is_seam(ei) and not self.is_degenerated(ei)

    @cached_property
    def free_edges(self) -> list[int]:
        """Indices of all free (boundary) edges."""
        return [i for i in range(self.n_edges) if self.is_free(i)]

    def non_manifold_edges(self) -> list[int]:
        """Edges shared by more than two faces."""
        return [i for i, fl in enumerate(self.edge_faces) if len(fl) > 2]

    @cached_property
    def components(self) -> list[list[int]]:
        """Connected components: lists of face indices joined through shared edges (a shell,
        a solid's boundary, or a sewn group of faces), each sorted, ordered by first face."""
        root = list(range(self.n_faces))  # union-find over the faces, joined by shared edges

        def find(i: int) -> int:
            while root[i] != i:
                root[i] = root[root[i]]
                i = root[i]
            return i

        for fl in self.edge_faces:
            for a, b in zip(fl[:-1], fl[1:]):
                ra, rb = find(a), find(b)
                if ra != rb:
                    root[max(ra, rb)] = min(ra, rb)
        groups: dict[int, list[int]] = {}
        for fi in range(self.n_faces):
            groups.setdefault(find(fi), []).append(fi)
        return sorted(groups.values(), key=lambda g: g[0])

    def component_of(self, faces: Iterable[int]) -> list[int]:
        """The component (sorted face indices) holding all of ``faces``; raises
        :class:`ShapeError` when they lie in different components."""
        faces = sorted(set(int(f) for f in faces))
        for comp in self.components:
            if faces[0] in comp:
                other = [f for f in faces if f not in comp]
                if other:
                    raise ShapeError(f"faces {faces[0]} and {other[0]} belong to different (unconnected) shells")
                return comp
        raise ShapeError(f"face {faces[0]} is not in this shape")

    def subshell(self, faces: Iterable[int]) -> Shell:
        """A :class:`Shell` of some of the faces (the same ``TopoDS`` faces and edges, in a
        compound, in the order given): e.g. one component of a file with several bodies."""
        return Shell(make_compound([self.faces[self.check_face(f)] for f in faces]))

    def neighbours(self, fi: int, ei: int) -> list[int]:
        """Faces on the other side of edge ``ei`` seen from face ``fi`` (the face itself for a seam)."""
        self.check_face(fi)
        fl = self.edge_faces[self.check_edge(ei)]
        if fi not in fl:
            raise ShapeError(f"edge {ei} is not an edge of face {fi}")
        if self.is_seam(ei, fi):
            return [fi]
        return [f for f in fl if f != fi]

    def pcurve(
        self, ei: int, fi: int, orientation: TopAbs_Orientation | None = None
    ) -> tuple[Geom2d_Curve, float, float]:
        """``(Geom2d_Curve, first, last)`` of edge ``ei`` on face ``fi``.

        For a seam edge the two pcurves differ; ``orientation`` (``TopAbs_FORWARD``
        or ``TopAbs_REVERSED``) chooses which one (default: the edge as stored).
        """
        e = self.edges[self.check_edge(ei)]
        f = self.faces[self.check_face(fi)]
        if orientation is not None:
            e = TopoDS.Edge_s(e.Oriented(orientation))
        c = BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0)
        if c is None:
            raise ShapeError(f"edge {ei} has no pcurve on face {fi}")
        first, last = BRep_Tool.Range_s(e, f)
        return c, first, last

    def interior_side(self, ei: int, fi: int, orientation: TopAbs_Orientation | None = None) -> float:
        """+1 if face ``fi`` lies on the left of the edge's pcurve (in uv, as returned by
        :meth:`pcurve` with the same ``orientation``), -1 if on the right.

        Decided once per (edge, face) with the trim test a small step either side of the
        pcurve away from its ends, so it does not depend on edge tolerances at one point.
        """
        key = (ei, fi, None if orientation is None else int(orientation))
        cache = self.__dict__.setdefault("_sides", {})
        if key in cache:
            return cache[key]
        from OCP.gp import gp_Pnt2d, gp_Vec2d

        c2, first, last = self.pcurve(ei, fi, orientation)
        surf = self.surface(fi)
        u0, u1, v0, v1 = surf.uv_bounds
        q, dq = gp_Pnt2d(), gp_Vec2d()
        votes = 0.0
        for frac in (0.5, 0.3, 0.7, 0.15, 0.85):
            c2.D1(first + frac * (last - first), q, dq)
            nrm = np.array([-dq.Y(), dq.X()])
            nrm /= max(np.linalg.norm(nrm), 1e-300)
            for rel in (1e-4, 1e-3, 1e-5):
                eps = rel * max(u1 - u0, v1 - v0)
                # no periodic wrap: a seam's two sides are then told apart by the uv box
                a, b = surf.inside(
                    np.array([q.X() + eps * nrm[0], q.X() - eps * nrm[0]]),
                    np.array([q.Y() + eps * nrm[1], q.Y() - eps * nrm[1]]),
                    wrap=False,
                )
                if a != b:
                    votes += 1.0 if a else -1.0
                    break
            if abs(votes) >= 2:
                break
        if votes == 0:
            raise ShapeError(f"cannot tell which side of edge {ei} face {fi} lies on")
        cache[key] = 1.0 if votes > 0 else -1.0
        return cache[key]

    def vertices(self, ei: int) -> tuple[int, int]:
        """Indices (into the shell's vertex map) of the edge's first and last vertex (forward)."""
        e = TopoDS.Edge_s(self.edges[self.check_edge(ei)].Oriented(TopAbs_FORWARD))
        v0, v1 = TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e)
        return self._vmap.FindIndex(v0) - 1, self._vmap.FindIndex(v1) - 1

    def vertex_point(self, vi: int) -> np.ndarray:
        return _xyz(BRep_Tool.Pnt_s(TopoDS.Vertex_s(self._vmap.FindKey(vi + 1))))

    def edge_info(self, ei: int) -> EdgeInfo:
        e = self.edges[self.check_edge(ei)]
        deg = self.is_degenerated(ei)
        v0, v1 = self.vertices(ei)
        start, end = self.vertex_point(v0), self.vertex_point(v1)
        if deg:
            length, mid = 0.0, start
        else:
            ad = BRepAdaptor_Curve(e)
            length = GCPnts_AbscissaPoint.Length_s(ad)
            mid = _xyz(ad.Value(0.5 * (ad.FirstParameter() + ad.LastParameter())))
        return EdgeInfo(
            ei, float(length), list(self.edge_faces[ei]), self.is_free(ei), self.is_seam(ei), deg, start, end, mid
        )

    def face_area(self, fi: int) -> float:
        """The area of face ``fi`` (mm²)."""
        return surface_area(self.faces[self.check_face(fi)])

    # -- chains ------------------------------------------------------------------------

    def chains(self, edges: Iterable[int] | None = None) -> list[EdgeChain]:
        """Split a set of edges (default: the free edges) into ordered chains.

        Chains break where a vertex has more or fewer than two of the edges.
        The result is deterministic: chains ordered by their smallest edge index,
        an open chain starting at its end with the smaller edge index, a closed
        one at its smallest edge, traversed forward.
        """
        todo = sorted(set(self.free_edges if edges is None else (self.check_edge(e) for e in edges)))
        todo = [e for e in todo if not self.is_degenerated(e)]
        ends = {e: self.vertices(e) for e in todo}
        at: dict[int, list[int]] = {}
        for e, (a, b) in ends.items():
            at.setdefault(a, []).append(e)
            at.setdefault(b, []).append(e)
        used: set[int] = set()
        out: list[EdgeChain] = []

        def walk(e0: int, fwd0: bool) -> EdgeChain:
            seq, dirs = [e0], [fwd0]
            used.add(e0)
            start_v = ends[e0][0] if fwd0 else ends[e0][1]
            v = ends[e0][1] if fwd0 else ends[e0][0]
            while True:
                nxt = [e for e in at.get(v, []) if e not in used]
                if len(at.get(v, [])) != 2 or not nxt:
                    break
                e = nxt[0]
                fwd = ends[e][0] == v
                seq.append(e)
                dirs.append(fwd)
                used.add(e)
                v = ends[e][1] if fwd else ends[e][0]
            closed = v == start_v and len(at.get(v, [])) == 2 and (len(seq) > 1 or ends[e0][0] == ends[e0][1])
            return EdgeChain(tuple(seq), tuple(dirs), closed)

        # open chains first from their ends (vertices with one edge or a branch)
        for e in todo:
            if e in used:
                continue
            a, b = ends[e]
            if len(at[a]) != 2 or len(at[b]) != 2:  # an end edge: walk away from the end vertex
                out.append(walk(e, len(at[a]) != 2))
        for e in todo:  # what is left are closed loops
            if e not in used:
                out.append(walk(e, True))
        out.sort(key=lambda c: min(c.edges))
        return out

    def chain(self, edges: Sequence[Any]) -> EdgeChain:
        """The one connected chain through ``edges`` (indices or edge objects, any order).

        Raises :class:`ShapeError` when the edges are not connected into a single
        chain (naming the gap), branch, or include degenerated edges.
        """
        idx = []
        for e in edges:
            idx.append(self.check_edge(e) if isinstance(e, (int, np.integer)) else self.edge_index(e))
        if not idx:
            raise ShapeError("no edges given for the boundary chain")
        if len(set(idx)) != len(idx):
            raise ShapeError(f"edge {[i for i in idx if idx.count(i) > 1][0]} is given twice")
        for i in idx:
            if self.is_degenerated(i):
                raise ShapeError(f"edge {i} is degenerated (a collapsed edge, e.g. a pole) and cannot be a boundary")
        at: dict[int, list[int]] = {}
        for e in idx:
            for v in set(self.vertices(e)):
                at.setdefault(v, []).append(e)
        branch = [v for v, es in at.items() if len(es) > 2]
        if branch:
            raise ShapeError(f"edges {sorted(at[branch[0]])} meet at one vertex: the chain branches")
        chains = self.chains(idx)
        if len(chains) != 1:
            a, b = chains[0], chains[1]
            gap = self._gap(a, b)
            raise ShapeError(f"edges {sorted(a.edges)} and {sorted(b.edges)} are not connected (gap {gap:.3g} mm)")
        return chains[0]

    def _gap(self, a: EdgeChain, b: EdgeChain) -> float:
        pa = [self.vertex_point(v) for e in a.edges for v in self.vertices(e)]
        pb = [self.vertex_point(v) for e in b.edges for v in self.vertices(e)]
        return float(min(np.linalg.norm(p - q) for p in pa for q in pb))


def chain_points(shell: Shell, chain: EdgeChain, per_edge: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """Points (k, 3) mm along a chain, in the chain's order (each edge traversed as
    ``chain.forward`` says), and their weights (the edge length each point stands for, mm)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GCPnts import GCPnts_AbscissaPoint

    pts, w = [], []
    for e, fwd in zip(chain.edges, chain.forward):
        ad = BRepAdaptor_Curve(shell.edges[e])
        t = np.linspace(ad.FirstParameter(), ad.LastParameter(), per_edge)
        length = GCPnts_AbscissaPoint.Length_s(ad)
        for ti in t if fwd else t[::-1]:
            p = ad.Value(float(ti))
            pts.append((p.X(), p.Y(), p.Z()))
            w.append(length / per_edge)
    return np.asarray(pts), np.asarray(w)


def surface_area(shape, eps: float | None = None) -> float:
    """The area of a shape's faces (mm²; a CadQuery shape or a ``TopoDS_Shape``): OCCT's fixed
    Gauss rule, or with ``eps`` its adaptive integration to that relative error (a strongly
    displaced spline face needs it: 0.7 % off by the fixed rule on the lofted last's 5 mm wrinkle,
    1e-10 with ``eps = 1e-9``)."""
    props = GProp_GProps()
    if eps is None:
        BRepGProp.SurfaceProperties_s(getattr(shape, "wrapped", shape), props)
    else:
        BRepGProp.SurfaceProperties_s(getattr(shape, "wrapped", shape), props, float(eps))
    return float(props.Mass())
