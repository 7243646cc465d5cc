"""Geodesics against closed forms and independent truths (docs: tolerances promised there)."""

from __future__ import annotations

import cadquery as cq
import numpy as np
import pytest
from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_NurbsConvert
from OCP.GC import GC_MakeArcOfEllipse
from OCP.Geom import Geom_SphericalSurface, Geom_SurfaceOfRevolution
from OCP.gp import gp_Ax1, gp_Ax2, gp_Ax3, gp_Dir, gp_Elips, gp_Pnt
from OCP.TopTools import TopTools_ListOfShape

import wrinkle_cq as wq
from wrinkle_cq.geodesics.tracer import geodesic, geodesic_fan

TIGHT = 1e-12  # local error per step (mm) for the closed-form checks


def _nurbs(shape):
    return BRepBuilderAPI_NurbsConvert(shape, True).Shape()


def _split(shape, tools):
    sp = BRepAlgoAPI_Splitter()
    a, t = TopTools_ListOfShape(), TopTools_ListOfShape()
    a.Append(shape)
    for tool in tools:
        t.Append(tool)
    sp.SetArguments(a)
    sp.SetTools(t)
    sp.Build()
    assert sp.IsDone()
    return sp.Shape()


def _plane_face(point, normal, size=400.0):
    return cq.Face.makePlane(size, size, basePnt=point, dir=normal).wrapped


def test_plane_straight_line_exact():
    box = cq.Workplane().box(100, 100, 10).val()
    d = np.array([1.0, 0.5, 0.0]) / np.hypot(1, 0.5)
    g = geodesic(box, (-10, -5, 5), d, 40)
    assert g.stop == "length" and abs(g.length - 40) < 1e-12
    assert np.allclose(g.end, np.array([-10, -5, 5]) + 40 * d, atol=1e-12)
    assert np.allclose(np.cross(g.points - g.points[0], d), 0, atol=1e-12)


def test_cylinder_helix():
    R = 30.0
    cyl = cq.Workplane().cylinder(300, R).faces("not %PLANE").val()
    for shape in (cyl.wrapped, _nurbs(cyl.wrapped)):
        g = geodesic(shape, (R, 0, 0), (0, 1, 1), 200, tol=TIGHT)
        s = g.length
        phi = s / np.sqrt(2) / R
        exact = np.array([R * np.cos(phi), R * np.sin(phi), s / np.sqrt(2)])
        assert s == pytest.approx(200, abs=1e-12)
        assert np.linalg.norm(g.end - exact) <= 1e-8 * R


@pytest.mark.quick
@pytest.mark.parametrize("convert", [False, True])
def test_sphere_great_circle_half_turn(convert):
    R = 50.0
    shape = cq.Workplane().sphere(R).val().wrapped
    if convert:
        shape = _nurbs(shape)  # double knots every 120 deg in u, at the equator in v
    start, d = np.array([R, 0, 0]), np.array([0, 1, 1]) / np.sqrt(2)
    g = geodesic(shape, start, d, np.pi * R, tol=TIGHT)
    normal = np.cross(start, d) / R
    assert np.abs(g.points @ normal).max() <= 1e-9 * R
    assert np.linalg.norm(g.end + start) <= 1e-9 * R  # antipode after a half turn


def _clairaut_drift(g):
    rho = np.hypot(g.points[:, 0], g.points[:, 1])
    e_phi = np.column_stack([-g.points[:, 1], g.points[:, 0], np.zeros(len(rho))]) / rho[:, None]
    c = rho * np.einsum("ij,ij->i", g.tangents, e_phi)  # rho sin(psi)
    phi = np.unwrap(np.arctan2(g.points[:, 1], g.points[:, 0]))
    return np.abs(c / c[0] - 1).max(), abs(phi[-1] - phi[0])


