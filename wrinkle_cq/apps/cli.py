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

from ..errors import WrinkleError
from .options import add_operator_options, c_of, input_args, number, vec3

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

    def filled(self) -> _Parser:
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
    from ..io.formats import read_metadata
    from ..io.inspection import describe, format_table

    model = _read(args)
    info = describe(model.shape, sewing=model.sewing, meta=read_metadata(args.input))
    if args.json:
        json.dump(info, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(format_table(info, title=str(args.input)))
    return EXIT_OK


def _plan_geodesic(args) -> None:
    """The geodesic's output checked before any work (wrinkle_cq.io.paths.plan; ``--force`` lets
    it be the input): its suffix decides its format (a curve's)."""
    from ..io.formats import check_output_suffix
    from ..io.paths import plan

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
        from ..io.formats import write_by_suffix

        if not (len(g.points) > 1 and np.linalg.norm(g.points[-1] - g.points[0]) > 1e-9):
            raise GeometryError(
                f"the geodesic has zero length (stop: {g.stop} at its start): no curve to write; nothing was written"
            )
        write_by_suffix(edge_through(g.points), args.output)
    if args.json:
        json.dump(
            {"points": g.points.tolist(), "arclength": g.arclength.tolist(), "faces": g.faces.tolist(), "stop": g.stop},
            sys.stdout,
        )
        print()
    else:
        e = g.end
        print(
            f"geodesic: {len(g.points)} points, length {g.length:.6f} mm, stop: {g.stop}, "
            f"end ({e[0]:.6f}, {e[1]:.6f}, {e[2]:.6f}), faces {sorted(set(int(f) for f in g.faces))}"
        )
    return EXIT_OK


def _cmd_operator(args) -> int:
    """An operator's command (:data:`wrinkle_cq.apps.operators.OPERATORS`): one
    :func:`~wrinkle_cq.apps.execute.execute` run, its warnings and its line (or JSON)."""
    from .execute import Run, execute
    from .operators import OPERATORS

    op = OPERATORS[args.command]
    c = c_of(args) if op.takes_c else None
    params = {name: getattr(args, name) for name in op.params if hasattr(args, name)}
    run = Run(
        op.name,
        args.input,
        args.output,
        c,
        params,
        getattr(args, "report", None),
        args.sew_tolerance,
        None if op.takes_c else args.body,
        {k: getattr(args, k) for k in op.extras},
        args.force,
    )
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


def _plan_batch_report(report, job_file, jobs) -> None:
    """The batch report may be none of the files the jobs read or write (inputs, outputs,
    reports, sidecars), nor the job file; its folder must be there. Checked before any job runs."""
    from pathlib import Path

    from ..errors import OutputFileError
    from ..io.paths import identity, plan
    from .jobs import sidecar

    plan(
        [(report, "batch report")],
        [(job_file, "job file")] + [(jb.input, f"input of job {jb.name!r}") for jb in jobs],
        force_option=False,
    )
    key = identity(report)
    for jb in jobs:
        for t, what in ((jb.output, "output"), (jb.report, "report"), (sidecar(Path(jb.output)), "sidecar")):
            if t is not None and identity(t) == key:
                raise OutputFileError(f"{report}: the batch report would be the {what} of job {jb.name!r}")


def _cmd_batch(args) -> int:
    """``run`` (one job) and ``batch`` (many): exit 0 all done, 1 some failed, 2 bad job file."""
    from pathlib import Path

    from ..errors import OutputFileError
    from .batch import BatchInterrupted, run_batch, summary_table, write_report
    from .cluster import run_dask
    from .jobs import load_jobs

    jobs = load_jobs(args.jobs)  # every field checked before any work (JobFileError -> exit 2)
    if args.command == "run" and len(jobs) != 1:
        from .jobs import JobFileError

        raise JobFileError(f"{args.jobs}: 'run' takes one job, the file expands to {len(jobs)}; use 'batch'")
    report = Path(args.report) if getattr(args, "report", None) else Path(args.jobs).with_name("batch-report.json")
    try:
        _plan_batch_report(report, args.jobs, jobs)
    except OutputFileError as exc:
        if getattr(args, "report", None):
            raise
        raise OutputFileError(
            f"{exc} (the batch report goes beside the job file by default: give --report PATH)"
        ) from None
    interrupted = False
    kw = dict(
        timeout=getattr(args, "timeout", None),
        skip_existing=getattr(args, "skip_existing", False),
        progress=not args.quiet and sys.stderr.isatty(),
    )
    try:
        if getattr(args, "dask", None):
            results = run_dask(jobs, args.dask, **kw)
        else:
            results = run_batch(
                jobs, workers=getattr(args, "workers", None) or (1 if args.command == "run" else None), **kw
            )
    except BatchInterrupted as exc:
        results, interrupted = exc.results, True
    try:
        write_report(report, results, jobs)
    except OutputFileError as exc:  # the jobs' own files stand: say so
        print(summary_table(results))
        done = sum(r.status == "done" for r in results)
        raise OutputFileError(
            f"{str(exc).replace('; nothing was written', '')}; that file was not written, the "
            f"outputs of the {done} job(s) done (listed above) were"
        ) from None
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
    from ..geometry.curves import Edges
    from .execute import Run, execute

    r = execute(
        Run(
            "parametric",
            src,
            out / "shoe_upper_wrinkled.step",
            Edges([3, 6, 9, 11]),
            {"amplitude": 2.0, "extent": 10.0, "count": 10},
            out / "report.json",
            extras={"preview": out / "preview.png"},
        )
    ).report
    print("demo (paper Fig. 9: n=10, e=10 mm, a=2 mm on the shoe upper's top line, edges 3,6,9,11):")
    print(
        f"  fit deviation {r['fit']['max_deviation']:.2e} mm at {r['fit']['check_points']} check points; "
        f"area {r['area']['before']:.1f} -> {r['area']['after']:.1f} mm2; {r['timings']['total']:.2f} s"
    )
    for name in ("shoe_upper_wrinkled.step", "report.json", "preview.png"):
        print(f"  wrote {out / name}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="wrinkle-cq", description="Wrinkle shape operators on smooth B-rep surfaces (STEP in, STEP out).")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    ins = sub.add_parser("inspect", help="list faces and edges (indices for --edges/--faces)")
    input_args(ins)
    ins.add_argument("--json", action="store_true", help="print JSON (schema in DESIGN.md)")
    ins.set_defaults(func=_cmd_inspect)

    geo = sub.add_parser("geodesic", help="trace one geodesic")
    input_args(geo)
    geo.add_argument(
        "--start", type=vec3, required=True, metavar="X,Y,Z", help="start point (mm), projected onto the shell"
    )
    geo.add_argument(
        "--direction", type=vec3, required=True, metavar="DX,DY,DZ", help="direction, projected into the tangent plane"
    )
    geo.add_argument("--length", type=number("length"), required=True, help="length in mm")
    geo.add_argument("--method", choices=["rk", "euler"], default="rk")
    geo.add_argument("--json", action="store_true")
    geo.add_argument("-o", "--output", help="write the geodesic as a B-spline curve to this STEP file")
    geo.add_argument("--force", action="store_true", help="allow overwriting the input file")
    geo.set_defaults(func=_cmd_geodesic)

    from .operators import CURVE, OPERATORS, PATTERN, SHAPE

    # the operators that write curves, then shapes, then patterns; each one's options are added
    # when it runs (its module loads then)
    for op in sorted(OPERATORS.values(), key=lambda o: (CURVE, SHAPE, PATTERN).index(o.writes)):
        sub.add_parser(
            op.name,
            help=op.help,
            fill=lambda q, op=op: (add_operator_options(q, op), q.set_defaults(func=_cmd_operator)),
        )

    run = sub.add_parser("run", help="run one job from a TOML job file")
    run.add_argument("jobs", metavar="JOB.toml")
    run.add_argument("--report", help="batch report JSON (default: batch-report.json beside the job file)")
    run.add_argument("--timeout", type=number("timeout"), default=None, help="kill the job after S seconds")
    run.add_argument("--skip-existing", action="store_true", help="skip when the output's fingerprint matches")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_batch)
    bat = sub.add_parser("batch", help="run many jobs from a TOML job file in worker processes")
    bat.add_argument("jobs", metavar="JOBS.toml")
    bat.add_argument("--workers", type=number("workers"), default=None, help="worker processes (default: the cores)")
    bat.add_argument("--timeout", type=number("timeout"), default=None, help="kill a job after S seconds")
    bat.add_argument(
        "--skip-existing",
        action="store_true",
        help="skip jobs whose output exists with a matching fingerprint (resume)",
    )
    bat.add_argument("--dask", metavar="ADDRESS", help="submit the jobs to this Dask scheduler instead")
    bat.add_argument("--report", help="batch report JSON (default: batch-report.json beside the job file)")
    bat.add_argument("--quiet", action="store_true", help="no progress bar")
    bat.set_defaults(func=_cmd_batch)

    demo = sub.add_parser("demo", help="the paper's Fig. 9 wrinkles on the bundled shoe upper")
    demo.add_argument("--out", default="wrinkle-demo", help="output folder (default: wrinkle-demo)")
    demo.set_defaults(func=_cmd_demo)
    return p


def main(argv=None) -> int:
    from ..io.paths import remove_live
    from .interrupts import Stop, install, restore, stopping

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
    from ..io.paths import remove_live
    from .interrupts import EXIT_CODE, Stop, stopping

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


_OPTION_NAMES = {
    "samples_per_wave (now": "--samples-per-wave (now",
    "samples_t (now": "--samples-t (now",
    "or the tolerance": "or --tolerance",
    "raise the tolerance": "raise --tolerance",
    "lower the amplitude or count": "lower --amplitude or --count",
}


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
