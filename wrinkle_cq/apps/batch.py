"""Job files and batch runs: many STEP-in/STEP-out jobs, in isolated worker processes.

A job file (TOML, parsed with ``tomllib``) holds one job (its keys at the top level) or many
(``[[job]]`` tables), and an optional ``[defaults]`` table merged into every job::

    [defaults]
    parameters = { tolerance = 0.01 }

    [[job]]
    name = "fig9"                                  # optional; default "<stem>-<n>"
    input = "fixtures/step/*.step"                 # a path or a glob, relative to this file
    operator = "parametric"                        # parametric | energy | offset | flatten
    edges = [3, 6, 9, 11]                          # edge indices (not for flatten), or one of:
    # curve = "vamp_line.step"                     #   a curve file (relative to this file)
    # through = [[x, y, z], [x, y, z], ...]        #   points a spline passes through
    # section = { point = [x, y, z], normal = [nx, ny, nz] }   # a plane section
    output = "out/{stem}_wrinkled.step"            # a file, or a folder ending in "/"
    report = "out/{stem}.json"                     # optional per-job report
    parameters = { amplitude = 2.0, extent = 10.0, count = 10 }

Templates: ``{stem}`` (input file name without suffix), ``{name}``, ``{operator}``, ``{index}``.
Every field of every job is checked before any work starts (:func:`load_jobs`); the error
names the file, the job and the field.

Output folders are created as needed. Running (:func:`run_batch`): jobs go to ``workers`` persistent worker processes (forked from
a fork server that has wrinkle_cq imported, then warmed once); a crash or a hang inside OCCT takes
down one worker, which is replaced, and its job is reported failed; ``timeout`` seconds per
job kill a hung one. Outputs are written to temporary files and renamed when complete; a killed
job's temporary files are removed. STEP outputs keep the input's shape name, the names and
colours of the faces outside the wrinkle region and its length unit (:mod:`wrinkle_cq.io.metadata`).
Each finished output gets a fingerprint sidecar
``<output>.wq.json`` (input hash + operator, edges, parameters + wrinkle_cq version), which
``skip_existing`` compares to skip a job that is already done and redo a stale one.
"""

from __future__ import annotations

import glob
import hashlib
import json
import math
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ParameterError, WrinkleError
from .operators import OPERATORS, job_value


def _native_threads() -> int | None:
    """Threads of this process (Linux ``/proc``), None where unknown."""
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return None


def _base_threads() -> int:
    """The threads any warm wrinkle_cq process has, all safe to fork: the main thread, numpy's
    BLAS pool (numpy is imported above) and the thread numba's first compiled call starts
    (a kernel loaded from numba's cache here)."""
    from ..geometry.nurbs_kernels import binom

    binom(3, 1)
    return _native_threads() or 0


_IMPORT_THREADS = _base_threads()


class JobFileError(WrinkleError):
    """The job file itself is bad (exit code 2 for the whole batch)."""


class WorkerStartError(WrinkleError):
    """Worker processes cannot be started on this machine."""


CURVE_KEYS = ("edges", "curve", "through", "section", "free_chain")  # the ways to give C: exactly one
# body: the named body (Rhino object, STEP product) whose free chain is C, or whose faces flatten takes
JOB_KEYS = {"name", "input", "operator", *CURVE_KEYS, "body", "output", "report", "parameters", "sew_tolerance"}


@dataclass
class Job:
    """One expanded job: a single input file and a single output path."""

    name: str
    input: Path
    operator: str
    edges: list
    output: Path
    parameters: dict
    report: Path | None = None
    index: int = 0
    sew_tolerance: float | None = None  # mm; None: relative to the model (wrinkle_cq.geometry.sewing); 0: no sewing
    curve: dict | None = None  # C as a curve instead of edges: {"curve": path} | {"through": [...]} | {"section": {...}}
    #   | {"free_chain": which, "body": name or None} (C in words: apps.selectors.ChainSelection)
    body: str | None = None  # flatten: the faces of the body of this name

    def to_dict(self) -> dict:
        return {"name": self.name, "input": str(self.input), "operator": self.operator, "edges": self.edges,
                "output": str(self.output), "parameters": self.parameters,
                "report": None if self.report is None else str(self.report), "index": self.index,
                "sew_tolerance": self.sew_tolerance, "curve": self.curve, "body": self.body}

    @property
    def c(self):
        """C as the operators take it: the edge indices, or the curve spec."""
        from ..geometry.curves import CurveFile, Section, Through

        if not self.curve:
            return self.edges
        if "curve" in self.curve:
            return CurveFile(self.curve["curve"])
        if "through" in self.curve:
            return Through(tuple(map(tuple, self.curve["through"])))
        if "free_chain" in self.curve:
            from .selectors import ChainSelection

            w = self.curve["free_chain"]
            return ChainSelection(tuple(w) if isinstance(w, list) else w, self.curve.get("body"))
        sec = self.curve["section"]
        return Section(tuple(sec["point"]), tuple(sec["normal"]))


