"""C along any curve (issue 15): sections, curve files, points, imprinting, tapers, variation.

Truth: on the sphere cap (R = 50 mm, fixtures/step/sphere_cap.step) the geodesics orthogonal to
a circle of latitude are meridians and the normal is radial, so a wrinkle along the latitude
theta0 on both sides is, at longitude phi and latitude theta (t = R (theta - theta0)),

    r(phi, theta) = R + max(0, 1 - |t|/e) a sin(n phi' + phase)

(phi' the longitude measured from C's start in C's direction). The phase and direction depend
on where and which way the curve starts; they are fitted (two numbers), the amplitude and the
form are not. Tolerance 0.03 mm (the issue's).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wrinkle_cq as wq
from wrinkle_cq.curves import Section, Through, parse_points, parse_section
from wrinkle_cq.errors import GeometryError, ParameterError
from wrinkle_cq.parametric import WaveProfile, smoothstep, taper

ROOT = Path(__file__).resolve().parents[1]
CAP = ROOT / "fixtures" / "step" / "sphere_cap.step"
UPPER = ROOT / "fixtures" / "step" / "shoe_upper.step"
R, LAT = 50.0, np.pi / 6
Z0, R0 = R * np.sin(LAT), R * np.cos(LAT)
A, E, N = 1.0, 8.0, 6


def _circle(n=41, z=Z0, r=R0, a0=0.0, a1=2 * np.pi):
    t = np.linspace(a0, a1, n)
    return [(r * np.cos(x), r * np.sin(x), z) for x in t]


def _surface_points(shape, per=36):
    """Points inside the trims of every face of ``shape`` (a uv grid per face)."""
    pts = []
    for f in wq.faces_of(shape):
        fs = wq.FaceSurface(f)
        u0, u1, v0, v1 = fs.uv_bounds
        u, v = np.meshgrid(np.linspace(u0, u1, per), np.linspace(v0, v1, per))
        u, v = u.ravel(), v.ravel()
        ok = fs.inside(u, v)
        pts.append(fs.sample(u[ok], v[ok]).point)
    return np.concatenate(pts)


def _closed_form_residual(shape, a, e, n, taper_fn=None):
    """Largest |r - R - w| over the result, with w the closed form (phase, direction fitted)."""
    P = _surface_points(shape)
    r = np.linalg.norm(P, axis=1)
    theta = np.arcsin(np.clip(P[:, 2] / r, -1, 1))
    phi = np.arctan2(P[:, 1], P[:, 0])
    t = R * (theta - LAT)
    dec = np.maximum(0.0, 1.0 - np.abs(t) / e)
    w = r - R
    best = np.inf
    for sgn in (1.0, -1.0):
        x = sgn * n * phi
        win = dec if taper_fn is None else dec * taper_fn(phi, sgn)
        M = np.column_stack([win * np.sin(x), win * np.cos(x)])
        coef, *_ = np.linalg.lstsq(M, w, rcond=None)
        psi = np.arctan2(coef[1], coef[0])
        res = np.abs(w - a * win * np.sin(x + psi))
        best = min(best, float(res.max()))
    return best


@pytest.fixture(scope="module")
def cap():
    return wq.read_shape(CAP)


@pytest.fixture(scope="module")
def circle_step(tmp_path_factory):
    """The circle of latitude as a curve file (a STEP of one edge)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.gp import gp_Ax2, gp_Circ, gp_Dir, gp_Pnt

    edge = BRepBuilderAPI_MakeEdge(gp_Circ(gp_Ax2(gp_Pnt(0, 0, Z0), gp_Dir(0, 0, 1)), R0)).Edge()
    path = tmp_path_factory.mktemp("curves") / "latitude.step"
    wq.write_step(edge, path)
    return path


@pytest.mark.parametrize("how", ["section", "file", "points"])
def test_latitude_both_sides_matches_closed_form(cap, circle_step, how):
    c = {"section": Section((0, 0, Z0), (0, 0, 1)), "file": circle_step, "points": Through(_circle())}[how]
    res = wq.parametric_wrinkle(cap, c, A, E, N, side="both")
    rep = res.report
    cur = rep["boundary"]["curve"]
    assert cur["imprinted"] and cur["closed"] and cur["distance"] < 1e-3
    assert rep["boundary"]["length"] == pytest.approx(2 * np.pi * R0, abs=2e-3)
    assert rep["fit"]["max_deviation"] <= 0.01
    from OCP.BRepCheck import BRepCheck_Analyzer

    assert BRepCheck_Analyzer(res.topods_shape).IsValid()
    assert _closed_form_residual(res.topods_shape, A, E, N) < 0.03


def test_auto_side_of_a_curve_is_both(cap):
    res = wq.parametric_wrinkle(cap, Section((0, 0, Z0), (0, 0, 1)), A, E, N)
    assert len(res.report["fit"]["poles"]) == 2  # a patch per side


