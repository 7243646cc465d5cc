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
    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self._negative_number_matcher = _NEGATIVE_VALUES  # (argparse's hook for "-1" values)

    def error(self, message):  # one line, exit 2 (argparse prints usage too; keep it short)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _read(args):
    """The input model of a command, loose faces sewn (``--sew-tolerance``)."""
    from ..io.shapes import read_model

    return read_model(args.input, sew_tolerance=args.sew_tolerance)


def _cmd_inspect(args) -> int:
    from ..io.inspection import describe, format_table

    from ..io.formats import read_metadata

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


def _curve_inputs(c) -> list:
    """The curve file among the inputs (for the path plan: never written over)."""
    from ..geometry.curves import CurveFile

    return [(c.path, "curve")] if isinstance(c, CurveFile) else []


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


def _plan(args, *outputs, force: bool = False, extra_inputs=()):
    """Check every path of a command before any work (wrinkle_cq.io.paths.plan): ``outputs`` are
    (path, what) pairs, the first one the primary output (``--force`` lets it be the input);
    ``extra_inputs`` other files read (a curve file)."""
    from ..io.paths import plan
    from ..io.formats import check_output_suffix

    if outputs and outputs[0][0] is not None:  # the output's suffix decides its format
        check_output_suffix(outputs[0][0], _WRITES.get(args.command, "shape"))
    return plan(list(outputs), [(args.input, "input")] + list(extra_inputs), force=force)


# what a command's -o holds (io.formats.OUTPUT_SUFFIXES)
_WRITES = {"geodesic": "curve", "offset": "curve", "flatten": "pattern", "forme": "pattern"}


def _cmd_geodesic(args) -> int:
    import numpy as np

    from ..geodesics.tracer import geodesic

    _plan(args, (args.output, "output"), force=args.force)
    shape = _read(args).shape
    g = geodesic(shape, args.start, args.direction, args.length, method=args.method)
    if args.output:
        from ..errors import GeometryError
        from ..geometry.curves import edge_through
        from ..io.formats import write_by_suffix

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


def _cmd_offset(args) -> int:
    from ..io.formats import write_by_suffix
    from ..wrinkle.offset import geodesic_offset_curve
    from .selectors import resolve_words

    c = _c_of(args)
    _plan(args, (args.output, "output"), force=args.force, extra_inputs=_curve_inputs(c))
    shape = _read(args).shape
    c, _ = resolve_words(shape, args.input, c)
    oc = geodesic_offset_curve(shape, c, args.distance, args.side, curve_tolerance=args.curve_tolerance)
    write_by_suffix(oc.topods_wire, args.output)
    if args.json:
        json.dump({"points": oc.sample(400).tolist(), "length": oc.length, "faces": sorted(set(int(f) for f in oc.faces)),
                   "distance": oc.distance, "side": oc.side, "max_deviation": oc.max_deviation}, sys.stdout)
        print()
    else:
        print(f"offset at {oc.distance:g} mm ({oc.side}): length {oc.length:.6f} mm, {len(oc.edges)} edge(s) "
              f"on faces {sorted(set(int(f) for f in oc.faces))}, max deviation from the shell {oc.max_deviation:.2e} mm "
              f"-> {args.output}")
    return EXIT_OK


def _write_json(path, data):
    from ..io.paths import write_text

    write_text(path, json.dumps(data, indent=1, default=float))


def _preview_of(result, path, title):
    import numpy as np
    from OCP.BRep import BRep_Tool

    from ..geometry.topology import faces_of
    from .preview import render

    # the wrinkled boundary C: each patch's iso-line at t = 0 (its first v parameter)
    curves = []
    for face in faces_of(result.topods_patch):
        surf = BRep_Tool.Surface_s(face)
        u0, u1, v0, _ = surf.Bounds()
        curves.append(np.array([(lambda p: (p.X(), p.Y(), p.Z()))(surf.Value(float(u), v0))
                                for u in np.linspace(u0, u1, 1200)]))
    render(result.topods_shape, path, curves=curves, title=title)


