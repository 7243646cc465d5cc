"""IGES in and out: the shape (mm; IGES from surfacers comes as loose faces, sewn by
:func:`wrinkle_cq.io.shapes.read_model`), written as IGES 5.3 with faces as BREP entities."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from OCP.IGESControl import IGESControl_Reader
from OCP.Interface import Interface_Static
from OCP.TopoDS import TopoDS_Shape

from ..errors import OutputFileError
from ..geometry.topology import as_topods
from .paths import write_atomic
from .xstep import quiet_occt, read_xstep, writer_failed

KIND, TITLE = "iges", "IGES"
SUFFIXES = (".iges", ".igs")
CURVES = True  # a curve may be written as IGES


def sniffs(head: bytes) -> bool:
    """The file's first bytes are an IGES file's (the section letter S and a sequence number in
    columns 73-80 of its first line)."""
    return len(head) >= 80 and head[72:73] == b"S" and head[73:80].strip().isdigit()


def read_raw(path: Path) -> TopoDS_Shape:
    """The shape of an IGES file as it is (mm, B-splines read C2, not sewn)."""
    Interface_Static.SetIVal_s("read.iges.bspline.continuity", 2)
    return read_xstep(IGESControl_Reader(), path, "IGES")


def write_iges(shape: Any, path: str | os.PathLike) -> Path:
    """Write ``shape`` to IGES (5.3, mm, faces as BREP entities), atomically."""
    from OCP.IGESControl import IGESControl_Writer

    topo = as_topods(shape)

    def _write(tmp: str) -> None:
        with quiet_occt():
            writer = IGESControl_Writer("MM", 1)
            if not writer.AddShape(topo):
                raise OutputFileError(f"{path}: the shape could not be translated to IGES")
            writer.ComputeModel()
            if not writer.Write(tmp):
                raise writer_failed("IGES", tmp)

    return write_atomic(path, _write)


write = write_iges
