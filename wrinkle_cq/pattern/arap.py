"""Weighted as-rigid-as-possible flattening, and the reweighting that spreads its largest error.

:func:`weighted_arap` is the local-global ARAP of Liu et al. 2008 (per-triangle energy
``sum_t w_t A_t |J_t - R_t|_F^2``, J_t the 2x2 Jacobian of the flat map in the triangle's own
frame, R_t its nearest rotation) with a weight per triangle; with all weights 1 it is the
energy libigl's ``arap_solve`` minimises (``tests/test_forme.py`` holds the two against each
other). Global step: the sparse normal equations ``G^T W G U = G^T W R``, one vertex pinned,
factorised once per weight set (``scipy.sparse.linalg.splu``).

:func:`spread_distortion` lowers the two figures the report gives, the area-weighted mean
and the largest of the per-triangle length error ``max_i |sigma_i - 1|``, by iteratively
reweighted steps from the converged unweighted map:

1. the mean: weights ``max(e, E_FLOOR)^(LP - 2)`` (an L_p norm, p < 2, of the error instead of
   ARAP's squares: the error is let gather where it must instead of being smeared everywhere),
   and a local step that leaves each triangle's smaller singular-value deviation free up to
   ``GAMMA`` times its larger one (its residual is then close to the larger deviation, the
   length error measured, rather than the Frobenius norm of both);
2. the largest: after ``MEAN_ROUNDS`` rounds, the triangles near the largest error get weight
   ``ALPHA (e / e_max)^P`` more, round after round (an L_p approximation of min-max).

Of the rounds' maps whose mean is at most ``budget`` (default: the given map's mean), the one
with the least mean among those whose largest error is within the tolerance ``MAX_TARGET`` (a
pattern maker's: the largest stretch a leather upper takes up when lasted) and within
``MAX_GAIN`` times the given map's largest is kept (both figures lower than the given map's);
if none is,
the one with the least largest error among those whose mean is at most ``1 + MEAN_SLACK`` times
the least mean reached. Units: mm, the map in the xy
plane.
"""

from __future__ import annotations

import numpy as np

from .export import triangle_stretch
from .svd2 import signed_svd

ALPHA = 2.0  # weight added per round to a triangle at the largest length error
P = 16  # sharpness: a triangle at 90 % of the largest error gets 0.9**16 = 0.19 of that
LP = 1.1  # the L_p norm of the length error the weights aim at (2: ARAP's)
E_FLOOR = 0.003  # length errors below this weigh as this in the L_p weights
GAMMA = 0.9  # a triangle's smaller singular-value deviation is free up to GAMMA x its larger one
MEAN_ROUNDS = 10  # rounds on the mean alone before the largest error is reweighted
ROUNDS = 45  # reweighting rounds in all
MAX_TARGET = 0.11  # the largest length error aimed at ...
MAX_GAIN = 0.94  # ... or this times the given map's, when lower
MEAN_SLACK = 0.02  # the kept map's mean is at most (1 + MEAN_SLACK) x the least mean reached
ARAP_STEPS = 100  # local-global steps of the first (unweighted) solve
STEP_ITERATIONS = 15  # local-global steps after each reweighting