def _write_outputs(res, input_path, output, report, preview, title: str, plot=None) -> None:
    """An operator's outputs (their paths already checked by :func:`_plan`): the STEP file (with
    the input's names, colours and unit), then the energy plot, the preview (when there is a
    patch to show) and the JSON report, each written atomically."""
    from ..io.formats import write_result

    write_result(res.topods_shape, output, input_path)
    res.report["input"], res.report["output"] = str(input_path), str(output)
    if plot:
        from .preview import plot_energy

        plot_energy(res.report, plot)
        res.report["plot"] = str(plot)
    if preview and res.topods_patch is not None:
        _preview_of(res, preview, title)
        res.report["preview"] = str(preview)
    if report:
        _write_json(report, res.report)


def _run_parametric(input_path, output, edges, amplitude, extent, count, side="auto", decay="linear",
                    tolerance=0.01, patch_only=False, report=None, preview=None, force=False, sew_tolerance=None,
                    samples_per_wave=16, samples_t=None, curve_tolerance=1.0, taper=None, amplitude_variation=0.0,
                    spacing_variation=0.0, seed=0):
    """The parametric job: read, wrinkle, write STEP (+ report, preview). Returns the result.
    ``edges``: C, as edge indices or a curve (:mod:`wrinkle_cq.geometry.curves`)."""
    from pathlib import Path as _P

    from ..wrinkle.operators import parametric_wrinkle
    from ..io.shapes import read_model
    from .selectors import resolve_words
    from ..io.paths import plan

    plan([(output, "output"), (report, "report"), (preview, "preview")],
         [(input_path, "input")] + _curve_inputs(edges), force=force)
    shape = read_model(input_path, sew_tolerance=sew_tolerance).shape
    edges, _ = resolve_words(shape, input_path, edges)
    res = parametric_wrinkle(shape, edges, amplitude, extent, count, side=side, decay=decay,
                             tolerance=tolerance, patch_only=patch_only, samples_per_wave=samples_per_wave,
                             samples_t=samples_t, curve_tolerance=curve_tolerance, taper=taper,
                             amplitude_variation=amplitude_variation, spacing_variation=spacing_variation, seed=seed)
    _write_outputs(res, input_path, output, report, preview,
                   f"{_P(input_path).name}: n={count:g} wrinkles, extent e={extent:g} mm, "
                   f"amplitude a={amplitude:g} mm (red: the boundary curve C)")
    return res


def _cmd_parametric(args) -> int:
    res = _run_parametric(args.input, args.output, _c_of(args), args.amplitude, args.extent, args.count,
                          args.side, args.decay, args.tolerance, args.patch_only, args.report, args.preview, args.force,
                          args.sew_tolerance, args.samples_per_wave, args.samples_t, args.curve_tolerance, args.taper,
                          args.amplitude_variation, args.spacing_variation, args.seed)
    r = res.report
    for w in r["warnings"]:
        print(f"wrinkle-cq: warning: {w}", file=sys.stderr)
    print(f"parametric wrinkle: {r['parameters']['count']:g} waves along {r['boundary']['length']:.2f} mm, "
          f"fit {r['fit']['max_deviation']:.2e} mm (tolerance {r['fit']['tolerance']}), area "
          f"{r['area']['before']:.1f} -> {r['area']['after']:.1f} mm2, {r['timings']['total']:.2f} s -> {args.output}")
    return EXIT_OK