def _ellipsoid_of_revolution(a=40.0, c=25.0):
    el = gp_Elips(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(0, 1, 0), gp_Dir(0, 0, 1)), a, c)  # major along z? set below
    el = gp_Elips(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(0, -1, 0), gp_Dir(1, 0, 0)), a, c)  # in the XZ plane, major along x
    arc = GC_MakeArcOfEllipse(el, -np.pi / 2 + 0.05, np.pi / 2 - 0.05, True).Value()
    surf = Geom_SurfaceOfRevolution(arc, gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)))
    return BRepBuilderAPI_MakeFace(surf, 0, 2 * np.pi, arc.FirstParameter(), arc.LastParameter(), 1e-7).Face()


@pytest.mark.quick
@pytest.mark.parametrize("convert", [False, True])
def test_clairaut_torus(convert):
    shape = cq.Solid.makeTorus(60, 20).wrapped
    if convert:
        shape = _nurbs(shape)
    psi = 0.3
    g = geodesic(shape, (80, 0, 0), (0, np.cos(psi), np.sin(psi)), 2 * np.pi * 80 * 1.2, tol=TIGHT)
    drift, turned = _clairaut_drift(g)
    assert turned >= 2 * np.pi
    assert drift <= 1e-8


@pytest.mark.parametrize("convert", [False, True])
def test_clairaut_ellipsoid_of_revolution(convert):
    face = _ellipsoid_of_revolution()
    fs = wq.FaceSurface(face)
    assert fs.kind == "SurfaceOfRevolution"
    shape = _nurbs(face) if convert else face
    g = geodesic(shape, (40, 0, 0), (0, np.sin(1.0), np.cos(1.0)), 2 * np.pi * 40 * 1.3, tol=TIGHT)
    drift, turned = _clairaut_drift(g)
    assert g.stop == "length" and turned >= 2 * np.pi
    assert drift <= 1e-8


def test_sphere_split_into_faces_stays_on_great_circle():
    R = 50.0
    sphere = wq.faces_of(cq.Workplane().sphere(R).val())[0]  # the face, not the solid
    split = _split(
        sphere,
        [
            _plane_face((0, 0, 10), (0.2, 0.3, 1)),
            _plane_face((5, 0, 0), (1, 0.1, 0.2)),
            _plane_face((0, -7, 0), (0.1, 1, -0.3)),
        ],
    )
    shell = wq.Shell(split)
    assert shell.n_faces >= 4
    start, d = np.array([0, -R, 0]), np.array([1, 0, 1]) / np.sqrt(2)
    g = geodesic(shell, start, d, 1.5 * np.pi * R, tol=TIGHT)
    assert g.stop == "length"
    assert len(set(g.faces.tolist())) >= 3
    normal = np.cross(start, d) / R
    assert np.abs(g.points @ normal).max() <= 1e-9 * R
    assert np.abs(np.linalg.norm(g.points, axis=1) - R).max() <= 1e-9 * R


def test_euler_converges_at_first_order():
    torus = cq.Solid.makeTorus(60, 20).wrapped
    start, d = (80, 0, 0), (0, np.cos(0.3), np.sin(0.3))
    ref = geodesic(torus, start, d, 100, tol=TIGHT)
    steps = np.array([0.4, 0.2, 0.1])
    errs = np.array(
        [np.linalg.norm(geodesic(torus, start, d, 100, method="euler", step=h).end - ref.end) for h in steps]
    )
    slope = np.polyfit(np.log(steps), np.log(errs), 1)[0]
    assert 0.8 <= slope <= 1.2, (steps, errs)


def test_euler_crosses_seams_like_rk():
    box = cq.Workplane().box(100, 100, 10).val()
    a = geodesic(box, (0, 0, 5), (1, 0.2, 0), 80)
    b = geodesic(box, (0, 0, 5), (1, 0.2, 0), 80, method="euler", step=0.5)
    assert a.faces[-1] == b.faces[-1] and np.linalg.norm(a.end - b.end) < 1e-6
    assert np.allclose(a.end, [31.553546, 15.689291, -5.0], atol=1e-5)  # unfolded straight line


def _zone(lat0=0.0, lat1=60.0, R=50.0):
    s = Geom_SphericalSurface(gp_Ax3(), R)
    return BRepBuilderAPI_MakeFace(s, 0, 2 * np.pi, np.radians(lat0), np.radians(lat1), 1e-7).Face()


