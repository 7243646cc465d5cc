"""The compiled geodesic tracer against its references: the packed surfaces and pcurves against
OCCT, its trim test against OCCT's classifier, its geodesics against the numpy lockstep tracer
(the same algorithm through per-face numpy/OCP calls) and, where it hands off, against a
closed form."""

from __future__ import annotations

import cadquery as cq
import numpy as np
import pytest
from OCP.BRep import BRep_Tool
from OCP.gp import gp_Pnt2d, gp_Vec2d

import wrinkle_cq as wq
from wrinkle_cq.geodesics import compiled as gc
from wrinkle_cq.geodesics import compiled_trim as ct
from wrinkle_cq.geodesics.defaults import MAX_STEP, TOL
from wrinkle_cq.geodesics.fan import sample_fan
from wrinkle_cq.geodesics.pack import edge_side_object, shell_arrays
from wrinkle_cq.geodesics.tracer import Tracer, geodesic, project_to_shell
from wrinkle_cq.geometry.boundary import Boundary
from wrinkle_cq.geometry.nurbs_kernels import alloc_scratch

PACKED = ["ellipsoid_mold", "patchwork", "shoe_last", "shoe_upper"]


def _cs(md):
    return (
        np.zeros((3, md + 1)),
        np.zeros((md + 1, md + 1)),
        np.zeros(md + 1),
        np.zeros(md + 1),
        np.zeros((2, md + 1)),
        np.zeros((3, 3)),
    )


@pytest.mark.parametrize("name", PACKED)
def test_packed_surfaces_and_pcurves_are_exact(fixture_shapes, name):
    """Every fast face evaluates as FaceSurface does (a plane as its bilinear B-spline), and
    every pcurve as OCCT's Geom2d curve, to rounding."""
    shell = wq.Shell(fixture_shapes[name])
    S = shell_arrays(shell)
    assert S.f_fast.all()  # these fixtures are all B-spline or plane faces
    rng = np.random.default_rng(1)
    D = np.zeros((3, 3, 3))
    sc = alloc_scratch(S.maxdeg, S.maxdeg, 2)
    for f in range(shell.n_faces):
        fs = shell.surface(f)
        u0, u1, v0, v1 = fs.uv_bounds
        u, v = rng.uniform(u0, u1, 20), rng.uniform(v0, v1, 20)
        ref = fs.derivatives(u, v, 2)
        scale = max(1.0, float(np.abs(ref[0, 0]).max()))
        for k in range(20):
            ct.surface_at(ct.face_of(S, f), u[k], v[k], -1, -1, 2, sc, D)
            for a, b in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)):
                assert np.allclose(D[a, b], ref[a, b, k], rtol=1e-12, atol=1e-12 * scale)
    C, cs = np.zeros((3, 2)), _cs(S.maxdeg)
    p, d1, d2 = gp_Pnt2d(), gp_Vec2d(), gp_Vec2d()
    for e in range(len(S.e_deg)):
        edge = edge_side_object(shell, e)
        face = shell.faces[int(S.e_face[e])]
        c2 = BRep_Tool.CurveOnSurface_s(edge, face, 0.0, 0.0)
        first, last = S.e_range[e]
        for t in np.linspace(first, last, 7):
            c2.D2(float(t), p, d1, d2)
            ct.pcurve_at(S, e, float(t), C, cs)
            assert np.allclose(C[0], (p.X(), p.Y()), atol=1e-12)
            assert np.allclose(C[1], (d1.X(), d1.Y()), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["patchwork", "shoe_last"])