def test_curve_off_the_surface_is_refused_naming_the_distance(cap):
    with pytest.raises(GeometryError, match=r"the curve is 5(\.\d+)? mm from the shell .* more than the 1 mm allowed"):
        wq.parametric_wrinkle(cap, Through(_circle(r=R0 + 5 * np.cos(LAT), z=Z0 + 5 * np.sin(LAT))), A, E, N)
    # within a looser tolerance the same curve is projected onto the sphere and wrinkled
    res = wq.parametric_wrinkle(cap, Through(_circle(r=R0 + 5 * np.cos(LAT), z=Z0 + 5 * np.sin(LAT))), A, E, N,
                                curve_tolerance=6.0)
    assert res.report["boundary"]["curve"]["distance"] == pytest.approx(5.0, abs=1e-3)
    assert _closed_form_residual(res.topods_shape, A, E, N) < 0.03


def test_section_missing_the_shell_is_refused(cap):
    with pytest.raises(wq.ShapeError, match="does not cut the shell"):
        wq.parametric_wrinkle(cap, Section((0, 0, 200), (0, 0, 1)), A, E, N)


def test_open_curve_ending_inside_a_face_fades_out(cap):
    """Half the latitude circle (phi from 0.5 to 0.5 + pi): not imprinted (its ends are inside
    the face), both sides, tapered over one wavelength at each end (the default); the result
    is the closed form times the taper window S(d / lambda) at both ends."""
    a0, a1, n = 0.5, 0.5 + np.pi, 4
    res = wq.parametric_wrinkle(cap, Through(_circle(31, a0=a0, a1=a1)), A, E, n)
    rep = res.report
    cur = rep["boundary"]["curve"]
    assert not cur["imprinted"] and cur["ends_on_free_boundary"] == [False, False]
    L = rep["boundary"]["length"]
    assert L == pytest.approx(R0 * np.pi, abs=2e-3)
    lam = L / n
    assert rep["parameters"]["taper"] == pytest.approx([lam, lam])

    def window(phi, sgn):  # C runs from a0 towards a1 (sgn = +1 is that direction)
        s = np.clip(np.mod(phi - a0, 2 * np.pi), 0, np.pi) * R0
        return np.where((np.mod(phi - a0, 2 * np.pi) <= np.pi), taper(s, L, (lam, lam)), 0.0)

    assert _closed_form_residual(res.topods_shape, A, E, n * 2, window) < 0.03  # n waves on half a circle
    from OCP.BRepCheck import BRepCheck_Analyzer

    assert BRepCheck_Analyzer(res.topods_shape).IsValid()


def test_taper_window_value_and_slope_vanish_at_the_ends():
    L, lam = 100.0, 20.0
    s = np.array([0.0, 1e-4, lam, 50.0, L - lam, L - 1e-4, L])
    w = taper(s, L, (lam, lam))
    assert w[0] == 0 and w[-1] == 0 and w[2] == 1 and w[3] == 1 and w[4] == 1
    assert w[1] < 1e-10 and w[5] < 1e-10  # ~ 10 (1e-4/20)^3: value and slope (and curvature) 0
    h = 1e-6
    assert abs((smoothstep(h) - smoothstep(0.0)) / h) < 1e-9
    prof = WaveProfile(L, 5, 2.0, False, tapers=(lam, lam))
    d = (prof(np.array([h, L - h])) - prof(np.array([0.0, L]))) / np.array([h, -h])
    assert np.all(np.abs(d) < 1e-8)


def test_random_variation_is_seeded_and_reported(cap):
    L = 2 * np.pi * R0
    p1 = WaveProfile(L, 6, 1.0, True, amplitude_variation=0.3, spacing_variation=0.2, seed=7)
    p2 = WaveProfile(L, 6, 1.0, True, amplitude_variation=0.3, spacing_variation=0.2, seed=7)
    p3 = WaveProfile(L, 6, 1.0, True, amplitude_variation=0.3, spacing_variation=0.2, seed=8)
    s = np.linspace(0, L, 500)
    assert np.array_equal(p1(s), p2(s)) and not np.allclose(p1(s), p3(s))
    wr = p1.report()["wrinkles"]
    assert len(wr) == 6 and wr[0]["s0"] == 0 and wr[-1]["s1"] == pytest.approx(L)
    lens = np.array([w["s1"] - w["s0"] for w in wr])
    assert np.all(np.abs(lens / (L / 6) - 1) <= 0.2 * 1.5) and np.ptp(lens) > 0  # rescaled to sum L
    amps = np.array([w["amplitude"] for w in wr])
    assert np.all((amps >= 0.7 - 1e-12) & (amps <= 1.3 + 1e-12)) and np.ptp(amps) > 0
    # one full wave per wrinkle: zero at each wrinkle's ends and periodic (smooth) across s = 0 = L
    assert np.allclose(p1(np.array([w["s0"] for w in wr])), 0.0, atol=1e-12)
    assert p1(np.array([1e-7]))[0] == pytest.approx(p1(np.array([L + 1e-7]))[0], abs=1e-9)
    res = wq.parametric_wrinkle(cap, Section((0, 0, Z0), (0, 0, 1)), A, E, N, amplitude_variation=0.3,
                                spacing_variation=0.2, seed=7)
    par = res.report["parameters"]
    assert par["seed"] == 7 and len(par["wrinkles"]) == N and res.report["fit"]["max_deviation"] <= 0.01
    with pytest.raises(ParameterError, match="amplitude_variation must be"):
        wq.parametric_wrinkle(cap, Section((0, 0, Z0), (0, 0, 1)), A, E, N, amplitude_variation=2.0)