def _run_energy(input_path, output, edges, extent, strips, beta, threshold, *, side="auto", sign="alternate",
                solver="dp", kstar="gauss-bonnet", decay="linear", tolerance=0.01, patch_only=False, report=None,
                plot=None, preview=None, force=False, sew_tolerance=None, samples_t=None, curve_tolerance=1.0,
                taper=None, amplitude_model="material"):
    """The energy job: read, wrinkle (paper §4), write STEP (+ report, plot, preview)."""
    from pathlib import Path as _P

    from ..wrinkle.operators import energy_wrinkle
    from ..io.shapes import read_model
    from .selectors import resolve_words
    from ..io.paths import plan

    plan([(output, "output"), (report, "report"), (plot, "plot"), (preview, "preview")],
         [(input_path, "input")] + _curve_inputs(edges), force=force)
    shape = read_model(input_path, sew_tolerance=sew_tolerance).shape
    edges, _ = resolve_words(shape, input_path, edges)
    res = energy_wrinkle(shape, edges, extent, strips, beta, threshold, side=side, sign=sign, solver=solver,
                         kstar=kstar, decay=decay, tolerance=tolerance, patch_only=patch_only, samples_t=samples_t,
                         curve_tolerance=curve_tolerance, taper=taper, amplitude_model=amplitude_model)
    _write_outputs(res, input_path, output, report, preview,
                   f"{_P(input_path).name}: {res.report['wrinkles']:g} wrinkles "
                   f"({len(res.report['pavings'])} pavings), extent {extent:g} mm", plot=plot)
    return res


def _cmd_energy(args) -> int:
    res = _run_energy(args.input, args.output, _c_of(args), args.extent, args.strips, args.beta, args.threshold,
                      side=args.side, sign=args.sign, solver=args.solver, kstar=args.kstar, decay=args.decay,
                      tolerance=args.tolerance, patch_only=args.patch_only, report=args.report, plot=args.plot,
                      preview=args.preview, force=args.force, sew_tolerance=args.sew_tolerance,
                      samples_t=args.samples_t, curve_tolerance=args.curve_tolerance, taper=args.taper,
                      amplitude_model=args.amplitude_model)
    r = res.report
    for w in r["warnings"]:
        print(f"wrinkle-cq: warning: {w}", file=sys.stderr)
    amps = [p["amplitude"] for p in r["pavings"]]
    print(f"energy wrinkle: {len(r['strips'])} strips, total K* {sum(x['K'] for x in r['strips']):.4g}, "
          f"{len(amps)} pavings = {r['wrinkles']:g} wrinkles"
          + (f", amplitude {min(amps):.2f}..{max(amps):.2f} mm" if amps else "")
          + f"; extra material target {r['area_increase_predicted']:.1f} mm2, measured "
          f"{r['area_increase_measured']:.1f} mm2 over the pavings (whole shell "
          f"{r['area'].get('increase_measured', float('nan')):.1f} mm2, {r['parameters']['amplitude_model']} "
          f"amplitudes); {r['timings']['total']:.2f} s -> {args.output}")
    return EXIT_OK


def _pattern_args(p, output: str, image: str) -> None:
    """The options flatten and forme share: the input, the faces (by index or name, or a body),
    the DXF output, the tessellation, the SVG/PNG images and the report."""
    _input_arg(p)
    p.add_argument("--faces", type=_faces, default=None, metavar="I,J,...",
                   help="face indices or names, comma-separated (default: all faces, one body)")
    p.add_argument("--body", metavar="NAME", help="the faces of the body of this name (a Rhino object, a STEP "
                                                  "product), e.g. 'Last Upper R'")
    p.add_argument("-o", "--output", required=True, help=output)
    p.add_argument("--deflection", type=_number("deflection"), default=None, help="tessellation chord deflection, mm")
    p.add_argument("--svg", help=f"SVG of {image}")
    p.add_argument("--png", help=f"PNG of {image}")
    p.add_argument("--report", help="report JSON")
    p.add_argument("--force", action="store_true", help="allow overwriting the input file")


def _pattern_input(args, extra_inputs=()):
    """For flatten and forme: the outputs planned, the shape read and the faces picked
    (``--faces`` indices or names, or ``--body NAME``; None: all)."""
    from .selectors import resolve_words

    _plan(args, (args.output, "output"), (args.svg, "SVG"), (args.png, "PNG"), (args.report, "report"),
          force=args.force, extra_inputs=extra_inputs)
    if args.body is not None and args.faces is not None:
        raise ParameterError("--body and --faces both pick the faces: give one")
    shape = _read(args).shape
    return shape, resolve_words(shape, args.input, None, args.body, args.faces)[1]


