"""One declaration per operator: the command line, the job files, the Workplane and
:func:`wrinkle_cq.apps.execute.run_job` all come from :data:`OPERATORS`.

An :class:`Operator` names its function (``"module:name"``, imported when it first runs, so
``wrinkle-cq --help`` and ``inspect`` load no numba), whether it takes the curve C or a set of
faces, and what it writes. Its parameters are read from the function's signature (defaults,
which are required); their ranges come from :data:`wrinkle_cq.validation.RANGES`, their choices
from the operator's own tuples (``choices``, ``"module:NAME"``). Adding an operator: its module
(in ``wrinkle/`` or ``pattern/``) and one :func:`register` call (or an entry below).

Size: the registry and every operator's declaration in one file (about 500 lines), so that what
each operator offers on the command line, in job files and on the Workplane reads in one place.
"""

from __future__ import annotations

import importlib
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

# what an operator's output file holds (wrinkle_cq.io.formats.OUTPUT_SUFFIXES)
SHAPE = "shape"
CURVE = "curve"
PATTERN = "pattern"


def load(ref):
    """``"package.module:name"`` imported (or ``ref`` itself when it is not a string)."""
    if not isinstance(ref, str):
        return ref
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


_EMPTY = inspect.Parameter.empty
_SOURCES: dict = {}


def _top_level(ref: str):
    """The module-level definition ``ref`` (``"module:name"``) names, read from its source
    without importing it (None when it cannot be found there)."""
    import ast
    import importlib.util

    module, _, name = ref.partition(":")
    if module not in _SOURCES:
        spec = importlib.util.find_spec(module)
        try:
            _SOURCES[module] = ast.parse(open(spec.origin).read()) if spec and spec.origin else None
        except (OSError, SyntaxError):
            _SOURCES[module] = None
    for node in getattr(_SOURCES[module], "body", ()):
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return node
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
            return node.value
    return None


def defaults_of(ref, names) -> dict:
    """``{parameter: default}`` of a function's parameters ``names`` (``_EMPTY`` when it has
    none); for a ``"module:name"`` reference read from the module's source when those defaults
    are literals (so that building the command line imports no operator: ``wrinkle-cq
    parametric --help`` loads no numba), else from its imported signature."""
    import ast

    node = _top_level(ref) if isinstance(ref, str) else None
    if node is not None:
        a = node.args
        pos = a.posonlyargs + a.args
        pairs = [(p.arg, _EMPTY) for p in pos[: len(pos) - len(a.defaults)]]
        pairs += list(zip([p.arg for p in pos[len(pos) - len(a.defaults) :]], a.defaults))
        pairs += [(p.arg, _EMPTY if d is None else d) for p, d in zip(a.kwonlyargs, a.kw_defaults)]
        given = dict(pairs)
        try:
            return {n: given[n] if given[n] is _EMPTY else ast.literal_eval(given[n]) for n in names}
        except (ValueError, KeyError):  # (a default that is not a literal)
            pass
    sig = inspect.signature(load(ref)).parameters
    return {n: sig[n].default for n in names}


def literal(ref):
    """A module-level tuple such as ``"wrinkle_cq.wrinkle.setup:SIDES"``, read from the source
    when it is a literal (else imported)."""
    import ast

    node = _top_level(ref) if isinstance(ref, str) else None
    try:
        return ast.literal_eval(node) if node is not None else load(ref)
    except ValueError:
        return load(ref)


@dataclass(frozen=True)
class Param:
    """One job-file field / command-line option of an operator: ``kind`` is ``number``,
    ``flag`` (true/false), ``choice``, or a structured kind (``faces``, ``plane``, ``cut``)."""

    name: str
    default: Any
    required: bool
    kind: str = "number"
    choices: tuple | None = None
    even: bool = False


@dataclass(frozen=True)
class Flag:
    """How a parameter shows on the command line (``help``, ``metavar``; ``choices`` when the
    command line offers fewer than the job files)."""

    name: str
    help: str | None = None
    metavar: str | None = None
    choices: tuple | None = None


