"""The ``wrinkle-cq`` command line (contract in DESIGN.md).

Exit codes: 0 done; 1 some batch jobs failed; 2 bad input or parameters (one
line on stderr, no traceback unless ``--debug``); 3 an internal error (a bug:
one line, rerun with ``--debug`` for the traceback).
"""

from __future__ import annotations

import argparse
import json
import re
import sys

from ..errors import ParameterError, WrinkleError

EXIT_OK, EXIT_SOME_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


# a value that starts with a minus sign and is numbers (a vector or a list of points, e.g.
# ``-1,0,0`` or ``-5,0,2;4,1,0``) is a value, not an option: argparse only knows plain ``-1``
_NUMBER = r"-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"
_NEGATIVE_VALUES = re.compile(rf"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?([,;]\s*({_NUMBER})?)*$")


class _Parser(argparse.ArgumentParser):
    """One-line errors (exit 2); ``fill``: adds the parser's arguments when it first parses (an
    operator's subcommand: its defaults and choices come from its module, loaded only then)."""

    def __init__(self, *args, fill=None, **kw):
        super().__init__(*args, **kw)
        self._negative_number_matcher = _NEGATIVE_VALUES  # (argparse's hook for "-1" values)
        self._fill = fill

    def filled(self) -> "_Parser":
        if self._fill is not None:
            fill, self._fill = self._fill, None
            fill(self)
        return self

    def parse_known_args(self, args=None, namespace=None):
        self.filled()
        return super().parse_known_args(args, namespace)

    def error(self, message):  # one line, exit 2 (argparse prints usage too; keep it short)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _read(args):
    """The input model of a command, loose faces sewn (``--sew-tolerance``)."""
    from ..io.shapes import read_model

    return read_model(args.input, sew_tolerance=args.sew_tolerance)