def test_offset_of_a_latitude_section_is_the_latitude_closed_form(cap):
    d = 6.0
    for side in ("left", "right"):
        oc = wq.geodesic_offset_curve(cap, Section((0, 0, Z0), (0, 0, 1)), d, side)
        lengths = [2 * np.pi * R * np.cos(LAT + sg * d / R) for sg in (1, -1)]
        assert min(abs(oc.length - x) for x in lengths) < 1e-3
        z = oc.sample(200)[:, 2]
        assert np.ptp(z) < 1e-4  # a circle of latitude


def test_open_curve_across_two_faces_of_the_upper_is_one_valid_shell():
    """A vamp line (the plane x = 200 across the toe): from lasting margin to lasting margin
    over two faces; its ends meet the margin obliquely and are pulled back (reported)."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    from wrinkle_cq.shell import Shell

    up = wq.read_shape(UPPER)
    res = wq.parametric_wrinkle(up, Section((200, 0, 60), (1, 0, 0)), 1.5, 8.0, 5, side="both")
    cur = res.report["boundary"]["curve"]
    assert cur["end_angles"][0] is not None and all(x > 0 for x in cur["pulled_back"])
    assert res.report["fit"]["max_deviation"] <= 0.01
    out = Shell(res.topods_shape)
    assert BRepCheck_Analyzer(res.topods_shape).IsValid() and len(out.components) == 1
    assert len(out.free_edges) and res.report["area"]["after"] > res.report["area"]["before"]


def test_loop_around_the_upper_crosses_every_face():
    """A closed section around the upper between the top line and the lasting margin crosses the
    four faces' seams: imprinted, wrinkled on both sides, one valid shell."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    from wrinkle_cq.shell import Shell

    up = wq.read_shape(UPPER)
    res = wq.parametric_wrinkle(up, LOOP, 1.0, 5.0, 24)
    cur = res.report["boundary"]["curve"]
    assert cur["imprinted"] and cur["closed"] and cur["faces_split"] >= 4
    assert BRepCheck_Analyzer(res.topods_shape).IsValid() and len(Shell(res.topods_shape).components) == 1


LOOP = Section((140.0, 0.0, 37.2), (0.094, 0.0, 1.0))  # around the upper, below the top line


def test_parsers():
    assert parse_points("1,2,3;-4,5,6").points == ((1.0, 2.0, 3.0), (-4.0, 5.0, 6.0))
    s = parse_section("0,0,25;0,0,2")
    assert s.point == (0.0, 0.0, 25.0) and s.normal == (0.0, 0.0, 1.0)
    for bad in ("1,2;3,4,5", "a,b,c", ""):
        with pytest.raises(ParameterError):
            parse_points(bad)
    with pytest.raises(ParameterError):
        parse_section("0,0,0")
    with pytest.raises(ParameterError, match="zero vector"):
        Section((0, 0, 0), (0, 0, 0))


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "wrinkle_cq.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT)


