"""Pavings and half-wave amplitudes (paper §4) against exhaustive search, MILP and quadrature."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import quad

import wrinkle_cq as wq
from wrinkle_cq.wrinkle.energy import half_wave_length, pave, segment_cost, sine_amplitude


def _instance(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 0.1, n), rng.uniform(2, 6, n), rng.uniform(1, 5, n)


def _exhaustive(K, LG, LO, beta, thr):
    n, best = len(K), None
    for cuts in itertools.product([0, 1], repeat=n - 1):
        b = [0] + [k + 1 for k, c in enumerate(cuts) if c] + [n]
        segs = [(b[i], b[i + 1] - 1) for i in range(len(b) - 1)]
        if all(K[i : j + 1].sum() >= thr for i, j in segs):
            c = sum(segment_cost(K, LG, LO, beta, i, j) for i, j in segs)
            if best is None or c < best[0]:
                best = (c, segs)
    return best


@pytest.mark.quick
@pytest.mark.parametrize("n", [1, 2, 5, 9, 14])
def test_dp_equals_exhaustive_search(n):
    for seed in range(4):
        K, LG, LO = _instance(n, seed)
        thr = 0.12
        ex = _exhaustive(K, LG, LO, 0.5, thr)
        p = pave(K, LG, LO, 0.5, thr)
        if ex is None:
            assert not p.feasible and p.segments == []
        else:
            assert p.feasible and p.cost == pytest.approx(ex[0], rel=1e-12)


def test_dp_and_milp_agree_and_anneal_never_beats_dp():
    for n in (10, 25, 40):
        for seed in range(3):
            K, LG, LO = _instance(n, 100 + seed)
            dp = pave(K, LG, LO, 0.3, 0.15)
            mi = pave(K, LG, LO, 0.3, 0.15, solver="milp")
            an = pave(K, LG, LO, 0.3, 0.15, solver="anneal")
            assert mi.cost == pytest.approx(dp.cost, rel=1e-9)
            assert not an.feasible or an.cost >= dp.cost * (1 - 1e-12)
            # a partition: contiguous, covering every strip once, each meeting the threshold
            assert dp.segments[0][0] == 0 and dp.segments[-1][1] == n - 1
            assert all(b[0] == a[1] + 1 for a, b in zip(dp.segments, dp.segments[1:]))
            assert all(K[i : j + 1].sum() >= 0.15 - 1e-12 for i, j in dp.segments)


@pytest.mark.quick
def test_threshold_monotone_and_infeasible_is_an_answer():
    K, LG, LO = _instance(30, 7)
    counts = [len(pave(K, LG, LO, 0.5, t).segments) for t in np.linspace(0.0, K.sum(), 25)]
    assert all(a >= b for a, b in zip(counts, counts[1:]))
    p = pave(K, LG, LO, 0.5, K.sum() * 1.01)
    assert not p.feasible and p.segments == [] and p.cost == 0.0  # zero wrinkles: drapes smoothly


def test_pave_bad_input():
    K, LG, LO = _instance(5, 0)
    for kw in ({"beta": 0}, {"beta": -1}, {"threshold": -0.1}, {"beta": float("nan")}):
        args = {"beta": 0.5, "threshold": 0.1, **kw}
        with pytest.raises(wq.ParameterError):
            pave(K, LG, LO, args["beta"], args["threshold"])
    with pytest.raises(wq.ParameterError):
        pave(K, LG, LO[:3], 0.5, 0.1)
    with pytest.raises(wq.ParameterError):
        pave(np.r_[K[:4], np.inf], LG, LO, 0.5, 0.1)
    with pytest.raises(wq.ParameterError, match="solver"):
        pave(K, LG, LO, 0.5, 0.1, solver="magic")


def _arc_excess_quad(L, a):
    """S - L by quadrature, written without cancellation: sqrt(1+x^2) - 1 = x^2 / (sqrt(1+x^2) + 1)."""
    k = np.pi * a / L
    f = lambda s: (k * np.cos(np.pi * s / L)) ** 2 / (np.sqrt(1 + (k * np.cos(np.pi * s / L)) ** 2) + 1)  # noqa: E731
    return quad(f, 0.0, L, epsabs=0.0, epsrel=2e-14, limit=200)[0]


@pytest.mark.parametrize("ratio", [1e-4, 1e-3, 1e-2, 0.1, 0.5, 1.0, 3.0, 10.0])
def test_sine_amplitude_inverts_the_arc_length(ratio):
    from scipy.optimize import brentq

    L = 37.0
    a = ratio * L
    S = L + _arc_excess_quad(L, a)
    # the truth for the S actually given (rounded to a double): invert the quadrature itself
    excess = S - L  # exact in floating point
    a_ref = brentq(lambda x: _arc_excess_quad(L, x) - excess, 0.5 * a, 2.0 * a, xtol=1e-16 * a, rtol=1e-15)
    assert sine_amplitude(L, S) == pytest.approx(a_ref, rel=1e-10)
    assert half_wave_length(L, a) == pytest.approx(S, rel=1e-13)


def test_sine_amplitude_edges():
    assert sine_amplitude(10.0, 10.0) == 0.0
    with pytest.raises(wq.ParameterError):
        sine_amplitude(10.0, 9.0)
    with pytest.raises(wq.ParameterError):
        sine_amplitude(0.0, 1.0)
