"""C along any curve (issue 15): sections, curve files, points, imprinting, tapers, variation.

Truth: on the sphere cap (R = 50 mm, fixtures/step/sphere_cap.step) the geodesics orthogonal to
a circle of latitude are meridians and the normal is radial, so a wrinkle along the latitude
theta0 on both sides is, at longitude phi and latitude theta (t = R (theta - theta0)),

    r(phi, theta) = R + max(0, 1 - |t|/e) a sin(n phi' + phase)

(phi' the longitude measured from C's start in C's direction). For points and a curve file
the start and the direction are the user's (longitude 0, counter-clockwise): nothing is fitted.
A plane section starts wherever OCCT's section does: its phase and direction are fitted (two
numbers), the amplitude and the form are not. The taper window is written out here,
``S(x) = 10 x^3 - 15 x^4 + 6 x^5``. Tolerance 0.03 mm (the issue's).
"""

from __future__ import annotations

import json
from pathlib import Path

import cli_fork
import numpy as np
import pytest

import wrinkle_cq as wq
from wrinkle_cq.errors import GeometryError, ParameterError
from wrinkle_cq.geometry.curves import Section, Through, parse_points, parse_section
from wrinkle_cq.wrinkle.parametric import WaveProfile, smoothstep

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


def _S(x):
    """The taper's smoothstep, written out (the truth, not the package's function)."""
    x = np.clip(x, 0.0, 1.0)
    return 10 * x**3 - 15 * x**4 + 6 * x**5


def _closed_form_residual(shape, a, e, n, window=None, phase0=None):
    """Largest |r - R - w| over the result, w the closed form ``max(0, 1 - |t|/e) a sin(n phi +
    phase)`` (times ``window(phi)``). ``phase0``: the known phase (direction counter-clockwise);
    None: phase and direction fitted (a section)."""
    P = _surface_points(shape)
    r = np.linalg.norm(P, axis=1)
    theta = np.arcsin(np.clip(P[:, 2] / r, -1, 1))
    phi = np.arctan2(P[:, 1], P[:, 0])
    t = R * (theta - LAT)
    dec = np.maximum(0.0, 1.0 - np.abs(t) / e)
    w = r - R
    win = dec if window is None else dec * window(phi)
    if phase0 is not None:
        return float(np.max(np.abs(w - a * win * np.sin(n * phi + phase0))))
    best = np.inf
    for sgn in (1.0, -1.0):
        x = sgn * n * phi
        M = np.column_stack([win * np.sin(x), win * np.cos(x)])
        coef, *_ = np.linalg.lstsq(M, w, rcond=None)
        psi = np.arctan2(coef[1], coef[0])
        best = min(best, float(np.max(np.abs(w - a * win * np.sin(x + psi)))))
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
    # points and the file start at longitude 0 and run counter-clockwise: the phase is known
    assert _closed_form_residual(res.topods_shape, A, E, N, phase0=None if how == "section" else 0.0) < 0.03


def test_a_loop_starts_where_the_users_curve_does(cap):
    """A loop of points starting at longitude 1 rad: imprinted, its edge starts at the face's
    seam, but the wave starts at the user's first point: sin(n (phi - 1))."""
    res = wq.parametric_wrinkle(cap, Through(_circle(a0=1.0, a1=1.0 + 2 * np.pi)), A, E, N)
    assert res.report["boundary"]["curve"]["start_offset"] > 0
    assert _closed_form_residual(res.topods_shape, A, E, N, phase0=-N * 1.0) < 0.03


def test_auto_side_of_a_curve_is_both(cap):
    res = wq.parametric_wrinkle(cap, Section((0, 0, Z0), (0, 0, 1)), A, E, N)
    assert len(res.report["fit"]["poles"]) == 2  # a patch per side


def test_curve_off_the_surface_is_refused_naming_the_distance(cap):
    with pytest.raises(GeometryError, match=r"the curve is 5(\.\d+)? mm from the shell .* more than the 1 mm allowed"):
        wq.parametric_wrinkle(cap, Through(_circle(r=R0 + 5 * np.cos(LAT), z=Z0 + 5 * np.sin(LAT))), A, E, N)
    # within a looser tolerance the same curve is projected onto the sphere and wrinkled
    res = wq.parametric_wrinkle(
        cap, Through(_circle(r=R0 + 5 * np.cos(LAT), z=Z0 + 5 * np.sin(LAT))), A, E, N, curve_tolerance=6.0
    )
    assert res.report["boundary"]["curve"]["distance"] == pytest.approx(5.0, abs=1e-3)
    assert _closed_form_residual(res.topods_shape, A, E, N, phase0=0.0) < 0.03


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

    def window(phi):  # C runs from a0 to a1 counter-clockwise; nothing beyond its end geodesics
        d = np.mod(phi - a0, 2 * np.pi)
        s = np.clip(d, 0, np.pi) * R0
        return np.where(d <= np.pi, _S(s / lam) * _S((L - s) / lam), 0.0)

    # n waves on half a circle: sin(2 pi n s / L) = sin(2 n (phi - a0)); start and direction known
    assert _closed_form_residual(res.topods_shape, A, E, n * 2, window, phase0=-2 * n * a0) < 0.03
    from OCP.BRepCheck import BRepCheck_Analyzer

    assert BRepCheck_Analyzer(res.topods_shape).IsValid()


