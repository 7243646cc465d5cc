"""Strips and their curvature integrals (paper §4.1) against closed forms.

On a surface of revolution the meridians are the geodesics orthogonal to a parallel, and over
a strip between two meridians (longitude span Δφ) from latitude v0 to v1,
∬ K dA = Δφ (sin v1 - sin v0) on the sphere and on the torus (K dA = cos v dv dφ there).
"""

import numpy as np
import pytest
from conftest import fixture_path
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.Geom import Geom_ToroidalSurface
from OCP.gp import gp_Ax3

import wrinkle_cq as wq
from wrinkle_cq.geodesics.fan import Fan
from wrinkle_cq.geodesics.tracer import Tracer
from wrinkle_cq.geometry.boundary import make_boundary
from wrinkle_cq.geometry.shell import Shell
from wrinkle_cq.wrinkle.strips import gauss_bonnet, signed_angle, strips_from_fan


def _strips(shape, edges, e, strips, sub, side="auto", M=None):
    shell = Shell.of(shape)
    b = make_boundary(shell, edges)
    s = b.equispaced(strips * sub + (0 if b.closed else 1))
    fr = b.start_frames(s, side)
    fan = Fan(Tracer(shell, 1e-10).trace(fr.face, fr.uv, fr.direction, np.full(len(s), e)), s=s, boundary=b)
    return strips_from_fan(fan, fr, strips, sub, e, M or 2 * sub + 1)


def _torus_band(v0, v1, R=40.0, r=10.0):
    face = BRepBuilderAPI_MakeFace(Geom_ToroidalSurface(gp_Ax3(), R, r), 0.0, 2 * np.pi, v0, v1, 1e-7).Face()
    shell = wq.Shell(face)
    # the parallel v = v0: the free edge at height z = r sin v0 and radius R + r cos v0
    rim = [
        ei
        for ei in shell.free_edges
        if abs(shell.edge_info(ei).midpoint[2] - r * np.sin(v0)) < 1e-6
        and abs(np.hypot(*shell.edge_info(ei).midpoint[:2]) - (R + r * np.cos(v0))) < 1e-6
    ]
    assert len(rim) == 1
    return face, rim


def test_signed_angle_and_turning():
    n = np.array([[0.0, 0, 1]])
    assert signed_angle(np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]]), n)[0] == pytest.approx(np.pi / 2)
    assert signed_angle(np.array([[1.0, 0, 0.3]]), np.array([[0.0, -1, 5]]), n)[0] == pytest.approx(-np.pi / 2)
    # a flat unit square strip: no curvature inside, Gauss-Bonnet gives 0 exactly
    c = np.array([[0.0, 0, 0], [0.5, 0, 0], [1, 0, 0]])
    o = c + [0, 1, 0]
    nn = np.tile([0.0, 0, 1], (3, 1))
    d = np.array([[0.0, 1, 0], [0, 1, 0]])
    assert abs(gauss_bonnet(c, nn, o, nn, d, d)) < 1e-14


@pytest.mark.quick
def test_sphere_zone_each_strip_matches_closed_form():
    """Sphere R = 50, C the equator, meridian strips up to latitude e/R: ≤ 1e-4 relative
    (the issue's bound) at the default density; the Richardson-combined result is O(h^4)."""
    R, e, n = 50.0, 30.0, 12
    truth = 2 * np.pi / n * np.sin(e / R)
    errs = []
    for sub in (2, 4, 8):
        st = _strips(wq.read_step(fixture_path("sphere_cap")), [1], e, n, sub)
        assert st.K == pytest.approx(np.full(n, truth), rel=1e-4 if sub == 8 else 1e-2)
        assert st.K_quadrature == pytest.approx(np.full(n, truth), rel=1e-4 if sub == 8 else 1e-2)
        assert st.LO == pytest.approx(np.full(n, 2 * np.pi * R * np.cos(e / R) / n), rel=1e-4 if sub == 2 else 1e-6)
        assert st.LG == pytest.approx(np.full(n, 2 * np.pi * R / n), rel=1e-12)
        errs.append(np.max(np.abs(st.K / truth - 1)))
    assert errs[2] <= 1e-6
    order = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert min(order) > 3.5  # fourth order


@pytest.mark.quick
@pytest.mark.parametrize(
    "v0,v1", [(np.pi / 4, 0.9 * np.pi), (0.6 * np.pi, 1.3 * np.pi)], ids=["band K<0 and K>0", "saddle K<0"]
)
def test_torus_band_closed_form(v0, v1):
    """Torus R = 40, r = 10: a band crossing the top circle (K changes sign) and an inner
    saddle band (K < 0 everywhere); C = the parallel v0, meridian strips to v1."""
    face, rim = _torus_band(v0, v1)
    r, n = 10.0, 8
    e = r * (v1 - v0) - 1e-6
    st = _strips(face, rim, e, n, 8)
    vend = v0 + e / r
    truth = 2 * np.pi / n * (np.sin(vend) - np.sin(v0))
    assert st.K == pytest.approx(np.full(n, truth), rel=1e-4, abs=1e-9)
    assert st.K_quadrature == pytest.approx(np.full(n, truth), rel=1e-4, abs=1e-9)
    if v0 > np.pi / 2:
        assert np.all(st.K < 0)
        assert st.K_abs == pytest.approx(-st.K_quadrature, rel=1e-9)
    else:
        assert np.all(st.K_abs > np.abs(st.K_quadrature))  # both signs inside each strip


def test_gauss_bonnet_and_quadrature_agree_under_refinement_on_a_bspline_saddle():
    """No closed form here (the patchwork's B-spline saddle-and-bump surface, C the plane
    seam chain, a region crossing seams): the two independent methods converge together."""
    src = wq.read_step(fixture_path("patchwork"))
    diffs = []
    for sub in (2, 4, 8):
        st = _strips(src, [3, 4, 9, 8], 8.0, 6, sub, side="left")
        diffs.append(np.max(np.abs(st.K - st.K_quadrature)))
    scale = np.max(np.abs(st.K))
    assert diffs[2] < 2e-3 * scale  # 9e-6 against strips of |K| up to 6.7e-3 (measured)
    assert diffs[2] < 0.1 * diffs[0]  # 3.5e-4 -> 9.3e-6 from sub 2 to 8


def test_strips_refuse_a_region_that_reaches_a_free_boundary():
    with pytest.raises(wq.GeometryError, match="free boundary"):
        _strips(wq.read_step(fixture_path("sphere_cap")), [1], 60.0, 6, 4)
