"""Running one operator on one input: the command line's operator commands and every job of a
job file go through :func:`execute` (plan the paths, read, turn words into indices, call the
operator of :data:`wrinkle_cq.apps.operators.OPERATORS`, write the output, the extra files and
the report)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .operators import CURVE, OPERATORS, PATTERN, SHAPE, Operator


@dataclass
class Run:
    """One run of an operator.

    ``c``: C as the operators take it (edge indices, a curve spec, a chain in words), for an
    operator that takes C; ``parameters``: the operator's own (those not given take the
    signature's defaults); ``body``: for an operator that takes faces, the faces of the body of
    this name; ``extras``: the command line's extra files (``preview``, ``plot``, ``svg``, ``png``:
    path or None); ``force``: the output may be the input. ``batch``: a job of a job file (the
    output's folders made, the sidecar planned, and an offset curve written with the input's
    STEP name and unit, as the batch always did; the command line writes it plain)."""

    operator: str
    input: Path
    output: Path
    c: Any = None
    parameters: dict = field(default_factory=dict)
    report: Path | None = None
    sew_tolerance: float | None = None
    body: str | None = None
    extras: dict = field(default_factory=dict)
    force: bool = False
    batch: bool = False
    sidecar: Path | None = None
    curve_file: Path | None = None  # a curve file C is read from (never written over)


@dataclass
class Outcome:
    """What :func:`execute` made: the operator's result and its report (as written)."""

    result: Any
    report: dict


def _planned(run: Run, op: Operator) -> None:
    """Every path checked before any work (wrinkle_cq.io.paths.plan)."""
    from ..io.paths import plan

    inputs = [(run.input, "input")] + ([(run.curve_file, "curve")] if run.curve_file is not None else [])
    if run.batch:  # output folders are made as needed (templates); only regular files are replaced
        plan([(run.output, "output"), (run.report, "report"), (run.sidecar, "sidecar")], inputs, make_folders=True,
             force_option=False)
        return
    if op.writes != SHAPE:  # the output's suffix decides its format (a shape's: when it is written)
        from ..io.shapes import check_output_suffix

        check_output_suffix(run.output, op.writes)
    named = {"svg": "SVG", "png": "PNG"}
    extras = [(run.extras.get(k), named.get(k, k)) for k in op.extras]
    report = [(run.report, "report")] if run.report is not None or op.writes != CURVE else []
    plan([(run.output, "output")] + (extras + report if op.writes == PATTERN else report + extras), inputs,
         force=run.force)


def execute(run: Run) -> Outcome:
    """Run one operator (see :class:`Run`): paths planned, the input read (loose faces sewn),
    C and faces given in words made indices, the operator called, its output, extra files and
    report written (each atomically)."""
    from ..errors import ParameterError
    from ..io.shapes import read_model
    from .selectors import resolve_words

    op = OPERATORS[run.operator]
    _planned(run, op)
    params = dict(run.parameters)
    faces = params.pop("faces", None)
    if run.body is not None and faces is not None:
        raise ParameterError("--body and --faces both pick the faces: give one")
    shape = read_model(run.input, sew_tolerance=run.sew_tolerance).shape
    c, faces = resolve_words(shape, run.input, run.c, run.body, faces)
    res = op.fn(shape, c if op.takes_c else faces, **params)
    _write_output(run, op, res)
    report = op.report(res)
    if run.batch or op.writes != PATTERN:
        report = {**report, "input": str(run.input), "output": str(run.output)} if run.batch else report
        if not run.batch:  # (the result's own report, as the command line always gave it)
            report.update(input=str(run.input), output=str(run.output))
    else:
        report = {"input": str(run.input), "output": str(run.output), **report}
    _write_extras(run, op, res, report)
    if run.report is not None:
        from ..io.paths import write_text

        write_text(run.report, json.dumps(report, indent=1, default=float))
    return Outcome(res, report)


def _write_output(run: Run, op: Operator, res) -> None:
    if op.writes == PATTERN:
        res.dxf(run.output) if str(run.output).lower().endswith(".dxf") else res.image(run.output)
        return
    shape = res.topods_shape if op.writes == SHAPE else res.topods_wire
    if op.writes == CURVE and not run.batch:
        from ..io.shapes import write_by_suffix

        write_by_suffix(shape, run.output)
        return
    from ..io.metadata import write_result  # names, colours and the length unit of the input kept (XCAF)

    write_result(shape, run.output, run.input)


def _write_extras(run: Run, op: Operator, res, report: dict) -> None:
    """The command line's extra files: the energy plot, the preview (when there is a patch to
    show), a pattern's SVG and PNG; the report names the plot and the preview."""
    ex = run.extras
    if ex.get("plot"):
        from .preview import plot_energy

        plot_energy(report, ex["plot"])
        report["plot"] = str(ex["plot"])
    if ex.get("preview") and res.topods_patch is not None:
        preview_of(res, ex["preview"], op.title(Path(run.input).name, res, run.parameters))
        report["preview"] = str(ex["preview"])
    for img in (ex.get("svg"), ex.get("png")):
        if img:
            res.image(img)


def preview_of(result, path, title) -> None:
    """A shaded PNG of a wrinkled shape with C in red (each patch's iso-line at t = 0, its first
    v parameter)."""
    import numpy as np
    from OCP.BRep import BRep_Tool

    from ..geometry.topology import faces_of
    from .preview import render

    curves = []
    for face in faces_of(result.topods_patch):
        surf = BRep_Tool.Surface_s(face)
        u0, u1, v0, _ = surf.Bounds()
        curves.append(np.array([(lambda p: (p.X(), p.Y(), p.Z()))(surf.Value(float(u), v0))
                                for u in np.linspace(u0, u1, 1200)]))
    render(result.topods_shape, path, curves=curves, title=title)