def test_taper_window_value_and_slope_vanish_at_the_ends():
    from wrinkle_cq.wrinkle.parametric import taper

    L, lam = 100.0, 20.0
    s = np.array([0.0, 1e-4, lam, 50.0, L - lam, L - 1e-4, L])
    w = taper(s, L, (lam, lam))
    assert np.allclose(
        taper(np.linspace(0, L, 101), L, (lam, lam)),
        _S(np.linspace(0, L, 101) / lam) * _S((L - np.linspace(0, L, 101)) / lam),
        atol=1e-15,
    )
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
    res = wq.parametric_wrinkle(
        cap, Section((0, 0, Z0), (0, 0, 1)), A, E, N, amplitude_variation=0.3, spacing_variation=0.2, seed=7
    )
    par = res.report["parameters"]
    assert par["seed"] == 7 and len(par["wrinkles"]) == N and res.report["fit"]["max_deviation"] <= 0.01
    with pytest.raises(ParameterError, match="amplitude_variation must be"):
        wq.parametric_wrinkle(cap, Section((0, 0, Z0), (0, 0, 1)), A, E, N, amplitude_variation=2.0)


@pytest.mark.quick
def test_offset_of_a_latitude_section_is_the_latitude_closed_form(cap):
    """The section runs counter-clockwise seen from +z on the outward-facing cap, so its left
    (N x T) is north: the left offset is the latitude theta + d/R, the right one theta - d/R."""
    d = 6.0
    for side, sg in (("left", 1.0), ("right", -1.0)):
        oc = wq.geodesic_offset_curve(cap, Section((0, 0, Z0), (0, 0, 1)), d, side)
        assert oc.length == pytest.approx(2 * np.pi * R * np.cos(LAT + sg * d / R), abs=1e-3)
        z = oc.sample(200)[:, 2]
        assert np.max(np.abs(z - R * np.sin(LAT + sg * d / R))) < 1e-4  # that circle of latitude
    with pytest.raises(ParameterError, match="choose side='left' or 'right'"):
        wq.geodesic_offset_curve(cap, Section((0, 0, Z0), (0, 0, 1)), d)


def test_loop_around_the_upper_crosses_every_face():
    """A closed section around the upper between the top line and the lasting margin crosses the
    four faces' seams: imprinted, wrinkled on both sides, one valid shell."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    from wrinkle_cq.geometry.shell import Shell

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
    return cli_fork.run(*args, cwd=ROOT, text=True)  # python -m wrinkle_cq ARGS, forked warm


def test_cli_section_through_and_curve(tmp_path, circle_step):
    rep = tmp_path / "r.json"
    r = _cli(
        "parametric",
        CAP,
        "-o",
        tmp_path / "a.step",
        "--section",
        f"0,0,{Z0};0,0,1",
        "--amplitude",
        A,
        "--extent",
        E,
        "--count",
        N,
        "--report",
        rep,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(rep.read_text())["boundary"]["curve"]["kind"] == "section"
    pts = ";".join(",".join(f"{c:.9f}" for c in p) for p in _circle())
    r = _cli(
        "parametric", CAP, "-o", tmp_path / "b.step", "--through", pts, "--amplitude", A, "--extent", E, "--count", N
    )
    assert r.returncode == 0, r.stderr
    r = _cli("offset", CAP, "-o", tmp_path / "c.step", "--curve", circle_step, "--distance", 5, "--side", "left")
    assert r.returncode == 0, r.stderr
    # two ways at once, none, or a curve file as the output: exit 2, one line, nothing written
    for args in (["--edges", "1", "--section", "0,0,1;0,0,1"], []):
        r = _cli("parametric", CAP, "-o", tmp_path / "d.step", *args, "--amplitude", 1, "--extent", 5, "--count", 4)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    r = _cli(
        "parametric", CAP, "-o", circle_step, "--curve", circle_step, "--amplitude", 1, "--extent", 5, "--count", 4
    )
    assert r.returncode == 2 and "curve" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "d.step").exists()
    r = _cli(
        "parametric",
        CAP,
        "-o",
        tmp_path / "e.step",
        "--through",
        "1,2,3;4,5,6",
        "--amplitude",
        1,
        "--extent",
        5,
        "--count",
        4,
    )
    assert r.returncode == 2 and "mm from the shell" in r.stderr and "Traceback" not in r.stderr


def test_job_file_with_section_and_curve(tmp_path, circle_step):
    from wrinkle_cq.apps.batch import run_batch
    from wrinkle_cq.apps.jobs import load_jobs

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


@pytest.mark.quick
def test_open_curve_from_free_boundary_to_free_boundary_is_imprinted():
    """A generator of the cylinder (the plane through the axis): it meets both rims at right
    angles and the rims are geodesics, so its ends stay on the free boundary; imprinted, both
    sides, no taper, one valid shell with the same free boundary length as before."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    from wrinkle_cq.geometry.shell import Shell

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
    assert sum(s["K_gauss_bonnet"] for s in rep["strips"]) == pytest.approx(
        sum(s["area"] for s in rep["strips"]) / R**2, rel=1e-6
    )