def test_fan_orthogonal_and_offset_of_latitude_circle():
    R = 50.0
    face = _zone()
    shell = wq.Shell(face)
    lower = [e for e in shell.free_edges if abs(shell.edge_info(e).midpoint[2]) < 1e-9][0]
    fan = geodesic_fan(shell, [lower], 30.0, count=128, tol=TIGHT)
    assert len(fan) == 128 and all(g.stop == "length" for g in fan)
    frames = fan.boundary.start_frames(fan.s, "auto")
    cosines = np.array([np.dot(g.tangents[0], t) for g, t in zip(fan, frames.tangent)])
    assert np.abs(np.arcsin(np.clip(cosines, -1, 1))).max() <= 1e-9  # orthogonal to C
    lat = np.arcsin(np.array([g.end[2] for g in fan]) / R)
    assert np.abs(lat - 30.0 / R).max() <= 1e-10  # the offset is the latitude circle at 30/R rad
    assert fan.fold_distance is None


def test_fold_found_past_focal_distance():
    R, alpha = 50.0, np.radians(40)
    sphere = cq.Workplane().sphere(R).val().wrapped
    pieces = wq.faces_of(_split(sphere, [_plane_face((0, R * np.cos(alpha), 0), (0, 1, 0))]))
    cap = [f for f in pieces if cq.Face(f).Center().y > R * np.cos(alpha)][0]
    shell = wq.Shell(cap)
    assert geodesic_fan(shell, shell.free_edges, 0.8 * R * alpha, count=64).fold_distance is None
    fan = geodesic_fan(shell, shell.free_edges, 1.3 * R * alpha, count=64)
    assert fan.fold_distance == pytest.approx(R * alpha, rel=1e-5)  # the cap's centre, a focal point


def test_bad_input_errors():
    box = cq.Workplane().box(100, 100, 10).val()
    with pytest.raises(wq.GeometryError, match="not on the shell"):
        geodesic(box, (0, 0, 500), (1, 0, 0), 10)
    with pytest.raises(wq.ParameterError, match="non-zero"):
        geodesic(box, (0, 0, 5), (0, 0, 0), 10)
    with pytest.raises(wq.ParameterError, match="parallel to the surface normal"):
        geodesic(box, (0, 0, 5), (0, 0, 1), 10)
    with pytest.raises(wq.ParameterError, match=">= 0"):
        geodesic(box, (0, 0, 5), (1, 0, 0), -1)
    with pytest.raises(wq.ParameterError, match="method"):
        geodesic(box, (0, 0, 5), (1, 0, 0), 1, method="magic")
    top = cq.Workplane().box(100, 100, 10).faces(">Z").val()
    shell = wq.Shell(top)
    opposite = [e for e in range(4) if not set(shell.vertices(e)) & set(shell.vertices(0))][0]
    with pytest.raises(wq.ShapeError, match="not connected"):
        geodesic_fan(top, [0, opposite], 10, count=4)
    other = cq.Workplane().box(5, 5, 5).edges().vals()[0]
    with pytest.raises(wq.ShapeError, match="does not belong"):
        geodesic_fan(top, [other], 10, count=4)
    with pytest.raises(wq.IndexOutOfRangeError):
        geodesic_fan(top, [17], 10, count=4)


