"""Running one operator on one input: the command line's operator commands and every job of a
job file go through :func:`execute` (plan the paths, read, turn words into indices, call the
operator of :data:`wrinkle_cq.apps.operators.OPERATORS`, write the output, the extra files and
the report). A job of a job file runs through :func:`run_job` (its result record, its
fingerprint sidecar ``<output>.wq.json``: input hash + operator, C, parameters + wrinkle_cq
version, which :func:`is_up_to_date` compares to skip a job that is already done and redo a
stale one).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import WrinkleError
from .jobs import Job, JobResult, sidecar
from .operators import CURVE, OPERATORS, PATTERN, SHAPE, Operator, job_value


@dataclass
class Run:
    """One run of an operator.

    ``c``: C, for an operator that takes C: one of the ways to give it (edges,
    :class:`~wrinkle_cq.geometry.curves.Edges`; a curve: :class:`~wrinkle_cq.geometry.curves.GivenCurve`;
    a chain in words: :class:`~wrinkle_cq.apps.selectors.ChainSelection`); ``parameters``: the operator's own (those not given take the
    signature's defaults); ``body``: for an operator that takes faces, the faces of the body of
    this name; ``extras``: the command line's extra files (``preview``, ``plot``, ``svg``, ``png``:
    path or None); ``force``: the output may be the input. ``batch``: a job of a job file (the
    output's folders made, the sidecar planned, and an offset curve written with the input's
    STEP name and unit, as the batch always did; the command line writes it plain)."""  # noqa: E501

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


@dataclass
class Outcome:
    """What :func:`execute` made: the operator's result and its report (as written)."""

    result: Any
    report: dict


def _planned(run: Run, op: Operator) -> None:
    """Every path checked before any work (wrinkle_cq.io.paths.plan)."""
    from ..io.paths import plan

    # (a curve file, a file a parameter names: never written over)
    inputs = [(run.input, "input")] + (run.c.files() if op.takes_c else []) + op.files(run.parameters)
    if run.batch:  # output folders are made as needed (templates); only regular files are replaced
        plan(
            [(run.output, "output"), (run.report, "report"), (run.sidecar, "sidecar")],
            inputs,
            make_folders=True,
            force_option=False,
        )
        return
    if op.writes != SHAPE:  # the output's suffix decides its format (a shape's: when it is written)
        from ..io.formats import check_output_suffix

        check_output_suffix(run.output, op.writes)
    named = {"svg": "SVG", "png": "PNG"}
    extras = [(run.extras.get(k), named.get(k, k)) for k in op.extras]
    report = [(run.report, "report")] if run.report is not None or op.writes != CURVE else []
    plan(
        [(run.output, "output")] + (extras + report if op.writes == PATTERN else report + extras),
        inputs,
        force=run.force,
    )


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
        from ..io.formats import write_by_suffix

        write_by_suffix(shape, run.output)
        return
    from ..io.formats import write_result  # names, colours and the length unit of the input kept (XCAF)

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
        curves.append(
            np.array([(lambda p: (p.X(), p.Y(), p.Z()))(surf.Value(float(u), v0)) for u in np.linspace(u0, u1, 1200)])
        )
    render(result.topods_shape, path, curves=curves, title=title)


# ------------------------------------------------------------------------------ a job of a job file


