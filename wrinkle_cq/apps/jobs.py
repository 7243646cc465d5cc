"""Job files: the schema, loading and checking, and the output templates.

A job file (TOML, parsed with ``tomllib``) holds one job (its keys at the top level) or many
(``[[job]]`` tables), and an optional ``[defaults]`` table merged into every job::

    [defaults]
    parameters = { tolerance = 0.01 }

    [[job]]
    name = "fig9"                                  # optional; default "<stem>-<n>"
    input = "fixtures/step/*.step"                 # a path or a glob, relative to this file
    operator = "parametric"                        # one of wrinkle_cq.apps.operators.OPERATORS
    edges = [3, 6, 9, 11]                          # edge indices (not for flatten), or one of:
    # curve = "vamp_line.step"                     #   a curve file (relative to this file)
    # through = [[x, y, z], [x, y, z], ...]        #   points a spline passes through
    # section = { point = [x, y, z], normal = [nx, ny, nz] }   # a plane section
    output = "out/{stem}_wrinkled.step"            # a file, or a folder ending in "/"
    report = "out/{stem}.json"                     # optional per-job report
    parameters = { amplitude = 2.0, extent = 10.0, count = 10 }

Templates: ``{stem}`` (input file name without suffix), ``{name}``, ``{operator}``, ``{index}``.
Every field of every job is checked before any work starts (:func:`load_jobs`); the error
names the file, the job and the field. The parameters an operator takes, their ranges and
choices come from its declaration (:mod:`wrinkle_cq.apps.operators`).
"""

from __future__ import annotations

import glob
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import WrinkleError
from .operators import OPERATORS


class JobFileError(WrinkleError):
    """The job file itself is bad (exit code 2 for the whole batch)."""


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
    curve: dict | None = (
        None  # C as a curve instead of edges: {"curve": path} | {"through": [...]} | {"section": {...}}
    )
    #   | {"free_chain": which, "body": name or None} (C in words: apps.selectors.ChainSelection)
    body: str | None = None  # flatten: the faces of the body of this name

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "input": str(self.input),
            "operator": self.operator,
            "edges": self.edges,
            "output": str(self.output),
            "parameters": self.parameters,
            "report": None if self.report is None else str(self.report),
            "index": self.index,
            "sew_tolerance": self.sew_tolerance,
            "curve": self.curve,
            "body": self.body,
        }

    @property
    def c(self):
        """C as the operators take it: the edges (:class:`~wrinkle_cq.geometry.curves.Edges`), or
        the way the curve was given, made again from :attr:`curve`."""
        ways = curve_ways()
        if not self.curve:
            return ways["edges"](self.edges)
        return ways[next(k for k in CURVE_KEYS if k in self.curve)].from_stored(self.curve)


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


def curve_ways() -> dict:
    """The ways to give C in a job file (:data:`CURVE_KEYS`), by key: each checks its value
    (``from_job``: as :attr:`Job.curve` stores it) and makes C from that again (``from_stored``)."""
    from ..geometry.curves import Edges, Section, Through
    from ..io.shapes import CurveFile
    from .selectors import ChainSelection

    return {"edges": Edges, "curve": CurveFile, "through": Through, "section": Section, "free_chain": ChainSelection}


def _check_curve(src, jname, key, v, base: Path):
    """A job's C given as ``key`` (one of :data:`CURVE_KEYS`; a curve file's path relative to the
    job file's folder ``base``), checked; edges as they are, the others as stored in :attr:`Job.curve`."""
    try:
        return curve_ways()[key].from_job(v, base)
    except WrinkleError as exc:
        raise _bad(src, jname, key, str(exc)) from None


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
                raise ValueError(
                    f"unknown field {{{name}}}"
                    if name.isidentifier()
                    else f"{{{name}}}: only the field's name, no attribute, index or position"
                )
            if conv is not None:
                raise ValueError(f"{{{name}!{conv}}}: no conversions")
            if "{" in spec or "}" in spec:
                raise ValueError(f"format spec {spec!r} holds a field")
            if spec and (len(spec) > 16 or any(int(w) > 255 for w in re.findall(r"\d+", spec))):
                raise ValueError(f"format spec {spec!r} too wide")
            parts.append(format(values[name], spec))
        out = "".join(parts)
    except (KeyError, IndexError, ValueError, AttributeError, TypeError) as exc:
        raise _bad(src, jname, fld, f"bad template {text!r} ({exc}); use {{stem}}, {{name}}, {{operator}}, {{index}}")  # noqa: B904
    from ..io.paths import check_name

    try:
        check_name(out, fld)
    except WrinkleError as exc:
        raise _bad(src, jname, fld, str(exc)) from None
    return out


def sidecar(output: Path) -> Path:
    """The fingerprint file beside a job's output (``<output>.wq.json``)."""
    return output.with_name(output.name + ".wq.json")