def test_fan_from_a_3d_curve_projected_onto_the_shell():
    from conftest import fixture_path

    R, lat = 50.0, np.radians(30)
    shell = wq.Shell(wq.read_step(fixture_path("sphere_cap")))
    circle = cq.Edge.makeCircle(R * np.cos(lat), pnt=cq.Vector(0, 0, R * np.sin(lat)))  # a latitude circle
    fan = geodesic_fan(shell, circle, 10.0, count=32, side="left", tol=TIGHT)
    assert fan.boundary.closed
    assert fan.boundary.length == pytest.approx(2 * np.pi * R * np.cos(lat), rel=1e-9)
    ends = np.array([g.end for g in fan])
    assert np.abs(np.arcsin(ends[:, 2] / R) - (lat + 10.0 / R)).max() <= 1e-10  # meridians, northwards
    starts = np.array([g.points[0] for g in fan])
    assert np.abs(starts[:, 2] - R * np.sin(lat)).max() <= 1e-8
    frames = fan.boundary.start_frames(fan.s, "left")
    assert np.abs(np.einsum("ij,ij->i", np.array([g.tangents[0] for g in fan]), frames.tangent)).max() <= 1e-9
    # a wire off to the side is projected radially: latitude atan(z / r)
    off = cq.Wire.assembleEdges([cq.Edge.makeCircle(44.0, pnt=cq.Vector(0, 0, 25.0))])
    fan = geodesic_fan(shell, off, 5.0, count=16, side="right", tol=TIGHT)
    starts = np.array([g.points[0] for g in fan])
    assert np.abs(np.arcsin(starts[:, 2] / R) - np.arctan2(25.0, 44.0)).max() <= 1e-8
    with pytest.raises(wq.ParameterError, match="left' or 'right"):
        geodesic_fan(shell, circle, 10.0, count=8, side="auto")
    with pytest.raises(wq.ShapeError, match="from the shell"):
        geodesic_fan(shell, cq.Edge.makeCircle(10.0, pnt=cq.Vector(0, 0, 200.0)), 5.0, count=8, side="left")


def test_compiled_stages_match_the_per_point_rhs(fixture_shapes):
    """The compiled Runge-Kutta stages (B-spline faces) against the numpy RHS path."""
    from wrinkle_cq.geodesics.lockstep import _AX
    from wrinkle_cq.geodesics.tracer import Tracer

    shell = wq.Shell(fixture_shapes["shoe_last"])
    tr = Tracer(shell)
    rng = np.random.default_rng(5)
    fi = 1
    u0, u1, v0, v1 = shell.surface(fi).uv_bounds
    n = 64
    y0 = np.column_stack(
        [rng.uniform(u0, u1, n), rng.uniform(v0, v1, n), rng.normal(size=n) * 1e-3, rng.normal(size=n) * 1e-3]
    )
    faces = np.full(n, fi)
    spu, spv, _ = tr.spans(faces, y0)
    ones = np.ones(n, dtype=np.int64)
    k0 = tr.rhs(faces, y0, ones, ones, spu, spv)[0]
    h = rng.uniform(0.1, 2.0, n)
    K = np.zeros((16, n, 4))
    K[0] = k0
    P, Su, Sv = tr._stages(faces, y0, h, K, 1, 16, spu, spv, ones, ones)
    R = np.zeros_like(K)
    R[0] = k0
    for s in range(1, 16):
        ys = y0 + h[:, None] * np.tensordot(_AX[s, :s], R[:s], axes=(0, 0))
        R[s], Pr, Sur, Svr = tr.rhs(faces, ys, ones, ones, spu, spv)
    assert np.allclose(K, R, rtol=1e-11, atol=1e-14)  # rounding of the two sums, grown over 15 stages
    assert np.allclose(P, Pr, atol=1e-9) and np.allclose(Su, Sur, rtol=1e-12) and np.allclose(Sv, Svr, rtol=1e-12)


def test_dop853_coefficients_are_scipys():
    """wrinkle_cq.geodesics.dop853 holds the DOP853 tableau as data (no scipy.integrate import at start-up):
    the very numbers of SciPy's implementation."""
    from scipy.integrate._ivp import dop853_coefficients as ref

    from wrinkle_cq.geodesics import dop853

    for k in ("A", "B", "C", "D", "E3", "E5"):
        assert np.array_equal(getattr(dop853, k), getattr(ref, k)), k
    assert (dop853.N_STAGES, dop853.N_STAGES_EXTENDED, dop853.INTERPOLATOR_POWER) == (
        ref.N_STAGES,
        ref.N_STAGES_EXTENDED,
        ref.INTERPOLATOR_POWER,
    )