@dataclass
class JobResult:
    name: str
    status: str  # done | skipped | failed | timeout | crashed | interrupted
    output: str | None = None
    error: str | None = None
    timings: dict = field(default_factory=dict)
    fingerprint: str | None = None
    summary: dict = field(default_factory=dict)


# ------------------------------------------------------------------------------ parsing


def _bad(src, job, fld, msg):
    where = f"{src}: job {job!r}" + (f", field {fld!r}" if fld else "")
    return JobFileError(f"{where}: {msg}")


def _check_curve(src, jname, key, v, base: Path) -> dict:
    """A job's C given as ``curve`` (a path, relative to the job file), ``through`` (a list of
    [x, y, z]) or ``section`` ({point, normal}), checked; as stored in :attr:`Job.curve`."""
    def triple(x):
        return (isinstance(x, list) and len(x) == 3
                and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in x))

    if key == "free_chain":
        from .selectors import parse_which

        if isinstance(v, str) and v.strip():
            try:
                return {"free_chain": parse_which(v)}
            except WrinkleError as exc:
                raise _bad(src, jname, "free_chain", str(exc)) from None
        if isinstance(v, int) and not isinstance(v, bool) and v >= 0:
            return {"free_chain": v}
        if triple(v):
            return {"free_chain": [float(c) for c in v]}
        raise _bad(src, jname, "free_chain", f"must be a direction such as '>Z', a chain index or a point [x, y, z] "
                                             f"(mm), got {v!r}")
    if key == "curve":
        if not isinstance(v, str) or not v.strip():
            raise _bad(src, jname, "curve", f"must be the path of a STEP/IGES/BREP curve file, got {v!r}")
        p = Path(v) if os.path.isabs(v) else base / v
        from ..errors import InputFileError
        from ..io.shapes import check_readable

        try:
            check_readable(p)  # (the command line's messages: no such file, a folder, a FIFO, empty)
        except InputFileError as exc:
            raise _bad(src, jname, "curve", str(exc)) from None
        return {"curve": str(p)}
    if key == "through":
        if not (isinstance(v, list) and len(v) >= 2 and all(triple(x) for x in v)):
            raise _bad(src, jname, "through", f"must be a list of at least 2 points [x, y, z] (mm), got {v!r}")
        return {"through": [[float(c) for c in x] for x in v]}
    if not (isinstance(v, dict) and set(v) == {"point", "normal"} and triple(v["point"]) and triple(v["normal"])
            and any(v["normal"])):
        raise _bad(src, jname, "section", f"must be {{ point = [x, y, z], normal = [nx, ny, nz] }} (normal not zero), "
                                          f"got {v!r}")
    return {"section": {"point": [float(c) for c in v["point"]], "normal": [float(c) for c in v["normal"]]}}


def _check_value(src, jname, op, key, v):
    problem = op.problem(key, v)
    if problem is not None:
        raise _bad(src, jname, f"parameters.{key}", problem)


def _template(src, jname, fld, text, values) -> str:
    """An output or report template filled in: only {stem} {name} {operator} {index}, with format
    specs of at most 16 characters and widths of at most 255 (a path's component); no attribute
    or index access (``{stem.__class__}``, ``{stem[0]}``), no conversions (``{stem!r}``)."""
    import re
    import string

    try:  # filled field by field: no attribute or index access, no conversion, no nested field
        parts = []
        for literal, name, spec, conv in string.Formatter().parse(str(text)):
            parts.append(literal)
            if name is None:
                continue
            if name not in values:
                raise ValueError(f"unknown field {{{name}}}" if name.isidentifier() else
                                 f"{{{name}}}: only the field's name, no attribute, index or position")
            if conv is not None:
                raise ValueError(f"{{{name}!{conv}}}: no conversions")
            if "{" in spec or "}" in spec:
                raise ValueError(f"format spec {spec!r} holds a field")
            if spec and (len(spec) > 16 or any(int(w) > 255 for w in re.findall(r"\d+", spec))):
                raise ValueError(f"format spec {spec!r} too wide")
            parts.append(format(values[name], spec))
        out = "".join(parts)
    except (KeyError, IndexError, ValueError, AttributeError, TypeError) as exc:
        raise _bad(src, jname, fld, f"bad template {text!r} ({exc}); use {{stem}}, {{name}}, {{operator}}, {{index}}")
    from ..io.paths import check_name

    try:
        check_name(out, fld)
    except WrinkleError as exc:
        raise _bad(src, jname, fld, str(exc)) from None
    return out


