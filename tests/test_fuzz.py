"""Fuzzing the operators on the fixtures (hypothesis): every run returns a valid, sewn result
whose displacement never exceeds the amplitude, or raises a WrinkleError -- never another
exception. A spoiled parameter (NaN, infinite, zero, negative) must be refused as a
ParameterError naming it; a valid set may be refused only for a geometric reason (a
GeometryError) or a parameter combination the docs name, and each case is wrinkled with a
plain valid set (:func:`test_every_fuzz_case_wrinkles_with_a_valid_set`), so a fuzz run that
refused everything would fail. `pytest tests/test_fuzz.py --hypothesis-profile=long` runs 1,000
examples."""

from __future__ import annotations

import math

import numpy as np
from conftest import fixture_path
from hypothesis import event, given
from hypothesis import strategies as st
from OCP.BRep import BRep_Tool
from OCP.BRepCheck import BRepCheck_Analyzer

import wrinkle_cq as wq
from wrinkle_cq.wrinkle.splice import _free_length

CASES = [
    ("sphere_cap", [1], "auto"),
    ("cylinder", [2], "auto"),
    ("ellipsoid_mold", [2, 5, 8, 11], "auto"),
    ("shoe_upper", [3, 6, 9, 11], "auto"),
    ("patchwork", [3, 4, 9, 8], "both"),
    ("sphere_cap", [1], "left"),
]
SHAPES: dict = {}


def _shape(name):
    if name not in SHAPES:
        SHAPES[name] = wq.read_step(fixture_path(name))
    return SHAPES[name]


BAD_VALUES = [math.nan, math.inf, -math.inf, 0.0, -1.0]
ZERO_ALLOWED = {"threshold"}  # (a threshold of 0: every strip may pave)
# refusals of a valid set of numbers for their combination (messages of wrinkle/operators.py and wrinkle/checks.py)
COMBINATION = ("must be an integer on a closed", "samples would be", "exceeds the smallest radius")
VALID = {
    "sphere_cap": (1.0, 5.0, 4),
    "cylinder": (1.0, 5.0, 4),
    "ellipsoid_mold": (1.0, 5.0, 8),
    "shoe_upper": (2.0, 10.0, 10),
    "patchwork": (1.0, 8.0, 6),
}


def _refusal(exc, which) -> str:
    """What a refusal says, checked: a spoiled parameter is a ParameterError naming it; with every
    parameter valid, a GeometryError or a named combination."""
    msg = str(exc)
    assert "\n" not in msg
    if which is not None:
        assert isinstance(exc, wq.ParameterError) and which in msg, f"{which}: {type(exc).__name__}: {msg}"
        return "spoiled parameter refused"
    assert isinstance(exc, wq.GeometryError) or (
        isinstance(exc, wq.ParameterError) and any(k in msg for k in COMBINATION)
    ), msg
    return f"refused: {type(exc).__name__}"


def spoil(params: dict, which, value):
    """Replace one parameter by a value the operator must refuse (``which`` None: keep all)."""
    if which is not None:
        params[which] = value
    return params


def _max_displacement(result, src) -> float:
    """Largest distance from points of the patch faces (a 9 x 9 grid on each) to the input shell."""
    sh = wq.Shell(src)
    pts = []
    for f in result.patch.Faces():
        s = BRep_Tool.Surface_s(f.wrapped)
        u0, u1, v0, v1 = s.Bounds()
        for u in np.linspace(u0, u1, 9):
            for v in np.linspace(v0, v1, 9):
                p = s.Value(float(u), float(v))
                pts.append((p.X(), p.Y(), p.Z()))
    pts = np.array(pts)
    best = np.full(len(pts), np.inf)
    for fi in range(sh.n_faces):
        pr = sh.surface(fi).project(pts)
        best = np.minimum(best, np.where(pr.inside, pr.distance, np.inf))
    return float(np.max(best[np.isfinite(best)]))


def _check(result, src, amplitude, tolerance=0.01):
    assert BRepCheck_Analyzer(result.shape.wrapped).IsValid()
    grown = _free_length(wq.Shell(result.shape)) - _free_length(wq.Shell(src))
    assert grown <= 0.5 * result.report["boundary"]["length"] + 0.1  # sewn: no tear
    assert _max_displacement(result, src) <= amplitude + 2 * tolerance


@given(
    case=st.sampled_from(CASES),
    amplitude=st.floats(0.05, 4.0),
    extent=st.floats(1.0, 60.0),
    count=st.one_of(st.integers(1, 30), st.floats(0.5, 30.0)),
    decay=st.sampled_from(["linear", "smooth"]),
    which=st.sampled_from([None, None, None, "amplitude", "extent", "count"]),
    bad=st.sampled_from(BAD_VALUES),
)
def test_parametric_fuzz(case, amplitude, extent, count, decay, which, bad):
    name, edges, side = case
    src = _shape(name)
    p = spoil({"amplitude": amplitude, "extent": extent, "count": count}, which, bad)
    try:
        r = wq.parametric_wrinkle(src, edges, p["amplitude"], p["extent"], p["count"], side=side, decay=decay)
    except wq.WrinkleError as exc:
        event(_refusal(exc, which))
        return
    assert which is None, f"{which} = {bad} was not refused"
    event("wrinkled")
    _check(r, src, p["amplitude"])


@given(
    case=st.sampled_from(CASES),
    extent=st.floats(2.0, 40.0),
    strips=st.integers(1, 40),
    beta=st.floats(0.005, 0.1),
    threshold=st.floats(0.0, 0.6),
    sign=st.sampled_from(["alternate", "outward", "inward"]),
    which=st.sampled_from([None, None, None, "extent", "strips", "beta", "threshold"]),
    bad=st.sampled_from(BAD_VALUES),
)
def test_energy_fuzz(case, extent, strips, beta, threshold, sign, which, bad):
    name, edges, side = case
    src = _shape(name)
    if which in ZERO_ALLOWED and bad == 0.0:
        which = None  # a valid value after all
    p = spoil({"extent": extent, "strips": strips, "beta": beta, "threshold": threshold}, which, bad)
    try:
        r = wq.energy_wrinkle(src, edges, p["extent"], p["strips"], p["beta"], p["threshold"], side=side, sign=sign)
    except wq.WrinkleError as exc:
        event(_refusal(exc, which))
        return
    assert which is None, f"{which} = {bad} was not refused"
    event("wrinkled" if r.patch is not None else "drapes (no paving)")
    if r.patch is None:  # no paving reached the threshold: the input comes back
        assert r.report["wrinkles"] == 0
        return
    _check(r, src, max(pv["amplitude"] for pv in r.report["pavings"]))


def test_every_fuzz_case_wrinkles_with_a_valid_set():
    """Each fuzzed case with plain valid parameters is wrinkled (both operators), so the fuzz
    tests' refusals are not all there is."""
    for name, edges, side in CASES:
        src = _shape(name)
        a, e, n = VALID[name]
        r = wq.parametric_wrinkle(src, edges, a, e, n, side=side)
        _check(r, src, a)
        r = wq.energy_wrinkle(src, edges, 8.0, 12, 0.05, 0.05, side=side)
        if r.patch is not None:
            _check(r, src, max(pv["amplitude"] for pv in r.report["pavings"]))
        else:
            assert r.report["wrinkles"] == 0 and r.report["warnings"]
