"""Parametric wrinkle building blocks (issue: parametric operator): the (s, t) region grid,
the displacement field and the B-spline patch, against the closed-form wrinkled sphere."""

from __future__ import annotations

import numpy as np
import pytest

import wrinkle_cq as wq
from wrinkle_cq.wrinkle.parametric import decay, displacement, wave
from wrinkle_cq.wrinkle.rebuild import fit_patch, max_deviation
from wrinkle_cq.wrinkle.region import region_from_fan

R, E, A, NW = 50.0, 20.0, 2.0, 10


@pytest.fixture(scope="module")
def sphere_region(fixture_shapes):
    shell = wq.Shell(fixture_shapes["sphere_cap"])
    fan = wq.geodesic_fan(shell, [1], E, count=160, side="auto")  # the equator rim, upwards
    return region_from_fan(fan, E, 21)


def _wrinkled_sphere(lon, t, kind="linear"):
    """Closed form: r = R + decay(t/e) a sin(2 pi n s / L) along meridians (s = R lon, t = R lat)."""
    r = R + decay(t / E, kind) * A * np.sin(NW * lon)
    lat = t / R
    return np.column_stack([r * np.cos(lat) * np.cos(lon), r * np.cos(lat) * np.sin(lon), r * np.sin(lat)])


def test_region_points_lie_on_meridians_at_distance_t(sphere_region):
    reg = sphere_region
    assert reg.closed and reg.L == pytest.approx(2 * np.pi * R)
    lat = np.arcsin(reg.points[..., 2] / R)
    assert np.abs(lat - reg.t[None, :] / R).max() <= 1e-8
    assert np.abs(np.linalg.norm(reg.points, axis=2) - R).max() <= 1e-12
    assert np.allclose(reg.normals, reg.points / R, atol=1e-12)  # outward normals


@pytest.mark.quick
@pytest.mark.parametrize("kind", ["linear", "smooth"])
def test_displacement_closed_form(sphere_region, kind):
    reg = sphere_region
    P = reg.points + displacement(reg, A, NW, kind=kind)
    lon = np.arctan2(reg.points[:, 0, 1], reg.points[:, 0, 0]) % (2 * np.pi)
    exact = R + decay(reg.t / E, kind)[None, :] * A * np.sin(NW * lon)[:, None]
    assert np.abs(np.linalg.norm(P, axis=2) - exact).max() <= 1e-9
    w = wave(reg.s, reg.L, NW)
    sgn = np.sign(w[np.abs(w) > 1e-9])
    assert np.count_nonzero(sgn != np.roll(sgn, 1)) == 2 * NW  # n full waves around the loop
    assert np.abs(displacement(reg, A, NW, kind=kind)[:, -1]).max() == 0.0  # zero at the extent
    assert np.linalg.norm(displacement(reg, A, NW, kind=kind), axis=2).max() == pytest.approx(A, rel=1e-3)
    if kind == "smooth":  # meets the untouched surface with zero slope and curvature
        x = np.array([1 - 1e-4, 1.0])
        assert abs(np.diff(decay(x, kind))[0]) / 1e-4 < 1e-6


@pytest.mark.quick
def test_patch_matches_closed_form_at_unfitted_points(sphere_region):
    reg = sphere_region
    P = reg.points + displacement(reg, A, NW)
    surf = fit_patch(P, 0.01, closed=True)
    rng = np.random.default_rng(1)
    lon, t = rng.uniform(0, 2 * np.pi, 3000), rng.uniform(0, E, 3000)
    assert max_deviation(surf, _wrinkled_sphere(lon, t)) <= 0.01
    u0, u1, v0, v1 = surf.Bounds()
    assert surf.Value(u0, v0).Distance(surf.Value(u1, v0)) <= 1e-9  # closed around the loop


def test_bad_parameters(sphere_region):
    for a, n in ((0, 10), (-1, 10), (float("nan"), 10), (2, 0), (2, float("inf"))):
        with pytest.raises(wq.ParameterError):
            displacement(sphere_region, a, n)
    with pytest.raises(wq.ParameterError, match="integer on a closed"):
        displacement(sphere_region, 2.0, 10.5)
    with pytest.raises(wq.ParameterError, match="decay"):
        decay(0.5, "cubic")