@dataclass(frozen=True)
class Operator:
    """An operator's declaration (module docstring).

    ``takes``: ``"C"`` (the function's second argument is the curve C) or ``"faces"`` (face
    indices, the job field ``faces``); ``writes``: :data:`SHAPE`, :data:`CURVE` or :data:`PATTERN`;
    ``fields``: the signature's parameters a job file may give, in the order its messages list
    them; ``required``: those required although the signature has a default; ``kinds``: the
    structured ones (``faces``, ``plane``, ``cut``, ``file``: a file the operator reads, relative to
    the job file, planned as an input; a job may give a ``file`` field named ``curve`` as its top-level
    ``curve`` key, as C is given); ``exclusive``: groups of fields of which a job gives at most one
    (or the ``"module:NAME"`` of such a tuple beside the function, which refuses them too: :attr:`exclusive_groups`);
    ``even``: integers that must be even. ``cli``: the subcommand's options in
    ``--help`` order (:class:`Flag`, or ``"<input>"``-style tokens for what every command of its
    kind has: see :func:`wrinkle_cq.apps.cli.add_operator_options`); ``extras``: the extra files
    the command line may write. ``report``, ``summary``, ``line``, ``title``: the report dict, the
    batch summary, the command's output line, the preview title; ``method``, ``method_args``,
    ``shows``, ``attach``: the ``cq.Workplane`` method (its positional parameters, what goes on the
    new Workplane's stack, the attributes it carries)."""

    name: str
    function: Any
    help: str
    takes: str
    writes: str
    fields: tuple[str, ...]
    report: Callable
    summary: Callable
    line: Callable
    required: tuple[str, ...] = ()
    choices: dict = field(default_factory=dict)
    kinds: dict = field(default_factory=dict)
    even: tuple[str, ...] = ()
    exclusive: tuple[tuple[str, ...], ...] | str = ()
    cli: tuple = ()
    extras: tuple[str, ...] = ()
    title: Callable | None = None
    warnings: bool = False  # the command line prints the report's warnings
    json: Callable | None = None  # what the command line's --json prints
    method: str | None = None
    method_args: tuple[str, ...] = ()
    method_doc: str = ""
    method_verb: str | None = None  # "no faces on the Workplane to <verb>" (default: the method's name)
    shows: Callable | None = None
    attach: Callable | None = None

    @property
    def suffix(self) -> str:
        """The output's suffix when a job's output is a folder."""
        return ".dxf" if self.writes == PATTERN else ".step"

    @property
    def takes_c(self) -> bool:
        return self.takes == "C"

    @cached_property
    def fn(self) -> Callable:
        return load(self.function)

    @cached_property
    def params(self) -> dict[str, Param]:
        """The fields as :class:`Param`, from the function's signature (:func:`defaults_of`)."""
        sig = defaults_of(self.function, self.fields)
        out = {}
        for name in self.fields:
            required = sig[name] is _EMPTY or name in self.required
            default = None if sig[name] is _EMPTY else sig[name]
            kind = self.kinds.get(name) or (
                "choice" if name in self.choices else "flag" if isinstance(default, bool) else "number"
            )
            out[name] = Param(
                name,
                default,
                required,
                kind,
                tuple(literal(self.choices[name])) if name in self.choices else None,
                name in self.even,
            )
        return out

    def files(self, params: dict) -> list:
        """The files the parameters ``params`` name (kind ``file``), as ``(path, name)`` inputs."""
        return [(params[n], n) for n, p in self.params.items() if p.kind == "file" and params.get(n) is not None]

    @cached_property
    def exclusive_groups(self) -> tuple[tuple[str, ...], ...]:
        """``exclusive`` as groups of field names (a ``"module:NAME"`` read by :func:`literal`)."""
        return tuple(map(tuple, literal(self.exclusive))) if isinstance(self.exclusive, str) else self.exclusive

    @property
    def required_fields(self) -> tuple[str, ...]:
        return tuple(n for n, p in self.params.items() if p.required)

    def problem(self, key: str, v) -> str | None:
        """What is wrong with the job-file value ``v`` of the field ``key`` (None: it is good)."""
        from ..validation import RANGES, describe_range

        p = self.params[key]
        if p.choices is not None:
            return None if v in p.choices else f"must be one of {', '.join(p.choices)}, got {v!r}"
        if p.kind in _STRUCTURED:
            return _STRUCTURED[p.kind](v)
        if p.kind == "flag":
            return None if isinstance(v, bool) else f"must be true or false, got {v!r}"
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return f"must be a number, got {v!r}"
        if not math.isfinite(v):
            return f"must be finite, got {v}"
        if key in RANGES:
            lo, hi, lo_ok, integer, _ = RANGES[key]
            if v > hi or v < lo or (v == lo and not lo_ok) or (integer and v != int(v)):
                return f"must be {describe_range(key)}, got {v}"
        if p.even and int(v) % 2:
            return f"must be even, got {v}"
        return None


