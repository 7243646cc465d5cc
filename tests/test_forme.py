"""The forme (wrinkle_cq.pattern.forme): a developable band split in two flattens exactly, the
mean forme of two equal halves is each of them, the DXF has the pattern maker's layers."""

from __future__ import annotations

import numpy as np
import pytest

import wrinkle_cq as wq
from wrinkle_cq.pattern.forme import centre_plane, forme

R, H = 30.0, 80.0  # fixtures/step/cylinder.step: radius and height (mm)


@pytest.fixture(scope="module")
def cylinder_forme(fixture_shapes):
    return forme(fixture_shapes["cylinder"], centre=((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)))


@pytest.mark.quick
def test_a_cylinder_band_split_in_two_flattens_to_two_rectangles(cylinder_forme):
    r = cylinder_forme.report
    for key in ("inside", "outside"):
        h = r[key]
        assert h["length_error"]["max"] <= 1e-3
        assert h["outline"]["centre"]["3d"] == pytest.approx(2 * H, rel=1e-3)
        for part in ("top", "feather"):  # half circumferences, laid straight
            assert h["outline"][part]["flat"] == pytest.approx(np.pi * R, rel=1e-3)
            assert abs(h["outline"][part]["error"]) <= 1e-3
        assert h["mean_distance"]["max"] <= 1e-3 * H
    # the mean of two equal rectangles is that rectangle, its area pi R H
    assert r["mean"]["area"] == pytest.approx(np.pi * R * H, rel=1e-3)
    assert r["mean"]["halves_spread"]["max"] <= 1e-3 * H
    # registered: the toe point at the origin (to the mesh's spacing), the back point on +x at
    # the diagonal's length (the toe on the feather line, the back on the top line: opposite
    # corners of the rectangle); the outside, mirrored, lies on the inside
    diag = np.hypot(np.pi * R, H)
    for pat in (cylinder_forme.inside, cylinder_forme.outside):
        assert np.min(np.linalg.norm(pat.outline[0], axis=1)) <= 1e-2
        assert np.min(np.linalg.norm(pat.outline[0] - [diag, 0.0], axis=1)) <= 1e-2
    lo, hi = cylinder_forme.inside.outline[0], cylinder_forme.outside.outline[0]
    assert np.allclose(np.sort(lo[:, 1]), np.sort(hi[:, 1]), atol=1e-3 * H)


def test_the_dxf_has_the_pattern_makers_layers(cylinder_forme, tmp_path):
    import ezdxf

    doc = ezdxf.readfile(cylinder_forme.dxf(tmp_path / "forme.dxf"))
    assert doc.header["$INSUNITS"] == 4
    by_layer = {}
    for e in doc.modelspace():
        by_layer.setdefault(e.dxf.layer, []).append(e)
    assert set(by_layer) == {"INSIDE", "OUTSIDE", "MEAN", "CENTRE"}
    assert all(e.closed for k in ("INSIDE", "OUTSIDE", "MEAN") for e in by_layer[k])
    assert len(by_layer["CENTRE"]) == 4  # front and back centre lines of each half
    png = cylinder_forme.image(tmp_path / "forme.png")
    assert png.stat().st_size > 1000


def test_the_rule_finds_a_vertical_plane_along_the_last(fixture_shapes):
    """The lofted last (toe along +x, up +z, its upper one face): the rule's plane holds the up
    direction, runs along the length (normal close to y) and passes through the back point."""
    point, normal = centre_plane(fixture_shapes["lofted_last"])
    assert abs(normal[2]) <= 0.05 and abs(normal[1]) >= 0.99
    assert point[0] < 30.0 and point[2] > 80.0  # the back of the heel, at the top line


@pytest.mark.quick
def test_bad_centres_are_refused(fixture_shapes):
    with pytest.raises(wq.ParameterError):
        forme(fixture_shapes["cylinder"], centre=((0, 0, 0), (0, 0, 0)))
    with pytest.raises(wq.ShapeError, match="does not cross"):
        forme(fixture_shapes["cylinder"], centre=((0, 0, 500.0), (0, 0, 1.0)))
    with pytest.raises(wq.ParameterError, match="foot"):
        forme(fixture_shapes["cylinder"], foot="middle")


@pytest.fixture(scope="module")
def lofted_halves(fixture_shapes):
    """The lofted last's upper cut by the rule's plane (unbalanced): the two plain patterns."""
    from wrinkle_cq.geometry.shell import Shell
    from wrinkle_cq.geometry.topology import make_compound
    from wrinkle_cq.pattern.centre_line import split_by_plane
    from wrinkle_cq.pattern.flatten import flatten

    shell = Shell(fixture_shapes["lofted_last"])
    point, normal = centre_plane(shell)
    return [flatten(make_compound(h)) for h in split_by_plane(shell, [0], point, normal)]


