"""Shapes from files: :func:`read_model` (any format of :data:`wrinkle_cq.io.formats.FORMATS`, by
content, the suffix as a fallback), its per-format spellings (:func:`read_step`, ...), and
:func:`read_curve` for a curve file. Writers are the formats' own (:mod:`wrinkle_cq.io.step`,
:mod:`~wrinkle_cq.io.iges`, :mod:`~wrinkle_cq.io.brep`, :mod:`~wrinkle_cq.io.rhino`), chosen by the
output's suffix in :mod:`wrinkle_cq.io.formats`.

All lengths are millimetres: the file's own length unit is converted on read. Loose faces (IGES
from surfacers) are sewn on read (:mod:`wrinkle_cq.geometry.sewing`), keeping the file's face
order. Face and edge indices are defined in :mod:`wrinkle_cq.geometry.topology`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from OCP.TopoDS import TopoDS_Shape

from ..errors import InputFileError, ParameterError
from ..geometry.curves import GivenCurve, chain_wire, chain_wires
from ..geometry.sewing import check_tolerance, sew
from ..geometry.topology import edges_of, faces_of, to_cq
from .formats import read_raw
from .paths import check_readable, plan, show

if TYPE_CHECKING:
    import cadquery as cq
    from OCP.TopoDS import TopoDS_Wire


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
    raw, kind = read_raw(path, format=format)
    shape, report = sew(raw, tol)
    return Model(shape, Path(path), kind, report)


def read_step(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> cq.Shape:
    """Read a STEP file into one CadQuery shape (lengths in mm; loose faces sewn, see
    :func:`read_model`; ``.wrapped`` is the ``TopoDS_Shape``, as :attr:`Model.shape` is)."""
    return to_cq(read_model(path, sew_tolerance=sew_tolerance, format="step").shape)


def read_iges(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> cq.Shape:
    """Read an IGES file (``IGESControl_Reader``) into one CadQuery shape (mm; loose faces
    sewn, see :func:`read_model`)."""
    return to_cq(read_model(path, sew_tolerance=sew_tolerance, format="iges").shape)


def read_brep(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> cq.Shape:
    """Read an OCCT ``.brep`` file into one CadQuery shape (BREP has no unit: taken as mm;
    loose faces sewn)."""
    return to_cq(read_model(path, sew_tolerance=sew_tolerance, format="brep").shape)


def read_3dm(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> cq.Shape:
    """Read a Rhino ``.3dm`` file's surfaces and Breps into one CadQuery shape (mm from the
    model's unit; separate objects sewn; see :mod:`wrinkle_cq.io.rhino` for what is exact)."""
    return to_cq(read_model(path, sew_tolerance=sew_tolerance, format="3dm").shape)


def read_shape(path: str | os.PathLike, *, sew_tolerance: float | None = None) -> cq.Shape:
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


def atomic_output(path: str | os.PathLike, *, input_paths=(), force: bool = False) -> Path:
    """Check that ``path`` can be written and is not one of ``input_paths`` (the same file by
    identity, however spelt; allowed with ``force``): :func:`wrinkle_cq.io.paths.plan` for one
    output. Returns the path."""
    plan([(path, "output")], [(p, "input") for p in input_paths], force=force)
    return Path(path)


def _curve_edges(path) -> list:
    """The edges of a STEP, IGES or BREP curve file (refused: unreadable, no edges, faces)."""
    shape, _ = read_raw(path, ("step", "iges", "brep"))
    if faces_of(shape):
        raise InputFileError(
            f"{show(Path(path))}: the file holds faces (a surface model), not curves: give the "
            "curve alone (edges or wires)"
        )
    edges = edges_of(shape)
    if not edges:
        raise InputFileError(f"{show(Path(path))}: the file holds no edges or wires")
    return edges


@dataclass(frozen=True)
class CurveFile(GivenCurve):
    """C as the edges or wires of a STEP, IGES or BREP file (:func:`read_curve`)."""

    path: str

    def wire(self, shape: Any = None) -> TopoDS_Wire:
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
    def from_stored(cls, d: dict) -> CurveFile:
        return cls(d["curve"])


def read_curve(path: str | os.PathLike) -> TopoDS_Wire:
    """The curve in a STEP, IGES or BREP file (its edges chained into one wire, mm).

    Raises :class:`~wrinkle_cq.errors.InputFileError` for a file that cannot be read, holds no
    edges, or holds faces (a surface model, not curves), :class:`~wrinkle_cq.errors.ShapeError`
    for several separate curves."""
    return chain_wire(_curve_edges(path), show(Path(path)))


def read_curves(path) -> list:
    """The curves in a STEP, IGES or BREP file: its edges chained into wires, one per separate
    curve (mm); refused as :func:`read_curve` refuses a file."""
    return chain_wires(_curve_edges(path), show(Path(path)))
