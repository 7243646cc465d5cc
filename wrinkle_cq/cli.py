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


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="wrinkle-cq", description="Wrinkle shape operators on smooth B-rep surfaces (STEP in, STEP out).")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    ins = sub.add_parser("inspect", help="list faces and edges (indices for --edges/--faces)")
    ins.add_argument("input", help="STEP, IGES or BREP file")
    ins.add_argument("--json", action="store_true", help="print JSON (schema in DESIGN.md)")
    ins.set_defaults(func=_cmd_inspect)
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