def _triple(x) -> bool:
    return (
        isinstance(x, list)
        and len(x) == 3
        and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in x)
    )


def plane_problem(v) -> str | None:
    """A plane ``{ point = [x, y, z], normal = [nx, ny, nz] }`` (normal not zero), or what is wrong."""
    if (
        isinstance(v, dict)
        and set(v) == {"point", "normal"}
        and _triple(v["point"])
        and _triple(v["normal"])
        and any(v["normal"])
    ):
        return None
    return f"must be {{ point = [x, y, z], normal = [nx, ny, nz] }} (normal not zero), got {v!r}"


def _faces_problem(v) -> str | None:
    def ok(x):
        return (isinstance(x, int) and not isinstance(x, bool) and x >= 0) or (isinstance(x, str) and x.strip())

    if isinstance(v, list) and v and all(ok(x) for x in v):
        return None
    return f"must be a non-empty list of face indices or names, got {v!r}"


def _cut_problem(v) -> str | None:
    if v == "auto" or (isinstance(v, list) and v and all(isinstance(x, int) and x >= 0 for x in v)):
        return None
    return f"must be \"auto\" or a list of edge indices, got {v!r}"


def _file_problem(v) -> str | None:
    return None if isinstance(v, str) and v.strip() else f"must be the path of a file, got {v!r}"


_STRUCTURED = {"faces": _faces_problem, "plane": plane_problem, "cut": _cut_problem, "file": _file_problem}


def job_value(op: Operator, key: str, v):
    """A checked job-file value as the operator's function takes it (a plane as (point, normal))."""
    if op.params[key].kind == "plane" and v is not None:
        return (v["point"], v["normal"])
    return v


# ------------------------------------------------------------------------------ the declarations

OPERATORS: dict[str, Operator] = {}


def register(op: Operator) -> Operator:
    """Add (or replace) an operator: the CLI, the job files and the Workplane take it from here."""
    OPERATORS[op.name] = op
    return op


def _wrinkle_report(res) -> dict:
    return res.report


def _pattern_report(pat) -> dict:
    return pat.report


def _shape_on_stack(res) -> list:
    return [res.shape]


def _outline_on_stack(pat) -> list:
    import cadquery as cq

    return [
        cq.Wire.makePolygon([cq.Vector(float(x), float(y), 0.0) for x, y in loop], close=True) for loop in pat.outline
    ]


def _mean_on_stack(fm) -> list:
    import cadquery as cq

    return [cq.Wire.makePolygon([cq.Vector(float(x), float(y), 0.0) for x, y in fm.mean], close=True)]


def _faces_of(r) -> list:
    return sorted(set(int(f) for f in r.faces))


# the options both wrinkle operators take, in --help order
_WRINKLE_CLI = (
    "<input>",
    "<output:STEP file for the wrinkled shape>",
    "<C>",
    Flag(
        "taper",
        "fade the wrinkles in over this length at each open end of C (default: one wavelength at an end "
        "inside the surface)",
        "MM",
    ),
    Flag("extent", "e, geodesic distance in mm"),
    Flag("side"),
    Flag("decay"),
    Flag("tolerance", "fit tolerance, mm"),
    Flag("samples_t", "samples along each geodesic for the rebuild (default: one per mm, at least 11)", "M"),
    Flag("patch_only", "write the wrinkled patch alone"),
    "<report>",
    "<preview>",
    "<force>",
)
_WRINKLE_CHOICES = {
    "side": "wrinkle_cq.wrinkle.setup:SIDES",
    "decay": "wrinkle_cq.wrinkle.parametric:DECAYS",
    "method": "wrinkle_cq.wrinkle.setup:METHODS",
}


def _pattern_cli(output: str, image: str, *own) -> tuple:
    """The options flatten and forme share (``output``: what -o holds; ``image``: what the SVG/PNG
    show), then the operator's own."""
    return (
        "<input>",
        "<faces>",
        "<body>",
        f"<output:{output}>",
        Flag("deflection", "tessellation chord deflection, mm"),
        f"<svg:{image}>",
        f"<png:{image}>",
        "<report>",
        "<force>",
    ) + own


