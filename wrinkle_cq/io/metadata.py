"""What a file says beyond geometry (:class:`Metadata`: the shape's name, its length unit, each
face's name, colour, layer and object), whatever the format that read it
(:func:`wrinkle_cq.io.formats.read_metadata`), and which input face each output face belongs to.

An output face that lies on an input face (untouched, or a piece of one the wrinkle region was
cut out of, matched by a point of it, the foot of its centroid, lying on that face) belongs to
that face (:func:`parent_face`). The wrinkle patch faces lie on no input face: they take the
owner of the face they were cut from, the neighbour they share the most edge length with
(:func:`face_owners`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps

from ..geometry.surface import FaceSurface


@dataclass
class FaceMeta:
    face: Any  # TopoDS_Face of the input (mm)
    name: str | None
    color: tuple | None  # (r, g, b) in 0..1
    layer: str | None = None  # the layer's full path (.3dm)
    source: int | None = None  # the index of the face's object in the file's object table (.3dm)

    @property
    def key(self) -> tuple:
        """What tells this face's owner apart: faces with equal keys belong to one object."""
        return (self.source, self.name, self.color, self.layer)


@dataclass
class Metadata:
    """What a file says beyond geometry: ``name`` of the shape, ``unit`` of its lengths
    (``write.step.unit`` spelling, e.g. "MM", "INCH"), and ``faces`` (:class:`FaceMeta`) with
    names and colours (STEP), layers and objects too (.3dm)."""

    name: str | None = None
    unit: str = "MM"
    faces: list = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return self.name is None and self.unit == "MM" and not any(f.name or f.color for f in self.faces)


def _centroid(face) -> np.ndarray:
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
    c = props.CentreOfMass()
    return np.array([c.X(), c.Y(), c.Z()])


def parent_face(face, meta: Metadata, tol: float):
    """The input face this output face lies on (its centroid on the input face, inside its
    trim), or None."""
    c = _centroid(face)
    own = FaceSurface(face).project(c[None, :])  # a point on the face itself, near its middle
    c = own.point[0]
    best, arg = np.inf, None
    for fm in meta.faces:
        pr = FaceSurface(fm.face).project(c[None, :])
        if pr.inside[0] and pr.distance[0] < best:
            best, arg = float(pr.distance[0]), fm
    return arg if best <= tol else None


def _edge_faces(faces) -> dict:
    """``{edge index: [(face index, edge length mm)]}`` over the edges of ``faces`` (shared edges
    by identity, as sewing leaves them)."""
    from OCP.BRepGProp import BRepGProp as _G
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopTools import TopTools_IndexedMapOfShape

    emap, out, lengths = TopTools_IndexedMapOfShape(), {}, {}
    for i, f in enumerate(faces):
        ex = TopExp_Explorer(f, TopAbs_EDGE)
        while ex.More():
            k = emap.Add(ex.Current())
            if k not in lengths:
                props = GProp_GProps()
                _G.LinearProperties_s(ex.Current(), props)
                lengths[k] = props.Mass()
            if all(j != i for j, _ in out.get(k, [])):
                out.setdefault(k, []).append((i, lengths[k]))
            ex.Next()
    return out


def face_owners(faces, meta: Metadata | None, tol: float = 1e-6) -> list:
    """The input face (:class:`FaceMeta`) each output face belongs to: the one it lies on
    (:func:`parent_face`); a face that lies on none (the wrinkled patch) belongs to the owner of
    the neighbours it shares the most edge length with (repeated, so a patch of several faces is
    reached from its border), and stays None only when it touches no owned face. So the patch
    takes the name, colour and object of the face it was cut from."""
    faces = list(faces)
    if meta is None or not meta.faces:
        return [None] * len(faces)
    owners = [parent_face(f, meta, tol) for f in faces]
    if all(o is not None for o in owners):
        return owners
    shared = _edge_faces(faces)
    nbrs: dict[int, list] = {}
    for pairs in shared.values():
        for i, _ in pairs:
            for j, length in pairs:
                if j != i:
                    nbrs.setdefault(i, []).append((j, length))
    changed = True
    while changed:
        changed = False
        for i in range(len(faces)):
            if owners[i] is not None:
                continue
            votes: dict[tuple, list] = {}
            for j, length in nbrs.get(i, []):
                if owners[j] is not None:
                    v = votes.setdefault(owners[j].key, [0.0, owners[j]])
                    v[0] += length
            if votes:
                owners[i] = max(votes.values(), key=lambda v: v[0])[1]
                changed = True
    return owners
