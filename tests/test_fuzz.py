"""Fuzzing the operators on the fixtures (hypothesis): every run returns a valid, sewn result
whose displacement never exceeds the amplitude, or raises a WrinkleError -- never another
exception. `pytest tests/test_fuzz.py --hypothesis-profile=long` runs 1,000 examples."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import event, given, strategies as st
from OCP.BRep import BRep_Tool
from OCP.BRepCheck import BRepCheck_Analyzer

import wrinkle_cq as wq
from wrinkle_cq.splice import _free_length

from conftest import fixture_path

CASES = [("sphere_cap", [1], "auto"), ("cylinder", [2], "auto"), ("ellipsoid_mold", [2, 5, 8, 11], "auto"),
         ("shoe_upper", [3, 6, 9, 11], "auto"), ("patchwork", [3, 4, 9, 8], "both"), ("sphere_cap", [1], "left")]
SHAPES: dict = {}


def _shape(name):
    if name not in SHAPES:
        SHAPES[name] = wq.read_step(fixture_path(name))
    return SHAPES[name]


BAD_VALUES = [math.nan, math.inf, -math.inf, 0.0, -1.0]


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


@given(case=st.sampled_from(CASES), amplitude=st.floats(0.05, 4.0), extent=st.floats(1.0, 60.0),
       count=st.one_of(st.integers(1, 30), st.floats(0.5, 30.0)), decay=st.sampled_from(["linear", "smooth"]),
       which=st.sampled_from([None, None, None, "amplitude", "extent", "count"]), bad=st.sampled_from(BAD_VALUES))
def test_parametric_fuzz(case, amplitude, extent, count, decay, which, bad):
    name, edges, side = case
    src = _shape(name)
    p = spoil({"amplitude": amplitude, "extent": extent, "count": count}, which, bad)
    try:
        r = wq.parametric_wrinkle(src, edges, p["amplitude"], p["extent"], p["count"], side=side, decay=decay)
    except wq.WrinkleError as exc:
        event(f"refused: {type(exc).__name__}")
        return
    event("wrinkled")
    _check(r, src, p["amplitude"])


@given(case=st.sampled_from(CASES), extent=st.floats(2.0, 40.0), strips=st.integers(1, 40), beta=st.floats(0.005, 0.1),
       threshold=st.floats(0.0, 0.6), sign=st.sampled_from(["alternate", "outward", "inward"]),
       which=st.sampled_from([None, None, None, "extent", "strips", "beta", "threshold"]),
       bad=st.sampled_from(BAD_VALUES))
def test_energy_fuzz(case, extent, strips, beta, threshold, sign, which, bad):
    name, edges, side = case
    src = _shape(name)
    p = spoil({"extent": extent, "strips": strips, "beta": beta, "threshold": threshold}, which, bad)
    try:
        r = wq.energy_wrinkle(src, edges, p["extent"], p["strips"], p["beta"], p["threshold"], side=side, sign=sign)
    except wq.WrinkleError as exc:
        event(f"refused: {type(exc).__name__}")
        return
    event("wrinkled" if r.patch is not None else "drapes (no paving)")
    if r.patch is None:  # no paving reached the threshold: the input comes back
        assert r.report["wrinkles"] == 0
        return
    _check(r, src, max(pv["amplitude"] for pv in r.report["pavings"]))