def _write_pattern_files(args, pattern) -> dict:
    """A Pattern's or Forme's DXF (or SVG, by the output's suffix), its SVG/PNG and the JSON
    report, as asked; its report."""
    pattern.dxf(args.output) if str(args.output).lower().endswith(".dxf") else pattern.image(args.output)
    for img in (args.svg, args.png):
        if img:
            pattern.image(img)
    if args.report:
        _write_json(args.report, {"input": str(args.input), "output": str(args.output), **pattern.report})
    return pattern.report


def _cmd_flatten(args) -> int:
    from ..pattern.flatten import flatten

    shape, faces = _pattern_input(args)
    pat = flatten(shape, faces, cut=args.cut, deflection=args.deflection)
    r = _write_pattern_files(args, pat)
    print(f"flat pattern: {r['triangles']} triangles, flat {r['area']['flat']:.1f} mm2 vs 3D {r['area']['exact']:.1f} mm2 "
          f"({100 * r['area']['flat_vs_exact']:+.3f} %), length error max {100 * r['length_error']['max']:.2f} % "
          f"mean {100 * r['length_error']['mean']:.2f} % -> {args.output}")
    return EXIT_OK


def _centre(text: str):
    """``--centre``: the centre plane as ``PX,PY,PZ;NX,NY,NZ`` (mm)."""
    from ..geometry.curves import parse_section

    try:
        sec = parse_section(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("section", "centre plane")) from None
    return (tuple(sec.point), tuple(sec.normal))


def _cmd_forme(args) -> int:
    from ..pattern.forme import forme

    shape, faces = _pattern_input(args, [] if args.curve is None else [(args.curve, "curve")])
    fm = forme(shape, faces, centre=args.centre, curve=args.curve, curve_tolerance=args.curve_tolerance,
               foot=args.foot, deflection=args.deflection)
    r = _write_pattern_files(args, fm)
    half = "; ".join(f"{k}: length error max {100 * r[k]['length_error']['max']:.2f} % mean "
                     f"{100 * r[k]['length_error']['mean']:.2f} %, area {100 * r[k]['area']['flat_vs_exact']:+.2f} %"
                     for k in ("inside", "outside"))
    print(f"forme: {half}; mean forme {r['mean']['area']:.0f} mm2, within {max(r[k]['mean_distance']['max'] for k in ('inside', 'outside')):.2f} mm "
          f"of each half -> {args.output}")
    return EXIT_OK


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
    res = _run_parametric(src, out / "shoe_upper_wrinkled.step", [3, 6, 9, 11], 2.0, 10.0, 10,
                          report=out / "report.json", preview=out / "preview.png")
    r = res.report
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