def _read_file(src: Path) -> tuple[dict, list]:
    """The job file's ``[defaults]`` and its raw job tables."""
    import tomllib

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
    return defaults, raw


def _job_c(src, jname, merged: dict, op, base: Path):
    """C of a job (edges, or the curve dict of :attr:`Job.curve`), checked: exactly one way for an
    operator that takes C, none for one that takes faces. Returns ``(edges, curve, given)``."""
    edges = merged.get("edges")
    given = [k for k in CURVE_KEYS if merged.get(k) is not None]
    curve = None
    if op.takes_c:
        if len(given) != 1:
            raise _bad(
                src,
                jname,
                "edges",
                f"give C exactly one way: one of {', '.join(CURVE_KEYS)} "
                f"({'none' if not given else ', '.join(given)} given)",
            )
        checked = _check_curve(src, jname, given[0], merged[given[0]], base)
        curve = None if given == ["edges"] else checked
    elif given:
        raise _bad(src, jname, given[0], f"is not used by the {op.name} operator (use parameters.faces or body)")
    return edges, curve, given


def _job_body(src, jname, merged: dict, op, given: list, curve, own_params: set):
    """The job's ``body`` checked (a free chain's body goes into ``curve``)."""
    body = merged.get("body")
    if body is None:
        return None
    if not isinstance(body, str) or not body.strip():
        raise _bad(src, jname, "body", f"must be the name of a body (a Rhino object, a STEP product), got {body!r}")
    if op.takes_c and given != ["free_chain"]:
        raise _bad(src, jname, "body", "picks the body whose free chain is C: give free_chain with it")
    if not op.takes_c and "faces" in own_params:
        raise _bad(src, jname, "body", "and parameters.faces both pick the faces: give one")
    if curve is not None:
        curve["body"] = body
    return body


def _job_sew_tolerance(src, jname, merged: dict) -> float | None:
    sew_tol = merged.get("sew_tolerance")
    if sew_tol is None:
        return None
    if (
        isinstance(sew_tol, bool)
        or not isinstance(sew_tol, (int, float))
        or not math.isfinite(sew_tol)
        or not 0 <= sew_tol <= 1e6
    ):
        raise _bad(src, jname, "sew_tolerance", f"must be a number of mm from 0 (no sewing) to 1e6, got {sew_tol!r}")
    return float(sew_tol)


def _job_parameters(src, jname, j: dict, defaults: dict, op, base: Path) -> dict:
    """The job's parameters: ``[defaults]`` ones where the operator has them, the job's own all
    known, the required ones there, each value checked (:meth:`Operator.problem`); a file's path
    made relative to the job file's folder ``base`` and checked readable."""
    if not isinstance(j.get("parameters", {}), dict) or not isinstance(defaults.get("parameters", {}), dict):
        raise _bad(src, jname, "parameters", "must be a table")
    allowed = tuple(op.params)  # (the required ones first)
    params = {**{k: v for k, v in defaults.get("parameters", {}).items() if k in allowed}, **j.get("parameters", {})}
    for key in op.required_fields:
        if key not in params:
            raise _bad(src, jname, f"parameters.{key}", f"is required by the {op.name} operator")
    for key, v in params.items():
        if key not in op.params:
            raise _bad(
                src,
                jname,
                f"parameters.{key}",
                f"is not a parameter of the {op.name} operator (known: {', '.join(allowed)})",
            )
        problem = op.problem(key, v)
        if problem is not None:
            raise _bad(src, jname, f"parameters.{key}", problem)
    for group in op.exclusive_groups:
        both = [k for k in group if params.get(k) is not None]
        if len(both) > 1:
            given = " and ".join(f"parameters.{k}" for k in both)
            raise _bad(src, jname, None, f"{given} are two ways to give one thing: give one of them")
    for path, key in op.files(params):
        from ..io.paths import check_readable

        params[key] = str(Path(path) if os.path.isabs(path) else base / path)
        try:
            check_readable(Path(params[key]))
        except WrinkleError as exc:
            raise _bad(src, jname, f"parameters.{key}", str(exc)) from None
    return params


def _job_inputs(src, jname, merged: dict, base: Path) -> list[str]:
    """The input files of a job (a path or a glob, relative to the job file)."""
    pattern = merged["input"] if os.path.isabs(merged["input"]) else str(base / merged["input"])
    inputs = sorted(glob.glob(pattern)) if glob.has_magic(pattern) else [pattern]
    if not inputs:
        raise _bad(src, jname, "input", f"no file matches {merged['input']!r}")
    for inp in inputs:
        if not Path(inp).is_file():
            raise _bad(src, jname, "input", f"{inp} does not exist")
    if len(inputs) > 1 and "{stem}" not in merged["output"] and not merged["output"].endswith("/"):
        raise _bad(src, jname, "output", f"{len(inputs)} inputs need {{stem}} in the output or a folder (ending in /)")
    return inputs


