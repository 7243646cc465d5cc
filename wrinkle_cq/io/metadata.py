"""Names, colours and the length unit of a STEP file, carried from input to output (XCAF).

:func:`read_metadata` reads the shape's name, each face's name and surface colour and the
file's length unit with ``STEPCAFControl_Reader``. :func:`write_step_with_metadata` writes a
result with ``STEPCAFControl_Writer`` in that unit, the shape named as before, and every output
face that lies on an input face (untouched, or a piece of one the wrinkle region was cut out of,
matched by a point of it, the foot of its centroid, lying on that face) given the input face's name and colour. The wrinkle
patch faces lie on no input face: they take the name and colour of the face they were cut from, the
neighbour they share the most edge length with (:func:`face_owners`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Quantity import Quantity_Color, Quantity_TypeOfColor
from OCP.STEPCAFControl import STEPCAFControl_Reader, STEPCAFControl_Writer
from OCP.STEPControl import STEPControl_AsIs
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool

from ..errors import InputFileError, OutputFileError
from ..geometry.surface import FaceSurface
from ..geometry.topology import as_topods, faces_of
from .paths import readable_alias
from .shapes import (STEP_SUFFIXES, check_output_suffix, quiet_occt, set_mm, sniff, write_atomic, write_by_suffix,
                     write_step, writer_failed)

# STEP unit names (as FileUnits reports them) -> write.step.unit values
_UNITS = {"millimetre": "MM", "millimeter": "MM", "mm": "MM", "centimetre": "CM", "centimeter": "CM",
          "metre": "M", "meter": "M", "m": "M", "inch": "INCH", "foot": "FT", "micrometre": "UM",
          "micrometer": "UM", "kilometre": "KM"}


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
    """What a STEP file says beyond geometry: ``name`` of the shape, ``unit`` of its lengths
    (``write.step.unit`` spelling, e.g. "MM", "INCH"), and ``faces`` with names and colours."""

    name: str | None = None
    unit: str = "MM"
    faces: list = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return self.name is None and self.unit == "MM" and not any(f.name or f.color for f in self.faces)


def _doc():
    from OCP.XCAFApp import XCAFApp_Application

    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    return doc


def _name_of(label) -> str | None:
    if label.IsNull() or not label.IsAttribute(TDataStd_Name.GetID_s()):
        return None
    attr = TDataStd_Name()
    label.FindAttribute(TDataStd_Name.GetID_s(), attr)
    return str(attr.Get().ToExtString())


def _plain_metadata(p: Path) -> Metadata | None:
    """The metadata of a STEP file that styles and names no face, read from its text (a tenth
    of the time of XCAF): one product's name, millimetres. None when the file has anything
    more (colours, face names, several products, another unit): XCAF reads those."""
    import re

    try:
        data = p.read_bytes()
    except OSError:
        return None
    if b"STYLED_ITEM" in data or b"COLOUR" in data or b"CONVERSION_BASED_UNIT" in data:
        return None
    if re.search(rb"ADVANCED_FACE\s*\(\s*'[^']", data) or b"SI_UNIT(.MILLI.,.METRE.)" not in data.replace(b" ", b""):
        return None
    products = re.findall(rb"=\s*PRODUCT\s*\(\s*'((?:[^']|'')*)'", data)
    if len(products) != 1:
        return None
    name = products[0].replace(b"''", b"'").decode("latin-1") or None
    return Metadata(name=name, unit="MM", faces=[])


def read_metadata(path) -> Metadata:
    """Names, colours and the length unit of a STEP file, or the objects' names and colours of a
    Rhino .3dm (:func:`wrinkle_cq.io.rhino.read_3dm_metadata`); an empty :class:`Metadata` for files
    without them, or for IGES/BREP. Files that style no face are read from their text
    (:func:`_plain_metadata`), the others with XCAF."""
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TColStd import TColStd_SequenceOfAsciiString

    p = Path(path)
    try:
        kind = sniff(p)
    except OSError:
        kind = None
    if kind == "3dm":
        from .rhino import read_3dm_metadata

        return read_3dm_metadata(p)
    if p.suffix.lower() not in (".step", ".stp"):
        return Metadata()
    plain = _plain_metadata(p)
    if plain is not None:
        return plain
    meta = Metadata()
    with quiet_occt(), readable_alias(p) as name:
        plain = STEPControl_Reader()
        if plain.ReadFile(name) == IFSelect_RetDone:
            lengths, angles, solid = (TColStd_SequenceOfAsciiString() for _ in range(3))
            plain.FileUnits(lengths, angles, solid)
            if lengths.Length() > 0:
                meta.unit = _UNITS.get(lengths.Value(1).ToCString().strip().lower(), "MM")
        set_mm()
        from OCP.STEPCAFControl import STEPCAFControl_Controller

        STEPCAFControl_Controller.Init_s()
        Interface_Static.SetIVal_s("read.stepcaf.subshapes.name", 1)
        doc = _doc()
        reader = STEPCAFControl_Reader()
        reader.SetColorMode(True)
        reader.SetNameMode(True)
        if reader.ReadFile(name) != IFSelect_RetDone or not reader.Transfer(doc):
            raise InputFileError(f"{path}: could not read the STEP file's names and colours")
    st = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    ct = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    free = TDF_LabelSequence()
    st.GetFreeShapes(free)
    if free.Length() == 0:
        return meta
    top = free.Value(1)
    meta.name = _name_of(top)
    shape = st.GetShape_s(top)
    col = Quantity_Color()
    kinds = (XCAFDoc_ColorType.XCAFDoc_ColorSurf, XCAFDoc_ColorType.XCAFDoc_ColorGen)
    whole = None  # a colour on the shape itself (common in exports) applies to faces without their own
    for kind in kinds:
        if ct.GetColor(shape, kind, col):
            whole = (col.Red(), col.Green(), col.Blue())
            break
    for face in faces_of(shape):
        c = whole
        for kind in kinds:
            if ct.GetColor(face, kind, col):
                c = (col.Red(), col.Green(), col.Blue())
                break
        sub = TDF_Label()
        name = _name_of(sub) if st.FindSubShape(top, face, sub) else None
        meta.faces.append(FaceMeta(face, name, c))
    return meta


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


def write_step_with_metadata(shape, path, meta: Metadata, *, tol: float = 1e-6) -> Path:
    """Write ``shape`` (mm) to STEP in ``meta.unit``, with the shape's name and the names and
    colours of the faces that lie on input faces; atomically."""
    topo = as_topods(shape)
    doc = _doc()
    st = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    ct = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    label = st.AddShape(topo, False)
    if meta.name:
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(meta.name))
    kept = 0
    out_faces = faces_of(topo)
    for face, fm in zip(out_faces, face_owners(out_faces, meta, tol)):
        if fm is None or (fm.color is None and fm.name is None):
            continue
        sub = st.AddSubShape(label, face)
        if sub.IsNull():
            continue
        if fm.color is not None:
            ct.SetColor(sub, Quantity_Color(*fm.color, Quantity_TypeOfColor.Quantity_TOC_RGB),
                        XCAFDoc_ColorType.XCAFDoc_ColorSurf)
        if fm.name:
            TDataStd_Name.Set_s(sub, TCollection_ExtendedString(fm.name))
        kept += 1

    def _write(tmp: str) -> None:
        Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
        Interface_Static.SetCVal_s("write.step.unit", meta.unit)
        Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
        from OCP.STEPCAFControl import STEPCAFControl_Controller

        STEPCAFControl_Controller.Init_s()
        Interface_Static.SetIVal_s("write.stepcaf.subshapes.name", 1)  # face names too
        with quiet_occt():
            w = STEPCAFControl_Writer()
            w.SetColorMode(True)
            w.SetNameMode(True)
            if not w.Transfer(doc, STEPControl_AsIs):
                raise OutputFileError(f"{path}: the shape could not be translated to STEP")
            if w.Write(tmp) != IFSelect_RetDone:
                raise writer_failed("STEP", tmp)

    try:
        return write_atomic(path, _write)
    finally:
        Interface_Static.SetCVal_s("write.step.unit", "MM")


def write_result(shape, path, input_path, meta: Metadata | None = None) -> Metadata | None:
    """Write an operator's result by the output's suffix: Rhino ``.3dm``
    (:func:`wrinkle_cq.io.rhino.write_3dm`), IGES or BREP, or STEP the way its input was
    (:func:`write_step_as_input`, whose :class:`Metadata` is returned for the next write)."""
    suffix = check_output_suffix(path, "shape")
    if suffix == ".3dm":
        from .rhino import write_3dm

        write_3dm(shape, path, input_path)
        return meta
    if suffix not in STEP_SUFFIXES:  # IGES or BREP: the geometry (names and colours are STEP's)
        write_by_suffix(shape, path)
        return meta
    return write_step_as_input(shape, path, input_path, meta)


def write_step_as_input(shape, path, input_path, meta: Metadata | None = None) -> Metadata:
    """Write a result to STEP the way its input was: the input's names, colours and length unit
    kept where it has them (:func:`write_step_with_metadata`), plain STEP in mm otherwise.
    Returns the input's :class:`Metadata` (pass it back to write more results of one input)."""
    meta = read_metadata(input_path) if meta is None else meta
    if not any(f.name or f.color for f in meta.faces):  # a name and a unit: the plain writer says them
        write_step(shape, path, unit=meta.unit, name=meta.name)
    else:
        write_step_with_metadata(shape, path, meta)
    return meta
