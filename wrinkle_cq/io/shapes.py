"""Reading and writing shapes: STEP, IGES, BREP (and .3dm) in, STEP, IGES or BREP (atomically) out,
the output's suffix deciding.

All lengths are millimetres: the file's own length unit is converted on read and
STEP is written in mm. Loose faces (IGES from surfacers) are sewn on read
(:mod:`wrinkle_cq.geometry.sewing`), keeping the file's face order. Face and edge indices are
defined in :mod:`wrinkle_cq.geometry.topology`; a curve file (edges or wires) is read by
:func:`read_curve`.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from OCP.BRep import BRep_Builder
from OCP.BRepTools import BRepTools
from OCP.IFSelect import IFSelect_RetDone
from OCP.IGESControl import IGESControl_Reader
from OCP.Interface import Interface_Static
from OCP.Message import Message
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer
from OCP.TopoDS import TopoDS_Shape

from ..errors import InputFileError, OutputFileError, ParameterError
from ..geometry.curves import GivenCurve, chain_wire
from ..geometry.sewing import check_tolerance, sew
from ..geometry.topology import as_topods, edges_of, faces_of, to_cq
from .paths import disk_full, plan, readable_alias, show, write_atomic as _write_atomic

if TYPE_CHECKING:
    import cadquery as cq
    from OCP.TopoDS import TopoDS_Wire

STEP_SUFFIXES = (".step", ".stp")
IGES_SUFFIXES = (".iges", ".igs")
BREP_SUFFIXES = (".brep", ".brp")
RHINO_SUFFIXES = (".3dm",)
# what each kind of output may be written as (the suffix decides the format)
OUTPUT_SUFFIXES = {"shape": STEP_SUFFIXES + IGES_SUFFIXES + BREP_SUFFIXES + RHINO_SUFFIXES,
                   "curve": STEP_SUFFIXES + IGES_SUFFIXES + BREP_SUFFIXES,
                   "pattern": (".dxf", ".svg")}


def check_output_suffix(path, kind: str) -> str:
    """The suffix (lower case) of an output of ``kind`` (a key of :data:`OUTPUT_SUFFIXES`: an
    operator's result, a curve, a flat pattern), or a one-line :class:`OutputFileError` before
    any work when no writer of that kind takes it."""
    suffix = Path(str(path)).suffix.lower()
    if suffix not in OUTPUT_SUFFIXES[kind]:
        what = f"a {suffix} file" if suffix else "a file without a suffix"
        raise OutputFileError(f"{show(path)}: cannot write {what} here (a {kind} is written as "
                              f"{', '.join(OUTPUT_SUFFIXES[kind])}, the suffix deciding the format); nothing was written")
    return suffix


# --------------------------------------------------------------------------- reading


def check_readable(path: Path) -> None:
    """An input that can be read: it exists, is a regular file (not a folder, FIFO or device,
    which would block or never end), is not empty and opens."""
    import stat as _stat

    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputFileError(f"{show(path)}: no such file") from None
    except OSError as exc:
        raise InputFileError(f"{show(path)}: cannot be read ({exc.strerror})") from None
    if _stat.S_ISDIR(st.st_mode):
        raise InputFileError(f"{show(path)}: is a folder, not a file")
    if not _stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{show(path)}: is not a regular file (a FIFO, device or socket)")
    if st.st_size == 0:
        raise InputFileError(f"{show(path)}: the file is empty")
    try:
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise InputFileError(f"{show(path)}: cannot be read ({exc.strerror})") from None


def sniff(path: Path) -> str:
    """Guess the format from the first bytes, falling back to the suffix."""
    with open(path, "rb") as fh:
        head = fh.read(2048)
    text = head.lstrip()
    if text.startswith(b"ISO-10303-21"):
        return "step"
    if text.startswith(b"DBRep_DrawableShape") or b"CASCADE Topology" in head:
        return "brep"
    if len(head) >= 80 and head[72:73] == b"S" and head[73:80].strip().isdigit():
        return "iges"
    if head.startswith(b"3D Geometry File Format "):  # openNURBS (Rhino)
        return "3dm"
    suffix = path.suffix.lower()
    if suffix in STEP_SUFFIXES:
        return "step"
    if suffix in IGES_SUFFIXES:
        return "iges"
    if suffix in BREP_SUFFIXES:
        return "brep"
    if suffix in RHINO_SUFFIXES:
        return "3dm"
    return "unknown"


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


def _read_xstep(reader, path: Path, kind: str) -> TopoDS_Shape:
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


def _read_step_raw(path: Path) -> TopoDS_Shape:
    return _read_xstep(STEPControl_Reader(), path, "STEP")


def _read_iges_raw(path: Path) -> TopoDS_Shape:
    Interface_Static.SetIVal_s("read.iges.bspline.continuity", 2)
    return _read_xstep(IGESControl_Reader(), path, "IGES")


def _read_brep_raw(path: Path) -> TopoDS_Shape:
    shape = TopoDS_Shape()
    with quiet_occt(), readable_alias(path) as name:
        ok = BRepTools.Read_s(shape, name, BRep_Builder())
    if not ok or shape.IsNull():
        raise InputFileError(f"{path}: not a readable BREP file")
    return shape


def _read_3dm_raw(path: Path) -> TopoDS_Shape:
    from .rhino import read_3dm_raw

    with readable_alias(path) as name:
        return read_3dm_raw(Path(name))


_RAW_READERS = {"step": _read_step_raw, "iges": _read_iges_raw, "brep": _read_brep_raw, "3dm": _read_3dm_raw}


def read_raw(path: str | os.PathLike, kinds=None) -> tuple[TopoDS_Shape, str]:
    """The shape in a file as it is (no sewing, mm) and its format; ``kinds``: the formats
    accepted (default all). InputFileError for a missing, empty, unreadable or unaccepted file."""
    p = Path(path)
    check_readable(p)
    kind = sniff(p)
    if kind not in _RAW_READERS or (kinds is not None and kind not in kinds):
        names = {"step": "STEP", "iges": "IGES", "brep": "BREP", "3dm": "Rhino .3dm"}
        want = ", ".join(names[k] for k in (kinds or _RAW_READERS))
        raise InputFileError(f"{show(p)}: unknown file format (expected {want})")
    return _RAW_READERS[kind](p), kind


@dataclass
class Model:
    """A shape as read: ``shape`` (mm, loose faces sewn), ``path``, ``format`` ("step", "iges",
    "brep") and ``sewing`` (:class:`~wrinkle_cq.geometry.sewing.SewReport`: the tolerance used and the
    free edges before and after)."""

    shape: TopoDS_Shape
    path: Path
    format: str
    sewing: Any = None


def read_model(path: str | os.PathLike, *, sew_tolerance: float | None = None, format: str | None = None) -> Model:
    """Read STEP, IGES or BREP (by content, the suffix as a fallback; or ``format``) into a
    :class:`Model` in mm, loose faces sewn (:func:`wrinkle_cq.geometry.sewing.sew`).

    Parameters
    ----------
    sew_tolerance : mm; None (default) = 1e-4 of the model's size; 0 = keep the file as it is

    Raises
    ------
    InputFileError
        Missing, empty, unreadable, unknown or truncated file; or a file with no faces.
    """
    tol = check_tolerance(sew_tolerance)
    p = Path(path)
    check_readable(p)
    kind = format or sniff(p)
    if kind not in _RAW_READERS:
        raise InputFileError(f"{path}: unknown file format (expected STEP, IGES, BREP or Rhino .3dm)")
    shape, report = sew(_RAW_READERS[kind](p), tol)
    return Model(shape, p, kind, report)


def read_step(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> "cq.Shape":
    """Read a STEP file into one CadQuery shape (lengths in mm; loose faces sewn, see
    :func:`read_model`; ``.wrapped`` is the ``TopoDS_Shape``, as :attr:`Model.shape` is)."""
    return to_cq(read_model(path, sew_tolerance=sew_tolerance, format="step").shape)


def read_iges(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> "cq.Shape":
    """Read an IGES file (``IGESControl_Reader``) into one CadQuery shape (mm; loose faces
    sewn, see :func:`read_model`)."""
    return to_cq(read_model(path, sew_tolerance=sew_tolerance, format="iges").shape)


def read_brep(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> "cq.Shape":
    """Read an OCCT ``.brep`` file into one CadQuery shape (BREP has no unit: taken as mm;
    loose faces sewn)."""
    return to_cq(read_model(path, sew_tolerance=sew_tolerance, format="brep").shape)


def read_3dm(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> "cq.Shape":
    """Read a Rhino ``.3dm`` file's surfaces and Breps into one CadQuery shape (mm from the
    model's unit; separate objects sewn; see :mod:`wrinkle_cq.io.rhino` for what is exact)."""
    return to_cq(read_model(path, sew_tolerance=sew_tolerance, format="3dm").shape)


def read_shape(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> "cq.Shape":
    """Read STEP, IGES or BREP by content (suffix as a fallback) into a CadQuery shape in mm
    (``cq.Workplane().add(shape)`` works; ``.wrapped`` is the ``TopoDS_Shape``), loose faces
    sewn (:func:`read_model`; ``sew_tolerance=0`` keeps the file as it is). The command line
    and the batch read with :func:`read_model`, which does not load CadQuery.

    Raises
    ------
    InputFileError
        Missing, empty, unreadable, unknown or truncated file; or a file with no faces.
    """
    return to_cq(read_model(path, sew_tolerance=sew_tolerance).shape)


# --------------------------------------------------------------------------- writing


def atomic_output(path: str | os.PathLike, *, input_paths=(), force: bool = False) -> Path:
    """Check that ``path`` can be written and is not one of ``input_paths`` (the same file by
    identity, however spelt; allowed with ``force``): :func:`wrinkle_cq.io.paths.plan` for one
    output. Returns the path."""
    plan([(path, "output")], [(p, "input") for p in input_paths], force=force)
    return Path(path)


def write_atomic(path: str | os.PathLike, write_to, *, check=None) -> Path:
    """:func:`wrinkle_cq.io.paths.write_atomic`: ``write_to(tmp)`` then a checked rename onto
    ``path``; either the complete new file is in place or nothing changed."""
    return _write_atomic(path, write_to, check=check)


def writer_failed(kind: str, tmp) -> OSError:
    """OCCT's writers say only that they failed: an OSError the atomic writer reports with the
    file's name (a full disk named as such)."""
    import errno

    return OSError(errno.ENOSPC if disk_full(tmp) else errno.EIO, f"OCCT's {kind} writer failed")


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


def write_by_suffix(shape: Any, path: str | os.PathLike) -> Path:
    """Write ``shape`` as STEP, IGES or BREP, as the suffix of ``path`` says (see
    :func:`check_output_suffix`)."""
    suffix = check_output_suffix(path, "curve")
    if suffix in IGES_SUFFIXES:
        return write_iges(shape, path)
    if suffix in BREP_SUFFIXES:
        return write_brep(shape, path)
    return write_step(shape, path)


def write_brep(shape: Any, path: str | os.PathLike) -> Path:
    """Write ``shape`` to an OCCT ``.brep`` file, atomically."""
    topo = as_topods(shape)

    def _write(tmp: str) -> None:
        if not BRepTools.Write_s(topo, tmp):
            raise writer_failed("BREP", tmp)

    return write_atomic(path, _write)


@dataclass(frozen=True)
class CurveFile(GivenCurve):
    """C as the edges or wires of a STEP, IGES or BREP file (:func:`read_curve`)."""

    path: str

    def wire(self, shape=None) -> "TopoDS_Wire":
        return read_curve(self.path)

    def describe(self) -> dict:
        return {"kind": "file", "path": self.path}

    def files(self) -> list:
        return [(self.path, "curve")]

    @staticmethod
    def from_job(v, base: Path) -> dict:
        """A job's ``curve``: the path of a readable curve file, relative to the job file's folder
        ``base`` (else an :class:`~wrinkle_cq.errors.InputFileError` or a ParameterError)."""
        if not isinstance(v, str) or not v.strip():
            raise ParameterError(f"must be the path of a STEP/IGES/BREP curve file, got {v!r}")
        p = Path(v) if os.path.isabs(v) else base / v
        check_readable(p)  # (the command line's messages: no such file, a folder, a FIFO, empty)
        return {"curve": str(p)}

    @classmethod
    def from_stored(cls, d: dict) -> "CurveFile":
        return cls(d["curve"])


def read_curve(path) -> "TopoDS_Wire":
    """The curve in a STEP, IGES or BREP file (its edges chained into one wire, mm).

    Raises :class:`~wrinkle_cq.errors.InputFileError` for a file that cannot be read, holds no
    edges, or holds faces (a surface model, not curves), :class:`~wrinkle_cq.errors.ShapeError`
    for several separate curves."""
    shape, _ = read_raw(path, ("step", "iges", "brep"))
    if faces_of(shape):
        raise InputFileError(f"{show(Path(path))}: the file holds faces (a surface model), not curves: give the "
                             "curve alone (edges or wires)")
    edges = edges_of(shape)
    if not edges:
        raise InputFileError(f"{show(Path(path))}: the file holds no edges or wires")
    return chain_wire(edges, show(Path(path)))