def test_trim_test_matches_occt_classifier(fixture_shapes, name):
    """The compiled trim test against FaceSurface.inside (polygon + BRepTopAdaptor_FClass2d near
    the boundary) on trimmed faces, with points crowded near the boundary (not within 1e-7)."""
    shell = wq.Shell(fixture_shapes[name])
    S = shell_arrays(shell)
    C, cs = np.zeros((3, 2)), _cs(S.maxdeg)
    rng = np.random.default_rng(7)
    checked = 0
    for f in range(shell.n_faces):
        fs = shell.surface(f)
        if fs.is_rectangle:
            continue
        u0, u1, v0, v1 = fs.uv_bounds
        pts = np.column_stack(
            [
                rng.uniform(u0 - 0.05 * (u1 - u0), u1 + 0.05 * (u1 - u0), 400),
                rng.uniform(v0 - 0.05 * (v1 - v0), v1 + 0.05 * (v1 - v0), 400),
            ]
        )
        # and points just either side of the boundary chords' vertices
        poly = np.concatenate(fs.boundary_polygons())
        near = poly[rng.integers(0, len(poly), 300)] + rng.normal(scale=1e-4 * max(u1 - u0, v1 - v0), size=(300, 2))
        pts = np.vstack([pts, near])
        far = fs.boundary_distance(pts[:, 0], pts[:, 1]) > 1e-7 * max(u1 - u0, v1 - v0)
        pts = pts[far]
        ref = fs.inside(pts[:, 0], pts[:, 1])
        ours = np.array([ct.in_trim(S, f, float(a), float(b), C, cs) for a, b in pts])
        assert np.array_equal(ours, ref), np.flatnonzero(ours != ref)[:5]
        checked += 1
    assert checked >= 1


def _fan_frames(shell, edges, count, side):
    b = Boundary(shell, edges)
    return b.start_frames(b.equispaced(count), side)


@pytest.mark.quick
@pytest.mark.parametrize(
    "name,edges,side,length",
    [
        ("shoe_last", None, "left", 100.0),
        ("patchwork", [0], "auto", 80.0),
        ("ellipsoid_mold", [2, 5, 8, 11], "auto", 40.0),
        ("shoe_upper", None, "auto", 60.0),
    ],
)
def test_compiled_fan_matches_numpy_lockstep(fixture_shapes, name, edges, side, length):
    """Same algorithm, two implementations: the same stops, end points and seam crossings
    within 1e-8 mm (step sizes may differ in the last bits of the error estimate, so the
    intermediate points need not sit at the same arc lengths)."""
    shell = wq.Shell(fixture_shapes[name])
    if edges is None:
        edges = shell.free_edges[:1] if name == "shoe_upper" else _shoe_last_edges(shell)
    fr = _fan_frames(shell, edges, 24, side)
    L = np.full(len(fr.face), length)
    fast = Tracer(shell, compiled=True).trace(fr.face, fr.uv, fr.direction, L)
    ref = Tracer(shell, compiled=False).trace(fr.face, fr.uv, fr.direction, L)
    for a, b in zip(fast, ref):
        assert a.stop == b.stop
        assert np.linalg.norm(a.end - b.end) <= 1e-8
        assert abs(a.length - b.length) <= 1e-9
        assert abs(len(a.points) - len(b.points)) <= 0.05 * len(b.points)
        assert np.linalg.norm(a.tangents[-1] - b.tangents[-1]) <= 1e-8
        assert np.linalg.norm(a.normals[-1] - b.normals[-1]) <= 1e-8
        ja, jb = np.flatnonzero(np.diff(a.faces)), np.flatnonzero(np.diff(b.faces))
        assert np.array_equal(a.faces[ja], b.faces[jb]) and np.array_equal(a.faces[ja + 1], b.faces[jb + 1])
        assert np.all(np.linalg.norm(a.points[ja] - b.points[jb], axis=1) <= 1e-8)


def _shoe_last_edges(shell):
    from wrinkle_cq.bench.geodesic_bench import shoe_last_boundary

    return shoe_last_boundary(shell)[1]