def test_our_arap_is_libigls(lofted_halves):
    """Two implementations of one energy: weighted_arap with unit weights and libigl's
    arap_solve, both from the same LSCM start run to convergence, agree on the distortion."""
    import igl

    from wrinkle_cq.pattern.arap import length_errors, weighted_arap

    pat = lofted_halves[0]
    P3, T = pat.points3d, pat.triangles
    ours = weighted_arap(P3, T, pat.flat, iterations=200)
    data = igl.ARAPData()
    data.max_iter = 200
    igl.arap_precomputation(P3, T, 2, np.array([0], dtype=np.int32), data)
    theirs = igl.arap_solve(pat.flat[[0]], data, pat.flat.copy())
    _, mx_o, mean_o = length_errors(P3, ours, T)
    _, mx_t, mean_t = length_errors(P3, theirs, T)
    assert mx_o == pytest.approx(mx_t, abs=2e-3) and mean_o == pytest.approx(mean_t, abs=2e-4)


def test_arap_flattens_a_developable_half_isometrically(fixture_shapes):
    """A half cylinder from a sheared start: the local-global steps reach the isometry."""
    from wrinkle_cq.geometry.shell import Shell
    from wrinkle_cq.geometry.topology import make_compound
    from wrinkle_cq.pattern.arap import length_errors, weighted_arap
    from wrinkle_cq.pattern.centre_line import split_by_plane
    from wrinkle_cq.pattern.flatten import flatten

    shell = Shell(fixture_shapes["cylinder"])
    half = split_by_plane(shell, [0], np.zeros(3), np.array([1.0, 0.0, 0.0]))[0]
    pat = flatten(make_compound(half), iterations=0)
    start = pat.flat @ np.array([[1.0, 0.3], [0.0, 0.8]])  # sheared and squashed
    _, mx, _ = length_errors(
        pat.points3d, weighted_arap(pat.points3d, pat.triangles, start, iterations=300), pat.triangles
    )
    assert mx <= 1e-3


@pytest.mark.slow
def test_spreading_lowers_the_mean_and_not_the_largest_error(lofted_halves):
    """The reweighting on the lofted last's plain halves: neither figure worse than the plain
    pattern's, the mean at least 5 % lower, the largest error within MAX_TARGET."""
    from wrinkle_cq.pattern.arap import MAX_TARGET, length_errors, spread_distortion

    for pat in lofted_halves:
        U, info = spread_distortion(pat.points3d, pat.triangles, pat.flat)
        _, mx, mean = length_errors(pat.points3d, U, pat.triangles)
        plain = pat.report["length_error"]
        assert mean <= 0.95 * plain["mean"] and mx <= min(plain["max"], MAX_TARGET)
        assert info["steps"] > 0 and info["max"] == pytest.approx(mx) and info["least_mean"] <= mean


@pytest.mark.slow
@pytest.mark.parametrize("name,faces", [("shoe_last", [1, 3]), ("lofted_last", None)])
def test_the_forme_of_the_bundled_lasts_is_below_plain_per_half_arap(fixture_shapes, name, faces):
    """The suite's measure of issue 25: on both bundled lasts, each half's max and mean length
    error below the plain per-half LSCM + ARAP pattern of the same half, the mean forme within
    the halves' spread, the inside on +y (a right last). (The rule's plane unbalanced: the
    balancing search is a dozen more flattenings; the lofted last's run checks it.)"""
    fm = forme(fixture_shapes[name], faces, balance=name == "lofted_last")
    r = fm.report
    for key in ("inside", "outside"):
        h = r[key]
        assert h["length_error"]["max"] < h["plain"]["length_error"]["max"]
        assert h["length_error"]["mean"] <= h["plain"]["length_error"]["mean"] + 1e-12
        assert abs(h["area"]["flat_vs_exact"]) <= 0.01
        assert h["mean_distance"]["max"] <= r["mean"]["halves_spread"]["max"] + 1e-9
    assert np.mean(fm.inside.points3d[:, 1]) > 0 > np.mean(fm.outside.points3d[:, 1])