def load_jobs(path) -> list[Job]:
    """Parse and validate a job file; every job expanded to one (input, output) pair. Paths are
    compared by identity (wrinkle_cq.io.paths.identity: any spelling, symlinks, hard links)."""
    import tomllib

    from ..errors import OutputFileError
    from ..io.paths import identity
    from ..io.shapes import check_output_suffix

    src = Path(path)
    try:
        data = tomllib.loads(src.read_text())
    except FileNotFoundError:
        raise JobFileError(f"{src}: the job file does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise JobFileError(f"{src}: cannot read the job file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise JobFileError(f"{src}: not valid TOML ({exc})") from None
    defaults = data.pop("defaults", {})
    if not isinstance(defaults, dict):
        raise JobFileError(f"{src}: [defaults] must be a table")
    if "job" in data:
        raw = data.pop("job")
        if data:
            raise JobFileError(f"{src}: unknown top-level keys {sorted(data)} beside [[job]]")
        if not isinstance(raw, list):
            raise JobFileError(f"{src}: 'job' must be an array of tables ([[job]])")
    else:
        raw = [data]
    if not raw or raw == [{}]:
        raise JobFileError(f"{src}: no jobs")
    base = src.resolve().parent
    jobs, outputs = [], {}
    for n, j in enumerate(raw, 1):
        if not isinstance(j, dict):
            raise JobFileError(f"{src}: job #{n} is not a table")
        merged = {**{k: v for k, v in defaults.items() if k != "parameters"}, **j}
        jname = str(merged.get("name", f"#{n}"))
        unknown = set(merged) - JOB_KEYS - {"parameters"}
        if unknown:
            raise _bad(src, jname, sorted(unknown)[0], f"unknown field (known: {', '.join(sorted(JOB_KEYS))})")
        op = merged.get("operator")
        if op not in OPERATORS:
            raise _bad(src, jname, "operator", f"must be one of {', '.join(OPERATORS)}, got {op!r}")
        spec = OPERATORS[op]
        for key in ("input", "output"):
            if not isinstance(merged.get(key), str) or not merged[key].strip():
                raise _bad(src, jname, key, "is required (a path)")
        edges = merged.get("edges")
        given = [k for k in CURVE_KEYS if merged.get(k) is not None]
        curve = None
        if spec.takes_c:
            if len(given) != 1:
                raise _bad(src, jname, "edges", f"give C exactly one way: one of {', '.join(CURVE_KEYS)} "
                                                f"({'none' if not given else ', '.join(given)} given)")
            if given == ["edges"]:
                if not (isinstance(edges, list) and edges and all(isinstance(e, int) and not isinstance(e, bool)
                                                                  and e >= 0 for e in edges)):
                    raise _bad(src, jname, "edges", f"must be a non-empty list of edge indices, got {edges!r}")
            else:
                curve = _check_curve(src, jname, given[0], merged[given[0]], base)
        elif given:
            raise _bad(src, jname, given[0], f"is not used by the {op} operator (use parameters.faces or body)")
        body = merged.get("body")
        if body is not None:
            if not isinstance(body, str) or not body.strip():
                raise _bad(src, jname, "body", f"must be the name of a body (a Rhino object, a STEP product), got {body!r}")
            if spec.takes_c and given != ["free_chain"]:
                raise _bad(src, jname, "body", "picks the body whose free chain is C: give free_chain with it")
            if not spec.takes_c and "faces" in {**defaults.get("parameters", {}), **j.get("parameters", {})}:
                raise _bad(src, jname, "body", "and parameters.faces both pick the faces: give one")
            if curve is not None:
                curve["body"] = body
        sew_tol = merged.get("sew_tolerance")
        if sew_tol is not None:
            if isinstance(sew_tol, bool) or not isinstance(sew_tol, (int, float)) or not math.isfinite(sew_tol) \
                    or not 0 <= sew_tol <= 1e6:
                raise _bad(src, jname, "sew_tolerance", f"must be a number of mm from 0 (no sewing) to 1e6, got {sew_tol!r}")
            sew_tol = float(sew_tol)
        if not isinstance(j.get("parameters", {}), dict) or not isinstance(defaults.get("parameters", {}), dict):
            raise _bad(src, jname, "parameters", "must be a table")
        # [defaults] parameters apply where the operator has them; the job's own must all be known
        allowed = tuple(spec.params)  # (the required ones first)
        params = {**{k: v for k, v in defaults.get("parameters", {}).items() if k in allowed},
                  **j.get("parameters", {})}
        for key in spec.required_fields:
            if key not in params:
                raise _bad(src, jname, f"parameters.{key}", f"is required by the {op} operator")
        for key, v in params.items():
            if key not in spec.params:
                raise _bad(src, jname, f"parameters.{key}", f"is not a parameter of the {op} operator (known: "
                                                            f"{', '.join(allowed)})")
            _check_value(src, jname, spec, key, v)
        pattern = merged["input"] if os.path.isabs(merged["input"]) else str(base / merged["input"])
        inputs = sorted(glob.glob(pattern)) if glob.has_magic(pattern) else [pattern]
        if not inputs:
            raise _bad(src, jname, "input", f"no file matches {merged['input']!r}")
        for inp in inputs:
            if not Path(inp).is_file():
                raise _bad(src, jname, "input", f"{inp} does not exist")
        out_t = merged["output"]
        if len(inputs) > 1 and "{stem}" not in out_t and not out_t.endswith("/"):
            raise _bad(src, jname, "output", f"{len(inputs)} inputs need {{stem}} in the output or a folder (ending in /)")
        for inp in inputs:
            stem = Path(inp).stem
            values = {"stem": stem, "name": j.get("name", stem), "operator": op, "index": len(jobs)}
            out = _template(src, jname, "output", out_t, values)
            if out.endswith("/"):
                out = out + f"{stem}_{op}{spec.suffix}"
            out_p = Path(out) if os.path.isabs(out) else base / out
            rep = merged.get("report")
            rep_p = None
            if rep is not None:
                if not isinstance(rep, str):
                    raise _bad(src, jname, "report", "must be a path")
                r = _template(src, jname, "report", rep, values)
                rep_p = Path(r) if os.path.isabs(r) else base / r
            key = identity(out_p)
            if key in {identity(i) for i in inputs} or key == identity(src):
                raise _bad(src, jname, "output", f"{out_p} would overwrite an input")
            try:  # the suffix decides the format
                check_output_suffix(out_p, spec.writes)
            except OutputFileError as exc:
                raise _bad(src, jname, "output", str(exc)) from None
            if key in outputs:
                raise _bad(src, jname, "output", f"{out_p} is also the output of job {outputs[key]!r}")
            outputs[key] = jname
            if rep_p is not None and len(inputs) > 1 and "{stem}" not in rep:
                raise _bad(src, jname, "report", f"{len(inputs)} inputs need {{stem}} in the report path")
            name = str(j.get("name", stem)) + (f"-{stem}" if len(inputs) > 1 and "name" in j else "")
            jobs.append(Job(name, Path(inp), op, list(edges or []), out_p, dict(params), rep_p, len(jobs), sew_tol,
                            None if curve is None else dict(curve), None if spec.takes_c else body))
    # no job may write what another job reads or writes (outputs, reports and their sidecars)
    reads = {identity(jb.input): jb.name for jb in jobs}
    reads.update({identity(jb.curve["curve"]): jb.name for jb in jobs if jb.curve and "curve" in jb.curve})
    reads[identity(src)] = "the job file"
    written: dict = {}
    for jb in jobs:
        for kind, target in (("output", jb.output), ("report", jb.report)):
            if target is None:
                continue
            for t in (identity(target), identity(sidecar(Path(target)))):
                if t in reads:
                    whose = reads[t] if reads[t] == "the job file" else f"the input of job {reads[t]!r}"
                    raise _bad(src, jb.name, kind, f"{target} would overwrite {whose}")
                if t in written:
                    raise _bad(src, jb.name, kind, f"{target} is also written by job {written[t]!r}")
                written[t] = jb.name
    names = [jb.name for jb in jobs]
    for jb in jobs:  # unique names for the report
        if names.count(jb.name) > 1:
            jb.name = f"{jb.name}-{jb.index}"
    return jobs


# ------------------------------------------------------------------------------ one job


def fingerprint(job: Job) -> str:
    """sha256 of the input file's bytes, the operator, edges and parameters, and the version."""
    from .. import __version__

    h = hashlib.sha256()
    with open(job.input, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    if job.curve and "curve" in job.curve:  # a curve file: its bytes too
        with open(job.curve["curve"], "rb") as fh:
            h.update(hashlib.sha256(fh.read()).digest())
    h.update(json.dumps({"operator": job.operator, "edges": job.edges, "parameters": job.parameters,
                         "sew_tolerance": job.sew_tolerance, "version": __version__,
                         **({"curve": job.curve} if job.curve else {})}, sort_keys=True).encode())
    return h.hexdigest()


def sidecar(output: Path) -> Path:
    return output.with_name(output.name + ".wq.json")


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
    job = job if isinstance(job, Job) else Job(**{**job, "input": Path(job["input"]), "output": Path(job["output"]),
                                                 "report": None if job.get("report") is None else Path(job["report"])})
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

        write_text(sidecar(job.output), json.dumps(
            {"fingerprint": fp, "output": _file_record(job.output),
             "report": None if job.report is None else _file_record(job.report), "job": job.to_dict()}, indent=1),
            what="sidecar")
    except WrinkleError as exc:
        exc = with_written(exc) if isinstance(exc, OutputFileError) else exc  # (what was written before it)
        return JobResult(job.name, "failed", str(job.output), str(exc), {"total": time.perf_counter() - t0})
    except MemoryError as exc:
        from ..validation import out_of_memory

        return JobResult(job.name, "failed", str(job.output), out_of_memory(exc), {"total": time.perf_counter() - t0})
    except OSError as exc:
        return JobResult(job.name, "failed", str(job.output), f"{exc.filename or job.output}: {exc.strerror or exc}",
                         {"total": time.perf_counter() - t0})
    except Exception as exc:  # noqa: BLE001 - reported, never raised into the batch
        msg = str(exc).splitlines()[0] if str(exc) else ""
        return JobResult(job.name, "failed", str(job.output), f"internal error: {type(exc).__name__}: {msg}",
                         {"total": time.perf_counter() - t0})
    return JobResult(job.name, "done", str(job.output), None, {"total": time.perf_counter() - t0}, fp, summary)


def _execute(job: Job) -> dict:
    """The job as one :func:`~wrinkle_cq.apps.execute.execute` run; its summary for the report."""
    from .execute import Run, execute

    op = OPERATORS[job.operator]
    params = {k: job_value(op, k, v) for k, v in job.parameters.items()}
    curve_file = job.curve["curve"] if job.curve and "curve" in job.curve else None
    out = execute(Run(job.operator, job.input, job.output, job.c if op.takes_c else None, params, job.report,
                      job.sew_tolerance, job.body, batch=True, sidecar=sidecar(job.output), curve_file=curve_file))
    return op.summary(out.result)


def _remove_partials(job: Job) -> None:
    """Temporary files a killed job left (its worker is gone: :func:`wrinkle_cq.io.paths.sweep`
    removes those of dead processes) in the folders of its output, sidecar and report."""
    from ..io.paths import sweep

    folders = {os.path.dirname(os.path.realpath(t)) for t in [job.output] + ([job.report] if job.report else [])}
    for folder in folders:
        sweep(folder)


# ------------------------------------------------------------------------------ the pool


def _run_job_one_thread(job: dict) -> "JobResult":
    """:func:`run_job` with the geodesic tracer on one thread (a Dask worker: the cluster
    already spreads the jobs over the cores)."""
    from ..geodesics import compiled as geodesic_compiled

    geodesic_compiled.THREADS = 1
    _one_numba_thread()
    return run_job(job)


def _one_numba_thread() -> None:
    """Numba's parallel surface kernel on this worker's own core only (the pool's processes
    are the parallelism; threads of each would fight for the same cores)."""
    try:
        import numba

        numba.set_num_threads(1)
    except (ImportError, ValueError, RuntimeError):
        pass


def _die_with_parent() -> None:
    """End this worker when its parent dies (SIGKILL, a crash), also in the middle of a job: the
    kernel's parent-death signal (Linux), else a thread that watches the parent's process id. A
    fork server's child: the fork server exits when the batch does, and the signal follows.
    What the job was writing is a temporary file the next write in that folder removes
    (:func:`wrinkle_cq.io.paths.sweep`)."""
    parent = os.getppid()
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        armed = False
    if os.getppid() != parent:  # (the parent died before the signal was armed)
        os._exit(1)
    if armed:
        return
    import threading

    def watch():
        while os.getppid() == parent:
            time.sleep(0.2)
        from ..io.paths import remove_live

        remove_live()
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _worker_loop(conn) -> None:
    # the parent decides (it kills a worker when it must, and stops cleanly on SIGINT, SIGTERM
    # and SIGHUP, which a terminal sends to the whole process group); a worker dies with it
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_IGN)
    _die_with_parent()
    _warm_up()  # a no-op cost when forked from a warm parent
    from ..geodesics import compiled as geodesic_compiled

    geodesic_compiled.THREADS = 1  # the pool already spreads the jobs over the cores
    _one_numba_thread()
    conn.send({"ready": True})
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        conn.send(run_job(msg).__dict__)


class _Worker:
    """A worker process; ``startup`` is the time from its start to ready (imports and the
    compiled kernels loaded: a fork of the pre-loaded fork server, or a fresh process)."""

    def __init__(self, ctx):
        self.conn, child = ctx.Pipe()
        self.t_start = time.perf_counter()
        self.proc = ctx.Process(target=_worker_loop, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.ready = False
        self.startup = None
        self.job: Job | None = None
        self.started = 0.0

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)
        self.conn.close()


def _warm_up() -> None:
    """Load the compiled numba kernels (from numba's cache, or compiled here and now) by
    evaluating a small B-spline face and tracing a geodesic on it, so a worker's first job does
    not pay for them."""
    from ..geodesics import compiled as geodesic_compiled

    geodesic_compiled.WAIT_FOR_KERNELS = True  # (a batch compiles once, before its workers fork)
    import numpy as np
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.GeomAPI import GeomAPI_PointsToBSplineSurface
    from OCP.TColgp import TColgp_Array2OfPnt
    from OCP.gp import gp_Pnt

    from ..geodesics.tracer import geodesic

    arr = TColgp_Array2OfPnt(1, 5, 1, 5)
    for i in range(5):
        for j in range(5):
            arr.SetValue(i + 1, j + 1, gp_Pnt(10.0 * i, 10.0 * j, 0.2 * i * j))
    face = BRepBuilderAPI_MakeFace(GeomAPI_PointsToBSplineSurface(arr).Surface(), 1e-7).Face()
    geodesic(face, np.array([20.0, 20.0, 1.0]), np.array([1.0, 0.3, 0.0]), 5.0)


def run_batch(jobs: list[Job], *, workers: int | None = None, timeout: float | None = None,
              skip_existing: bool = False, progress: bool = True, on_result=None) -> list[JobResult]:
    """Run the jobs on ``workers`` processes (default: the machine's cores); see the module
    docstring. Returns one :class:`JobResult` per job, in job order."""
    import multiprocessing as mp
    from multiprocessing.connection import wait

    workers = max(1, int(workers or os.cpu_count() or 1))
    if timeout is not None and not (timeout > 0):
        raise ParameterError(f"timeout must be > 0 s, got {timeout}")
    results: dict[int, JobResult] = {}
    todo = []
    pos = {id(jb): n for n, jb in enumerate(jobs)}  # results by position (hand-made Jobs may share .index)
    for jb in jobs:
        if skip_existing and is_up_to_date(jb):
            results[pos[id(jb)]] = JobResult(jb.name, "skipped", str(jb.output), None, {}, None)
        else:
            todo.append(jb)
    bar = _Progress(len(jobs), progress)
    for r in results.values():
        bar.update(r)
    if not todo:
        bar.close()
        return [results[n] for n in range(len(jobs))]
    queue = list(todo)
    interrupted = False
    pool: list[_Worker] = []

    # SIGTERM, SIGINT and SIGHUP: the first stops the batch (workers killed, partial files removed, what
    # finished reported); later ones are ignored until the caller has written its report
    from .interrupts import Stop, install, restore

    install()
    try:
        # fork this process once it is warm when it has no threads beyond those it had on
        # import (numpy's BLAS pool, which re-initialises itself in a forked child): the CLI's
        # case, workers ready in milliseconds. With other threads alive (OCCT's mesher, numba's
        # parallel pool: a fork could copy a lock one of them holds) a fork server, a clean
        # process with wrinkle_cq imported, forks them.
        methods = mp.get_all_start_methods()
        _warm_up()
        if "fork" in methods and _native_threads() is not None and _native_threads() <= _IMPORT_THREADS:
            ctx = mp.get_context("fork")
        elif "forkserver" in methods:
            ctx = mp.get_context("forkserver")
            # (the heavy modules loaded once in the fork server: each worker forks warm)
            ctx.set_forkserver_preload(["wrinkle_cq.apps.batch", "wrinkle_cq.wrinkle.operators",
                                        "wrinkle_cq.geodesics.compiled", "wrinkle_cq.pattern.flatten",
                                        "wrinkle_cq.io.metadata", "wrinkle_cq.wrinkle.offset"])
        else:
            ctx = mp.get_context("spawn")
        pool = [_Worker(ctx) for _ in range(min(workers, len(todo)))]
        restarts = 0
        while queue or any(w.job for w in pool):
            for w in pool:
                if w.ready and w.job is None and queue:
                    w.job, w.started = queue.pop(0), time.perf_counter()
                    w.conn.send(w.job.to_dict())
            busy = [w for w in pool if w.job is not None or not w.ready]
            ready = wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=0.2)
            now = time.perf_counter()
            for i, w in enumerate(pool):
                if not w.ready:
                    died = False
                    if w.conn in ready:
                        try:
                            w.conn.recv()
                            w.ready, w.startup = True, now - w.t_start
                        except (EOFError, OSError):
                            died = True
                    elif not w.proc.is_alive():
                        died = True
                    elif now - w.t_start > 300.0:
                        raise WorkerStartError("a worker process did not start within 300 s")
                    if died:  # killed while starting (no job lost): a new one, a few times at most
                        restarts += 1
                        if restarts > 2 * len(pool) + 2:
                            raise WorkerStartError(f"worker processes keep dying while they start (exit code "
                                                   f"{w.proc.exitcode})")
                        w.kill()
                        pool[i] = _Worker(ctx)
                    continue
                if w.job is None:
                    continue
                status = None
                if w.conn in ready:
                    try:
                        res = JobResult(**w.conn.recv())
                        res.timings["worker_startup"] = w.startup
                        status = res
                    except (EOFError, OSError):
                        status = JobResult(w.job.name, "crashed", str(w.job.output),
                                           f"the worker process died (exit code {w.proc.exitcode})")
                elif w.proc.sentinel in ready or not w.proc.is_alive():
                    w.proc.join(1)
                    status = JobResult(w.job.name, "crashed", str(w.job.output),
                                       f"the worker process died (exit code {w.proc.exitcode}, e.g. a crash in OCCT)")
                elif timeout is not None and now - w.started > timeout:
                    status = JobResult(w.job.name, "timeout", str(w.job.output),
                                       f"killed after the {timeout:g} s timeout")
                if status is None:
                    continue
                job = w.job
                if status.status in ("crashed", "timeout"):
                    status.timings["total"] = now - w.started
                    w.kill()
                    _remove_partials(job)
                    pool[i] = _Worker(ctx)  # a fresh worker for the rest of the queue
                else:
                    w.job = None
                results[pos[id(job)]] = status
                bar.update(status)
                if on_result:
                    on_result(status)
    except (KeyboardInterrupt, Stop):
        interrupted = True
        for w in pool:
            if w.job is not None:
                results[pos[id(w.job)]] = JobResult(w.job.name, "interrupted", str(w.job.output),
                                                    "the batch was interrupted")
                w.kill()
                _remove_partials(w.job)
        for jb in queue:
            results[pos[id(jb)]] = JobResult(jb.name, "interrupted", str(jb.output),
                                             "not started: the batch was interrupted")
    finally:
        for w in pool:
            if w.proc.is_alive():
                try:
                    w.conn.send(None)
                except OSError:
                    pass
                w.proc.join(2)
                if w.proc.is_alive():
                    w.proc.kill()
        bar.close()
        restore()
    out = [results[n] for n in range(len(jobs))]
    if interrupted:
        raise BatchInterrupted(out)
    return out


