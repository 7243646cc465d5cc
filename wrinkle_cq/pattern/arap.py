"""Weighted as-rigid-as-possible flattening, and the reweighting that spreads its largest error.

:func:`weighted_arap` is the local-global ARAP of Liu et al. 2008 (per-triangle energy
``sum_t w_t A_t |J_t - R_t|_F^2``, J_t the 2x2 Jacobian of the flat map in the triangle's own
frame, R_t its nearest rotation) with a weight per triangle; with all weights 1 it is the
energy libigl's ``arap_solve`` minimises (``tests/test_forme.py`` holds the two against each
other). Global step: the sparse normal equations ``G^T W G U = G^T W R``, one vertex pinned,
factorised once per weight set (``scipy.sparse.linalg.splu``).

:func:`spread_distortion` is iteratively reweighted ARAP towards the least largest length error
(an L_p approximation of min-max): starting from the converged map, the triangles whose length
error is near the largest get weight ``ALPHA (e / e_max)^P`` added, step after step, as long as
the area-weighted mean length error stays within ``budget`` (default: the given map's mean, so
that the result is no worse on average than the map it starts from); the map with the least
largest error is kept. (Holding the mean to the converged unweighted ARAP's instead leaves no
room: the first reweighting step already raises it.) Units: mm, the map in the xy
plane.
"""

from __future__ import annotations

import numpy as np

from .export import triangle_stretch

ALPHA = 1.0  # weight added per step to a triangle at the largest length error
P = 16  # sharpness: a triangle at 90 % of the largest error gets 0.9**16 = 0.19 of that
STEPS = 12  # reweighting steps at most
ARAP_STEPS = 100  # local-global steps of the first (unweighted) solve
STEP_ITERATIONS = 20  # local-global steps after each reweighting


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


def weighted_arap(P3: np.ndarray, T: np.ndarray, U0: np.ndarray, weights: np.ndarray | None = None,
                  iterations: int = ARAP_STEPS, pin: int = 0) -> np.ndarray:
    """The flat map (n, 2) minimising ``sum_t w_t A_t |J_t - R_t|^2`` from ``U0`` by
    ``iterations`` local-global steps, vertex ``pin`` held where ``U0`` has it."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    m, n = len(T), len(P3)
    D, area = gradient_operator(P3, T)
    w = np.ones(m) if weights is None else np.asarray(weights, dtype=float)
    G = sp.csr_matrix((D.reshape(-1), (np.repeat(np.arange(2 * m), 3), np.repeat(T[:, None, :], 2, axis=1).reshape(-1))),
                      shape=(2 * m, n))
    W = sp.diags(np.repeat(w * area, 2))
    L = (G.T @ W @ G).tocsc()
    keep = np.setdiff1d(np.arange(n), [pin])
    lu = splu(L[keep][:, keep].tocsc())
    U = np.array(U0, dtype=float, copy=True)
    fixed = L[:, [pin]] @ U[[pin]]
    for _ in range(int(iterations)):
        J = np.einsum("tij,tjk->tik", D, U[T])  # (grad x, grad y) as columns
        Us, _, Vt = np.linalg.svd(J)
        flip = np.linalg.det(Us @ Vt) < 0
        Us[flip, :, 1] *= -1.0
        R = Us @ Vt
        rhs = np.asarray(G.T @ (W @ R.reshape(2 * m, 2)) - fixed)
        U[keep] = lu.solve(rhs[keep])
    return U


def length_errors(P3: np.ndarray, U: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Per triangle ``max |sigma - 1|`` and its largest and area-weighted mean values."""
    le = np.max(np.abs(triangle_stretch(P3, U, T) - 1.0), axis=1)
    area = 0.5 * np.linalg.norm(np.cross(P3[T[:, 1]] - P3[T[:, 0]], P3[T[:, 2]] - P3[T[:, 0]]), axis=1)
    return le, float(le.max()), float(np.sum(le * area) / area.sum())


def spread_distortion(P3: np.ndarray, T: np.ndarray, U0: np.ndarray, budget: float | None = None,
                      stop=None) -> tuple[np.ndarray, dict]:
    """The flat map with the least largest length error whose mean stays within ``budget``
    (default: ``U0``'s mean), by the reweighting of the module docstring. ``stop()``, when given,
    is called between steps (a signal check). Returns ``(U, {steps, max, mean})``."""
    _, mx0, mean0 = length_errors(P3, U0, T)
    U = weighted_arap(P3, T, U0)
    le, mx, mn = length_errors(P3, U, T)
    budget = mean0 if budget is None else float(budget)
    best = (mx, mn, U, 0)
    if mn > budget:
        best = (mx0, mean0, np.array(U0, dtype=float), 0)
    w = np.ones(len(T))
    for step in range(1, STEPS + 1):
        if stop is not None:
            stop()
        w = w + ALPHA * (le / le.max()) ** P
        U2 = weighted_arap(P3, T, U, w, STEP_ITERATIONS)
        le2, mx2, mn2 = length_errors(P3, U2, T)
        if mn2 > budget:
            break
        U, le = U2, le2
        if mx2 < best[0]:
            best = (mx2, mn2, U2, step)
    return best[2], {"steps": best[3], "max": best[0], "mean": best[1], "start_max": mx0, "start_mean": mean0}


__all__ = ["gradient_operator", "length_errors", "spread_distortion", "weighted_arap"]