def test_review_cases_refused_or_wrinkled_clearly(cap, tmp_path):
    """Cases an independent review found: an end on a corner of the free boundary (pulled
    back, not a crash or a hang), a curve along a periodic seam (kept on the surface), a loop
    whose ends miss each other by a hair, a curve file holding faces, a C of the wrong type."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    def sph(lon, lat):
        return (R * np.cos(lat) * np.cos(lon), R * np.cos(lat) * np.sin(lon), R * np.sin(lat))

    res = wq.parametric_wrinkle(cap, Through([sph(0.5 * x, 0.5 * x) for x in np.linspace(0, 1, 41)]), 1.0, 5.0, 4)
    assert res.report["boundary"]["curve"]["pulled_back"][0] > 0  # the seam/rim corner at (50, 0, 0)
    assert BRepCheck_Analyzer(res.topods_shape).IsValid()
    cyl = wq.read_shape(ROOT / "fixtures" / "step" / "cylinder.step")
    res = wq.parametric_wrinkle(cyl, Section((30.0, 0.0, 40.0), (0.0, 1.0, 0.0)), 1.0, 10.0, 3)  # on the seam
    assert not res.report["boundary"]["curve"]["imprinted"] and BRepCheck_Analyzer(res.topods_shape).IsValid()
    pts = _circle()
    near = pts[:-1] + [(pts[-1][0], pts[-1][1] + 1e-4, pts[-1][2])]  # closes within 1e-3 mm: a loop
    assert wq.parametric_wrinkle(cap, Through(near), A, E, N).report["boundary"]["closed"]
    gap = pts[:-1] + [(R0 * np.cos(-0.002), R0 * np.sin(-0.002), Z0)]  # 0.09 mm short: refused early
    with pytest.raises(GeometryError, match=r"two ends are 0\.0\d+ mm apart"):
        wq.parametric_wrinkle(cap, Through(gap), A, E, N)
    with pytest.raises(wq.InputFileError, match="holds faces"):
        wq.parametric_wrinkle(cap, CAP, A, E, N)
    with pytest.raises(ParameterError, match="C must be edge indices"):
        wq.parametric_wrinkle(cap, 42, A, E, N)


def test_force_never_overwrites_the_curve_file(tmp_path, circle_step):
    before = circle_step.read_bytes()
    r = _cli(
        "parametric",
        CAP,
        "-o",
        circle_step,
        "--curve",
        circle_step,
        "--amplitude",
        A,
        "--extent",
        E,
        "--count",
        N,
        "--force",
    )
    assert r.returncode == 2 and "would overwrite the curve" in r.stderr and circle_step.read_bytes() == before


def test_vamp_example_fit_and_fallback():
    """The example's vamp wrinkle (a = 2, e = 10, n = 6, smooth decay; the plane x = 200 across
    the toe, from lasting margin to lasting margin over two faces): OCCT's grid interpolation
    overshoots beside C's ends there and the (s, t) not-a-knot fit is taken (reported); half a
    wavelength of taper at the pulled-back ends."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    from wrinkle_cq.geometry.shell import Shell

    up = wq.read_shape(UPPER)
    res = wq.parametric_wrinkle(up, Section((200, 0, 60), (1, 0, 0)), 2.0, 10.0, 6, decay="smooth")
    rep = res.report
    cur = rep["boundary"]["curve"]
    assert cur["end_angles"][0] is not None and all(x > 0 for x in cur["pulled_back"])  # the margin, obliquely
    assert rep["fit"]["max_deviation"] <= 0.01 and "not-a-knot (s, t)" in rep["fit"]["method"]
    assert rep["parameters"]["taper"] == pytest.approx([0.5 * rep["boundary"]["length"] / 6] * 2)
    out = Shell(res.topods_shape)  # the vamp example's output is one valid shell
    assert BRepCheck_Analyzer(res.topods_shape).IsValid() and len(out.components) == 1
    assert rep["area"]["after"] > rep["area"]["before"]
