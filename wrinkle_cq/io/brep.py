"""OCCT's own ``.brep`` format in and out (exact: the B-rep as OCCT holds it, in mm)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from OCP.BRep import BRep_Builder
from OCP.BRepTools import BRepTools
from OCP.TopoDS import TopoDS_Shape

from ..errors import InputFileError
from ..geometry.topology import as_topods
from .paths import readable_alias, write_atomic
from .xstep import quiet_occt, writer_failed

KIND, TITLE = "brep", "BREP"
SUFFIXES = (".brep", ".brp")
CURVES = True  # a curve may be written as BREP


def sniffs(head: bytes) -> bool:
    """The file's first bytes are an OCCT BREP file's."""
    return head.lstrip().startswith(b"DBRep_DrawableShape") or b"CASCADE Topology" in head


def read_raw(path: Path) -> TopoDS_Shape:
    """The shape of an OCCT ``.brep`` file as it is (mm, OCCT's own unit)."""
    shape = TopoDS_Shape()
    with quiet_occt(), readable_alias(path) as name:
        ok = BRepTools.Read_s(shape, name, BRep_Builder())
    if not ok or shape.IsNull():
        raise InputFileError(f"{path}: not a readable BREP file")
    return shape


def write_brep(shape: Any, path: str | os.PathLike) -> Path:
    """Write ``shape`` to an OCCT ``.brep`` file, atomically."""
    topo = as_topods(shape)

    def _write(tmp: str) -> None:
        if not BRepTools.Write_s(topo, tmp):
            raise writer_failed("BREP", tmp)

    return write_atomic(path, _write)


write = write_brep
