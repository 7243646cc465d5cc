"""Geodesics through poles (wrinkle_cq.geodesics.poles): over the pole of an analytic and a NURBS sphere
onto the opposite meridian (closed form: a great circle reaches the antipode after pi R), in
both tracers, and a fan past the collapsed end of a loft."""

from __future__ import annotations

import cadquery as cq
import numpy as np
import pytest
from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert

import wrinkle_cq as wq
from wrinkle_cq.geodesics.poles import shell_poles
from wrinkle_cq.geodesics.tracer import Tracer, project_to_shell

R = 50.0


def _spheres():
    s = cq.Workplane().sphere(R).val().wrapped
    return {"analytic": s, "nurbs": BRepBuilderAPI_NurbsConvert(s, True).Shape()}


SPHERES = _spheres()


def _starts(shell, lon, lat=0.0):
    pts = np.column_stack(
        [R * np.cos(lat) * np.cos(lon), R * np.cos(lat) * np.sin(lon), np.full(len(lon), R * np.sin(lat))]
    )
    faces, uvs = [], []
    for p in pts:
        fi, uv, _, _ = project_to_shell(shell, p)
        faces.append(fi)
        uvs.append(uv)
    return pts, np.array(faces), np.array(uvs)


@pytest.mark.parametrize("kind", ["analytic", "nurbs"])
@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("up", [1.0, -1.0])
def test_meridians_go_over_the_pole_to_the_antipode(kind, compiled, up):
    """Meridians from the equator over the north (or south) pole: after pi R they are at the
    antipode to 1e-9 mm (they stopped on the pole as 'singular' before), and after a whole turn
    (both poles) back at the start."""
    shell = wq.Shell(SPHERES[kind])
    lon = np.array([0.3, 1.0, 1.7, 2.5, 4.0, 5.5])  # off the seam (longitude 0)
    pts, faces, uvs = _starts(shell, lon)
    d = np.tile([0.0, 0.0, up], (len(lon), 1))
    tr = Tracer(shell, compiled=compiled)
    half = tr.trace(faces, uvs, d, np.full(len(lon), np.pi * R))
    for g, p in zip(half, pts):
        assert g.stop == "length"
        assert np.linalg.norm(g.end + p) <= 1e-9
        assert np.max(np.abs(np.linalg.norm(g.points, axis=1) - R)) <= 1e-9
    whole = tr.trace(faces, uvs, d, np.full(len(lon), 2 * np.pi * R))
    for g, p in zip(whole, pts):
        assert g.stop == "length" and np.linalg.norm(g.end - p) <= 1e-8


@pytest.mark.quick
@pytest.mark.parametrize("kind", ["analytic", "nurbs"])
def test_great_circles_grazing_the_pole(kind):
    """Great circles passing 1e-6 .. 1 mm from the pole (inside and outside the hop ball) reach the
    antipode after pi R to 2e-8 mm: the tracer's own accuracy at tol 1e-9 over 157 mm (the circle
    1 mm from the pole, which never hops, is 1.0e-8 off on the NURBS sphere), not the hop's."""
    shell = wq.Shell(SPHERES[kind])
    radius = shell_poles(shell).radius
    miss = np.array([1e-6, 1e-3, 0.3 * radius, 3 * radius, 1.0])  # distance from the pole, mm
    lon = np.full(len(miss), 0.7)
    pts, faces, uvs = _starts(shell, lon)
    tilt = np.pi / 2 - miss / R  # the great circle's highest latitude is 90 deg - tilt
    d = np.column_stack([-np.sin(lon) * np.cos(tilt), np.cos(lon) * np.cos(tilt), np.sin(tilt)])
    for compiled in (True, False):
        for g, p in zip(Tracer(shell, compiled=compiled).trace(faces, uvs, d, np.full(len(lon), np.pi * R)), pts):
            assert g.stop == "length"
            assert np.linalg.norm(g.end + p) <= 2e-8