class BatchInterrupted(Exception):
    """Ctrl-C / SIGTERM / SIGHUP during a batch: ``results`` has what finished and what did not."""

    def __init__(self, results):
        super().__init__("the batch was interrupted")
        self.results = results


class _Progress:
    """tqdm progress bar with done / failed / left (quiet when ``enabled`` is False)."""

    def __init__(self, total, enabled):
        self.done = self.failed = 0
        self.total = total
        self.bar = None
        if enabled:
            import tqdm as _tqdm
            from tqdm import tqdm

            _tqdm.tqdm.monitor_interval = 0  # no monitor thread (the pool may fork this process)
            self.bar = tqdm(total=total, unit="job", dynamic_ncols=True, leave=True)

    def update(self, r: JobResult):
        if r.status in ("done", "skipped"):
            self.done += 1
        else:
            self.failed += 1
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(done=self.done, failed=self.failed, left=self.total - self.done - self.failed)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def summary_table(results: list[JobResult]) -> str:
    """A plain-text table: one line per job (status, time, output or error)."""
    w = max([len(r.name) for r in results] + [4])
    lines = [f"{'job':<{w}}  {'status':<11} {'time s':>7}  output / error", "-" * (w + 40)]
    for r in results:
        t = r.timings.get("total")
        lines.append(f"{r.name:<{w}}  {r.status:<11} {'' if t is None else f'{t:7.2f}':>7}  "
                     f"{r.error if r.error else r.output}")
    n = {s: sum(1 for r in results if r.status == s) for s in ("done", "skipped", "failed", "timeout", "crashed",
                                                                "interrupted")}
    lines.append(", ".join(f"{k} {v}" for k, v in n.items() if v) or "no jobs")
    return "\n".join(lines)


