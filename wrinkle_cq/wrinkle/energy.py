"""Surface-energy wrinkles (paper §4): pavings of strips and the amplitude of a sine half-wave.

Pure numpy/scipy; the strips' curvature integrals come from the geodesic fan (a later layer).

Paving (§4.2)
-------------
Strips 0..n-1 carry ``K*_k`` (integral of Gaussian curvature), ``LG_k`` (length on C) and
``LO_k`` (length on the offset curve). A paving merges contiguous strips i..j; its cost is

    F_ij = beta * K*_ij * (LG_ij + LO_ij),   K*_ij = sum_{k=i..j} K*_k  (likewise LG, LO),

and it must satisfy ``K*_ij >= threshold``. :func:`pave` partitions all strips into pavings of
least total cost. ``solver="dp"`` is an exact dynamic programme over prefix sums,
``best[j] = min_i best[i-1] + F_ij`` (O(n^2), provably optimal); ``"milp"`` solves the paper's
0/1 programme (as an exact cover: every strip in exactly one paving) with HiGHS through
``scipy.optimize.milp``; ``"anneal"`` is simulated annealing as the paper used, for comparison.

Amplitude (§4.1)
----------------
A paving of length L stretched to S by its wrinkle holds one half-wave ``a sin(pi s / L)``:

    S = int_0^L sqrt(1 + (a pi / L)^2 cos^2(pi s / L)) ds = (2 L / pi) E(-k^2),   k = pi a / L,

with E the complete elliptic integral of the second kind in the parameter convention of
``scipy.special.ellipe``. :func:`sine_amplitude` inverts it for a.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe

from ..errors import ParameterError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

SOLVERS = ("dp", "milp", "anneal")


@dataclass
class Paving:
    """A partition of the strips: ``segments`` inclusive (first, last) strip indices in order
    (the paper's x_ij = 1), ``cost`` the total F, ``feasible`` False when no paving meets the
    threshold (then no segments: the region drapes without wrinkles)."""

    segments: list[tuple[int, int]] = field(default_factory=list)
    cost: float = 0.0
    feasible: bool = True
    solver: str = "dp"


def _inputs(K, LG, LO, beta, threshold):
    K, LG, LO = (np.asarray(x, dtype=float).ravel() for x in (K, LG, LO))
    if not (len(K) == len(LG) == len(LO)) or len(K) == 0:
        raise ParameterError("K, LG and LO must be non-empty arrays of the same length")
    for name, arr in (("K", K), ("LG", LG), ("LO", LO)):
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name} has non-finite values")
    if np.any(LG < 0) or np.any(LO < 0):
        raise ParameterError("strip lengths LG and LO must be >= 0")
    if not np.isfinite(beta) or beta <= 0:
        raise ParameterError(f"beta must be a finite number > 0, got {beta}")
    if not np.isfinite(threshold) or threshold < 0:
        raise ParameterError(f"threshold must be a finite number >= 0, got {threshold}")
    return K, LG, LO


def segment_cost(K, LG, LO, beta, i, j) -> float:
    """F_ij of strips i..j (inclusive)."""
    return float(beta * np.sum(K[i : j + 1]) * (np.sum(LG[i : j + 1]) + np.sum(LO[i : j + 1])))


def pave(
    K: ArrayLike, LG: ArrayLike, LO: ArrayLike, beta: float, threshold: float, solver: str = "dp", *, seed: int = 0
) -> Paving:
    """Least-cost partition of the strips into pavings (see the module docstring)."""
    K, LG, LO = _inputs(K, LG, LO, float(beta), float(threshold))
    if solver not in SOLVERS:
        raise ParameterError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    tol = 1e-12 * max(1.0, float(np.abs(K).sum()))
    if K.sum() < threshold - tol:
        return Paving([], 0.0, False, solver)
    if solver == "dp":
        return _pave_dp(K, LG, LO, float(beta), float(threshold), tol)
    if solver == "milp":
        return _pave_milp(K, LG, LO, float(beta), float(threshold), tol)
    return _pave_anneal(K, LG, LO, float(beta), float(threshold), tol, seed)


def _pave_dp(K, LG, LO, beta, thr, tol) -> Paving:
    n = len(K)
    PK = np.concatenate([[0.0], np.cumsum(K)])
    PL = np.concatenate([[0.0], np.cumsum(LG + LO)])
    best = np.full(n + 1, np.inf)  # best[j]: strips 0..j-1 paved
    best[0] = 0.0
    arg = np.zeros(n + 1, dtype=np.int64)
    for j in range(1, n + 1):
        kij = PK[j] - PK[:j]  # segments i..j-1 for i = 0..j-1
        cost = best[:j] + beta * kij * (PL[j] - PL[:j])
        cost[kij < thr - tol] = np.inf
        i = int(np.argmin(cost))
        best[j], arg[j] = cost[i], i
    if not np.isfinite(best[n]):
        return Paving([], 0.0, False, "dp")
    segs, j = [], n
    while j > 0:
        i = int(arg[j])
        segs.append((i, j - 1))
        j = i
    return Paving(segs[::-1], float(best[n]), True, "dp")


def _pave_milp(K, LG, LO, beta, thr, tol) -> Paving:
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import lil_matrix

    n = len(K)
    PK = np.concatenate([[0.0], np.cumsum(K)])
    PL = np.concatenate([[0.0], np.cumsum(LG + LO)])
    pairs = [(i, j) for i in range(n) for j in range(i, n) if PK[j + 1] - PK[i] >= thr - tol]
    c = np.array([beta * (PK[j + 1] - PK[i]) * (PL[j + 1] - PL[i]) for i, j in pairs])
    A = lil_matrix((n, len(pairs)))
    for col, (i, j) in enumerate(pairs):
        A[i : j + 1, col] = 1.0  # strip k lies in paving (i, j)
    res = milp(
        c,
        constraints=LinearConstraint(A.tocsr(), 1.0, 1.0),
        integrality=np.ones(len(pairs)),
        bounds=Bounds(0, 1),
        options={"presolve": True},
    )
    if res.status != 0 or res.x is None:
        return Paving([], 0.0, False, "milp")
    segs = sorted(p for p, x in zip(pairs, res.x) if x > 0.5)
    return Paving(segs, float(sum(beta * (PK[j + 1] - PK[i]) * (PL[j + 1] - PL[i]) for i, j in segs)), True, "milp")


def _pave_anneal(K, LG, LO, beta, thr, tol, seed, sweeps: int = 400) -> Paving:
    """Simulated annealing over the cut positions (a cut after strip k: flip one at a time)."""
    n = len(K)
    rng = np.random.default_rng(seed)
    PK = np.concatenate([[0.0], np.cumsum(K)])
    PL = np.concatenate([[0.0], np.cumsum(LG + LO)])
    penalty = 10.0 * beta * (abs(PK[-1]) + 1.0) * (PL[-1] + 1.0) + 1.0

    def cost_of(cuts):
        b = np.concatenate([[0], np.flatnonzero(cuts) + 1, [n]])
        k = PK[b[1:]] - PK[b[:-1]]
        ln = PL[b[1:]] - PL[b[:-1]]
        return float(np.sum(beta * k * ln) + penalty * np.count_nonzero(k < thr - tol))

    cuts = np.zeros(max(n - 1, 0), dtype=bool)
    cur = cost_of(cuts)
    best, best_cuts = cur, cuts.copy()
    if n > 1:
        T0 = max(abs(cur), 1e-12)
        steps = sweeps * (n - 1)
        for it in range(steps):
            T = T0 * (1e-6 ** (it / steps))
            k = rng.integers(n - 1)
            cuts[k] = ~cuts[k]
            new = cost_of(cuts)
            if new <= cur or rng.random() < np.exp(-(new - cur) / T):
                cur = new
                if cur < best:
                    best, best_cuts = cur, cuts.copy()
            else:
                cuts[k] = ~cuts[k]
    b = np.concatenate([[0], np.flatnonzero(best_cuts) + 1, [n]])
    segs = [(int(b[i]), int(b[i + 1] - 1)) for i in range(len(b) - 1)]
    feasible = all(PK[j + 1] - PK[i] >= thr - tol for i, j in segs)
    return Paving(segs if feasible else [], best if feasible else 0.0, feasible, "anneal")


def _excess(k: np.ndarray) -> np.ndarray:
    """(2/pi) E(-k^2) - 1: the relative stretch of a half-wave, without cancellation for small k."""
    k = np.asarray(k, dtype=float)
    m = k * k
    series = m / 4 - 3 * m**2 / 64 + 5 * m**3 / 256 - 175 * m**4 / 16384 + 441 * m**5 / 65536
    return np.where(m < 1e-3, series, (2.0 / np.pi) * ellipe(-m) - 1.0)


def half_wave_length(length: float, amplitude: float) -> float:
    """Arc length S of ``a sin(pi s / L)`` over [0, L] (mm): ``(2L/pi) E(-(pi a / L)^2)``."""
    return float(length * (1.0 + _excess(np.pi * amplitude / length)))


def sine_amplitude(length: float, stretched_length: float) -> float:
    """Amplitude a (mm) of the half-wave ``a sin(pi s / L)`` whose arc length over [0, L] is
    ``stretched_length`` (S >= L). Exact inverse of :func:`half_wave_length` to ~1e-12
    relative, also for tiny stretches (the series of E near 0 avoids the cancellation of S - L).
    """
    L, S = float(length), float(stretched_length)
    if not np.isfinite(L) or L <= 0:
        raise ParameterError(f"length must be a finite number > 0, got {length}")
    if not np.isfinite(S) or S < L:
        raise ParameterError(f"the stretched length must be >= the length ({L}), got {stretched_length}")
    r = (S - L) / L  # S - L is exact for S near L (Sterbenz): no cancellation here
    if r == 0.0:
        return 0.0
    hi = max(np.pi * S / (2 * L), 2.0 * np.sqrt(r)) * 1.01  # E(-k^2) >= k: k <= pi S / (2 L)
    k = brentq(lambda x: float(_excess(x)) - r, 0.0, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    return k * L / np.pi