def _parametric_line(res, output) -> str:
    r = res.report
    return (
        f"parametric wrinkle: {r['parameters']['count']:g} waves along {r['boundary']['length']:.2f} mm, "
        f"fit {r['fit']['max_deviation']:.2e} mm (tolerance {r['fit']['tolerance']}), area "
        f"{r['area']['before']:.1f} -> {r['area']['after']:.1f} mm2, {r['timings']['total']:.2f} s -> {output}"
    )


register(
    Operator(
        "parametric",
        "wrinkle_cq.wrinkle.operators:parametric_wrinkle",
        "parametric wrinkles along an edge chain (paper section 3)",
        "C",
        SHAPE,
        (
            "amplitude",
            "extent",
            "count",
            "side",
            "decay",
            "phase",
            "tolerance",
            "samples_per_wave",
            "samples_t",
            "patch_only",
            "method",
            "curve_tolerance",
            "taper",
            "amplitude_variation",
            "spacing_variation",
            "seed",
        ),
        _wrinkle_report,
        lambda res: {
            "fit": res.report["fit"]["max_deviation"],
            "area_before": res.report["area"]["before"],
            "area_after": res.report["area"]["after"],
        },
        _parametric_line,
        choices=_WRINKLE_CHOICES,
        cli=_WRINKLE_CLI
        + (
            Flag("amplitude", "a, mm"),
            Flag("count", "n, number of wrinkles along the chain"),
            Flag("samples_per_wave", "samples along C per wavelength for the rebuild (default 16)", "K"),
            Flag("amplitude_variation", "random per-wrinkle amplitude variation, a fraction (default 0)", "F"),
            Flag("spacing_variation", "random per-wrinkle wavelength variation, a fraction (default 0)", "F"),
            Flag("seed", "seed of the random variation (default 0)"),
        ),
        extras=("preview",),
        warnings=True,
        title=lambda name, res, p: (
            f"{name}: n={p['count']:g} wrinkles, extent e={p['extent']:g} mm, "
            f"amplitude a={p['amplitude']:g} mm (red: the boundary curve C)"
        ),
        method="wrinkle",
        method_args=("amplitude", "extent", "count", "side", "decay", "tolerance", "patch_only"),
        method_doc="""Parametric wrinkles (paper section 3) along the edges selected on the stack, or along
    ``curve``.

    The solid or shell the edges belong to is taken from the Workplane's context
    (``findSolid``), or from the first parent object holding faces; the result is a new
    Workplane holding the wrinkled shape (``newObject``). ``amplitude``, ``extent`` in mm,
    ``count`` wrinkles along the chain; see :func:`wrinkle_cq.wrinkle.operators.parametric_wrinkle`.

    C may also be a curve that is not an edge of the shape (projected and imprinted, wrinkled
    on both sides): ``curve=`` a CadQuery/build123d edge or wire, a STEP/IGES/BREP file of
    curves, ``wq.Through(points)`` or ``wq.Section(point, normal)``; or edges/wires on the
    stack that are not the shape's (``.add(cq.Edge.makeSpline(...))``).

    Example::

        import cadquery as cq
        import wrinkle_cq as wq

        shape = wq.read_step("fixtures/step/shoe_upper.step")
        top = [cq.Edge(wq.edges_of(shape)[i]) for i in (3, 6, 9, 11)]  # indices as `inspect` lists
        wrinkled = cq.Workplane().add(shape).newObject(top).wrinkle(2.0, 10.0, 10)
    """,
        shows=_shape_on_stack,
        attach=lambda res: {"result": res, "report": res.report},
    )
)


def _energy_line(res, output) -> str:
    r = res.report
    amps = [p["amplitude"] for p in r["pavings"]]
    return (
        f"energy wrinkle: {len(r['strips'])} strips, total K* {sum(x['K'] for x in r['strips']):.4g}, "
        f"{len(amps)} pavings = {r['wrinkles']:g} wrinkles"
        + (f", amplitude {min(amps):.2f}..{max(amps):.2f} mm" if amps else "")
        + f"; extra material target {r['area_increase_predicted']:.1f} mm2, measured "
        f"{r['area_increase_measured']:.1f} mm2 over the pavings (whole shell "
        f"{r['area'].get('increase_measured', float('nan')):.1f} mm2, {r['parameters']['amplitude_model']} "
        f"amplitudes); {r['timings']['total']:.2f} s -> {output}"
    )