def _cmd_inspect(args) -> int:
    from ..io.inspection import describe, format_table

    from ..io.metadata import read_metadata

    model = _read(args)
    info = describe(model.shape, sewing=model.sewing, meta=read_metadata(args.input))
    if args.json:
        json.dump(info, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(format_table(info, title=str(args.input)))
    return EXIT_OK


def _vec3(text: str):
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z numbers, got {text!r}") from None
    if len(vals) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers, got {text!r}")
    return vals


def _indices(text: str):
    try:
        out = [int(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated indices like 3,7,9, got {text!r}") from None
    if not out or any(i < 0 or i > 10**9 for i in out):
        raise argparse.ArgumentTypeError(f"expected comma-separated indices from 0 like 3,7,9, got {text!r}")
    return out


def _faces(text: str):
    """``--faces``: face indices and names mixed (``3,7`` or ``"Last Upper R"``; a name stands for
    all the faces the file gives it)."""
    out = [int(x) if x.strip().isdigit() else x.strip() for x in text.split(",") if x.strip() != ""]
    if not out or any(isinstance(i, int) and i > 10**9 for i in out):
        raise argparse.ArgumentTypeError(f"expected comma-separated face indices or names, got {text!r}")
    return out


def _which(text: str):
    """``--free-chain``: an index, a direction (``>Z``) or a point ``x,y,z`` (mm)."""
    from .selectors import parse_which

    try:
        return parse_which(text)
    except WrinkleError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _through(text: str):
    from ..geometry.curves import parse_points

    try:
        return parse_points(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _section(text: str):
    from ..geometry.curves import parse_section

    try:
        return parse_section(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _curve_arg(p, what: str = "C") -> None:
    """Exactly one of --edges/--curve/--through/--section: the curve C (and --curve-tolerance)."""
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--edges", type=_indices, metavar="I,J,...", help=f"{what} as edges of the shell (indices as "
                   "'inspect' lists them)")
    g.add_argument("--curve", metavar="FILE", help=f"{what} as the curve(s) in a STEP/IGES/BREP file (chained), "
                   "projected onto the shell along its normals and imprinted")
    g.add_argument("--through", type=_through, metavar="X,Y,Z;X,Y,Z;...",
                   help=f"{what} as the spline through these points (a loop when the first and last coincide)")
    g.add_argument("--section", type=_section, metavar="PX,PY,PZ;NX,NY,NZ",
                   help=f"{what} where the plane through P with normal N cuts the shell (the loop nearest P)")
    g.add_argument("--free-chain", type=_which, metavar="WHICH",
                   help=f"{what} as a free boundary chain: '>Z' (farthest up; '<X', '>-Y'...), a point x,y,z it "
                        "passes nearest, or its index as 'inspect' lists it")
    p.add_argument("--body", metavar="NAME", help="with --free-chain: the chain of the body of this name (a Rhino "
                                                  "object, a STEP product), e.g. 'Last Upper R'")
    p.add_argument("--curve-tolerance", type=_number("curve_tolerance"), default=1.0, metavar="D",
                   help="largest distance (mm) of a --curve/--through curve from the shell (default 1)")


def _c_of(args):
    """C as the operators take it: edge indices, or a curve spec (:mod:`wrinkle_cq.geometry.curves`)."""
    from ..geometry.curves import CurveFile

    from .selectors import ChainSelection

    if args.body is not None and args.free_chain is None:
        raise ParameterError("--body picks the body whose free chain is C: give --free-chain with it")
    if args.free_chain is not None:
        return ChainSelection(args.free_chain, args.body)
    if args.edges is not None:
        return args.edges
    if args.curve is not None:
        return CurveFile(args.curve)
    return args.through if args.through is not None else args.section


def _is_curve_file(c) -> bool:
    """C is read from a curve file (an input of the path plan: never written over)."""
    from ..geometry.curves import CurveFile

    return isinstance(c, CurveFile)


def _cut(text: str):
    """``--cut``: 'auto' or edge indices."""
    return "auto" if text.strip() == "auto" else _indices(text)


def _number(name: str):
    """An argparse type: a number within the range ``wrinkle_cq.validation`` gives ``name``."""

    def parse(text: str):
        from ..validation import check_number

        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        try:
            return check_number(name, value)
        except WrinkleError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = name
    return parse


def _plan_geodesic(args) -> None:
    """The geodesic's output checked before any work (wrinkle_cq.io.paths.plan; ``--force`` lets
    it be the input): its suffix decides its format (a curve's)."""
    from ..io.paths import plan
    from ..io.shapes import check_output_suffix

    if args.output is not None:
        check_output_suffix(args.output, "curve")
    plan([(args.output, "output")], [(args.input, "input")], force=args.force)


def _cmd_geodesic(args) -> int:
    import numpy as np

    from ..geodesics.tracer import geodesic

    _plan_geodesic(args)
    shape = _read(args).shape
    g = geodesic(shape, args.start, args.direction, args.length, method=args.method)
    if args.output:
        from ..errors import GeometryError
        from ..geometry.curves import edge_through
        from ..io.shapes import write_by_suffix

        if not (len(g.points) > 1 and np.linalg.norm(g.points[-1] - g.points[0]) > 1e-9):
            raise GeometryError(f"the geodesic has zero length (stop: {g.stop} at its start): no curve to write; "
                                f"nothing was written")
        write_by_suffix(edge_through(g.points), args.output)
    if args.json:
        json.dump({"points": g.points.tolist(), "arclength": g.arclength.tolist(), "faces": g.faces.tolist(),
                   "stop": g.stop}, sys.stdout)
        print()
    else:
        e = g.end
        print(f"geodesic: {len(g.points)} points, length {g.length:.6f} mm, stop: {g.stop}, "
              f"end ({e[0]:.6f}, {e[1]:.6f}, {e[2]:.6f}), faces {sorted(set(int(f) for f in g.faces))}")
    return EXIT_OK


def _cmd_operator(args) -> int:
    """An operator's command (:data:`wrinkle_cq.apps.operators.OPERATORS`): one
    :func:`~wrinkle_cq.apps.execute.execute` run, its warnings and its line (or JSON)."""
    from .execute import Run, execute
    from .operators import OPERATORS

    op = OPERATORS[args.command]
    c = _c_of(args) if op.takes_c else None
    params = {name: getattr(args, name) for name in op.params if hasattr(args, name)}
    run = Run(op.name, args.input, args.output, c, params, getattr(args, "report", None), args.sew_tolerance,
              None if op.takes_c else args.body, {k: getattr(args, k) for k in op.extras}, args.force,
              curve_file=c.path if _is_curve_file(c) else None)
    out = execute(run)
    if op.warnings:
        for w in out.report["warnings"]:
            print(f"wrinkle-cq: warning: {w}", file=sys.stderr)
    if getattr(args, "json", False):
        json.dump(op.json(out.result), sys.stdout)
        print()
    else:
        print(op.line(out.result, args.output))
    return EXIT_OK


def _centre(text: str):
    """``--centre``: the centre plane as ``PX,PY,PZ;NX,NY,NZ`` (mm)."""
    from ..geometry.curves import parse_section

    try:
        sec = parse_section(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("section", "centre plane")) from None
    return (tuple(sec.point), tuple(sec.normal))


def _plan_batch_report(report, job_file, jobs) -> None:
    """The batch report may be none of the files the jobs read or write (inputs, outputs,
    reports, sidecars), nor the job file; its folder must be there. Checked before any job runs."""
    from pathlib import Path

    from .batch import sidecar
    from ..errors import OutputFileError
    from ..io.paths import identity, plan

    plan([(report, "batch report")], [(job_file, "job file")] + [(jb.input, f"input of job {jb.name!r}") for jb in jobs],
         force_option=False)
    key = identity(report)
    for jb in jobs:
        for t, what in ((jb.output, "output"), (jb.report, "report"), (sidecar(Path(jb.output)), "sidecar")):
            if t is not None and identity(t) == key:
                raise OutputFileError(f"{report}: the batch report would be the {what} of job {jb.name!r}")


def _cmd_batch(args) -> int:
    """``run`` (one job) and ``batch`` (many): exit 0 all done, 1 some failed, 2 bad job file."""
    from pathlib import Path

    from .batch import BatchInterrupted, load_jobs, run_batch, run_dask, summary_table, write_report
    from ..errors import OutputFileError

    jobs = load_jobs(args.jobs)  # every field checked before any work (JobFileError -> exit 2)
    if args.command == "run" and len(jobs) != 1:
        from .batch import JobFileError

        raise JobFileError(f"{args.jobs}: 'run' takes one job, the file expands to {len(jobs)}; use 'batch'")
    report = Path(args.report) if getattr(args, "report", None) else Path(args.jobs).with_name("batch-report.json")
    try:
        _plan_batch_report(report, args.jobs, jobs)
    except OutputFileError as exc:
        if getattr(args, "report", None):
            raise
        raise OutputFileError(f"{exc} (the batch report goes beside the job file by default: give --report PATH)") \
            from None
    interrupted = False
    kw = dict(timeout=getattr(args, "timeout", None), skip_existing=getattr(args, "skip_existing", False),
              progress=not args.quiet and sys.stderr.isatty())
    try:
        if getattr(args, "dask", None):
            results = run_dask(jobs, args.dask, **kw)
        else:
            results = run_batch(jobs, workers=getattr(args, "workers", None) or (1 if args.command == "run" else None), **kw)
    except BatchInterrupted as exc:
        results, interrupted = exc.results, True
    try:
        write_report(report, results, jobs)
    except OutputFileError as exc:  # the jobs' own files stand: say so
        print(summary_table(results))
        done = sum(r.status == "done" for r in results)
        raise OutputFileError(f"{str(exc).replace('; nothing was written', '')}; that file was not written, the "
                              f"outputs of the {done} job(s) done (listed above) were") from None
    print(summary_table(results))
    print(f"report: {report}")
    if interrupted:
        print("wrinkle-cq: interrupted: finished jobs are listed above; no partial outputs were left", file=sys.stderr)
        return EXIT_SOME_FAILED
    return EXIT_OK if all(r.status in ("done", "skipped") for r in results) else EXIT_SOME_FAILED


def _cmd_demo(args) -> int:
    from pathlib import Path

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    src = Path(__file__).resolve().parents[2] / "fixtures" / "step" / "shoe_upper.step"  # the source checkout
    if not src.exists():
        from ..errors import InputFileError

        raise InputFileError(f"{src}: the bundled shoe upper is missing (run from a source checkout)")
    from .execute import Run, execute

    r = execute(Run("parametric", src, out / "shoe_upper_wrinkled.step", [3, 6, 9, 11],
                    {"amplitude": 2.0, "extent": 10.0, "count": 10}, out / "report.json",
                    extras={"preview": out / "preview.png"})).report
    print("demo (paper Fig. 9: n=10, e=10 mm, a=2 mm on the shoe upper's top line, edges 3,6,9,11):")
    print(f"  fit deviation {r['fit']['max_deviation']:.2e} mm at {r['fit']['check_points']} check points; "
          f"area {r['area']['before']:.1f} -> {r['area']['after']:.1f} mm2; {r['timings']['total']:.2f} s")
    for name in ("shoe_upper_wrinkled.step", "report.json", "preview.png"):
        print(f"  wrote {out / name}")
    return EXIT_OK


def _input_arg(p, help_text: str = "STEP, IGES, BREP or Rhino .3dm file") -> None:
    """The input model and how loose faces are sewn on read (every command that reads one)."""
    p.add_argument("input", help=help_text)
    p.add_argument("--sew-tolerance", type=_number("sew_tolerance"), default=None, metavar="T",
                   help="sew loose faces within T mm on read (default: 1e-4 of the model size; 0: keep the file as it is)")


# the command line's spelling of the parts every operator command of its kind has (the tokens of
# an Operator's ``cli``; ``<output:TEXT>`` says what -o holds, ``<svg:TEXT>`` what the image shows)
_HELP = {"report": "report JSON", "preview": "preview PNG of the wrinkled shape", "plot": "PNG of K* per strip and "
         "the pavings", "force": "allow overwriting the input file"}


def _token(p, token: str) -> None:
    name, _, text = token.strip("<>").partition(":")
    if name == "input":
        _input_arg(p)
    elif name == "C":
        _curve_arg(p, text or "C")
    elif name == "output":
        p.add_argument("-o", "--output", required=True, help=text)
    elif name == "faces":
        p.add_argument("--faces", type=_faces, default=None, metavar="I,J,...",
                       help="face indices or names, comma-separated (default: all faces, one body)")
    elif name == "body":
        p.add_argument("--body", metavar="NAME", help="the faces of the body of this name (a Rhino object, a STEP "
                                                      "product), e.g. 'Last Upper R'")
    elif name in ("svg", "png"):
        p.add_argument(f"--{name}", help=f"{name.upper()} of {text}")
    elif name in ("force", "json"):
        p.add_argument(f"--{name}", action="store_true", **({"help": _HELP[name]} if name in _HELP else {}))
    else:
        p.add_argument(f"--{name}", help=_HELP[name])


_KIND_TYPES = {"faces": _faces, "plane": _centre, "cut": _cut}


def add_operator_options(p, op) -> None:
    """An operator's options on its subcommand, in the order of its declaration's ``cli``: tokens
    (:func:`_token`) and :class:`~wrinkle_cq.apps.operators.Flag` s, whose type, default, choices and
    whether they are required come from the operator's parameters."""
    for item in op.cli:
        if isinstance(item, str):
            _token(p, item)
            continue
        prm = op.params[item.name]
        kw = {"help": item.help} if item.help is not None else {}
        if item.metavar is not None:
            kw["metavar"] = item.metavar
        if prm.kind == "flag":
            p.add_argument("--" + item.name.replace("_", "-"), action="store_true", **kw)
            continue
        if prm.choices is not None:
            kw["choices"] = list(item.choices or prm.choices)
        else:
            kw["type"] = _KIND_TYPES[prm.kind] if prm.kind in _KIND_TYPES else _number(item.name)
        kw.update(required=True) if prm.required else kw.update(default=prm.default)
        p.add_argument("--" + item.name.replace("_", "-"), **kw)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="wrinkle-cq", description="Wrinkle shape operators on smooth B-rep surfaces (STEP in, STEP out).")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    ins = sub.add_parser("inspect", help="list faces and edges (indices for --edges/--faces)")
    _input_arg(ins)
    ins.add_argument("--json", action="store_true", help="print JSON (schema in DESIGN.md)")
    ins.set_defaults(func=_cmd_inspect)

    geo = sub.add_parser("geodesic", help="trace one geodesic")
    _input_arg(geo)
    geo.add_argument("--start", type=_vec3, required=True, metavar="X,Y,Z", help="start point (mm), projected onto the shell")
    geo.add_argument("--direction", type=_vec3, required=True, metavar="DX,DY,DZ", help="direction, projected into the tangent plane")
    geo.add_argument("--length", type=_number("length"), required=True, help="length in mm")
    geo.add_argument("--method", choices=["rk", "euler"], default="rk")
    geo.add_argument("--json", action="store_true")
    geo.add_argument("-o", "--output", help="write the geodesic as a B-spline curve to this STEP file")
    geo.add_argument("--force", action="store_true", help="allow overwriting the input file")
    geo.set_defaults(func=_cmd_geodesic)

    from .operators import CURVE, OPERATORS, PATTERN, SHAPE

    # the operators that write curves, then shapes, then patterns; each one's options are added
    # when it runs (its module loads then)
    for op in sorted(OPERATORS.values(), key=lambda o: (CURVE, SHAPE, PATTERN).index(o.writes)):
        sub.add_parser(op.name, help=op.help, fill=lambda q, op=op: (add_operator_options(q, op),
                                                                       q.set_defaults(func=_cmd_operator)))

    run = sub.add_parser("run", help="run one job from a TOML job file")
    run.add_argument("jobs", metavar="JOB.toml")
    run.add_argument("--report", help="batch report JSON (default: batch-report.json beside the job file)")
    run.add_argument("--timeout", type=_number("timeout"), default=None, help="kill the job after S seconds")
    run.add_argument("--skip-existing", action="store_true", help="skip when the output's fingerprint matches")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_batch)
    bat = sub.add_parser("batch", help="run many jobs from a TOML job file in worker processes")
    bat.add_argument("jobs", metavar="JOBS.toml")
    bat.add_argument("--workers", type=_number("workers"), default=None, help="worker processes (default: the cores)")
    bat.add_argument("--timeout", type=_number("timeout"), default=None, help="kill a job after S seconds")
    bat.add_argument("--skip-existing", action="store_true",
                     help="skip jobs whose output exists with a matching fingerprint (resume)")
    bat.add_argument("--dask", metavar="ADDRESS", help="submit the jobs to this Dask scheduler instead")
    bat.add_argument("--report", help="batch report JSON (default: batch-report.json beside the job file)")
    bat.add_argument("--quiet", action="store_true", help="no progress bar")
    bat.set_defaults(func=_cmd_batch)

    demo = sub.add_parser("demo", help="the paper's Fig. 9 wrinkles on the bundled shoe upper")
    demo.add_argument("--out", default="wrinkle-demo", help="output folder (default: wrinkle-demo)")
    demo.set_defaults(func=_cmd_demo)
    return p


def main(argv=None) -> int:
    from .interrupts import Stop, install, restore, stopping
    from ..io.paths import remove_live

    install()  # the first SIGINT/SIGTERM/SIGHUP stops cleanly (temporary files removed), later ones are ignored
    for stream in (sys.stdout, sys.stderr):  # what the terminal cannot show is escaped (é -> \xe9), never fatal
        try:
            stream.reconfigure(errors="backslashreplace")
        except (AttributeError, ValueError, OSError):  # (a replaced or closed stream)
            pass
    try:
        return _main(argv)
    except Stop as stop:  # (outside a command: while parsing, or after its own handling)
        remove_live()
        _say("wrinkle-cq: interrupted")
        return stop.exit_code
    finally:
        if stopping() is None:  # after a stop, later signals stay ignored until the process ends
            restore()


def _main(argv) -> int:
    from .interrupts import EXIT_CODE, Stop, stopping
    from ..io.paths import remove_live

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command not in ("inspect", "batch", "run"):  # (a batch forks: no extra thread in its parent)
        from .watchdog import start

        start()  # a signal is answered within a second, also inside one long native call
    try:
        return args.func(args)
    except Exception as exc:  # noqa: BLE001 - sorted out below
        if stopping() is None:  # (a signal inside a C extension's import comes out as ImportError)
            return _failed(args, exc)
        remove_live()
        _say("wrinkle-cq: interrupted; nothing was left half-written")
        return EXIT_CODE.get(stopping(), 130)
    except (KeyboardInterrupt, Stop) as exc:
        remove_live()
        _say("wrinkle-cq: interrupted; nothing was left half-written")
        return getattr(exc, "exit_code", 130)


def _say(line: str) -> None:
    """One line on stderr after a stop, also when the terminal is gone (SIGHUP: EIO)."""
    try:
        print(line, file=sys.stderr)
    except (OSError, ValueError):
        pass


_OPTION_NAMES = {"samples_per_wave (now": "--samples-per-wave (now", "samples_t (now": "--samples-t (now",
                 "or the tolerance": "or --tolerance", "raise the tolerance": "raise --tolerance",
                 "lower the amplitude or count": "lower --amplitude or --count"}


def _option_names(msg: str) -> str:
    """An API error message with the parameters it names spelt as this command line's options."""
    for api, opt in _OPTION_NAMES.items():
        msg = msg.replace(api, opt)
    return msg


def _failed(args, exc) -> int:
    """The exit code and one line for an exception a command raised (the traceback with --debug)."""
    if args.debug and not isinstance(exc, BrokenPipeError):
        raise exc
    if isinstance(exc, WrinkleError):
        from ..errors import OutputFileError
        from ..io.paths import with_written

        if isinstance(exc, OutputFileError):  # (what was written before it, named)
            exc = with_written(exc)
        print(f"wrinkle-cq: error: {_option_names(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if isinstance(exc, BrokenPipeError):  # e.g. piped into head
        return EXIT_OK
    if isinstance(exc, MemoryError):  # the size asked and the limit met (ulimit's too)
        from ..validation import out_of_memory

        print(f"wrinkle-cq: error: {out_of_memory(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if isinstance(exc, OSError):  # a file system refusal that escaped a writer's own handling
        name = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"wrinkle-cq: error: {name}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    msg = str(exc).splitlines()[0] if str(exc) else ""
    print(f"wrinkle-cq: internal error: {type(exc).__name__}: {msg} (rerun with --debug)", file=sys.stderr)
    return EXIT_INTERNAL


def run() -> int:
    """The process's entry (the console script, ``python -m wrinkle_cq``): :func:`main`, and
    after a stop the process ends at once with its exit code (signals still arriving then would
    otherwise turn Python's own shutdown into a death by SIGINT). After a command that finished,
    a Ctrl-C during the interpreter's shutdown (a few hundred ms with OCCT loaded, when Python
    has put the default handler back) is ignored: the work is done and its exit code stands."""
    import os
    import signal

    from .interrupts import stopping

    code = main()
    if stopping() is not None:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):  # (a closed terminal)
                pass
        os._exit(code)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # (left as it is by Python's shutdown)
    return code


if __name__ == "__main__":
    sys.exit(run())