def test_cli_section_through_and_curve(tmp_path, circle_step):
    rep = tmp_path / "r.json"
    r = _cli("parametric", CAP, "-o", tmp_path / "a.step", "--section", f"0,0,{Z0};0,0,1", "--amplitude", A,
             "--extent", E, "--count", N, "--report", rep)
    assert r.returncode == 0, r.stderr
    assert json.loads(rep.read_text())["boundary"]["curve"]["kind"] == "section"
    pts = ";".join(",".join(f"{c:.9f}" for c in p) for p in _circle())
    r = _cli("parametric", CAP, "-o", tmp_path / "b.step", "--through", pts, "--amplitude", A, "--extent", E,
             "--count", N)
    assert r.returncode == 0, r.stderr
    r = _cli("offset", CAP, "-o", tmp_path / "c.step", "--curve", circle_step, "--distance", 5, "--side", "left")
    assert r.returncode == 0, r.stderr
    # two ways at once, none, or a curve file as the output: exit 2, one line, nothing written
    for args in (["--edges", "1", "--section", "0,0,1;0,0,1"], []):
        r = _cli("parametric", CAP, "-o", tmp_path / "d.step", *args, "--amplitude", 1, "--extent", 5, "--count", 4)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    r = _cli("parametric", CAP, "-o", circle_step, "--curve", circle_step, "--amplitude", 1, "--extent", 5,
             "--count", 4)
    assert r.returncode == 2 and "curve" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "d.step").exists()
    r = _cli("parametric", CAP, "-o", tmp_path / "e.step", "--through", "1,2,3;4,5,6", "--amplitude", 1,
             "--extent", 5, "--count", 4)
    assert r.returncode == 2 and "mm from the shell" in r.stderr and "Traceback" not in r.stderr


def test_job_file_with_section_and_curve(tmp_path, circle_step):
    from wrinkle_cq.batch import load_jobs, run_batch

    jf = tmp_path / "jobs.toml"
    jf.write_text(f"""
[[job]]
name = "sec"
input = "{CAP}"
operator = "parametric"
section = {{ point = [0, 0, {Z0}], normal = [0, 0, 1] }}
output = "{tmp_path}/sec.step"
parameters = {{ amplitude = 1.0, extent = 8.0, count = 6 }}

[[job]]
name = "file"
input = "{CAP}"
operator = "offset"
curve = "{circle_step}"
output = "{tmp_path}/off.step"
parameters = {{ distance = 5.0, side = "left" }}
""")
    jobs = load_jobs(jf)
    assert jobs[0].curve == {"section": {"point": [0.0, 0.0, Z0], "normal": [0.0, 0.0, 1.0]}}
    out = run_batch(jobs, workers=1)
    assert [r.status for r in out] == ["done", "done"], [r.error for r in out]
    bad = tmp_path / "bad.toml"
    bad.write_text(jf.read_text().replace('name = "sec"', 'name = "sec"\nedges = [1]'))
    with pytest.raises(wq.WrinkleError, match="exactly one way"):
        load_jobs(bad)


def test_workplane_curve_keyword(cap):
    cq = pytest.importorskip("cadquery")
    wp = cq.Workplane().add(cap).wrinkle(A, E, N, curve=Section((0, 0, Z0), (0, 0, 1)))
    assert wp.report["boundary"]["curve"]["imprinted"]
    # a user's spline on the stack, not an edge of the shape
    spline = cq.Edge.makeSpline([cq.Vector(*p) for p in _circle(13)[:-1]], periodic=True)
    wp2 = cq.Workplane().add(cap).add(spline).wrinkle(A, E, N)
    assert wp2.report["boundary"]["curve"]["kind"] == "curve"
    assert wp2.report["fit"]["max_deviation"] <= 0.01


def test_open_curve_from_free_boundary_to_free_boundary_is_imprinted():
    """A generator of the cylinder (the plane through the axis): it meets both rims at right
    angles and the rims are geodesics, so its ends stay on the free boundary; imprinted, both
    sides, no taper, one valid shell with the same free boundary length as before."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    from wrinkle_cq.shell import Shell

    cyl = wq.read_shape(ROOT / "fixtures" / "step" / "cylinder.step")
    res = wq.parametric_wrinkle(cyl, Section((-30.0, 0.0, 40.0), (0.0, 1.0, 0.0)), 1.0, 10.0, 3)
    cur = res.report["boundary"]["curve"]
    assert cur["imprinted"] and cur["ends_on_free_boundary"] == [True, True] and cur["pulled_back"] == [0.0, 0.0]
    assert cur["end_angles"] == pytest.approx([90.0, 90.0], abs=1e-6)
    assert res.report["parameters"]["taper"] == [0.0, 0.0]
    assert res.report["boundary"]["length"] == pytest.approx(80.0, abs=1e-6)
    assert BRepCheck_Analyzer(res.topods_shape).IsValid() and len(Shell(res.topods_shape).components) == 1


def test_energy_operator_along_a_section(cap):
    """The energy operator takes a curve too (the latitude section, both sides)."""
    res = wq.energy_wrinkle(cap, Section((0, 0, Z0), (0, 0, 1)), 8.0, 12, beta=0.05, threshold=0.001)
    rep = res.report
    assert rep["boundary"]["curve"]["imprinted"] and len(rep["strips"]) == 12
    # K* of a strip pair (both sides) is its Gaussian curvature integral, K = 1/R^2 on the sphere
    assert sum(s["K_gauss_bonnet"] for s in rep["strips"]) == pytest.approx(sum(s["area"] for s in rep["strips"]) / R**2,
                                                                            rel=1e-6)
