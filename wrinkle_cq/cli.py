"""The ``wrinkle-cq`` command line (contract in DESIGN.md).

Exit codes: 0 done; 1 some batch jobs failed; 2 bad input or parameters (one
line on stderr, no traceback unless ``--debug``); 3 an internal error (a bug:
one line, rerun with ``--debug`` for the traceback).
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import WrinkleError

EXIT_OK, EXIT_SOME_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too; keep it short)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _cmd_inspect(args) -> int:
    from .inspection import describe, format_table
    from .io import read_shape

    shape = read_shape(args.input)
    info = describe(shape)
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
        return [int(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated indices like 3,7,9, got {text!r}") from None


def _write_curve_step(wire_or_edge, path, inputs=()):
    from .io import atomic_output, write_step

    atomic_output(path, input_paths=inputs)
    write_step(wire_or_edge, path)


def _cmd_geodesic(args) -> int:
    import numpy as np

    from .geodesics import geodesic
    from .io import read_shape

    shape = read_shape(args.input)
    g = geodesic(shape, args.start, args.direction, args.length, method=args.method)
    if args.output:
        import cadquery as cq

        pts = [cq.Vector(*p) for p in g.points]
        keep = [pts[0]] + [q for p, q in zip(pts, pts[1:]) if (q - p).Length > 1e-9]
        _write_curve_step(cq.Edge.makeSpline(keep) if len(keep) > 1 else cq.Vertex.makeVertex(*g.points[0]),
                          args.output, [args.input])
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
    from .io import atomic_output, read_shape, write_step
    from .offset import geodesic_offset_curve

    shape = read_shape(args.input)
    atomic_output(args.output, input_paths=[args.input], force=args.force)
    oc = geodesic_offset_curve(shape, args.edges, args.distance, args.side)
    write_step(oc.wire, args.output)
    if args.json:
        import numpy as np

        dense = np.array([oc.wire.positionAt(float(t)).toTuple() for t in np.linspace(0, 1, 400)])
        json.dump({"points": dense.tolist(), "length": oc.length, "faces": sorted(set(int(f) for f in oc.faces)),
                   "distance": oc.distance, "side": oc.side, "max_deviation": oc.max_deviation}, sys.stdout)
        print()
    else:
        print(f"offset at {oc.distance:g} mm ({oc.side}): length {oc.length:.6f} mm, {len(oc.wire.Edges())} edge(s) "
              f"on faces {sorted(set(int(f) for f in oc.faces))}, max deviation from the shell {oc.max_deviation:.2e} mm "
              f"-> {args.output}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="wrinkle-cq", description="Wrinkle shape operators on smooth B-rep surfaces (STEP in, STEP out).")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    ins = sub.add_parser("inspect", help="list faces and edges (indices for --edges/--faces)")
    ins.add_argument("input", help="STEP, IGES or BREP file")
    ins.add_argument("--json", action="store_true", help="print JSON (schema in DESIGN.md)")
    ins.set_defaults(func=_cmd_inspect)

    geo = sub.add_parser("geodesic", help="trace one geodesic")
    geo.add_argument("input")
    geo.add_argument("--start", type=_vec3, required=True, metavar="X,Y,Z", help="start point (mm), projected onto the shell")
    geo.add_argument("--direction", type=_vec3, required=True, metavar="DX,DY,DZ", help="direction, projected into the tangent plane")
    geo.add_argument("--length", type=float, required=True, help="length in mm")
    geo.add_argument("--method", choices=["rk", "euler"], default="rk")
    geo.add_argument("--json", action="store_true")
    geo.add_argument("-o", "--output", help="write the geodesic as a B-spline curve to this STEP file")
    geo.set_defaults(func=_cmd_geodesic)

    off = sub.add_parser("offset", help="geodesic offset curve of an edge chain")
    off.add_argument("input")
    off.add_argument("--edges", type=_indices, required=True, metavar="I,J,...")
    off.add_argument("--distance", type=float, required=True, help="geodesic distance in mm")
    off.add_argument("--side", choices=["auto", "left", "right"], default="auto")
    off.add_argument("-o", "--output", required=True, help="STEP file for the offset curve")
    off.add_argument("--force", action="store_true", help="allow overwriting the input file")
    off.add_argument("--json", action="store_true")
    off.set_defaults(func=_cmd_offset)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except WrinkleError as exc:
        if args.debug:
            raise
        print(f"wrinkle-cq: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. piped into head
        return EXIT_OK
    except KeyboardInterrupt:
        print("wrinkle-cq: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the CLI must not print a traceback
        if args.debug:
            raise
        msg = str(exc).splitlines()[0] if str(exc) else ""
        print(f"wrinkle-cq: internal error: {type(exc).__name__}: {msg} (rerun with --debug)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
