"""The file formats, one table: each kind (``step``, ``iges``, ``brep``, ``3dm``) with how its files
are told (their first bytes, their suffix as a fallback), read (the shape as it is, mm, not sewn),
how their names and colours are read, and how a shape is written to one. One module per format
(:mod:`~wrinkle_cq.io.step`, :mod:`~wrinkle_cq.io.iges`, :mod:`~wrinkle_cq.io.brep`,
:mod:`~wrinkle_cq.io.rhino`) defines ``KIND``, ``TITLE``, ``SUFFIXES``, ``CURVES`` (a curve may be
written to it), ``sniffs(head)``, ``read_raw(path)``, ``write(shape, path)`` and, where the format
has them, ``read_metadata(path)``; adding a format is one such module and one entry in
:data:`FORMATS`.

The output's suffix decides what is written (:func:`check_output_suffix` before any work,
:func:`write_result` and :func:`write_by_suffix` after it).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from OCP.TopoDS import TopoDS_Shape

from ..errors import InputFileError, OutputFileError
from . import brep, iges, rhino, step
from .metadata import Metadata
from .paths import check_readable, show


@dataclass(frozen=True)
class Format:
    """One file format: ``kind`` (the name the code uses), ``title`` (the one messages use),
    ``suffixes`` (lower case, with the dot), ``curves`` (a curve may be written to it),
    ``sniffs(head: bytes) -> bool``, ``read_raw(path) -> TopoDS_Shape``,
    ``write(shape, path) -> Path`` and ``read_metadata(path) -> Metadata`` (None: the format
    carries no names or colours)."""

    kind: str
    title: str
    suffixes: tuple
    curves: bool
    sniffs: Callable[[bytes], bool]
    read_raw: Callable[[Path], TopoDS_Shape]
    write: Callable[..., Path]
    read_metadata: Callable[[Path], Metadata] | None = None

    @classmethod
    def of(cls, module: ModuleType) -> Format:
        """The entry a format module declares."""
        return cls(
            module.KIND,
            module.TITLE,
            module.SUFFIXES,
            module.CURVES,
            module.sniffs,
            module.read_raw,
            module.write,
            getattr(module, "read_metadata", None),
        )


#: kind -> format, in the order messages list them
FORMATS = {f.kind: f for f in map(Format.of, (step, iges, brep, rhino))}
#: the order files are told by their first bytes (a BREP header is checked before IGES's columns)
_SNIFF_ORDER = ("step", "brep", "iges", "3dm")
#: what each kind of output may be written as (the suffix decides the format)
OUTPUT_SUFFIXES = {
    "shape": tuple(s for f in FORMATS.values() for s in f.suffixes),
    "curve": tuple(s for f in FORMATS.values() if f.curves for s in f.suffixes),
    "pattern": (".dxf", ".svg"),
}


def titles(kinds=None) -> str:
    """``"STEP, IGES, BREP or Rhino .3dm"``: the formats ``kinds`` (default all) for a message."""
    names = [FORMATS[k].title for k in (kinds or FORMATS)]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def sniff(path: Path) -> str:
    """The format of ``path`` (a key of :data:`FORMATS`) from its first bytes, falling back to its
    suffix; ``"unknown"``."""
    with open(path, "rb") as fh:
        head = fh.read(2048)
    for kind in _SNIFF_ORDER:
        if FORMATS[kind].sniffs(head):
            return kind
    suffix = path.suffix.lower()
    for f in FORMATS.values():
        if suffix in f.suffixes:
            return f.kind
    return "unknown"


def read_raw(path: str | os.PathLike, kinds=None, *, format: str | None = None) -> tuple[TopoDS_Shape, str]:
    """The shape in a file as it is (no sewing, mm) and its format; ``kinds``: the formats
    accepted (default all); ``format``: the file's format, not told by its content (:func:`sniff`).
    InputFileError for a missing, empty, unreadable or unaccepted file (the one home of the
    input checks of :func:`wrinkle_cq.io.shapes.read_model` and of a curve file)."""
    p = Path(path)
    check_readable(p)
    kind = format or sniff(p)
    if kind not in FORMATS or (kinds is not None and kind not in kinds):
        raise InputFileError(f"{show(p)}: unknown file format (expected {titles(kinds)})")
    return FORMATS[kind].read_raw(p), kind


def read_metadata(path) -> Metadata:
    """Names, colours and the length unit a file carries (STEP: :func:`wrinkle_cq.io.step.read_metadata`;
    Rhino .3dm: :func:`wrinkle_cq.io.rhino.read_metadata`); an empty :class:`Metadata` for files
    without them, or for IGES/BREP."""
    p = Path(path)
    try:
        kind = sniff(p)
    except OSError:
        kind = None
    f = FORMATS.get(kind)
    if f is None or f.read_metadata is None:
        return Metadata()
    return f.read_metadata(p)


def check_output_suffix(path, kind: str) -> str:
    """The suffix (lower case) of an output of ``kind`` (a key of :data:`OUTPUT_SUFFIXES`: an
    operator's result, a curve, a flat pattern), or a one-line :class:`OutputFileError` before
    any work when no writer of that kind takes it."""
    suffix = Path(str(path)).suffix.lower()
    if suffix not in OUTPUT_SUFFIXES[kind]:
        what = f"a {suffix} file" if suffix else "a file without a suffix"
        raise OutputFileError(
            f"{show(path)}: cannot write {what} here (a {kind} is written as "
            f"{', '.join(OUTPUT_SUFFIXES[kind])}, the suffix deciding the format); nothing was written"
        )
    return suffix


def _by_suffix(suffix: str) -> Format:
    return next(f for f in FORMATS.values() if suffix in f.suffixes)


def write_by_suffix(shape: Any, path: str | os.PathLike) -> Path:
    """Write ``shape`` (a curve or any shape's geometry) as STEP, IGES or BREP, as the suffix of
    ``path`` says (see :func:`check_output_suffix`)."""
    return _by_suffix(check_output_suffix(path, "curve")).write(shape, path)


def write_result(shape, path, input_path, meta: Metadata | None = None) -> Metadata | None:
    """Write an operator's result by the output's suffix: Rhino ``.3dm``
    (:func:`wrinkle_cq.io.rhino.write_3dm`, the input's objects kept), IGES or BREP (the geometry:
    names and colours are STEP's and Rhino's), or STEP the way its input was
    (:func:`write_step_as_input`, whose :class:`Metadata` is returned for the next write)."""
    suffix = check_output_suffix(path, "shape")
    if suffix in rhino.SUFFIXES:
        rhino.write_3dm(shape, path, input_path)
        return meta
    if suffix not in step.SUFFIXES:
        write_by_suffix(shape, path)
        return meta
    return write_step_as_input(shape, path, input_path, meta)


def write_step_as_input(shape, path, input_path, meta: Metadata | None = None) -> Metadata:
    """Write a result to STEP the way its input was: the input's names, colours and length unit
    kept where it has them (:func:`wrinkle_cq.io.step.write_step_with_metadata`), plain STEP in mm
    otherwise. Returns the input's :class:`Metadata` (pass it back to write more results of one input)."""
    meta = read_metadata(input_path) if meta is None else meta
    if not any(f.name or f.color for f in meta.faces):  # a name and a unit: the plain writer says them
        step.write_step(shape, path, unit=meta.unit, name=meta.name)
    else:
        step.write_step_with_metadata(shape, path, meta)
    return meta
