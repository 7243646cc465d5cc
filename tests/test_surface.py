"""Vectorised surface evaluation against the per-point OCP reference and closed forms."""

from __future__ import annotations

import cadquery as cq
import numpy as np
import pytest
from conftest import FIXTURE_NAMES
from OCP.BRep import BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_NurbsConvert
from OCP.BRepClass3d import BRepClass3d_SolidClassifier
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.Geom import Geom_BezierSurface, Geom_OffsetSurface
from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
from OCP.gp import gp_Pnt, gp_Pnt2d
from OCP.TColgp import TColgp_Array2OfPnt
from OCP.TopAbs import TopAbs_IN, TopAbs_ON, TopAbs_OUT

import wrinkle_cq as wq
from wrinkle_cq.geometry.surface import FaceSurface

# Documented accuracy (docs/architecture.md): positions to 1e-9 mm, derivatives to
# 1e-9 relative to their magnitude (at least 1 mm per parameter unit).
TOL = 1e-9


def _random_inside(fs: FaceSurface, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    u0, u1, v0, v1 = fs.uv_bounds
    u = rng.uniform(u0, u1, 4 * n)
    v = rng.uniform(v0, v1, 4 * n)
    keep = fs.inside(u, v)
    return u[keep][:n], v[keep][:n]


def _max_rel_error(D, R):
    worst = 0.0
    for i in range(D.shape[0]):
        for j in range(D.shape[1] - i):
            scale = max(1.0, float(np.abs(R[i, j]).max()))
            worst = max(worst, float(np.abs(D[i, j] - R[i, j]).max()) / scale)
    return worst


def _synthetic_faces():
    """Faces of every kind OCCT has, both orientations, analytic and NURBS-converted."""
    shapes = {
        "sphere": cq.Workplane().sphere(50).val().wrapped,
        "cylinder": cq.Workplane().cylinder(40, 12).val().wrapped,
        "cone": cq.Solid.makeCone(20, 5, 30).wrapped,
        "torus": cq.Solid.makeTorus(60, 20).wrapped,
        "revolution": cq.Workplane("XZ")
        .spline([(5, 0), (8, 5), (6, 10), (9, 15)], includeCurrent=False)
        .lineTo(0, 15)
        .lineTo(0, 0)
        .close()
        .revolve(360)
        .val()
        .wrapped,
        "extrusion": cq.Workplane().ellipse(10, 5).extrude(5).val().wrapped,
    }
    faces = []
    for name, shp in shapes.items():
        for conv in (False, True):
            s = BRepBuilderAPI_NurbsConvert(shp, True).Shape() if conv else shp
            faces += [(f"{name}{'-nurbs' if conv else ''}-{i}", f) for i, f in enumerate(wq.faces_of(s))]
    # Bezier and offset surfaces
    arr = TColgp_Array2OfPnt(1, 4, 1, 4)
    for i in range(4):
        for j in range(4):
            arr.SetValue(i + 1, j + 1, gp_Pnt(10.0 * i, 10.0 * j, 3.0 * np.sin(i + 0.5 * j)))
    bez = Geom_BezierSurface(arr)
    faces.append(("bezier", BRepBuilderAPI_MakeFace(bez, 1e-7).Face()))
    faces.append(("offset-bezier", BRepBuilderAPI_MakeFace(Geom_OffsetSurface(bez, 2.5), 1e-7).Face()))
    rev = [f for n, f in faces if n.startswith("revolution-")][0]
    faces.append(
        (
            "offset-revolution",
            BRepBuilderAPI_MakeFace(
                Geom_OffsetSurface(BRep_Tool.Surface_s(rev), -1.0), 0.1, 6.0, 0.1, 0.9, 1e-7
            ).Face(),
        )
    )
    return faces


SYNTHETIC = _synthetic_faces()


@pytest.mark.parametrize("name,face", SYNTHETIC, ids=[n for n, _ in SYNTHETIC])
def test_every_surface_kind_matches_reference(name, face):
    fs = FaceSurface(face)
    assert fs.evaluator.exact_numpy, f"{name}: {fs.kind} fell back to the per-point path"
    u, v = _random_inside(fs, 300)
    assert u.size >= 100
    assert _max_rel_error(fs.derivatives(u, v, 2), fs.reference_derivatives(u, v, 2)) <= TOL


@pytest.mark.quick
@pytest.mark.parametrize("name", FIXTURE_NAMES)
def test_fixture_faces_match_reference(name, fixture_shapes):
    for fi, face in enumerate(wq.faces_of(fixture_shapes[name])):
        fs = FaceSurface(face)
        u, v = _random_inside(fs, 200, seed=fi)
        assert u.size >= 50, f"{name} face {fi}: too few points inside the trim"
        err = _max_rel_error(fs.derivatives(u, v, 2), fs.reference_derivatives(u, v, 2))
        assert err <= TOL, f"{name} face {fi} ({fs.kind}): {err:.3g}"


def test_impeller_faces_match_reference():
    from conftest import external

    shape = wq.read_iges(external("impeller.igs"), sew_tolerance=0)  # the faces as the file has them
    faces = wq.faces_of(shape)
    assert len(faces) == 277
    compared = 0
    for fi in range(0, 277, 7):  # a spread of B-spline and revolution faces
        fs = FaceSurface(faces[fi])
        u, v = _random_inside(fs, 40, seed=fi)
        if u.size:
            assert _max_rel_error(fs.derivatives(u, v, 2), fs.reference_derivatives(u, v, 2)) <= TOL
            compared += 1
    assert compared >= 30  # (of the 40 faces tried; a face whose trim holds none of the random points is skipped)


def test_normals_follow_face_orientation_and_point_outside():
    solid = cq.Workplane().sphere(20).union(cq.Workplane().box(30, 10, 10)).val().wrapped
    for shape in (solid, BRepBuilderAPI_NurbsConvert(solid, True).Shape()):
        classifier = BRepClass3d_SolidClassifier(shape)
        for face in wq.faces_of(shape):
            fs = FaceSurface(face)
            u, v = _random_inside(fs, 20)
            s = fs.sample(u, v)
            ref = np.cross(s.su, s.sv)
            ref /= np.linalg.norm(ref, axis=1)[:, None]
            assert np.allclose(s.normal, -ref if fs.reversed else ref, atol=1e-12)
            for p, n in zip(s.point, s.normal):
                classifier.Perform(gp_Pnt(*(p + 0.05 * n)), 1e-7)
                assert classifier.State() == TopAbs_OUT
                classifier.Perform(gp_Pnt(*(p - 0.05 * n)), 1e-7)
                assert classifier.State() == TopAbs_IN


@pytest.mark.quick
@pytest.mark.parametrize("convert", [False, True])
def test_curvatures_closed_forms(convert):
    R, r, Rc = 50.0, 20.0, 12.0
    shapes = {
        "sphere": cq.Workplane().sphere(R).val().wrapped,
        "torus": cq.Solid.makeTorus(60.0, r).wrapped,
        "cylinder": cq.Workplane().cylinder(40, Rc).faces("not %PLANE").val().wrapped,
    }
    for name, shp in shapes.items():
        if convert:
            shp = BRepBuilderAPI_NurbsConvert(shp, True).Shape()
        fs = FaceSurface(wq.faces_of(shp)[0])
        u, v = _random_inside(fs, 500)
        s = fs.sample(u, v)
        if name == "sphere":
            assert np.allclose(s.K, 1 / R**2, rtol=1e-10, atol=0)
            assert np.allclose(s.H, -1 / R, rtol=1e-10, atol=0)  # outward normal: bends away
        elif name == "cylinder":
            assert np.allclose(s.K, 0.0, atol=1e-12)
            assert np.allclose(s.H, -1 / (2 * Rc), rtol=1e-10, atol=0)
        else:
            # exact position on the torus: cos of the tube angle from the point itself
            rho = np.hypot(s.point[:, 0], s.point[:, 1])
            cosv = (rho - 60.0) / r
            assert np.allclose(s.K, cosv / (r * (60.0 + r * cosv)), rtol=0, atol=1e-12)
            assert np.allclose(s.H, -(60.0 + 2 * r * cosv) / (2 * r * (60.0 + r * cosv)), rtol=0, atol=1e-12)


@pytest.mark.parametrize("convert", [False, True])
def test_degenerate_poles_are_finite_and_flagged(convert):
    shp = cq.Workplane().sphere(50).val().wrapped
    if convert:
        shp = BRepBuilderAPI_NurbsConvert(shp, True).Shape()
    fs = FaceSurface(wq.faces_of(shp)[0])
    u = np.array([0.0, 1.0, 2.5, 0.7])
    v = np.array([np.pi / 2, -np.pi / 2, np.pi / 2, 0.3])
    s = fs.sample(u, v)
    assert s.singular.tolist() == [True, True, True, False]
    for arr in (s.normal, s.K, s.H, s.christoffel):
        assert np.all(np.isfinite(arr))
    assert np.allclose(s.normal, s.point / 50.0, atol=1e-12)  # the exact limit, outward
    assert np.allclose(s.K, 1 / 2500.0, rtol=1e-6)


def test_c0_knot_lines_are_evaluated_one_sided():
    """A NURBS-converted sphere has double knots; each side is the limit from that side."""
    shp = BRepBuilderAPI_NurbsConvert(cq.Workplane().sphere(50).val().wrapped, True).Shape()
    fs = FaceSurface(wq.faces_of(shp)[0])
    data = fs.evaluator.bspline
    u0, u1 = fs.uv_bounds[:2]
    inner = np.unique(data.uknots[(data.uknots > u0 + 1e-9) & (data.uknots < u1 - 1e-9)])
    counts = [(data.uknots == k).sum() for k in inner]
    k = inner[int(np.argmax(counts))]
    assert max(counts) >= 2
    v = np.array([0.4])
    right = fs.derivatives([k], v, 2, uside=1)
    left = fs.derivatives([k], v, 2, uside=-1)
    assert np.abs(right[2, 0] - left[2, 0]).max() > 1e-3  # Suu jumps across the C0 line
    h = 1e-7
    assert np.allclose(right[2, 0], fs.reference_derivatives([k + h], v)[2, 0], atol=1e-4)
    assert np.allclose(left[2, 0], fs.reference_derivatives([k - h], v)[2, 0], atol=1e-4)
    assert np.allclose(right[0, 0], left[0, 0], atol=1e-12)  # positions agree (C0)


def test_christoffel_symbols_sphere_closed_form():
    R = 50.0
    fs = FaceSurface(wq.faces_of(cq.Workplane().sphere(R).val().wrapped)[0])
    u, v = _random_inside(fs, 200)
    g = fs.sample(u, v).christoffel  # [:, k, i, j]; sphere: E = R^2 cos^2 v, G = R^2
    assert np.allclose(g[:, 0, 0, 1], -np.tan(v), rtol=1e-10)  # Gamma^u_uv
    assert np.allclose(g[:, 0, 1, 0], -np.tan(v), rtol=1e-10)
    assert np.allclose(g[:, 1, 0, 0], np.sin(v) * np.cos(v), atol=1e-12)  # Gamma^v_uu
    for k, i, j in [(0, 0, 0), (0, 1, 1), (1, 0, 1), (1, 1, 1)]:
        assert np.allclose(g[:, k, i, j], 0.0, atol=1e-12)


def test_projection_matches_occt_and_reports_outside():
    shape = BRepBuilderAPI_NurbsConvert(cq.Solid.makeTorus(60, 20).wrapped, True).Shape()
    fs = FaceSurface(wq.faces_of(shape)[0])
    rng = np.random.default_rng(3)
    u, v = _random_inside(fs, 200)
    base = fs.sample(u, v)
    P = base.point + rng.uniform(-5, 5, (u.size, 1)) * base.normal
    proj = fs.project(P)
    occ = GeomAPI_ProjectPointOnSurf()
    for p, d in zip(P, proj.distance):
        occ.Init(gp_Pnt(*p), fs.geom)
        assert abs(occ.LowerDistance() - d) <= 1e-9
    assert proj.converged.all() and proj.inside.all()
    # with a nearby guess Newton lands on the same point
    guess = np.column_stack([u, v]) + 0.01
    assert np.allclose(fs.project(P, guess).point, proj.point, atol=1e-9)
    # a trimmed disc: points over the cut-away corner project outside the trim
    disc = cq.Workplane().circle(10).extrude(1).faces("<Z").val().wrapped
    fd = FaceSurface(disc)
    pr = fd.project(np.array([[0.0, 0.0, 3.0], [9.5, 9.5, -2.0]]))
    assert pr.inside.tolist() == [True, False]
    assert np.allclose(pr.distance, [3.0, 2.0], atol=1e-9)


@pytest.mark.parametrize("name", FIXTURE_NAMES)
def test_inside_matches_exact_classifier(name, fixture_shapes):
    rng = np.random.default_rng(7)
    for face in wq.faces_of(fixture_shapes[name]):
        fs = FaceSurface(face)
        u0, u1, v0, v1 = fs.uv_bounds
        u, v = rng.uniform(u0, u1, 400), rng.uniform(v0, v1, 400)
        cls = BRepTopAdaptor_FClass2d(face, 1e-9)
        ref = [cls.Perform(gp_Pnt2d(a, b)) in (TopAbs_IN, TopAbs_ON) for a, b in zip(u, v)]
        assert fs.inside(u, v).tolist() == ref


# -------------------------------------------------------------------- periodic B-splines


def _periodic_cases(tmp_path_factory):
    import periodic_shapes as ps

    tmp = tmp_path_factory.mktemp("periodic")
    cases = {
        "loft-ruled": wq.faces_of(ps.loft(True))[0],
        "loft-smooth-step": wq.faces_of(ps.loft_via_step(tmp))[0],
        "u-periodic-rational": ps.periodic_face(True, False),
        "u-periodic-polynomial": ps.periodic_face(True, False, rational=False),
        "v-periodic-rational": ps.periodic_face(False, True),
        "doubly-periodic": ps.periodic_face(True, True),
        "doubly-periodic-polynomial": ps.periodic_face(True, True, rational=False),
    }
    return cases


@pytest.fixture(scope="module")
def periodic_faces(tmp_path_factory):
    return _periodic_cases(tmp_path_factory)


PERIODIC = [
    "loft-ruled",
    "loft-smooth-step",
    "u-periodic-rational",
    "u-periodic-polynomial",
    "v-periodic-rational",
    "doubly-periodic",
    "doubly-periodic-polynomial",
]


@pytest.mark.parametrize("name", PERIODIC)
def test_periodic_bspline_matches_reference_in_every_period(name, periodic_faces):
    """u-, v- and doubly periodic B-spline faces (lofts through closed sections, one read back
    from STEP, and surfaces built periodic) at random uv, also two periods outside the first,
    against BRepAdaptor_Surface.D2 at the documented 1e-9 (this evaluated to (0, 0, 0) for
    non-rational periodic surfaces: OCCT's SetUNotPeriodic leaves their weights at 0)."""
    fs = FaceSurface(periodic_faces[name])
    assert fs.u_period or fs.v_period, f"{name} is not periodic"
    u0, u1, v0, v1 = fs.uv_bounds
    rng = np.random.default_rng(3)
    su, sv = (fs.u_period or 0.0) * 2, (fs.v_period or 0.0) * 2
    u = rng.uniform(u0 - su, u1 + su, 400)
    v = rng.uniform(v0 - sv, v1 + sv, 400)
    assert _max_rel_error(fs.derivatives(u, v, 2), fs.reference_derivatives(u, v, 2)) <= TOL
    # unrolled over a window straddling the seam: the compiled tracer's exact packing
    bs = fs.evaluator.bspline
    un = bs.unwrapped(
        None if bs.uperiod is None else (u0 - 0.7 * bs.uperiod, u1 + 1.3 * bs.uperiod),
        None if bs.vperiod is None else (v0 - 0.7 * bs.vperiod, v1 + 1.3 * bs.vperiod),
    )
    assert un.uperiod is None and un.vperiod is None
    uw = rng.uniform(u0 - 0.7 * su / 2, u1 + 1.3 * su / 2, 400) if su else u
    vw = rng.uniform(v0 - 0.7 * sv / 2, v1 + 1.3 * sv / 2, 400) if sv else v
    assert _max_rel_error(un.derivatives(uw, vw, 2), fs.reference_derivatives(uw, vw, 2)) <= TOL
