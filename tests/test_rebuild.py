"""Rebuilding displaced grids: the break-aware fit and the vectorised check-point deviation."""

import numpy as np
import pytest

from wrinkle_cq.wrinkle.rebuild import (
    fit_patch,
    fit_patch_breaks,
    max_deviation,
    max_deviation_reference,
    split_at_breaks,
)


def _kinked(U, V):
    """Two half-waves of different length and amplitude meeting with a kink at u = 4."""
    z = np.where(U < 4, 2 * np.sin(np.pi * U / 4), -np.sin(np.pi * (U - 4) / 6)) * (1 - V / 5)
    return np.stack([U, V, z], -1)


@pytest.mark.quick
def test_break_fit_represents_the_kink_and_a_smooth_fit_overshoots():
    u, v = np.linspace(0, 10, 41), np.linspace(0, 5, 11)
    grid = _kinked(*np.meshgrid(u, v, indexing="ij"))
    rng = np.random.default_rng(0)
    uu, vv = rng.uniform(0, 10, 3000), rng.uniform(0, 5, 3000)
    truth = _kinked(uu, vv)
    s = fit_patch_breaks(grid, u, v, [0, 4, 10])
    ev = np.array([s.Value(a, b).Coord() for a, b in zip(uu, vv)])
    assert np.max(np.linalg.norm(ev - truth, axis=1)) < 1e-4  # O(h^4) away from the kink, exact at it
    assert max_deviation(s, truth, np.column_stack([uu, vv])) < 1e-4
    smooth = fit_patch(grid)
    assert max_deviation(smooth, truth) > 0.01  # the C2 fit rings at the kink
    pieces = split_at_breaks(s, [0, 4, 10])
    assert [p.Bounds()[:2] for p in pieces] == [pytest.approx((0, 4)), pytest.approx((4, 10))]


@pytest.mark.quick
def test_vectorised_deviation_equals_the_occt_reference():
    u, v = np.linspace(0, 10, 21), np.linspace(0, 5, 11)
    U, V = np.meshgrid(u, v, indexing="ij")
    grid = np.stack([U, V, np.sin(U) * np.cos(V)], -1)
    surf = fit_patch(grid)
    rng = np.random.default_rng(1)
    uu, vv = rng.uniform(0, 10, 500), rng.uniform(0, 5, 500)
    pts = np.stack([uu, vv, np.sin(uu) * np.cos(vv)], -1)
    assert max_deviation(surf, pts) == pytest.approx(max_deviation_reference(surf, pts), rel=1e-6, abs=1e-9)
