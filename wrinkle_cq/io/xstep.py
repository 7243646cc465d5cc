"""What OCCT's data exchange (XSTEP: the STEP and IGES translators) and its writers share here:
silenced message printers (:func:`quiet_occt`), the reader's unit set to mm (:func:`set_mm`), one
read of a file by a translator with one-line errors (:func:`read_xstep`), and the error an OCCT
writer's bare failure becomes (:func:`writer_failed`)."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Message import Message
from OCP.TopoDS import TopoDS_Shape

from ..errors import InputFileError
from .paths import disk_full, readable_alias, show


@contextlib.contextmanager
def quiet_occt():
    """Silence OCCT's message printers (reader chatter on stdout) inside the block.

    Set ``WRINKLE_CQ_OCCT_MESSAGES=1`` to keep them. Our own errors say what went wrong.
    """
    if os.environ.get("WRINKLE_CQ_OCCT_MESSAGES"):
        yield
        return
    messenger = Message.DefaultMessenger_s()
    printers = list(messenger.Printers())
    for p in printers:
        messenger.RemovePrinter(p)
    try:
        yield
    finally:
        for p in printers:
            messenger.AddPrinter(p)


def set_mm() -> None:
    # importStep and other readers change this global; set it on every read.
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")


def read_xstep(reader, path: Path, kind: str) -> TopoDS_Shape:
    set_mm()
    with quiet_occt(), readable_alias(path) as name:
        status = reader.ReadFile(name)
        if status != IFSelect_RetDone:
            raise InputFileError(f"{show(path)}: not a readable {kind} file (syntax error: truncated, or not {kind})")
        if hasattr(reader, "SetSystemLengthUnit"):
            reader.SetSystemLengthUnit(1.0)  # model lengths converted to mm
        if reader.NbRootsForTransfer() == 0:
            raise InputFileError(f"{path}: the {kind} file holds no shape (no transferable roots)")
        reader.TransferRoots()
    if reader.NbShapes() == 0:
        raise InputFileError(f"{path}: no shape could be transferred from the {kind} file (truncated or corrupt?)")
    shape = reader.OneShape()
    if shape.IsNull():
        raise InputFileError(f"{path}: the {kind} file gave an empty shape (truncated or corrupt?)")
    return shape


def writer_failed(kind: str, tmp) -> OSError:
    """OCCT's writers say only that they failed: an OSError the atomic writer reports with the
    file's name (a full disk named as such)."""
    import errno

    return OSError(errno.ENOSPC if disk_full(tmp) else errno.EIO, f"OCCT's {kind} writer failed")
