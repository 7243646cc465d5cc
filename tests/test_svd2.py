"""The closed-form 2x2 SVD (wrinkle_cq/pattern/svd2.py) against LAPACK's (numpy.linalg.svd), on
random matrices and on the special ones a flattening meets: conformal maps (equal singular
values), turned-over triangles (negative determinant), rank one and tiny matrices."""

from __future__ import annotations

import numpy as np
import pytest

from wrinkle_cq.pattern.svd2 import signed_svd, singular_values


def _stack() -> np.ndarray:
    rng = np.random.default_rng(7)
    J = rng.normal(size=(5000, 2, 2))
    J[:50] = 3.0 * np.eye(2)  # conformal: s1 == s2
    t = rng.uniform(0, 2 * np.pi, 50)
    J[50:100] = np.stack([np.stack([np.cos(t), -np.sin(t)], -1), np.stack([np.sin(t), np.cos(t)], -1)], -2)
    J[100:150] = np.array([[1.0, 0.0], [0.0, -1.0]])  # a reflection
    J[150:200, 1] = 2.0 * J[150:200, 0]  # rank one
    J[200:250] *= 1e-9  # tiny
    J[250:300] *= 1e6  # large
    return J


@pytest.mark.quick
def test_nan_stays_nan():
    J = np.array([[[np.nan, 0.0], [0.0, 1.0]], [[0.0, 0.0], [0.0, 0.0]]])
    assert np.isnan(singular_values(J)[0]).all() and np.isnan(signed_svd(J)[1][0]).all()
    assert np.array_equal(singular_values(J)[1], [0.0, 0.0])


@pytest.mark.quick
def test_singular_values_match_lapack():
    J = _stack()
    ref = np.linalg.svd(J, compute_uv=False)
    assert np.allclose(singular_values(J), ref, rtol=1e-13, atol=1e-13 * ref[:, :1])


def test_signed_svd_is_a_decomposition_into_rotations():
    J = _stack()
    U, s, Vt = signed_svd(J)
    scale = np.abs(J).max(axis=(1, 2))[:, None, None]
    assert np.all(np.abs(U @ (s[:, :, None] * Vt) - J) <= 1e-14 * scale + 1e-300)
    assert np.allclose(np.linalg.det(U), 1.0, atol=1e-14) and np.allclose(np.linalg.det(Vt), 1.0, atol=1e-14)
    assert np.all(s[:, 0] >= np.abs(s[:, 1]) * (1 - 1e-14))
    det = np.linalg.det(J)
    assert np.all(
        np.sign(s[:, 1])[np.abs(det) > 1e-12 * scale[:, 0, 0] ** 2]
        == np.sign(det)[np.abs(det) > 1e-12 * scale[:, 0, 0] ** 2]
    )


def test_the_nearest_rotation_is_lapacks():
    """ARAP's local step: the rotation nearest to J (polar decomposition), by LAPACK with the
    reflection turned, as the flattening computed it before the closed form."""
    J = _stack()
    sv = np.linalg.svd(J, compute_uv=False)
    full = sv[:, 0] - sv[:, 1] > 1e-9 * sv[:, 0]  # (not a scaled reflection, whose nearest rotation is not unique)
    full[np.linalg.det(J) > 0] = True  # (a scaled rotation's is)
    Us, sv, Vt = np.linalg.svd(J[full])
    flip = np.linalg.det(Us @ Vt) < 0
    Us[flip, :, 1] *= -1.0
    U, s, Vt2 = signed_svd(J[full])
    assert np.abs(U @ Vt2 - Us @ Vt).max() <= 1e-12