def _wrinkle_args(p) -> None:
    """The arguments both wrinkle operators take (input, output, C, extent, side, decay, fit,
    patch-only, report, preview, force)."""
    _input_arg(p)
    p.add_argument("-o", "--output", required=True, help="STEP file for the wrinkled shape")
    _curve_arg(p)
    p.add_argument("--taper", type=_number("taper"), default=None, metavar="MM",
                   help="fade the wrinkles in over this length at each open end of C (default: one wavelength "
                        "at an end inside the surface)")
    p.add_argument("--extent", type=_number("extent"), required=True, help="e, geodesic distance in mm")
    p.add_argument("--side", choices=["auto", "left", "right", "both"], default="auto")
    p.add_argument("--decay", choices=["linear", "smooth"], default="linear")
    p.add_argument("--tolerance", type=_number("tolerance"), default=0.01, help="fit tolerance, mm")
    p.add_argument("--samples-t", type=_number("samples_t"), default=None, metavar="M",
                   help="samples along each geodesic for the rebuild (default: one per mm, at least 11)")
    p.add_argument("--patch-only", action="store_true", help="write the wrinkled patch alone")
    p.add_argument("--report", help="report JSON")
    p.add_argument("--preview", help="preview PNG of the wrinkled shape")
    p.add_argument("--force", action="store_true", help="allow overwriting the input file")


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

    off = sub.add_parser("offset", help="geodesic offset curve of an edge chain or a curve on the shell")
    _input_arg(off)
    _curve_arg(off, "the curve to offset")
    off.add_argument("--distance", type=_number("distance"), required=True, help="geodesic distance in mm")
    off.add_argument("--side", choices=["auto", "left", "right"], default="auto")
    off.add_argument("-o", "--output", required=True, help="STEP file for the offset curve")
    off.add_argument("--force", action="store_true", help="allow overwriting the input file")
    off.add_argument("--json", action="store_true")
    off.set_defaults(func=_cmd_offset)

    par = sub.add_parser("parametric", help="parametric wrinkles along an edge chain (paper section 3)")
    _wrinkle_args(par)
    par.add_argument("--amplitude", type=_number("amplitude"), required=True, help="a, mm")
    par.add_argument("--count", type=_number("count"), required=True, help="n, number of wrinkles along the chain")
    par.add_argument("--samples-per-wave", type=_number("samples_per_wave"), default=16, metavar="K",
                     help="samples along C per wavelength for the rebuild (default 16)")
    par.add_argument("--amplitude-variation", type=_number("amplitude_variation"), default=0.0, metavar="F",
                     help="random per-wrinkle amplitude variation, a fraction (default 0)")
    par.add_argument("--spacing-variation", type=_number("spacing_variation"), default=0.0, metavar="F",
                     help="random per-wrinkle wavelength variation, a fraction (default 0)")
    par.add_argument("--seed", type=_number("seed"), default=0, help="seed of the random variation (default 0)")
    par.set_defaults(func=_cmd_parametric)

    en = sub.add_parser("energy", help="surface-energy wrinkles: strips, Gauss-Bonnet, paving (paper section 4)")
    _wrinkle_args(en)
    en.add_argument("--strips", type=_number("strips"), default=30, help="number of strips (default 30)")
    en.add_argument("--beta", type=_number("beta"), required=True, help="material coefficient: relative area increase per K*")
    en.add_argument("--threshold", type=_number("threshold"), required=True, help="least K* of a paving (stiffer: higher)")
    en.add_argument("--solver", choices=["dp", "milp", "anneal"], default="dp")
    en.add_argument("--sign", choices=["alternate", "outward", "inward"], default="alternate")
    en.add_argument("--kstar", choices=["gauss-bonnet", "quadrature", "absolute"], default="gauss-bonnet")
    en.add_argument("--amplitude-model", choices=["material", "paper"], default="material",
                    help="material (default): each paving's amplitude takes up its extra material beta K* A exactly; "
                         "paper: the paper's boundary-length rule")
    en.add_argument("--plot", help="PNG of K* per strip and the pavings")
    en.set_defaults(func=_cmd_energy)

    fl = sub.add_parser("flatten", help="flat cutting pattern (DXF) of a set of faces, with a distortion report")
    _pattern_args(fl, "DXF file for the pattern (mm)", "the pattern with the stretch colour map")
    fl.add_argument("--cut", type=_cut, default=None, help="'auto' or edge indices I,J to cut a set that is not a disc")
    fl.set_defaults(func=_cmd_flatten)

    fo = sub.add_parser("forme", help="the last's upper in two flat halves (inside, outside) and the mean forme (DXF)")
    _pattern_args(fo, "DXF file (layers INSIDE, OUTSIDE, MEAN, CENTRE; mm)", "both halves with their stretch maps")
    cl = fo.add_mutually_exclusive_group()
    cl.add_argument("--centre", type=_centre, default=None, metavar="PX,PY,PZ;NX,NY,NZ",
                    help="the centre plane (default: the rule of wrinkle_cq.pattern.forme)")
    cl.add_argument("--curve", metavar="FILE", help="the centre line as the curves in a STEP/IGES/BREP file (front and "
                    "back, each from the top line to the feather line), projected and imprinted")
    fo.add_argument("--curve-tolerance", type=_number("curve_tolerance"), default=1.0, metavar="D",
                    help="largest distance (mm) of the --curve curves from the upper (default 1)")
    fo.add_argument("--foot", choices=["right", "left"], default="right", help="which half is the inside")
    fo.set_defaults(func=_cmd_forme)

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