def write_report(path, results: list[JobResult], jobs: list[Job]) -> Path:
    """``batch-report.json``: one entry per job (status, error, timings, output, fingerprint)."""
    from ..io.paths import write_text

    data = [{**r.__dict__, "input": str(j.input), "operator": j.operator} for r, j in zip(results, jobs)]
    return write_text(path, json.dumps(data, indent=1, default=float), what="batch report")


DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")


def check_dask_address(address: str, probe: float = 3.0) -> str:
    """A Dask scheduler's address (``[scheme://]host:port``, scheme tcp by default) checked before
    any work: a known scheme, a host, a port in 1..65535; for plain tcp, a scheduler must answer
    there within ``probe`` s (it speaks first: a length-prefixed handshake), so that a closed
    port, an HTTP server or anything else is one line naming the address. Returns the address
    with its scheme."""
    import socket
    import struct
    from urllib.parse import urlsplit

    text = str(address).strip()
    full = text if "://" in text else f"tcp://{text}"
    try:
        u = urlsplit(full)
        host, port = u.hostname, u.port
    except ValueError as exc:
        raise ParameterError(f"--dask {text!r}: not an address [scheme://]host:port ({exc})") from None
    if u.scheme not in DASK_SCHEMES:
        raise ParameterError(f"--dask {text!r}: the scheme must be one of {', '.join(DASK_SCHEMES)}, got {u.scheme!r}")
    if not host or port is None or port == 0 or u.path not in ("", "/") or u.query or u.fragment:
        raise ParameterError(f"--dask {text!r}: not an address [scheme://]host:port (e.g. tcp://127.0.0.1:8786)")
    if u.scheme != "tcp":
        return full
    try:
        with socket.create_connection((host, port), timeout=probe) as sock:
            sock.settimeout(probe)
            head = b""
            while len(head) < 16:
                chunk = sock.recv(16 - len(head))
                if not chunk:
                    break
                head += chunk
    except socket.timeout:
        raise ParameterError(f"--dask {full}: something listens there but no Dask scheduler answered within "
                             f"{probe:g} s (a Dask scheduler greets first)") from None
    except OSError as exc:
        raise ParameterError(f"--dask {full}: cannot connect ({exc.strerror or exc})") from None
    if len(head) < 16 or not 0 < struct.unpack("<Q", head[:8])[0] < 1 << 24:
        raise ParameterError(f"--dask {full}: what answers there is not a Dask scheduler (it does not speak "
                             f"Dask's protocol)")
    return full