def fingerprint(job: Job) -> str:
    """sha256 of the input file's bytes, the operator, edges and parameters, and the version."""
    from .. import __version__

    h = hashlib.sha256()
    with open(job.input, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    for path, _ in job.c.files() + OPERATORS[job.operator].files(job.parameters):  # files read: their bytes too
        with open(path, "rb") as fh:
            h.update(hashlib.sha256(fh.read()).digest())
    h.update(
        json.dumps(
            {
                "operator": job.operator,
                "edges": job.edges,
                "parameters": job.parameters,
                "sew_tolerance": job.sew_tolerance,
                "version": __version__,
                **({"curve": job.curve} if job.curve else {}),
            },
            sort_keys=True,
        ).encode()
    )
    return h.hexdigest()


def _file_record(path) -> dict | None:
    """{path, size, sha256} of a file as it is now, or None when it is missing."""
    p = Path(path)
    try:
        h = hashlib.sha256()
        with open(p, "rb") as fh:
            size = 0
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
                size += len(chunk)
    except OSError:
        return None
    return {"path": str(p), "size": size, "sha256": h.hexdigest()}


def is_up_to_date(job: Job, fp: str | None = None) -> bool:
    """The output (and the report, when the job has one) are there exactly as the last run of
    this very job wrote them: the sidecar records the job's fingerprint, and the size and sha256
    of the output and of the report at its path. A truncated, emptied or edited output, a
    deleted report or a report path that changed all mean: redo the job."""
    side = sidecar(job.output)
    try:
        data = json.loads(side.read_text())
    except (OSError, ValueError):
        return False
    if data.get("fingerprint") != (fp or fingerprint(job)):
        return False
    if data.get("output") != _file_record(job.output):
        return False
    want = None if job.report is None else _file_record(job.report)
    return data.get("report") == want and (job.report is None or want is not None)


def run_job(job: Job | dict) -> JobResult:
    """Run one job in this process (the worker's body); a :class:`WrinkleError` becomes a
    ``failed`` result with its one-line message."""
    job = (
        job
        if isinstance(job, Job)
        else Job(
            **{
                **job,
                "input": Path(job["input"]),
                "output": Path(job["output"]),
                "report": None if job.get("report") is None else Path(job["report"]),
            }
        )
    )
    from ..errors import OutputFileError
    from ..io.paths import with_written, written_since

    t0 = time.perf_counter()
    written_since(reset=True)
    try:
        # a sidecar certifies its output: it goes first, and comes back only after the output
        try:
            os.remove(sidecar(job.output))
        except FileNotFoundError:
            pass
        summary = _execute(job)
        fp = fingerprint(job)
        from ..io.paths import write_text

        write_text(
            sidecar(job.output),
            json.dumps(
                {
                    "fingerprint": fp,
                    "output": _file_record(job.output),
                    "report": None if job.report is None else _file_record(job.report),
                    "job": job.to_dict(),
                },
                indent=1,
            ),
            what="sidecar",
        )
    except WrinkleError as exc:
        exc = with_written(exc) if isinstance(exc, OutputFileError) else exc  # (what was written before it)
        return JobResult(job.name, "failed", str(job.output), str(exc), {"total": time.perf_counter() - t0})
    except MemoryError as exc:
        from ..validation import out_of_memory

        return JobResult(job.name, "failed", str(job.output), out_of_memory(exc), {"total": time.perf_counter() - t0})
    except OSError as exc:
        return JobResult(
            job.name,
            "failed",
            str(job.output),
            f"{exc.filename or job.output}: {exc.strerror or exc}",
            {"total": time.perf_counter() - t0},
        )
    except Exception as exc:  # noqa: BLE001 - reported, never raised into the batch
        msg = str(exc).splitlines()[0] if str(exc) else ""
        return JobResult(
            job.name,
            "failed",
            str(job.output),
            f"internal error: {type(exc).__name__}: {msg}",
            {"total": time.perf_counter() - t0},
        )
    return JobResult(job.name, "done", str(job.output), None, {"total": time.perf_counter() - t0}, fp, summary)


def _execute(job: Job) -> dict:
    """The job as one :func:`execute` run; its summary for the report."""
    op = OPERATORS[job.operator]
    params = {k: job_value(op, k, v) for k, v in job.parameters.items()}
    out = execute(
        Run(
            job.operator,
            job.input,
            job.output,
            job.c if op.takes_c else None,
            params,
            job.report,
            job.sew_tolerance,
            job.body,
            batch=True,
            sidecar=sidecar(job.output),
        )
    )
    return op.summary(out.result)
