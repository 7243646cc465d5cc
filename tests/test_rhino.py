"""Rhino .3dm in (issue 17, reading): files this project makes itself with rhino3dm -- a
periodic rational surface, a trimmed face, two named objects on layers, a model in inches --
read back and evaluated against rhino3dm's own PointAt."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import wrinkle_cq as wq

r = pytest.importorskip("rhino3dm")


def _periodic_rational_surface(R=20.0, h=40.0, n=8):
    """A u-periodic, rational, cubic x linear NURBS surface: a wavy closed band (the shape of a
    last's upper band), weights != 1 so that it is truly rational."""
    p = 3
    ns = r.NurbsSurface.Create(3, True, p + 1, 2, n + p, 2)
    ns.KnotsU.CreatePeriodicKnots(1.0)
    ns.KnotsV.CreateUniformKnots(1.0)
    for i in range(n + p):
        a = 2 * math.pi * (i % n) / n
        rad = R * (1.0 + 0.15 * math.cos(3 * a))
        w = 1.0 + 0.3 * math.sin(a) ** 2
        for j in range(2):
            x, y, z = rad * math.cos(a), 0.8 * rad * math.sin(a), h * j + 2.0 * math.sin(2 * a)
            ns.Points[i, j] = r.Point4d(w * x, w * y, w * z, w)
    assert ns.IsValid and ns.IsPeriodic(0) and ns.IsRational
    return ns


def _write(model, path):
    assert model.Write(str(path), 7)
    return path


def _rhino_points(ns, m=9):
    (u0, u1), (v0, v1) = (ns.Domain(0).T0, ns.Domain(0).T1), (ns.Domain(1).T0, ns.Domain(1).T1)
    uv = [(u, v) for u in np.linspace(u0, u1, m) for v in np.linspace(v0, v1, m)]
    return np.array(uv), np.array([[p.X, p.Y, p.Z] for p in (ns.PointAt(u, v) for u, v in uv)])


def test_periodic_rational_surface_is_exact(tmp_path):
    ns = _periodic_rational_surface()
    m = r.File3dm()
    m.Settings.ModelUnitSystem = r.UnitSystem.Millimeters
    m.Objects.AddSurface(ns)
    path = _write(m, tmp_path / "band.3dm")
    shape = wq.read_3dm(path)
    shell = wq.Shell(shape)
    assert shell.n_faces == 1
    uv, want = _rhino_points(ns)
    got = shell.surface(0).point(uv[:, 0], uv[:, 1])
    assert np.abs(got - want).max() <= 1e-9
    # the closed band: its two free edges are the two rims, as read (a seam joins the rest)
    assert len(shell.chains()) == 2


def test_trimmed_face_and_two_named_objects_on_layers(tmp_path):
    m = r.File3dm()
    m.Settings.ModelUnitSystem = r.UnitSystem.Millimeters
    for name in ("Last Upper R", "Last Sole R"):
        layer = r.Layer()
        layer.Name = name
        m.Layers.Add(layer)
    disc = r.Brep.CreateTrimmedPlane(r.Plane.WorldXY(), r.Circle(r.Point3d(0, 0, 0), 10.0).ToNurbsCurve())
    att = r.ObjectAttributes()
    att.Name, att.LayerIndex = "disc", 1
    m.Objects.AddBrep(disc, att)
    att2 = r.ObjectAttributes()
    att2.Name, att2.LayerIndex = "band", 0
    m.Objects.AddSurface(_periodic_rational_surface(), att2)
    path = _write(m, tmp_path / "two.3dm")
    model = wq.io.read_model(path)
    shell = wq.Shell(model.shape)
    assert shell.n_faces == 2 and len(shell.components) == 2  # far apart: sewing joins nothing
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    assert BRepCheck_Analyzer(model.shape).IsValid()
    areas = []
    for i in range(2):
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(shell.faces[i], props, 1e-10)  # (adaptive: exact to 1e-10)
        areas.append(props.Mass())
    i = int(np.argmin(areas))
    assert areas[i] == pytest.approx(math.pi * 100.0, rel=1e-9)  # the disc trimmed by a circle of r = 10
    # its trim is the circle: boundary points at r = 10 to 1e-7 mm (the pcurves' projection)
    info = [shell.edge_info(e) for e in shell.face_edges[i]]
    assert all(abs(np.hypot(*ei.midpoint[:2]) - 10.0) <= 1e-7 for ei in info)
    fs = shell.surface(i)
    pr = fs.project(np.array([[9.9, 0.0, 0.0], [0.0, -9.9, 0.0], [7.2, 7.2, 0.0]]))
    assert list(pr.inside) == [True, True, False]  # (7.2, 7.2) is 10.18 mm from the centre


def test_model_unit_is_honoured(tmp_path):
    ns = _periodic_rational_surface()
    m = r.File3dm()
    m.Settings.ModelUnitSystem = r.UnitSystem.Inches
    m.Objects.AddSurface(ns)
    shell = wq.Shell(wq.read_shape(_write(m, tmp_path / "inch.3dm")))  # by content, not by suffix
    uv, want = _rhino_points(ns)
    assert np.abs(shell.surface(0).point(uv[:, 0], uv[:, 1]) - 25.4 * want).max() <= 1e-9 * 25.4 * 40


def test_3dm_on_the_command_line_inspect_and_wrinkle(tmp_path):
    m = r.File3dm()
    m.Objects.AddSurface(_periodic_rational_surface())
    path = _write(m, tmp_path / "band.3dm")
    ins = subprocess.run([sys.executable, "-m", "wrinkle_cq.cli", "inspect", str(path), "--json"],
                         capture_output=True, text=True)
    assert ins.returncode == 0, ins.stderr
    import json

    info = json.loads(ins.stdout)
    assert info["faces"][0]["type"] == "nurbs" and len(info["free_chains"]) == 2
    top = max(info["free_chains"], key=lambda c: np.mean([info["edges"][e]["midpoint"][2] for e in c["edges"]]))
    out = tmp_path / "w.step"
    run = subprocess.run([sys.executable, "-m", "wrinkle_cq.cli", "parametric", str(path), "-o", str(out),
                          "--edges", ",".join(map(str, top["edges"])), "--amplitude", "1", "--extent", "8",
                          "--count", "6"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert wq.Shell(wq.read_step(out)).n_faces >= 2


def test_a_3dm_without_surfaces_is_a_clear_error(tmp_path):
    m = r.File3dm()
    m.Objects.AddPoint(r.Point3d(1, 2, 3))
    path = _write(m, tmp_path / "points.3dm")
    with pytest.raises(wq.InputFileError, match="no surfaces or Breps"):
        wq.read_3dm(path)


def test_names_and_colours_of_objects_survive_a_wrinkle(tmp_path):
    """Object names (or the layer's path) and display colours (the object's own, or its layer's)
    become the output STEP's face names and colours, as a STEP input's would."""
    import json

    from wrinkle_cq.metadata import read_metadata

    m = r.File3dm()
    layer = r.Layer()
    layer.Name, layer.Color = "Uppers", (200, 30, 30, 255)
    m.Layers.Add(layer)
    band = r.ObjectAttributes()
    band.Name, band.LayerIndex = "Last Upper R", 0  # colour from its layer
    m.Objects.AddSurface(_periodic_rational_surface(), band)
    disc = r.ObjectAttributes()
    disc.Name, disc.LayerIndex = "disc", 0
    disc.ColorSource, disc.ObjectColor = r.ObjectColorSource.ColorFromObject, (20, 40, 220, 255)
    m.Objects.AddBrep(r.Brep.CreateTrimmedPlane(r.Plane(r.Point3d(0, 0, 200), r.Vector3d(0, 0, 1)),
                                                r.Circle(r.Point3d(0, 0, 200), 10.0).ToNurbsCurve()), disc)
    path = _write(m, tmp_path / "named.3dm")
    meta = read_metadata(path)
    assert [f.name for f in meta.faces] == ["Last Upper R", "disc"]
    assert np.allclose(meta.faces[0].color, (200 / 255, 30 / 255, 30 / 255))
    assert np.allclose(meta.faces[1].color, (20 / 255, 40 / 255, 220 / 255))
    info = json.loads(subprocess.run([sys.executable, "-m", "wrinkle_cq.cli", "inspect", str(path), "--json"],
                                     capture_output=True, text=True, check=True).stdout)
    band_chains = [c for c in info["free_chains"] if all(info["edges"][e]["midpoint"][2] < 100 for e in c["edges"])]
    top = max(band_chains, key=lambda c: np.mean([info["edges"][e]["midpoint"][2] for e in c["edges"]]))
    out = tmp_path / "w.step"
    run = subprocess.run([sys.executable, "-m", "wrinkle_cq.cli", "parametric", str(path), "-o", str(out),
                          "--edges", ",".join(map(str, top["edges"])), "--amplitude", "1", "--extent", "8",
                          "--count", "6"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    names = {f.name for f in read_metadata(out).faces}
    assert names - {None} == {"Last Upper R", "disc"}  # (the wrinkled patch is new: it lies on no input face)
    blue = [f for f in read_metadata(out).faces if f.name == "disc"]
    assert len(blue) == 1 and np.allclose(blue[0].color, (20 / 255, 40 / 255, 220 / 255), atol=1e-3)


def test_write_3dm_round_trips_exactly_and_keeps_names(tmp_path):
    """.3dm -> OCCT -> .3dm: the written surface equals the original at sample points to 1e-9 mm
    (evaluated by rhino3dm itself), with the object's name and colour kept."""
    from wrinkle_cq.rhino import write_3dm

    ns = _periodic_rational_surface()
    m = r.File3dm()
    att = r.ObjectAttributes()
    att.Name, att.ColorSource, att.ObjectColor = "Last Upper R", r.ObjectColorSource.ColorFromObject, (10, 200, 30, 255)
    m.Objects.AddSurface(ns, att)
    src = _write(m, tmp_path / "in.3dm")
    out = write_3dm(wq.read_3dm(src), tmp_path / "out.3dm", src)
    back = r.File3dm.Read(str(out))
    assert len(back.Objects) == 1 and back.Objects[0].Attributes.Name == "Last Upper R"
    assert tuple(back.Objects[0].Attributes.ObjectColor)[:3] == (10, 200, 30)
    face = back.Objects[0].Geometry.Faces[0]
    uv, want = _rhino_points(ns)
    got = np.array([[p.X, p.Y, p.Z] for p in (face.PointAt(u, v) for u, v in uv)])
    assert np.abs(got - want).max() <= 1e-9


def test_wrinkled_patch_to_3dm_and_a_trimmed_result_refused(tmp_path):
    from conftest import fixture_path

    args = [sys.executable, "-m", "wrinkle_cq.cli", "parametric", str(fixture_path("shoe_upper")), "--edges", "3,6,9,11",
            "--amplitude", "2", "--extent", "10", "--count", "10"]
    run = subprocess.run(args + ["-o", str(tmp_path / "patch.3dm"), "--patch-only"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    ref = wq.parametric_wrinkle(wq.read_step(fixture_path("shoe_upper")), [3, 6, 9, 11], 2.0, 10.0, 10,
                                patch_only=True)
    back = wq.Shell(wq.read_3dm(tmp_path / "patch.3dm"))
    fs, rs = back.surface(0), wq.Shell(ref.patch).surface(0)
    u0, u1, v0, v1 = rs.uv_bounds
    u, v = np.meshgrid(np.linspace(u0, u1, 15), np.linspace(v0, v1, 7))
    pts = rs.point(u.ravel(), v.ravel())
    assert np.abs(fs.project(pts).distance).max() <= 1e-9 and back.n_faces == 1
    assert back.face_area(0) == pytest.approx(wq.Shell(ref.patch).face_area(0), rel=1e-9)
    full = subprocess.run(args + ["-o", str(tmp_path / "full.3dm")], capture_output=True, text=True)
    assert full.returncode == 2 and full.stderr.count("\n") == 1 and "trimmed" in full.stderr
    assert not (tmp_path / "full.3dm").exists()
