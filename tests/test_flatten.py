"""Flat patterns: developable surfaces flatten isometrically (closed-form developments), a
spherical cap converges under refinement, the wrinkled upper needs the extra material its 3D
area says, and the DXF reads back."""

from __future__ import annotations

import cadquery as cq
import cli_fork
import ezdxf
import numpy as np
import pytest
from conftest import fixture_path
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.Geom import Geom_ConicalSurface, Geom_CylindricalSurface, Geom_SphericalSurface
from OCP.gp import gp_Ax3

import wrinkle_cq as wq
from wrinkle_cq.pattern.flatten import flatten


def _corners(p):
    """Flat end points of the boundary edges (the B-rep vertices on the pattern)."""
    return np.array([pl[0] for pl in p.edges.values()] + [pl[-1] for pl in p.edges.values()])


def _check_isometric(p, rel=1e-3):
    r = p.report
    assert r["area"]["flat"] == pytest.approx(r["area"]["exact"], rel=rel)
    for e in r["boundary_edges"]:
        assert e["flat"] == pytest.approx(e["exact"], rel=rel), e
    assert r["flipped_triangles"] == 0


@pytest.mark.quick
def test_cylinder_patch_develops_to_its_rectangle():
    R, th, h = 30.0, np.pi / 2, 40.0
    face = BRepBuilderAPI_MakeFace(Geom_CylindricalSurface(gp_Ax3(), R), 0, th, 0, h, 1e-7).Face()
    p = flatten(face)
    _check_isometric(p)
    c = _corners(p)
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    assert d.max() == pytest.approx(np.hypot(R * th, h), rel=1e-3)  # the rectangle's diagonal
    assert len(p.outline) == 1
    x, y = p.outline[0][:, 0], p.outline[0][:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(R * th * h, rel=1e-3)


@pytest.mark.quick
def test_cone_patch_develops_to_its_annular_sector():
    """OCCT cone: P(u, v) = (R + v sin a)(cos u, sin u) + v cos a z; slant radius from the apex
    rho = R / sin a + v; the development is a sector of angle theta sin a."""
    a, R, th, L = np.radians(25.0), 20.0, np.pi, 50.0
    face = BRepBuilderAPI_MakeFace(Geom_ConicalSurface(gp_Ax3(), a, R), 0, th, 0, L, 1e-7).Face()
    p = flatten(face)
    _check_isometric(p)
    r0, r1, phi = R / np.sin(a), R / np.sin(a) + L, th * np.sin(a)
    c = _corners(p)
    d = np.unique(np.round(np.linalg.norm(c[:, None] - c[None], axis=2), 6))
    truth = [L, 2 * r0 * np.sin(phi / 2), 2 * r1 * np.sin(phi / 2), np.sqrt(r0**2 + r1**2 - 2 * r0 * r1 * np.cos(phi))]
    for t in truth:
        assert np.min(np.abs(d - t)) / t < 1e-3


def test_spherical_cap_distortion_is_reported_and_converges():
    R, lat = 50.0, np.pi / 3  # the cap above latitude 60 deg: a disc with the pole inside
    face = BRepBuilderAPI_MakeFace(Geom_SphericalSurface(gp_Ax3(), R), 0, 2 * np.pi, lat, np.pi / 2, 1e-7).Face()
    exact = 2 * np.pi * R**2 * (1 - np.sin(lat))
    flats, meshes = [], []
    for defl in (0.2, 0.05, 0.0125):
        p = flatten(face, deflection=defl)
        r = p.report
        assert r["area"]["exact"] == pytest.approx(exact, rel=1e-9)
        assert r["length_error"]["max"] > 1e-3  # a sphere cannot be flattened without stretch
        assert r["area"]["flat"] == pytest.approx(r["area"]["mesh"] * (1 + r["area"]["flat_vs_mesh"]), rel=1e-12)
        flats.append(r["area"]["flat"])
        meshes.append(r["area"]["mesh"])
    assert abs(meshes[2] - exact) < abs(meshes[1] - exact) < abs(meshes[0] - exact)
    assert abs(flats[2] - flats[1]) < abs(flats[1] - flats[0])


@pytest.fixture(scope="module")
def upper_patterns():
    up = wq.read_step(fixture_path("shoe_upper"))
    r = wq.parametric_wrinkle(up, [3, 6, 9, 11], 2.0, 10.0, 10)
    return up, r, flatten(r, cut="auto")


def test_wrinkled_upper_needs_the_extra_material_its_area_says(upper_patterns):
    up, r, p = upper_patterns
    x = p.report["extra_material"]
    assert x["exact_area_increase"] == pytest.approx(r.report["area"]["after"] - r.report["area"]["before"], rel=1e-6)
    slack = (
        abs(p.report["area"]["flat_vs_exact"]) * p.report["area"]["exact"]
        + abs(x["smooth_flat_area"] / x["smooth_exact_area"] - 1) * x["smooth_exact_area"]
    )
    assert x["mm2"] > 0 and abs(x["mm2"] - x["exact_area_increase"]) <= slack
    assert len(p.reference) >= 16  # the wrinkle geodesics drawn for the cutter


def test_dxf_reads_back_closed_in_mm(upper_patterns, tmp_path):
    _, _, p = upper_patterns
    out = p.dxf(tmp_path / "upper.dxf")
    doc = ezdxf.readfile(out)
    assert doc.header["$INSUNITS"] == 4
    outl = [e for e in doc.modelspace() if e.dxf.layer == "OUTLINE"]
    ref = [e for e in doc.modelspace() if e.dxf.layer == "REFERENCE"]
    assert len(outl) == 1 and all(e.closed for e in outl) and len(ref) == len(p.reference)
    pts = np.array([v[:2] for v in outl[0].get_points()])
    assert np.allclose(pts, p.outline[0], atol=1e-9)
    for name in ("u.svg", "u.png"):
        p.image(tmp_path / name)
        assert (tmp_path / name).stat().st_size > 1000


def test_bad_input():
    up = wq.read_step(fixture_path("shoe_upper"))
    with pytest.raises(wq.ShapeError, match="cut"):
        flatten(up)
    with pytest.raises(wq.ShapeError, match="not connected"):
        flatten(up, [0, 2])
    with pytest.raises(wq.ShapeError, match="closed surface"):
        flatten(wq.read_step(fixture_path("torus")))
    with pytest.raises(wq.IndexOutOfRangeError):
        flatten(up, [7])
    with pytest.raises(wq.ParameterError, match="interior"):
        flatten(up, cut=[3])  # a free edge (the top line) is not a cut
    with pytest.raises(wq.ParameterError, match="interior"):
        flatten(up, cut=[999])
    with pytest.raises(wq.ParameterError, match="empty"):
        flatten(up, cut=[])


def test_cut_along_a_named_seam_and_the_workplane_method():
    up = wq.to_cq(wq.read_step(fixture_path("shoe_upper")))
    p = flatten(up, cut=[0])
    assert p.report["flipped_triangles"] == 0 and len(p.outline) == 1
    wp = cq.Workplane().add(up).flatten(cut=[0])
    assert (
        len(wp.vals()) == 1
        and isinstance(wp.val(), cq.Wire)
        and wp.pattern.report["area"]["flat"] == pytest.approx(p.report["area"]["flat"], rel=1e-9)
    )


def test_cli_flatten(tmp_path):
    out, rep = tmp_path / "p.dxf", tmp_path / "r.json"
    run = lambda *a: cli_fork.run(*a, text=True)  # noqa: E731 - python -m wrinkle_cq ARGS, forked warm
    ok = run(
        "flatten", fixture_path("shoe_upper"), "--cut", "auto", "-o", out, "--report", rep, "--png", tmp_path / "p.png"
    )
    assert ok.returncode == 0, ok.stderr
    assert out.exists() and rep.exists() and (tmp_path / "p.png").exists()
    bad = run("flatten", fixture_path("shoe_upper"), "-o", tmp_path / "q.dxf")
    assert bad.returncode == 2 and "cut" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "q.dxf").exists()