def test_cli_forme(tmp_path):
    import subprocess
    import sys

    from conftest import fixture_path

    out = tmp_path / "f.dxf"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wrinkle_cq",
            "forme",
            str(fixture_path("cylinder")),
            "--centre",
            "0,0,0;1,0,0",
            "-o",
            str(out),
            "--report",
            str(tmp_path / "f.json"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0 and "inside: length error max 0.00 %" in r.stdout
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wrinkle_cq",
            "forme",
            str(fixture_path("cylinder")),
            "--centre",
            "0,0,500;0,0,1",
            "-o",
            str(tmp_path / "g.dxf"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and not (tmp_path / "g.dxf").exists()


def test_forme_in_a_job_file(tmp_path):
    from conftest import fixture_path

    from wrinkle_cq.apps.batch import run_batch
    from wrinkle_cq.apps.jobs import load_jobs

    (tmp_path / "jobs.toml").write_text(
        f'[[job]]\ninput = "{fixture_path("cylinder")}"\noperator = "forme"\noutput = "out/{{stem}}_forme.dxf"\n'
        'parameters = { centre = { point = [0, 0, 0], normal = [1, 0, 0] }, foot = "left" }\n'
    )
    res = run_batch(load_jobs(tmp_path / "jobs.toml"), workers=1, progress=False)
    assert [r.status for r in res] == ["done"], res[0].error
    assert res[0].summary["inside"] <= 1e-3 and (tmp_path / "out" / "cylinder_forme.dxf").stat().st_size > 0
    (tmp_path / "bad.toml").write_text(
        f'[[job]]\ninput = "{fixture_path("cylinder")}"\noperator = "forme"\n'
        'output = "o.dxf"\nparameters = { centre = [0, 0, 0] }\n'
    )
    with pytest.raises(wq.WrinkleError, match="centre"):
        load_jobs(tmp_path / "bad.toml")
    (tmp_path / "both.toml").write_text(  # the centre line as a plane and as a curve: refused as forme() refuses it
        f'[[job]]\ninput = "{fixture_path("cylinder")}"\noperator = "forme"\noutput = "o.dxf"\n'
        'parameters = { centre = { point = [0, 0, 0], normal = [1, 0, 0] }, curve = "c.step" }\n'
    )
    two_ways = r"job '[^']+': parameters\.centre and parameters\.curve are two ways to give one thing: give one"
    with pytest.raises(wq.WrinkleError, match=two_ways):
        load_jobs(tmp_path / "both.toml")


# ----------------------------------------------------------------------------- the centre line as a curve


def _section_file(shape, faces, point, normal, path):
    """The plane's section of the upper (its front and back arcs) written to a STEP curve file."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Section
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt

    from wrinkle_cq.geometry.shell import Shell
    from wrinkle_cq.geometry.topology import make_compound

    sh = Shell(shape)
    upper = make_compound([sh.faces[i] for i in (faces if faces is not None else range(sh.n_faces))])
    sec = BRepAlgoAPI_Section(upper, gp_Pln(gp_Pnt(*map(float, point)), gp_Dir(*map(float, normal))), False)
    sec.Build()
    return wq.write_step(sec.Shape(), path)


@pytest.mark.slow
def test_a_centre_curve_equal_to_the_planes_section_gives_the_planes_halves(fixture_shapes, tmp_path):
    """The shoe last's upper cut along the curves where the rule's plane meets it (a STEP file,
    imprinted) and cut by that plane: the same halves. Tolerances: 3D areas 1e-5 relative (the
    same surface cut along the same line), flat areas 1e-4, the outlines within 0.5 mm of each
    other (Hausdorff; the two cuts' tessellations differ along the cut), the mean formes within
    0.3 mm, the largest length errors within 0.002 (plain per-half patterns: no reweighting to
    amplify the tessellations' difference)."""
    from wrinkle_cq.pattern.registration import distance

    shape, faces = fixture_shapes["shoe_last"], [1, 3]
    point, normal = centre_plane(shape, faces)
    path = _section_file(shape, faces, point, normal, tmp_path / "centre.step")
    by_plane = forme(shape, faces, centre=(point, normal), spread=False)
    by_curve = forme(shape, faces, curve=path, spread=False)
    assert by_curve.report["centre"]["curve"]["kind"] == "file"
    assert np.allclose(by_curve.report["centre"]["normal"], normal, atol=1e-6)  # the fitted plane, turned as the rule's
    for key in ("inside", "outside"):
        a, b = by_plane.report[key], by_curve.report[key]
        assert b["area"]["exact"] == pytest.approx(a["area"]["exact"], rel=1e-5)
        assert b["area"]["flat"] == pytest.approx(a["area"]["flat"], rel=1e-4)
        assert b["length_error"]["max"] == pytest.approx(a["length_error"]["max"], abs=2e-3)
        assert b["outline"]["centre"]["3d"] == pytest.approx(a["outline"]["centre"]["3d"], rel=1e-4)
        la, lb = getattr(by_plane, key).outline[0], getattr(by_curve, key).outline[0]
        assert max(distance(la, lb).max(), distance(lb, la).max()) <= 0.5
    assert max(distance(by_plane.mean, by_curve.mean).max(), distance(by_curve.mean, by_plane.mean).max()) <= 0.3


def test_a_centre_curve_in_the_cli_the_workplane_and_a_job(tmp_path):
    """The cylinder band cut along its two generators at x = 0 (a curve file, and a CadQuery
    compound of the two edges): two rectangles, as the plane x = 0 gives; a curve that does not
    reach the top line is refused (one line, exit 2); the job key ``curve``."""
    import subprocess
    import sys

    import cadquery as cq
    from conftest import fixture_path

    import wrinkle_cq.apps.plugin  # noqa: F401  (registers Workplane.forme)
    from wrinkle_cq.apps.batch import run_batch
    from wrinkle_cq.apps.jobs import load_jobs

    lines = [cq.Edge.makeLine(cq.Vector(0, s * R, 0), cq.Vector(0, s * R, H)) for s in (1, -1)]
    wq.write_step(cq.Compound.makeCompound(lines).wrapped, tmp_path / "gen.step")
    short = cq.Edge.makeLine(cq.Vector(0, R, 0), cq.Vector(0, R, H / 2))  # ends inside the face
    wq.write_step(cq.Compound.makeCompound([short, lines[1]]).wrapped, tmp_path / "short.step")
    out = tmp_path / "f.dxf"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wrinkle_cq",
            "forme",
            str(fixture_path("cylinder")),
            "--curve",
            str(tmp_path / "gen.step"),
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "inside: length error max 0.00 %" in r.stdout and "outside: length error max 0.00 %" in r.stdout
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wrinkle_cq",
            "forme",
            str(fixture_path("cylinder")),
            "--curve",
            str(tmp_path / "short.step"),
            "-o",
            str(tmp_path / "g.dxf"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and not (tmp_path / "g.dxf").exists()
    wp = cq.importers.importStep(str(fixture_path("cylinder"))).forme(curve=cq.Compound.makeCompound(lines))
    for key in ("inside", "outside"):
        assert wp.forme.report[key]["area"]["flat"] == pytest.approx(np.pi * R * H, rel=1e-3)
    (tmp_path / "jobs.toml").write_text(
        f'[[job]]\ninput = "{fixture_path("cylinder")}"\noperator = "forme"\ncurve = "gen.step"\n'
        'output = "out/{stem}_forme.dxf"\n'
    )
    res = run_batch(load_jobs(tmp_path / "jobs.toml"), workers=1, progress=False)
    assert [x.status for x in res] == ["done"], res[0].error
    assert res[0].summary["inside"] <= 1e-3 and res[0].summary["outside"] <= 1e-3
    (tmp_path / "bad.toml").write_text(
        f'[[job]]\ninput = "{fixture_path("cylinder")}"\noperator = "forme"\ncurve = "gen.step"\n'
        'output = "o.dxf"\nparameters = { centre = { point = [0, 0, 0], normal = [1, 0, 0] } }\n'
    )
    with pytest.raises(wq.WrinkleError, match="centre"):
        load_jobs(tmp_path / "bad.toml")


# ----------------------------------------------------------------------------- a wrinkled upper


@pytest.mark.slow
def test_a_wrinkled_uppers_forme_carries_the_wrinkles_material(fixture_shapes):
    """Parametric wrinkles on the lofted last's top line, then the forme of the wrinkled upper
    cut by the smooth last's centre plane (the pattern maker's line): its halves' 3D areas add up
    to the wrinkled area OCCT measures (5e-4: the split's halves, measured on their own, miss
    ~1e-4 of the lofted last's area), their flat areas to it within the forme's area tolerance
    (1 %, module docstring), and they hold more material than the smooth upper's forme."""
    src = fixture_shapes["lofted_last"]
    res = wq.parametric_wrinkle(src, [2], amplitude=4.0, extent=20.0, count=12)
    area = res.report["area"]
    assert area["after"] > area["before"]
    centre = centre_plane(src)
    smooth, wrinkled = forme(src, centre=centre), forme(res, centre=centre)

    def total(fm, what):
        return sum(fm.report[k]["area"][what] for k in ("inside", "outside"))

    assert total(wrinkled, "exact") == pytest.approx(area["after"], rel=5e-4)
    assert total(wrinkled, "flat") == pytest.approx(area["after"], rel=0.01)
    assert total(smooth, "exact") == pytest.approx(area["before"], rel=5e-4)
    assert total(wrinkled, "flat") > total(smooth, "flat")
    assert total(wrinkled, "flat") - total(smooth, "flat") >= 0.25 * (area["after"] - area["before"])