def test_buffer_overflow_continues_exactly(fixture_shapes):
    """A small point buffer makes the kernel stop and resume many times: same geodesics."""
    shell = wq.Shell(fixture_shapes["shoe_last"])
    fr = _fan_frames(shell, _shoe_last_edges(shell), 8, "left")
    L = np.full(8, 100.0)
    a = gc.trace(shell, fr.face, fr.uv, fr.direction, L, TOL, MAX_STEP, cap=512, threads=1)
    b = gc.trace(shell, fr.face, fr.uv, fr.direction, L, TOL, MAX_STEP, cap=8, threads=2)
    for pa, pb in zip(a[0], b[0]):
        assert len(pb) > len(pa)
        for ca, cb in zip(zip(*pa), zip(*pb)):
            assert np.array_equal(np.concatenate(ca), np.concatenate(cb))
    assert np.array_equal(a[1], b[1])


@pytest.mark.quick
def test_handoff_across_a_cylindrical_fillet_closed_form():
    """Top plane (compiled) -> cylindrical fillet (not packed: handed off to the numpy tracer)
    -> side plane. Orthogonal to the fillet's axis the geodesic is the profile: 7 mm of plane,
    a quarter circle of radius 3, then down the side; obliquely, the unrolled straight line."""
    box = cq.Workplane().box(20, 20, 20).edges("|Y and >Z and >X").fillet(3).val()
    shell = wq.Shell(box)
    S = shell_arrays(shell)
    top = shell_arrays(shell).f_fast[project_to_shell(shell, (0, 0, 10))[0]]
    slow = {shell.surface(f).kind for f in range(shell.n_faces) if not S.f_fast[f]}
    assert top and slow == {"Cylinder", "Plane"}  # the fillet, and the two planes its arcs trim
    arc = 1.5 * np.pi
    g = geodesic(box, (0, 0, 10), (1, 0, 0), 7 + arc + 5, tol=1e-12)
    assert np.linalg.norm(g.end - np.array([10.0, 0.0, 2.0])) <= 1e-9
    assert len(set(g.faces.tolist())) == 3
    # oblique: unrolled, the path is straight at 45 degrees to the axis
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    g = geodesic(box, (0, -8, 10), d, np.sqrt(2) * (7 + arc + 2), tol=1e-12)
    assert np.linalg.norm(g.end - np.array([10.0, -8 + 7 + arc + 2, 5.0])) <= 1e-9
    ref = Tracer(shell, 1e-12, compiled=False).trace(g.faces[:1], g.uv[:1], d[None], [g.length])[0]
    assert np.linalg.norm(ref.end - g.end) <= 1e-10


def test_sample_fan_matches_per_geodesic_interpolation(fixture_shapes):
    shell = wq.Shell(fixture_shapes["shoe_last"])
    fr = _fan_frames(shell, _shoe_last_edges(shell), 12, "left")
    geos = Tracer(shell).trace(fr.face, fr.uv, fr.direction, np.linspace(20, 60, 12))
    t = np.linspace(0, 70, 97)
    P, T, N = sample_fan(geos, t)
    for k, g in enumerate(geos):
        p, d = g.at(t)
        assert np.allclose(P[k], p, atol=1e-12) and np.allclose(T[k], d, atol=1e-12)
        assert np.allclose(N[k], g.normals_at(t), atol=1e-9)


@pytest.mark.parametrize("name", PACKED)
def test_random_geodesics_match_numpy_lockstep(fixture_shapes, name):
    """Random starts and directions, 10-300 mm: many seam crossings, free boundaries, and the
    shoe last's feather line, whose two pcurves are 0.019 mm apart (both tracers keep the foot
    of the crossing point on the neighbour face)."""
    shell = wq.Shell(fixture_shapes[name])
    rng = np.random.default_rng(11)
    F, UV, D = [], [], []
    while len(F) < 30:
        f = int(rng.integers(shell.n_faces))
        fs = shell.surface(f)
        u0, u1, v0, v1 = fs.uv_bounds
        u, v = rng.uniform(u0, u1), rng.uniform(v0, v1)
        if not fs.inside([u], [v])[0]:
            continue
        n = fs.sample([u], [v]).normal[0]
        d = rng.normal(size=3)
        d -= (d @ n) * n
        F.append(f), UV.append((u, v)), D.append(d / np.linalg.norm(d))
    L = rng.uniform(10, 300, len(F))
    fast = Tracer(shell, compiled=True).trace(np.array(F), np.array(UV), np.array(D), L)
    ref = Tracer(shell, compiled=False).trace(np.array(F), np.array(UV), np.array(D), L)
    assert sum(np.count_nonzero(np.diff(g.faces)) for g in ref) >= 10
    for a, b in zip(fast, ref):
        assert a.stop == b.stop
        assert abs(a.length - b.length) <= 1e-8
        assert np.linalg.norm(a.end - b.end) <= 1e-8