def _toe_loft(tmp_path):
    """A loft from a vertex (a collapsed toe end) through elliptic rings, symmetric under
    x -> -x and y -> -y, read back from STEP (u-periodic, one degenerated edge at the tip)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeVertex, BRepBuilderAPI_MakeWire
    from OCP.BRepOffsetAPI import BRepOffsetAPI_ThruSections
    from OCP.gp import gp_Ax2, gp_Dir, gp_Elips, gp_Pnt

    ts = BRepOffsetAPI_ThruSections(False, False)
    ts.AddVertex(BRepBuilderAPI_MakeVertex(gp_Pnt(0, 0, -25)).Vertex())
    for z, a, b in [(0.0, 30.0, 18.0), (30.0, 40.0, 25.0), (60.0, 35.0, 22.0)]:
        e = BRepBuilderAPI_MakeEdge(gp_Elips(gp_Ax2(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1)), a, b)).Edge()
        ts.AddWire(BRepBuilderAPI_MakeWire(e).Wire())
    ts.Build()
    wq.write_step(ts.Shape(), tmp_path / "toe.step")
    return wq.Shell(wq.read_step(tmp_path / "toe.step"))


@pytest.mark.quick
def test_through_a_lofted_collapsed_end(tmp_path):
    """A loft from a point is a cone at its tip (not smooth: the straightest rule of
    wrinkle_cq.geodesics.poles). A geodesic in the symmetry plane y = 0 goes over the tip and, by the
    x -> -x symmetry, ends at the mirror image of its start after twice its distance to the
    tip; and a fan from the rim past the tip is traced the same by both tracers (and by a
    compiled trace at tol 1e-12)."""
    shell = _toe_loft(tmp_path)
    poles = shell_poles(shell)
    assert len(poles.items) == 1 and shell.surface(0).u_period
    assert poles.items[0].conical and 5.5 < poles.items[0].total < 5.9  # an apex of 325 deg
    tip = poles.items[0].point
    start = np.array([35.0, 0.0, 60.0])
    fi, uv, P, _ = project_to_shell(shell, start, max_distance=5.0)
    # straight down the surface in the plane y = 0 (the tangent of the y = 0 section at P)
    n = shell.surface(fi).normal(uv[:1], uv[1:])[0]
    d = np.cross(n, [0.0, 1.0, 0.0])
    d = d if d[2] < 0 else -d
    for compiled in (True, False):
        tr = Tracer(shell, 1e-10, compiled=compiled)
        probe = tr.trace(np.array([fi]), uv[None], d[None], np.array([400.0]))[0]
        k = int(np.argmin(np.linalg.norm(probe.points - tip, axis=1)))
        assert np.linalg.norm(probe.points[k] - tip) <= 2 * poles.radius  # it went over the tip
        # the arc length at the tip: the hop's ends straddle it (straight line to 1e-12 there)
        s_tip = probe.arclength[k] + np.linalg.norm(tip - probe.points[k]) * np.sign(
            np.dot(tip - probe.points[k], probe.tangents[k])
        )
        g = tr.trace(np.array([fi]), uv[None], d[None], np.array([2 * s_tip]))[0]
        assert g.stop == "length"
        assert np.max(np.abs(g.points[:, 1])) <= 1e-9  # stays in the symmetry plane
        assert np.linalg.norm(g.end - P * [-1, 1, 1]) <= 1e-6
    rim = [e for e in range(shell.n_edges) if shell.is_free(e)]
    fans = [wq.geodesic_fan(shell, rim, 110.0, count=48, tol=t, method="rk") for t in (1e-9, 1e-12)]
    numpy = Tracer(shell, compiled=False)
    b = wq.Boundary(shell, rim)
    fr = b.start_frames(b.equispaced(48), "auto")
    ref = numpy.trace(fr.face, fr.uv, fr.direction, np.full(48, 110.0))
    for g1, g2, g3 in zip(fans[0], fans[1], ref):
        # (geodesics passing a few mm from an apex with a deficit of 0.6 rad spread apart: errors
        # of 1e-9 per step grow to ~1e-7 at 110 mm; the compiled fan is 4e-9 off the tol-1e-12 one)
        assert g1.stop == g2.stop == g3.stop == "length"
        assert np.linalg.norm(g1.end - g3.end) <= 5e-7 and np.linalg.norm(g1.end - g2.end) <= 5e-7
    near = min(np.min(np.linalg.norm(g.points - tip, axis=1)) for g in fans[0])
    assert near < 1.0  # the fan passes the collapsed end within a millimetre
