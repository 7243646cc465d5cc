"""Closed-form singular value decompositions of many 2x2 matrices at once.

The flattening's local steps and its distortion figures take the SVD of one 2x2 Jacobian per
triangle, tens of thousands per step. ``numpy.linalg.svd`` on an ``(m, 2, 2)`` stack calls
LAPACK once per matrix (~1.7 µs each here); the closed form below is a few array operations on
the whole stack (~25x faster) and agrees with LAPACK to rounding (``tests/test_svd2.py`` holds
the two against each other). A NaN in a matrix gives NaN singular values (LAPACK refuses it
with an error).

For ``J = [[a, b], [c, d]]``, with ``E, F, G, H = (a+d)/2, (a-d)/2, (c+b)/2, (c-b)/2``:
``J = R(phi) diag(s1, s2) R(theta)`` with ``s1 = hypot(E, H) + hypot(F, G) >= 0``,
``s2 = det(J) / s1`` (the sign of ``det J``: negative for a triangle turned over),
``phi = (atan2(H, E) + atan2(G, F)) / 2`` and ``theta = (atan2(H, E) - atan2(G, F)) / 2``,
``R(x)`` the rotation by ``x`` (J. Blinn, "Consider the lowly 2x2 matrix", 1996).
"""

from __future__ import annotations

import numpy as np


def _rotations(x: np.ndarray) -> np.ndarray:
    """``(m, 2, 2)`` rotations by the angles ``x`` (rad), counter-clockwise."""
    c, s = np.cos(x), np.sin(x)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def _blinn(J: np.ndarray):
    """``E, F, G, H`` of the module docstring, ``s1`` and the signed ``s2 = det J / s1`` (0 for
    J = 0; NaN stays NaN)."""
    a, b, c, d = J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1]
    E, F, G, H = 0.5 * (a + d), 0.5 * (a - d), 0.5 * (c + b), 0.5 * (c - b)
    s1 = np.hypot(E, H) + np.hypot(F, G)
    with np.errstate(invalid="ignore", divide="ignore"):
        s2 = np.where(s1 > 0.0, (a * d - b * c) / s1, s1 * 0.0)
    return E, F, G, H, s1, s2


def singular_values(J: np.ndarray) -> np.ndarray:
    """``(m, 2)`` singular values ``s1 >= s2 >= 0`` of an ``(m, 2, 2)`` stack (LAPACK's order)."""
    *_, s1, s2 = _blinn(J)
    return np.stack([s1, np.abs(s2)], -1)


def signed_svd(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(U, s, Vt)`` with ``J = U diag(s) Vt`` for an ``(m, 2, 2)`` stack, ``U`` and ``Vt``
    rotations (determinant +1) and ``s = (s1, s2)``, ``s1 >= |s2|``, ``s2 < 0`` where ``det J
    < 0``: the decomposition ARAP's local step wants (its nearest rotation is ``U @ Vt``)."""
    E, F, G, H, s1, s2 = _blinn(J)
    a1, a2 = np.arctan2(G, F), np.arctan2(H, E)
    return _rotations(0.5 * (a2 + a1)), np.stack([s1, s2], -1), _rotations(0.5 * (a2 - a1))


__all__ = ["signed_svd", "singular_values"]