def _job_paths(src, jname, merged: dict, op, inp: str, inputs: list, values: dict, base: Path, outputs: dict):
    """The output and report paths of a job on one input, checked: a template filled, not an
    input, a suffix of the operator's kind, no other job's output."""
    from ..errors import OutputFileError
    from ..io.formats import check_output_suffix
    from ..io.paths import identity

    stem = Path(inp).stem
    out = _template(src, jname, "output", merged["output"], values)
    if out.endswith("/"):
        out = out + f"{stem}_{op.name}{op.suffix}"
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
        check_output_suffix(out_p, op.writes)
    except OutputFileError as exc:
        raise _bad(src, jname, "output", str(exc)) from None
    if key in outputs:
        raise _bad(src, jname, "output", f"{out_p} is also the output of job {outputs[key]!r}")
    outputs[key] = jname
    if rep_p is not None and len(inputs) > 1 and "{stem}" not in rep:
        raise _bad(src, jname, "report", f"{len(inputs)} inputs need {{stem}} in the report path")
    return out_p, rep_p


def _expand(src: Path, n: int, j, defaults: dict, base: Path, jobs: list, outputs: dict) -> None:
    """Job table #n checked and expanded to one :class:`Job` per input, appended to ``jobs``."""
    if not isinstance(j, dict):
        raise JobFileError(f"{src}: job #{n} is not a table")
    merged = {**{k: v for k, v in defaults.items() if k != "parameters"}, **j}
    jname = str(merged.get("name", f"#{n}"))
    unknown = set(merged) - JOB_KEYS - {"parameters"}
    if unknown:
        raise _bad(src, jname, sorted(unknown)[0], f"unknown field (known: {', '.join(sorted(JOB_KEYS))})")
    name = merged.get("operator")
    if name not in OPERATORS:
        raise _bad(src, jname, "operator", f"must be one of {', '.join(OPERATORS)}, got {name!r}")
    op = OPERATORS[name]
    for key in ("input", "output"):
        if not isinstance(merged.get(key), str) or not merged[key].strip():
            raise _bad(src, jname, key, "is required (a path)")
    if (
        not op.takes_c
        and merged.get("curve") is not None
        and op.params.get("curve") is not None
        and op.params["curve"].kind == "file"
    ):  # a faces operator's curve file (the forme's centre line)
        if "curve" in j.get("parameters", {}):
            raise _bad(src, jname, "curve", "and parameters.curve both give the curve: give one")
        j = {**j, "parameters": {**j.get("parameters", {}), "curve": merged.pop("curve")}}
    edges, curve, given = _job_c(src, jname, merged, op, base)
    body = _job_body(
        src, jname, merged, op, given, curve, set({**defaults.get("parameters", {}), **j.get("parameters", {})})
    )
    sew_tol = _job_sew_tolerance(src, jname, merged)
    params = _job_parameters(src, jname, j, defaults, op, base)
    inputs = _job_inputs(src, jname, merged, base)
    for inp in inputs:
        stem = Path(inp).stem
        values = {"stem": stem, "name": j.get("name", stem), "operator": name, "index": len(jobs)}
        out_p, rep_p = _job_paths(src, jname, merged, op, inp, inputs, values, base, outputs)
        jn = str(j.get("name", stem)) + (f"-{stem}" if len(inputs) > 1 and "name" in j else "")
        jobs.append(
            Job(
                jn,
                Path(inp),
                name,
                list(edges or []),
                out_p,
                dict(params),
                rep_p,
                len(jobs),
                sew_tol,
                None if curve is None else dict(curve),
                None if op.takes_c else body,
            )
        )


def _check_no_overlap(src: Path, jobs: list) -> None:
    """No job may write what another job reads or writes (outputs, reports and their sidecars)."""
    from ..io.paths import identity

    reads = {identity(jb.input): jb.name for jb in jobs}
    reads.update(
        {
            identity(path): jb.name
            for jb in jobs
            for path, _ in jb.c.files() + OPERATORS[jb.operator].files(jb.parameters)
        }
    )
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


def load_jobs(path: str | os.PathLike) -> list[Job]:
    """Parse and validate a job file; every job expanded to one (input, output) pair. Paths are
    compared by identity (wrinkle_cq.io.paths.identity: any spelling, symlinks, hard links)."""
    src = Path(path)
    defaults, raw = _read_file(src)
    base = src.resolve().parent
    jobs: list[Job] = []
    outputs: dict = {}
    for n, j in enumerate(raw, 1):
        _expand(src, n, j, defaults, base, jobs, outputs)
    _check_no_overlap(src, jobs)
    names = [jb.name for jb in jobs]
    for jb in jobs:  # unique names for the report
        if names.count(jb.name) > 1:
            jb.name = f"{jb.name}-{jb.index}"
    return jobs
