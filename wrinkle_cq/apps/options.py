"""The command line's option types and builders: values parsed and range-checked as argparse
types (a bad value is argparse's one-line error, exit 2), the ways to give C, and an operator's
options built from its declaration (:func:`add_operator_options`)."""

from __future__ import annotations

import argparse

from ..errors import ParameterError, WrinkleError


def vec3(text: str):
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z numbers, got {text!r}") from None
    if len(vals) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers, got {text!r}")
    return vals


def indices(text: str):
    try:
        out = [int(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated indices like 3,7,9, got {text!r}") from None
    if not out or any(i < 0 or i > 10**9 for i in out):
        raise argparse.ArgumentTypeError(f"expected comma-separated indices from 0 like 3,7,9, got {text!r}")
    return out


def faces_arg(text: str):
    """``--faces``: face indices and names mixed (``3,7`` or ``"Last Upper R"``; a name stands for
    all the faces the file gives it)."""
    out = [int(x) if x.strip().isdigit() else x.strip() for x in text.split(",") if x.strip() != ""]
    if not out or any(isinstance(i, int) and i > 10**9 for i in out):
        raise argparse.ArgumentTypeError(f"expected comma-separated face indices or names, got {text!r}")
    return out


def which_arg(text: str):
    """``--free-chain``: an index, a direction (``>Z``) or a point ``x,y,z`` (mm)."""
    from .selectors import parse_which

    try:
        return parse_which(text)
    except WrinkleError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def through_arg(text: str):
    from ..geometry.curves import parse_points

    try:
        return parse_points(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def section_arg(text: str):
    from ..geometry.curves import parse_section

    try:
        return parse_section(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def curve_args(p, what: str = "C") -> None:
    """Exactly one of --edges/--curve/--through/--section: the curve C (and --curve-tolerance)."""
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "--edges",
        type=indices,
        metavar="I,J,...",
        help=f"{what} as edges of the shell (indices as 'inspect' lists them)",
    )
    g.add_argument(
        "--curve",
        metavar="FILE",
        help=f"{what} as the curve(s) in a STEP/IGES/BREP file (chained), "
        "projected onto the shell along its normals and imprinted",
    )
    g.add_argument(
        "--through",
        type=through_arg,
        metavar="X,Y,Z;X,Y,Z;...",
        help=f"{what} as the spline through these points (a loop when the first and last coincide)",
    )
    g.add_argument(
        "--section",
        type=section_arg,
        metavar="PX,PY,PZ;NX,NY,NZ",
        help=f"{what} where the plane through P with normal N cuts the shell (the loop nearest P)",
    )
    g.add_argument(
        "--free-chain",
        type=which_arg,
        metavar="WHICH",
        help=f"{what} as a free boundary chain: '>Z' (farthest up; '<X', '>-Y'...), a point x,y,z it "
        "passes nearest, or its index as 'inspect' lists it",
    )
    p.add_argument(
        "--body",
        metavar="NAME",
        help="with --free-chain: the chain of the body of this name (a Rhino "
        "object, a STEP product), e.g. 'Last Upper R'",
    )
    p.add_argument(
        "--curve-tolerance",
        type=number("curve_tolerance"),
        default=1.0,
        metavar="D",
        help="largest distance (mm) of a --curve/--through curve from the shell (default 1)",
    )


def c_of(args):
    """C as the operators take it: edge indices, or a curve spec (:mod:`wrinkle_cq.geometry.curves`)."""
    from ..geometry.curves import Edges
    from ..io.shapes import CurveFile
    from .selectors import ChainSelection

    if args.body is not None and args.free_chain is None:
        raise ParameterError("--body picks the body whose free chain is C: give --free-chain with it")
    if args.free_chain is not None:
        return ChainSelection(args.free_chain, args.body)
    if args.edges is not None:
        return Edges(args.edges)
    if args.curve is not None:
        return CurveFile(args.curve)
    return args.through if args.through is not None else args.section


def cut_arg(text: str):
    """``--cut``: 'auto' or edge indices."""
    return "auto" if text.strip() == "auto" else indices(text)


def number(name: str):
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


def centre_arg(text: str):
    """``--centre``: the centre plane as ``PX,PY,PZ;NX,NY,NZ`` (mm)."""
    from ..geometry.curves import parse_section

    try:
        sec = parse_section(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("section", "centre plane")) from None
    return (tuple(sec.point), tuple(sec.normal))


def input_args(p, help_text: str = "STEP, IGES, BREP or Rhino .3dm file") -> None:
    """The input model and how loose faces are sewn on read (every command that reads one)."""
    p.add_argument("input", help=help_text)
    p.add_argument(
        "--sew-tolerance",
        type=number("sew_tolerance"),
        default=None,
        metavar="T",
        help="sew loose faces within T mm on read (default: 1e-4 of the model size; 0: keep the file as it is)",
    )


# the command line's spelling of the parts every operator command of its kind has (the tokens of
# an Operator's ``cli``; ``<output:TEXT>`` says what -o holds, ``<svg:TEXT>`` what the image shows)


# the command line's spelling of the parts every operator command of its kind has (the tokens of
# an Operator's ``cli``; ``<output:TEXT>`` says what -o holds, ``<svg:TEXT>`` what the image shows)
_HELP = {
    "report": "report JSON",
    "preview": "preview PNG of the wrinkled shape",
    "plot": "PNG of K* per strip and the pavings",
    "force": "allow overwriting the input file",
}


def add_token(p, token: str) -> None:
    name, _, text = token.strip("<>").partition(":")
    if name == "input":
        input_args(p)
    elif name == "C":
        curve_args(p, text or "C")
    elif name == "output":
        p.add_argument("-o", "--output", required=True, help=text)
    elif name == "faces":
        p.add_argument(
            "--faces",
            type=faces_arg,
            default=None,
            metavar="I,J,...",
            help="face indices or names, comma-separated (default: all faces, one body)",
        )
    elif name == "body":
        p.add_argument(
            "--body",
            metavar="NAME",
            help="the faces of the body of this name (a Rhino object, a STEP product), e.g. 'Last Upper R'",
        )
    elif name in ("svg", "png"):
        p.add_argument(f"--{name}", help=f"{name.upper()} of {text}")
    elif name in ("force", "json"):
        p.add_argument(f"--{name}", action="store_true", **({"help": _HELP[name]} if name in _HELP else {}))
    else:
        p.add_argument(f"--{name}", help=_HELP[name])


_KIND_TYPES = {"faces": faces_arg, "plane": centre_arg, "cut": cut_arg, "file": str}


def add_operator_options(p, op) -> None:
    """An operator's options on its subcommand, in the order of its declaration's ``cli``: tokens
    (:func:`add_token`) and :class:`~wrinkle_cq.apps.operators.Flag` s, whose type, default, choices and
    whether they are required come from the operator's parameters."""
    for item in op.cli:
        if isinstance(item, str):
            add_token(p, item)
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
            kw["type"] = _KIND_TYPES[prm.kind] if prm.kind in _KIND_TYPES else number(item.name)
        kw.update(required=True) if prm.required else kw.update(default=prm.default)
        p.add_argument("--" + item.name.replace("_", "-"), **kw)