def _nurbs(shape):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert

    return BRepBuilderAPI_NurbsConvert(shape, True).Shape()


def test_crossing_a_circular_edge_lands_on_the_circle():
    """A NURBS cylinder's cap is bounded by one closed circular edge: the crossing point is on
    the circle and the geodesic does not jump onto the wall (found in review: the feet were seeded
    from the step's start, which on the closed edge went to the far end)."""
    shell = wq.Shell(_nurbs(cq.Workplane().cylinder(20, 5).val().wrapped))
    fi, uv, _, _ = project_to_shell(shell, (3.573396622862417, -1.862503233490135, 10.0))
    d = np.array([[-0.10117607337423014, 0.9948685351223912, 0.0]])
    for compiled in (True, False):
        g = Tracer(shell, compiled=compiled).trace(np.array([fi]), uv[None], d, [8.0])[0]
        j = np.flatnonzero(np.diff(g.faces))[0]
        assert np.hypot(*g.points[j, :2]) == pytest.approx(5.0, abs=1e-9)
        assert np.linalg.norm(g.points[j + 1] - g.points[j]) <= 1e-9


@pytest.mark.slow
def test_fans_on_a_filleted_nurbs_box_never_jump():
    """Fans from many edges of a box with every edge filleted (26 NURBS faces, vertices where
    three fillets meet): between consecutive records the chord never exceeds the arc length, for
    both tracers, and they agree where no geodesic meets a pole or runs exactly along an edge."""
    shell = wq.Shell(_nurbs(cq.Workplane().box(20, 20, 20).edges().fillet(3).val().wrapped))
    count = 0
    for e in [i for i in range(shell.n_edges) if len(shell.edge_faces[i]) == 2 and not shell.is_seam(i)][::4]:
        b = Boundary(shell, [e])
        try:
            fr = b.start_frames(b.equispaced(9), "left")
        except wq.WrinkleError:  # an end of the edge where the two faces meet at a vertex
            continue
        L = np.full(9, 40.0)
        for compiled in (True, False):
            for g in Tracer(shell, compiled=compiled).trace(fr.face, fr.uv, fr.direction, L):
                chord = np.linalg.norm(np.diff(g.points, axis=0), axis=1)
                assert np.all(chord <= np.diff(g.arclength) + 1e-6), (e, compiled, chord.max())
                count += 1
    assert count >= 100


def test_a_geodesic_along_an_edge_leaves_through_its_vertex_without_a_jump():
    """Started on the top face's straight edge and heading along it into a vertical fillet's
    end vertex (review finding: the pcurve distance past the edge's end is to its tangent line,
    zero all along it, so the crossing was accepted 1.5 mm early and the point jumped)."""
    shell = wq.Shell(_nurbs(cq.Workplane().box(20, 16, 12).edges("|Z").fillet(3).val().wrapped))
    side = Tracer(shell).trace(
        np.array([0]), project_to_shell(shell, (-10, 0, 6))[1][None], np.array([[0, 1.0, 0]]), [12.0]
    )[0]
    for compiled in (True, False):
        g = Tracer(shell, compiled=compiled).trace(
            np.array([1]), np.array([[0.0, 8.0]]), np.array([[0.0, 1.0, 0.0]]), [12.0]
        )[0]
        chord = np.linalg.norm(np.diff(g.points, axis=0), axis=1)
        assert np.all(chord <= np.diff(g.arclength) + 1e-6)
        # the geodesic runs along the edge: it is the one started on the side face, to the
        # accuracy of where along the vertex it changes face
        assert np.linalg.norm(g.end - side.end) <= 1e-3


