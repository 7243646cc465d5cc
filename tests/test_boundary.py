"""The boundary curve C by arc length (vectorised ArcLength) against closed forms and against
OCCT's GCPnts_AbscissaPoint at a tight tolerance."""

from __future__ import annotations

import cadquery as cq
import numpy as np
import pytest
from conftest import fixture_path
from scipy.special import ellipeinc

import wrinkle_cq as wq
from wrinkle_cq.geometry.boundary import Boundary


@pytest.mark.quick
def test_circle_by_arc_length_is_exact():
    """The chord from the start to the point at arc length s is 2 R sin(s / 2R)."""
    R = 17.0
    shell = wq.Shell(cq.Workplane().cylinder(40, R).val())
    circ = [e for e in range(shell.n_edges) if abs(Boundary(shell, [e]).length - 2 * np.pi * R) < 1e-6]
    b = Boundary(shell, [circ[0]])
    assert b.length == pytest.approx(2 * np.pi * R, abs=1e-12)
    s = np.linspace(0, b.length, 50, endpoint=False)
    p = b.sample(s).point
    assert np.allclose(np.linalg.norm(p - p[0], axis=1), 2 * R * np.sin(s / (2 * R)), atol=1e-12)


@pytest.mark.quick
def test_ellipse_by_arc_length_matches_the_elliptic_integral():
    """On x = a cos(theta), y = b sin(theta) the arc length from theta = 0 is
    a (E(pi/2 | m) - E(pi/2 - theta | m)), m = 1 - b^2/a^2 (incomplete elliptic integral)."""
    a, bb = 30.0, 12.0
    face = cq.Face.makeFromWires(cq.Wire.assembleEdges([cq.Edge.makeEllipse(a, bb)]))
    b = Boundary(wq.Shell(face), [0])
    m = 1.0 - (bb / a) ** 2

    def arc(theta):
        return a * (ellipeinc(np.pi / 2, m) - ellipeinc(np.pi / 2 - theta, m))

    assert b.length == pytest.approx(4 * a * ellipeinc(np.pi / 2, m), rel=1e-13)
    s = np.linspace(0, b.length, 41)
    p = b.sample(s).point
    theta = np.unwrap(np.arctan2(p[:, 1] / bb, p[:, 0] / a))
    assert np.allclose(np.abs(arc(theta) - arc(theta[0])), s, atol=1e-10)


@pytest.mark.parametrize("name", ["ellipsoid_mold", "patchwork", "shoe_last", "shoe_upper"])
def test_bspline_edges_match_gcpnts_at_tight_tolerance(name):
    shell = wq.Shell(wq.read_step(fixture_path(name)))
    edges = [e for e in range(shell.n_edges) if not shell.is_degenerated(e)][:4]
    for e in edges:
        b = Boundary(shell, [e])
        s = np.linspace(0, b.length, 33)
        a, r = b.sample(s), b.sample_reference(s)
        assert np.abs(a.point - r.point).max() <= 1e-9
        assert np.abs(a.tangent - r.tangent).max() <= 1e-9
        assert np.abs(a.t - r.t).max() <= 1e-12 * max(1.0, np.abs(r.t).max())


def test_both_kinds_of_c_are_boundary_curves_and_agree_with_the_closed_form():
    """The latitude 30 deg of the sphere cap (R = 50 mm) given as a curve not of the shell
    (ProjectedBoundary) lies on the sphere at z = R sin 30, with length 2 pi R cos 30; the cap's
    rim given as its edge (Boundary) and as a wire projected onto the shell gives the same points
    at the same arc lengths. Both are BoundaryCurves, the interface every consumer of C uses."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.gp import gp_Ax2, gp_Circ, gp_Dir, gp_Pnt

    from wrinkle_cq.geometry.boundary import BoundaryCurve, ProjectedBoundary

    R = 50.0
    shell = wq.Shell(wq.read_step(fixture_path("sphere_cap")))
    lat = BRepBuilderAPI_MakeEdge(gp_Circ(gp_Ax2(gp_Pnt(0, 0, R * 0.5), gp_Dir(0, 0, 1)), R * np.cos(np.pi / 6))).Edge()
    pb = ProjectedBoundary(shell, lat)
    assert isinstance(pb, BoundaryCurve) and pb.closed
    assert pb.length == pytest.approx(2 * np.pi * R * np.cos(np.pi / 6), rel=1e-9)
    p = pb.sample(pb.equispaced(200)).point
    assert np.allclose(np.linalg.norm(p, axis=1), R, atol=1e-9) and np.allclose(p[:, 2], R * 0.5, atol=1e-6)

    rim = Boundary(shell, [1])
    assert isinstance(rim, BoundaryCurve)
    as_wire = ProjectedBoundary(shell, shell.edges[1])  # (the edge's own direction; the chain's may be reversed)
    assert as_wire.length == pytest.approx(rim.length, rel=1e-9)
    s = np.linspace(0, rim.length, 97)[:-1]
    s_wire = s if rim.chain.forward[0] else np.mod(rim.length - s, rim.length)
    assert np.max(np.linalg.norm(as_wire.sample(s_wire).point - rim.sample(s).point, axis=1)) < 1e-6