register(
    Operator(
        "energy",
        "wrinkle_cq.wrinkle.operators:energy_wrinkle",
        "surface-energy wrinkles: strips, Gauss-Bonnet, paving (paper section 4)",
        "C",
        SHAPE,
        (
            "extent",
            "beta",
            "threshold",
            "strips",
            "side",
            "sign",
            "solver",
            "kstar",
            "decay",
            "tolerance",
            "sub",
            "samples_t",
            "patch_only",
            "method",
            "curve_tolerance",
            "taper",
            "amplitude_model",
        ),
        _wrinkle_report,
        lambda res: {
            "wrinkles": res.report["wrinkles"],
            "area_before": res.report["area"]["before"],
            "area_after": res.report["area"]["after"],
            "material_target": res.report["area_increase_predicted"],
            "material_measured": res.report["area_increase_measured"],
        },
        _energy_line,
        required=("beta", "threshold"),
        even=("sub",),
        choices={
            **_WRINKLE_CHOICES,
            "sign": "wrinkle_cq.wrinkle.operators:SIGNS",
            "solver": "wrinkle_cq.wrinkle.energy:SOLVERS",
            "kstar": "wrinkle_cq.wrinkle.operators:KSTARS",
            "amplitude_model": "wrinkle_cq.wrinkle.material:MODELS",
        },
        cli=_WRINKLE_CLI
        + (
            Flag("strips", "number of strips (default 30)"),
            Flag("beta", "material coefficient: relative area increase per K*"),
            Flag("threshold", "least K* of a paving (stiffer: higher)"),
            Flag("solver"),
            Flag("sign"),
            Flag("kstar"),
            Flag(
                "amplitude_model",
                "material (default): each paving's amplitude takes up its extra material beta K* A "
                "exactly; paper: the paper's boundary-length rule",
            ),
            "<plot>",
        ),
        extras=("plot", "preview"),
        warnings=True,
        title=lambda name, res, p: (
            f"{name}: {res.report['wrinkles']:g} wrinkles ({len(res.report['pavings'])} pavings), "
            f"extent {p['extent']:g} mm"
        ),
        method="wrinkleEnergy",
        method_args=("extent", "strips", "beta", "threshold", "sign", "side"),
        method_doc="""Surface-energy wrinkles (paper section 4) along the edges selected on the stack: strips
    by geodesics, Gauss-Bonnet K*, least-material paving, one half-wave per paving; see
    :func:`wrinkle_cq.wrinkle.operators.energy_wrinkle`. Returns a new Workplane with the wrinkled shape
    (the input shape when no paving reaches the threshold). ``curve``: as in ``wrinkle``.

    Example::

        mold = wq.read_step("fixtures/step/ellipsoid_mold.step")
        rim = [cq.Edge(wq.edges_of(mold)[i]) for i in (2, 5, 8, 11)]
        wrinkled = cq.Workplane().add(mold).newObject(rim).wrinkleEnergy(15.0, 30, beta=0.05, threshold=0.1)
    """,
        shows=_shape_on_stack,
        attach=lambda res: {"result": res, "report": res.report},
    )
)


def _offset_line(oc, output) -> str:
    return (
        f"offset at {oc.distance:g} mm ({oc.side}): length {oc.length:.6f} mm, {len(oc.edges)} edge(s) "
        f"on faces {_faces_of(oc)}, max deviation from the shell {oc.max_deviation:.2e} mm -> {output}"
    )


register(
    Operator(
        "offset",
        "wrinkle_cq.wrinkle.offset:geodesic_offset_curve",
        "geodesic offset curve of an edge chain or a curve on the shell",
        "C",
        CURVE,
        ("distance", "side", "spacing", "curve_tolerance"),
        lambda oc: {
            "operator": "offset",
            "length": oc.length,
            "distance": oc.distance,
            "side": oc.side,
            "points": oc.points.tolist(),
            "faces": [int(f) for f in oc.faces],
        },
        lambda oc: {"length": oc.length},
        _offset_line,
        choices={"side": "wrinkle_cq.wrinkle.setup:SIDES"},
        cli=(
            "<input>",
            "<C:the curve to offset>",
            Flag("distance", "geodesic distance in mm"),
            Flag("side", choices=("auto", "left", "right")),
            "<output:STEP file for the offset curve>",
            "<force>",
            "<json>",
        ),
        json=lambda oc: {
            "points": oc.sample(400).tolist(),
            "length": oc.length,
            "faces": _faces_of(oc),
            "distance": oc.distance,
            "side": oc.side,
            "max_deviation": oc.max_deviation,
        },
    )
)


