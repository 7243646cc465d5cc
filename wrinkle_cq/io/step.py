"""STEP (ISO 10303-21) in and out: the shape (mm, whatever unit the file has), the names, colours
and length unit (XCAF) carried from input to output.

:func:`read_metadata` reads the shape's name, each face's name and surface colour and the
file's length unit with ``STEPCAFControl_Reader``. :func:`write_step_with_metadata` writes a
result with ``STEPCAFControl_Writer`` in that unit, the shape named as before, and every output
face that lies on an input face given the input face's name and colour
(:func:`wrinkle_cq.io.metadata.face_owners`). :func:`write_step` writes plain AP214 in mm.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Quantity import Quantity_Color, Quantity_TypeOfColor
from OCP.STEPCAFControl import STEPCAFControl_Reader, STEPCAFControl_Writer
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.TopoDS import TopoDS_Shape
from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool

from ..errors import InputFileError, OutputFileError
from ..geometry.topology import as_topods, faces_of
from .metadata import FaceMeta, Metadata, face_owners
from .paths import readable_alias, write_atomic
from .xstep import quiet_occt, read_xstep, set_mm, writer_failed

KIND, TITLE = "step", "STEP"
SUFFIXES = (".step", ".stp")
CURVES = True  # a curve may be written as STEP


def sniffs(head: bytes) -> bool:
    """The file's first bytes are a STEP file's."""
    return head.lstrip().startswith(b"ISO-10303-21")


def read_raw(path: Path) -> TopoDS_Shape:
    """The shape of a STEP file as it is (mm, not sewn)."""
    return read_xstep(STEPControl_Reader(), path, "STEP")


# STEP unit names (as FileUnits reports them) -> write.step.unit values
_UNITS = {
    "millimetre": "MM",
    "millimeter": "MM",
    "mm": "MM",
    "centimetre": "CM",
    "centimeter": "CM",
    "metre": "M",
    "meter": "M",
    "m": "M",
    "inch": "INCH",
    "foot": "FT",
    "micrometre": "UM",
    "micrometer": "UM",
    "kilometre": "KM",
}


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
    """Names, colours and the length unit of a STEP file; an empty :class:`Metadata` for a file
    without them or not named ``.step``/``.stp``. Files that style no face are read from their
    text (:func:`_plain_metadata`), the others with XCAF."""
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TColStd import TColStd_SequenceOfAsciiString

    p = Path(path)
    if p.suffix.lower() not in SUFFIXES:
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


def name_products(writer, name: str) -> None:
    """Name every product of a ``STEPControl_Writer``'s transferred model ``name`` (name and
    id; OCCT's translator would append a per-process transfer counter to its own)."""
    from OCP.TCollection import TCollection_HAsciiString

    model = writer.WS().Model()
    for i in range(1, model.NbEntities() + 1):
        ent = model.Value(i)
        if type(ent).__name__ == "StepBasic_Product":
            ent.SetName(TCollection_HAsciiString(name))
            ent.SetId(TCollection_HAsciiString(name))


def write_step(shape: Any, path: str | os.PathLike, *, unit: str = "MM", name: str | None = None) -> Path:
    """Write ``shape`` to STEP (AP214, mm by default; ``name``: the product's name), atomically.

    The file appears complete at ``path`` or not at all.
    """
    topo = as_topods(shape)

    def _write(tmp: str) -> None:
        Interface_Static.SetCVal_s("write.step.unit", unit)
        Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
        with quiet_occt():
            writer = STEPControl_Writer()
            status = writer.Transfer(topo, STEPControl_AsIs)
            if status != IFSelect_RetDone:
                raise OutputFileError(f"{path}: the shape could not be translated to STEP")
            if name:  # the product's name (as the input had it)
                name_products(writer, name)
            if writer.Write(tmp) != IFSelect_RetDone:
                raise writer_failed("STEP", tmp)

    return write_atomic(path, _write)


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
            ct.SetColor(
                sub,
                Quantity_Color(*fm.color, Quantity_TypeOfColor.Quantity_TOC_RGB),
                XCAFDoc_ColorType.XCAFDoc_ColorSurf,
            )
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


write = write_step