def gradient_operator(P3: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per triangle the 2x3 matrix D_t with ``grad f = D_t f[T_t]`` for a function linear on
    the triangle (in its own orthonormal 2D frame), and the triangles' areas (mm²)."""
    p0, p1, p2 = P3[T[:, 0]], P3[T[:, 1]], P3[T[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    l1 = np.linalg.norm(e1, axis=1)
    x = e1 / l1[:, None]
    n = np.cross(e1, e2)
    area = 0.5 * np.linalg.norm(n, axis=1)
    y = np.cross(n / (2.0 * area)[:, None], x)
    E = np.zeros((len(T), 2, 2))  # rows: the two edge vectors in the triangle's frame
    E[:, 0, 0] = l1
    E[:, 1, 0] = np.sum(e2 * x, axis=1)
    E[:, 1, 1] = np.sum(e2 * y, axis=1)
    Einv = np.linalg.inv(E)
    D = np.empty((len(T), 2, 3))
    D[:, :, 1], D[:, :, 2] = Einv[:, :, 0], Einv[:, :, 1]
    D[:, :, 0] = -(Einv[:, :, 0] + Einv[:, :, 1])
    return D, area


def weighted_arap(
    P3: np.ndarray,
    T: np.ndarray,
    U0: np.ndarray,
    weights: np.ndarray | None = None,
    iterations: int = ARAP_STEPS,
    pin: int = 0,
    gamma: float = 0.0,
) -> np.ndarray:
    """The flat map (n, 2) minimising ``sum_t w_t A_t |J_t - R_t|^2`` from ``U0`` by
    ``iterations`` local-global steps, vertex ``pin`` held where ``U0`` has it. ``gamma`` > 0:
    the local target is ``R_t`` times J_t's singular values clipped to ``1 +- gamma m_t`` (m_t
    their larger deviation from 1), not the rotation alone (module docstring)."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    m, n = len(T), len(P3)
    D, area = gradient_operator(P3, T)
    w = np.ones(m) if weights is None else np.asarray(weights, dtype=float)
    G = sp.csr_matrix(
        (D.reshape(-1), (np.repeat(np.arange(2 * m), 3), np.repeat(T[:, None, :], 2, axis=1).reshape(-1))),
        shape=(2 * m, n),
    )
    W = sp.diags(np.repeat(w * area, 2))
    L = (G.T @ W @ G).tocsc()
    keep = np.setdiff1d(np.arange(n), [pin])
    lu = splu(L[keep][:, keep].tocsc())
    U = np.array(U0, dtype=float, copy=True)
    fixed = L[:, [pin]] @ U[[pin]]
    for _ in range(int(iterations)):
        J = np.einsum("tij,tjk->tik", D, U[T])  # (grad x, grad y) as columns
        Us, sv, Vt = signed_svd(J)  # rotations; sv[:, 1] < 0 where the triangle is turned over
        if gamma > 0.0:
            m_t = gamma * np.max(np.abs(sv - 1.0), axis=1, keepdims=True)
            R = Us @ ((1.0 + np.clip(sv - 1.0, -m_t, m_t))[:, :, None] * Vt)
        else:
            R = Us @ Vt
        rhs = np.asarray(G.T @ (W @ R.reshape(2 * m, 2)) - fixed)
        U[keep] = lu.solve(rhs[keep])
    return U


def length_errors(P3: np.ndarray, U: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Per triangle ``max |sigma - 1|`` and its largest and area-weighted mean values."""
    le = np.max(np.abs(triangle_stretch(P3, U, T) - 1.0), axis=1)
    area = 0.5 * np.linalg.norm(np.cross(P3[T[:, 1]] - P3[T[:, 0]], P3[T[:, 2]] - P3[T[:, 0]]), axis=1)
    return le, float(le.max()), float(np.sum(le * area) / area.sum())


def spread_distortion(
    P3: np.ndarray, T: np.ndarray, U0: np.ndarray, budget: float | None = None, stop=None
) -> tuple[np.ndarray, dict]:
    """The flat map with the least largest length error whose mean stays within ``budget``
    (default: ``U0``'s mean), chosen among the rounds' maps as the module docstring says. ``stop()``, when given, is called between rounds (a
    signal check). Returns ``(U, {steps, max, mean, least_mean, start_max, start_mean})``."""  # noqa: E501
    _, mx0, mean0 = length_errors(P3, U0, T)
    budget = mean0 if budget is None else float(budget)
    U = weighted_arap(P3, T, U0)
    le, mx, mn = length_errors(P3, U, T)
    maps = [(mx, mn, U, 0)]
    lam = np.zeros(len(T))
    for step in range(1, ROUNDS + 1):
        if stop is not None:
            stop()
        base = np.maximum(le, E_FLOOR) ** (LP - 2.0)
        if step > MEAN_ROUNDS:
            lam = lam + ALPHA * (le / le.max()) ** P
        U = weighted_arap(P3, T, U, base / np.median(base) * (1.0 + lam), STEP_ITERATIONS, gamma=GAMMA)
        le, mx, mn = length_errors(P3, U, T)
        maps.append((mx, mn, U, step))
    least = min(m[1] for m in maps)
    within = [m for m in maps if m[1] <= budget and m[0] <= min(MAX_TARGET, MAX_GAIN * mx0)]
    ok = [m for m in maps if m[1] <= min(budget, (1.0 + MEAN_SLACK) * least)]
    if within:
        best = min(within, key=lambda m: m[1])
    else:
        best = min(ok, key=lambda m: m[0]) if ok else (mx0, mean0, np.array(U0, dtype=float), 0)
    return best[2], {
        "steps": best[3],
        "max": best[0],
        "mean": best[1],
        "least_mean": least,
        "start_max": mx0,
        "start_mean": mean0,
    }


__all__ = ["gradient_operator", "length_errors", "spread_distortion", "weighted_arap"]