def run_dask(jobs: list[Job], address: str, *, timeout: float | None = None, skip_existing: bool = False,
             progress: bool = True) -> list[JobResult]:
    """The same jobs on an existing Dask cluster (``dask.distributed``, the ``[dask]`` extra).
    The workers read and write the files, so the paths must be valid on every worker."""
    address = check_dask_address(address)
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError("--dask needs dask.distributed: pip install 'wrinkle_cq[dask]'") from None
    results: dict[int, JobResult] = {}
    try:
        client = Client(address, timeout=30)
    except (OSError, TimeoutError, ValueError, MemoryError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ParameterError(f"--dask {address}: cannot connect to a Dask scheduler there ({msg})") from None
    bar = _Progress(len(jobs), progress)
    with client:
        threads = client.nthreads()
        if any(n != 1 for n in threads.values()):
            raise ParameterError("each Dask worker must run one thread (OCCT's STEP reading and writing is not "
                                 "thread-safe): start the workers with --nthreads 1")
        futs = {}
        for n, jb in enumerate(jobs):
            if skip_existing and is_up_to_date(jb):
                results[n] = JobResult(jb.name, "skipped", str(jb.output))
                bar.update(results[n])
            else:
                futs[client.submit(_run_job_one_thread, jb.to_dict(), pure=False, key=f"wq-{n}-{time.time_ns()}")] = n
        t0 = time.perf_counter()
        try:
            # the timeout bounds the whole submission here (timeout x jobs): Dask cannot kill a running task
            for fut in as_completed(futs, timeout=timeout * max(1, len(futs)) if timeout else None):
                n = futs[fut]
                try:
                    r = fut.result()
                except Exception as exc:  # noqa: BLE001 - a dead worker is a failed job
                    r = JobResult(jobs[n].name, "crashed", str(jobs[n].output),
                                  f"the Dask worker failed: {type(exc).__name__}")
                results[n] = r
                bar.update(r)
        except TimeoutError:
            for fut, n in futs.items():
                if n not in results:
                    fut.cancel()
                    results[n] = JobResult(jobs[n].name, "timeout", str(jobs[n].output),
                                           f"not finished after {time.perf_counter() - t0:.0f} s")
    bar.close()
    return [results[n] for n in range(len(jobs))]
