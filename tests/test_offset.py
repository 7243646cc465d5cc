"""Geodesic offset curves: closed form on the sphere, seams on the patchwork, STEP out."""

from __future__ import annotations

import json

import cli_fork
import numpy as np
import pytest
from conftest import fixture_path

import wrinkle_cq as wq
from wrinkle_cq.wrinkle.offset import geodesic_offset, geodesic_offset_curve

R = 50.0


@pytest.mark.quick
def test_offset_of_latitude_circle_is_latitude_circle(fixture_shapes):
    oc = geodesic_offset_curve(fixture_shapes["sphere_cap"], [1], 20.0)
    lat = 20.0 / R
    assert oc.length == pytest.approx(2 * np.pi * R * np.cos(lat), rel=1e-7)
    pts = np.array([oc.wire.positionAt(t).toTuple() for t in np.linspace(0, 1, 200)])
    assert np.abs(np.arcsin(pts[:, 2] / np.linalg.norm(pts, axis=1)) - lat).max() <= 1e-7
    assert oc.max_deviation <= 1e-6
    assert oc.wire.IsClosed()


@pytest.mark.parametrize("side,faces", [("left", {0, 3}), ("right", {1, 2})])
def test_offset_crossing_seams_is_split_per_face_and_lies_on_the_shell(fixture_shapes, tmp_path, side, faces):
    """The curved (cylinder) seam loop of the patchwork, offset both ways: each side of it
    spans two faces, so the offset crosses the plane seam twice."""
    shape = fixture_shapes["patchwork"]
    loop = [3, 4, 9, 8]
    oc = geodesic_offset_curve(shape, loop, 15.0, side)
    assert set(oc.faces.tolist()) == faces
    edges = oc.wire.Edges()
    assert len(edges) == 2 and oc.wire.IsClosed()
    assert oc.max_deviation <= 1e-5
    for a, b in zip(edges, edges[1:] + edges[:1]):  # consecutive edges meet on the seam
        assert (
            min((p - q).Length for p in (a.startPoint(), a.endPoint()) for q in (b.startPoint(), b.endPoint())) <= 1e-9
        )
    # the loop is nearly a circle of radius ~45 mm: the offsets are ~2 pi (r +- 15) long
    r = wq.Shell(shape)
    loop_length = sum(r.edge_info(e).length for e in loop)
    expected = loop_length + (1 if side == "left" else -1) * 2 * np.pi * 15.0
    assert oc.length == pytest.approx(expected, rel=0.02)
    out = wq.write_step(geodesic_offset(shape, loop, 15.0, side), tmp_path / "off.step")
    assert len(wq.edges_of(wq.read_step(out))) == 2


@pytest.mark.quick
def test_offset_errors(fixture_shapes):
    with pytest.raises(wq.ParameterError):
        geodesic_offset_curve(fixture_shapes["sphere_cap"], [1], 0.0)
    with pytest.raises(wq.GeometryError, match="leaves the shell"):
        geodesic_offset_curve(fixture_shapes["sphere_cap"], [1], 60.0)  # beyond the 60 deg rim
    with pytest.raises(wq.ShapeError, match="not connected"):
        geodesic_offset_curve(fixture_shapes["sphere_cap"], [1, 2], 5.0)


def _cli(*args):
    return cli_fork.run(*args, text=True)  # python -m wrinkle_cq ARGS, forked warm


def test_cli_geodesic_and_offset(tmp_path):
    r = _cli(
        "geodesic",
        fixture_path("sphere_cap"),
        "--start",
        "50,0,0",
        "--direction",
        "0,1,1",
        "--length",
        "40",
        "--json",
        "-o",
        tmp_path / "g.step",
    )
    assert r.returncode == 0, r.stderr
    g = json.loads(r.stdout)
    assert set(g) == {"points", "arclength", "faces", "stop"} and g["stop"] == "length"
    assert g["arclength"][-1] == pytest.approx(40.0)
    p = np.array(g["points"])
    n = np.cross([50, 0, 0], np.array([0, 1, 1]) / np.sqrt(2)) / 50
    assert np.abs(p @ n).max() < 1e-9  # a great circle
    assert len(wq.edges_of(wq.read_step(tmp_path / "g.step"))) == 1
    r = _cli(
        "offset", fixture_path("sphere_cap"), "--edges", "1", "--distance", "20", "-o", tmp_path / "o.step", "--json"
    )
    assert r.returncode == 0, r.stderr
    o = json.loads(r.stdout)
    assert set(o) >= {"points", "length", "faces", "distance", "side"}
    assert o["length"] == pytest.approx(2 * np.pi * R * np.cos(20 / R), rel=1e-7)
    # bad input: one line, exit 2
    for args in (
        ["geodesic", fixture_path("sphere_cap"), "--start", "0,0,500", "--direction", "1,0,0", "--length", "5"],
        ["geodesic", fixture_path("sphere_cap"), "--start", "50,0,0", "--direction", "1,0,0", "--length", "5"],
        ["geodesic", fixture_path("sphere_cap"), "--start", "50,0,0", "--direction", "0,1,0", "--length", "-5"],
        ["offset", fixture_path("sphere_cap"), "--edges", "1,2", "--distance", "5", "-o", tmp_path / "x.step"],
        ["offset", fixture_path("sphere_cap"), "--edges", "7", "--distance", "5", "-o", tmp_path / "x.step"],
        ["offset", fixture_path("sphere_cap"), "--edges", "1", "--distance", "5", "-o", fixture_path("sphere_cap")],
    ):
        r = _cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "x.step").exists()


def test_closed_offset_whose_wrap_pair_crosses_a_seam():
    """The shoe last's feather line starts on a side seam: the offset on the sides crosses
    the seam between the last and the first traced point. It must be the two face runs, not a
    third run around the whole loop (that made the splice drop untouched faces)."""
    src = wq.read_step(fixture_path("shoe_last"))
    oc = wq.geodesic_offset_curve(src, [0, 1], 15.0, "left")
    lengths = sorted(e.Length() for e in oc.wire.Edges())
    assert len(lengths) == 2 and sum(lengths) == pytest.approx(623.4, abs=1.0)
    assert oc.max_deviation < 1e-5