def test_periodic_faces_are_packed_and_traced_across_the_seam(tmp_path):
    """A smooth loft through closed sections read back from STEP (u-periodic, a C0 knot at the
    seam): its face is packed for the compiled kernel (unrolled exactly), and random geodesics
    of 200 mm that cross the periodic seam agree between the compiled kernel, the numpy
    tracer (which wraps the parameter instead) and a numpy trace at tol 1e-13 / 1 mm steps, to
    1e-7 mm (the tracers' own accuracy at tol 1e-9 over 200 mm)."""
    import periodic_shapes as ps

    shell = wq.Shell(ps.loft_via_step(tmp_path))
    S = shell_arrays(shell)
    assert S.f_fast.all()
    fs = shell.surface(0)
    assert fs.u_period
    rng = np.random.default_rng(0)
    n = 40
    u0, u1, v0, v1 = fs.uv_bounds
    uv = np.column_stack([rng.uniform(u0, u1, n), rng.uniform(v0 + 0.2 * (v1 - v0), v1 - 0.2 * (v1 - v0), n)])
    smp = fs.sample(uv[:, 0], uv[:, 1])
    t = smp.su / np.linalg.norm(smp.su, axis=1)[:, None]
    ang = rng.uniform(-0.3, 0.3, n)[:, None]
    d = np.cos(ang) * t + np.sin(ang) * np.cross(smp.normal, t)
    f0, L = np.zeros(n, dtype=int), np.full(n, 200.0)
    fast = Tracer(shell).trace(f0, uv, d, L)
    ref = Tracer(shell, compiled=False).trace(f0, uv, d, L)
    tight = Tracer(shell, 1e-13, 1.0, compiled=False).trace(f0, uv, d, L)
    crossed = sum(np.any(np.abs(np.diff(g.uv[:, 0])) > 0.5 * fs.u_period) for g in ref)
    assert crossed >= 10  # most of them go round the seam
    for a, b, c in zip(fast, ref, tight):
        assert a.stop == b.stop == c.stop
        assert np.linalg.norm(a.end - b.end) <= 1e-7
        assert np.linalg.norm(a.end - c.end) <= 1e-7 and np.linalg.norm(b.end - c.end) <= 1e-7


@pytest.mark.slow
def test_a_cold_cache_says_so_once_and_traces_with_numpy_meanwhile(tmp_path):
    """First run after installing (an empty numba cache): one line says the kernel compiles in
    the background, the command does not wait for it and gives the warm run's answer (the numpy
    tracer is the same algorithm); the background compiler is stopped here at once."""
    import json
    import os
    import subprocess
    import sys

    from conftest import fixture_path, kill_background_compilers

    args = [
        sys.executable,
        "-m",
        "wrinkle_cq_launcher",
        "geodesic",
        str(fixture_path("shoe_last")),
        "--start",
        "150,36.8,3.9",
        "--direction",
        "0,0,1",
        "--length",
        "40",
        "--json",
    ]
    warm = subprocess.run(args, capture_output=True, text=True, timeout=300)
    env = {k: v for k, v in os.environ.items() if k != "WRINKLE_CQ_COMPILE"}  # (the suite sets "wait")
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    cold = subprocess.run(args, capture_output=True, text=True, timeout=300, env=env)
    try:
        assert warm.returncode == cold.returncode == 0, cold.stderr
        assert cold.stderr.count("compiling the geodesic kernel in the background") == 1
        assert cold.stderr.count("\n") == 1 and "compiling" not in warm.stderr
        a, b = json.loads(warm.stdout), json.loads(cold.stdout)
        assert (
            len(a["points"]) == len(b["points"])
            and np.linalg.norm(np.subtract(a["points"][-1], b["points"][-1])) <= 1e-7
        )
    finally:
        kill_background_compilers(tmp_path)