def _flatten_line(pat, output) -> str:
    r = pat.report
    return (
        f"flat pattern: {r['triangles']} triangles, flat {r['area']['flat']:.1f} mm2 vs 3D "
        f"{r['area']['exact']:.1f} mm2 ({100 * r['area']['flat_vs_exact']:+.3f} %), length error max "
        f"{100 * r['length_error']['max']:.2f} % mean {100 * r['length_error']['mean']:.2f} % -> {output}"
    )


register(
    Operator(
        "flatten",
        "wrinkle_cq.pattern.flatten:flatten",
        "flat cutting pattern (DXF) of a set of faces, with a distortion report",
        "faces",
        PATTERN,
        ("faces", "cut", "deflection", "angle", "iterations"),
        _pattern_report,
        lambda pat: {"flat_area": pat.report["area"]["flat"], "length_error_max": pat.report["length_error"]["max"]},
        _flatten_line,
        kinds={"faces": "faces", "cut": "cut"},
        cli=_pattern_cli(
            "DXF file for the pattern (mm)",
            "the pattern with the stretch colour map",
            Flag("cut", "'auto' or edge indices I,J to cut a set that is not a disc"),
        ),
        extras=("svg", "png"),
        method="flatten",
        method_args=("cut",),
        method_doc="""Flat cutting pattern of the faces selected on the stack (or of the whole shape on it):
    a new Workplane holding the outline as closed polyline wires in the XY plane (mm); the
    :class:`wrinkle_cq.pattern.export.Pattern` (DXF export, distortion report) is its ``pattern``
    attribute. See :func:`wrinkle_cq.pattern.flatten`.

    Example::

        wp = cq.Workplane().add(wq.read_step("fixtures/step/shoe_upper.step")).flatten(cut="auto")
        wp.pattern.dxf("upper.dxf")
    """,
        shows=_outline_on_stack,
        attach=lambda pat: {"pattern": pat},
    )
)


def _forme_line(fm, output) -> str:
    r = fm.report
    half = "; ".join(
        f"{k}: length error max {100 * r[k]['length_error']['max']:.2f} % mean "
        f"{100 * r[k]['length_error']['mean']:.2f} %, area {100 * r[k]['area']['flat_vs_exact']:+.2f} %"
        for k in ("inside", "outside")
    )
    within = max(r[k]['mean_distance']['max'] for k in ('inside', 'outside'))
    return f"forme: {half}; mean forme {r['mean']['area']:.0f} mm2, within {within:.2f} mm of each half -> {output}"


register(
    Operator(
        "forme",
        "wrinkle_cq.pattern.forme:forme",
        "the last's upper in two flat halves (inside, outside) and the mean forme (DXF)",
        "faces",
        PATTERN,
        ("faces", "centre", "curve", "curve_tolerance", "foot", "deflection"),
        _pattern_report,
        lambda fm: {k: fm.report[k]["length_error"]["max"] for k in ("inside", "outside")},
        _forme_line,
        kinds={"faces": "faces", "centre": "plane", "curve": "file"},
        choices={"foot": "wrinkle_cq.pattern.forme:FEET"},
        exclusive="wrinkle_cq.pattern.forme:EXCLUSIVE",
        cli=_pattern_cli(
            "DXF file (layers INSIDE, OUTSIDE, MEAN, CENTRE; mm)",
            "both halves with their stretch maps",
            Flag("centre", "the centre plane (default: the rule of wrinkle_cq.pattern.forme)", "PX,PY,PZ;NX,NY,NZ"),
            Flag(
                "curve",
                "the centre line as the curves in a STEP/IGES/BREP file (front and back, each "
                "from the top line to the feather line), projected and imprinted",
                "FILE",
            ),
            Flag("curve_tolerance", "largest distance (mm) of the --curve curves from the upper (default 1)", "D"),
            Flag("foot", "which half is the inside"),
        ),
        extras=("svg", "png"),
        method="forme",
        method_verb="take the forme of",
        method_doc="""The forme of the last's upper on the stack (its faces, or the selected ones): a new
    Workplane holding the mean forme's outline as a closed polyline wire in the XY plane (mm);
    the :class:`wrinkle_cq.pattern.forme.Forme` (the two halves, DXF/SVG/PNG, the report) is its
    ``forme`` attribute. See :func:`wrinkle_cq.pattern.forme.forme`.""",
        shows=_mean_on_stack,
        attach=lambda fm: {"forme": fm},
    )
)
