"""Rhino .3dm in and out (issue 17): files this project makes itself with rhino3dm -- a
periodic rational surface, a trimmed face, two named objects on layers, a model in inches --
read back and evaluated against rhino3dm's own PointAt; shapes with trimmed faces (wrinkle
results, holes, seams, poles) written and read back; and :mod:`wrinkle_cq.io.opennurbs`, which
builds rhino3dm Breps of any topology from openNURBS archive records."""

from __future__ import annotations

import base64
import math

import cli_fork
import numpy as np
import pytest

import wrinkle_cq as wq
from wrinkle_cq.io import opennurbs as on
from wrinkle_cq.io.opennurbs import Edge, Face, Iso, Loop, LoopType, Trim, TrimType, Vertex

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
    model = wq.read_model(path)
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
    ins = cli_fork.run("inspect", path, "--json", text=True)
    assert ins.returncode == 0, ins.stderr
    import json

    info = json.loads(ins.stdout)
    assert info["faces"][0]["type"] == "nurbs" and len(info["free_chains"]) == 2
    top = max(info["free_chains"], key=lambda c: np.mean([info["edges"][e]["midpoint"][2] for e in c["edges"]]))
    out = tmp_path / "w.step"
    run = cli_fork.run(
        "parametric",
        path,
        "-o",
        out,
        "--edges",
        ",".join(map(str, top["edges"])),
        "--amplitude",
        "1",
        "--extent",
        "8",
        "--count",
        "6",
        text=True,
    )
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

    from wrinkle_cq.io.formats import read_metadata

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
    m.Objects.AddBrep(
        r.Brep.CreateTrimmedPlane(
            r.Plane(r.Point3d(0, 0, 200), r.Vector3d(0, 0, 1)), r.Circle(r.Point3d(0, 0, 200), 10.0).ToNurbsCurve()
        ),
        disc,
    )
    path = _write(m, tmp_path / "named.3dm")
    meta = read_metadata(path)
    assert [f.name for f in meta.faces] == ["Last Upper R", "disc"]
    assert np.allclose(meta.faces[0].color, (200 / 255, 30 / 255, 30 / 255))
    assert np.allclose(meta.faces[1].color, (20 / 255, 40 / 255, 220 / 255))
    info = json.loads(cli_fork.run("inspect", path, "--json", text=True, check=True).stdout)
    band_chains = [c for c in info["free_chains"] if all(info["edges"][e]["midpoint"][2] < 100 for e in c["edges"])]
    top = max(band_chains, key=lambda c: np.mean([info["edges"][e]["midpoint"][2] for e in c["edges"]]))
    out = tmp_path / "w.step"
    run = cli_fork.run(
        "parametric",
        path,
        "-o",
        out,
        "--edges",
        ",".join(map(str, top["edges"])),
        "--amplitude",
        "1",
        "--extent",
        "8",
        "--count",
        "6",
        text=True,
    )
    assert run.returncode == 0, run.stderr
    names = {f.name for f in read_metadata(out).faces}
    assert names - {None} == {"Last Upper R", "disc"}  # (the wrinkled patch is new: it lies on no input face)
    blue = [f for f in read_metadata(out).faces if f.name == "disc"]
    assert len(blue) == 1 and np.allclose(blue[0].color, (20 / 255, 40 / 255, 220 / 255), atol=1e-3)


@pytest.mark.quick
def test_write_3dm_round_trips_exactly_and_keeps_names(tmp_path):
    """.3dm -> OCCT -> .3dm: the written surface equals the original at sample points to 1e-9 mm
    (evaluated by rhino3dm itself), with the object's name and colour kept."""
    from wrinkle_cq.io.rhino import write_3dm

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


def test_wrinkled_patch_and_the_whole_result_to_3dm(tmp_path):
    from conftest import fixture_path

    args = [
        "parametric",
        fixture_path("shoe_upper"),
        "--edges",
        "3,6,9,11",
        "--amplitude",
        "2",
        "--extent",
        "10",
        "--count",
        "10",
    ]
    run = cli_fork.run(*args, "-o", tmp_path / "patch.3dm", "--patch-only", text=True)
    assert run.returncode == 0, run.stderr
    ref = wq.parametric_wrinkle(wq.read_step(fixture_path("shoe_upper")), [3, 6, 9, 11], 2.0, 10.0, 10, patch_only=True)
    back = wq.Shell(wq.read_3dm(tmp_path / "patch.3dm"))
    fs, rs = back.surface(0), wq.Shell(ref.patch).surface(0)
    u0, u1, v0, v1 = rs.uv_bounds
    u, v = np.meshgrid(np.linspace(u0, u1, 15), np.linspace(v0, v1, 7))
    pts = rs.point(u.ravel(), v.ravel())
    assert np.abs(fs.project(pts).distance).max() <= 1e-9 and back.n_faces == 1
    assert back.face_area(0) == pytest.approx(wq.Shell(ref.patch).face_area(0), rel=1e-9)
    full = cli_fork.run(*args, "-o", tmp_path / "full.3dm", text=True)
    assert full.returncode == 0, full.stderr
    assert wq.Shell(wq.read_3dm(tmp_path / "full.3dm")).n_faces == 5  # the spliced upper, trimmed faces and all


# --------------------------------------------------------------------------- writing trimmed faces


def _areas(shape):
    """Face areas (mm^2), adaptive integration to 1e-10 (the default rule is off by ~3e-4 on
    faces trimmed by rational curves)."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    out = []
    for f in wq.faces_of(shape):
        g = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, g, 1e-10)
        out.append(g.Mass())
    return np.array(out)


def _inside_uv(face, n=9):
    """uv points of a face inside its trims (a grid over its uv box, classified)."""
    from OCP.BRepTools import BRepTools
    from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
    from OCP.gp import gp_Pnt2d
    from OCP.TopAbs import TopAbs_IN

    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    cls = BRepTopAdaptor_FClass2d(face, 1e-9)
    uv = [(u, v) for u in np.linspace(u0, u1, n + 2)[1:-1] for v in np.linspace(v0, v1, n + 2)[1:-1]]
    return [p for p in uv if cls.Perform(gp_Pnt2d(*p)) == TopAbs_IN]


def _check_written(shape, path):
    """``shape`` written to .3dm: every Brep valid in rhino3dm, every face there; read back, the
    same number of faces and each face's area to 1e-6; each written surface equal to OCCT's at
    the face's inside points to 1e-9 mm (the face's own surface where it is a B-spline, else
    the converted one, whose points lie on the face's to 1e-9 mm). Returns the parsed Breps
    and the largest deviation."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.Geom import Geom_BSplineSurface
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_REVERSED

    from wrinkle_cq.io import opennurbs
    from wrinkle_cq.io.rhino import _nurbs_face, write_3dm

    out = write_3dm(shape, path)
    breps = [o.Geometry for o in r.File3dm.Read(str(out)).Objects]
    assert all(b.IsValidWithLog[0] for b in breps)
    faces = wq.faces_of(shape)
    rhino_faces = [b.Faces[i] for b in breps for i in range(len(b.Faces))]
    assert len(rhino_faces) == len(faces)
    a0, a1 = _areas(shape), _areas(wq.read_shape(out))
    assert len(a1) == len(a0)
    for a in a0:  # each face's area is a read face's (the reader sews: its face order is its own)
        assert np.abs(a1 - a).min() <= 1e-6 * a, (a0, a1)
    worst = 0.0
    for face, rf in zip(faces, rhino_faces):  # one shell, one name: the Brep's faces in face order
        nf, _, _, (du, dv) = _nurbs_face(face)
        own = isinstance(BRep_Tool.Surface_s(face), Geom_BSplineSurface)
        srf, orig, ns = BRepAdaptor_Surface(nf), BRep_Tool.Surface_s(face), rf.UnderlyingSurface()
        for u, v in _inside_uv(nf):
            p, q = srf.Value(u, v), ns.PointAt(u + du, v + dv)
            worst = max(worst, p.Distance(gp_Pnt(q.X, q.Y, q.Z)))
            if not own:
                assert GeomAPI_ProjectPointOnSurf(p, orig).LowerDistance() <= 1e-9
        assert rf.OrientationIsReversed == (face.Orientation() == TopAbs_REVERSED)
    assert worst <= 1e-9
    tables = [opennurbs.parse_brep(b) for b in breps]
    _check_topology_kept(shape, out, tables)
    return tables


def _check_topology_kept(shape, path, tables):
    """Read back without sewing (``sew_tolerance=0``), the file keeps the Brep's own topology
    (issue 24, row 16): as many bodies as the shape has, each Rhino edge that two faces use one
    OCCT edge shared by both, the same free edges; valid for BRepCheck."""
    from collections import defaultdict

    from OCP.BRepCheck import BRepCheck_Analyzer

    back = wq.read_model(path, sew_tolerance=0).shape
    mine, theirs = wq.Shell(back), wq.Shell(shape)
    assert BRepCheck_Analyzer(back).IsValid()
    users = defaultdict(list)  # (Brep, Rhino edge) -> the faces of its trims
    for k, t in enumerate(tables):
        for tr in t.trims:
            if tr.edge >= 0:
                users[k, tr.edge].append(t.loops[tr.loop].face)
    mated = sum(len(f) == 2 and len(set(f)) == 2 for f in users.values())  # two trims, two faces
    shared = [e for e in range(mine.n_edges) if len(set(mine.edge_info(e).faces)) == 2]
    assert len(shared) == mated
    assert len(mine.components) == len(theirs.components)
    assert len(mine.free_edges) == len(theirs.free_edges)


@pytest.mark.parametrize(
    "name, args",
    [("sphere_cap", ([1], 1.0, 5.0, 4)), ("shoe_upper", ([3, 6, 9, 11], 2.0, 10.0, 10))],
    ids=["sphere-cap", "fig9-upper"],
)
def test_spliced_wrinkle_results_to_3dm(tmp_path, name, args):
    """The spliced results (the wrinkled patch in the trimmed shell) written whole: one valid
    Brep (polysurface) with its faces mated along their shared edges."""
    from conftest import fixture_path

    res = wq.parametric_wrinkle(wq.read_step(fixture_path(name)), *args)
    (t,) = _check_written(res.shape, tmp_path / f"{name}.3dm")
    assert len(t.faces) == len(wq.faces_of(res.shape))
    assert "mated" in {tr.type.name for tr in t.trims}


def _primitive(kind):
    from conftest import fixture_path
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    from OCP.BRepPrimAPI import (
        BRepPrimAPI_MakeBox,
        BRepPrimAPI_MakeCylinder,
        BRepPrimAPI_MakeSphere,
        BRepPrimAPI_MakeTorus,
    )
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt

    tilted = gp_Ax2(gp_Pnt(1, 2, 3), gp_Dir(0.3, -0.2, 1.0), gp_Dir(1.0, 0.0, 0.3))
    if kind == "holed-plate":
        hole = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(10, 10, -1), gp_Dir(0, 0, 1)), 3, 7).Shape()
        return BRepAlgoAPI_Cut(BRepPrimAPI_MakeBox(20, 20, 5).Shape(), hole).Shape()
    if kind == "cylinder":
        return BRepPrimAPI_MakeCylinder(tilted, 5.0, 10.0).Shape()
    if kind == "sphere":
        return BRepPrimAPI_MakeSphere(tilted, 5.0).Shape()
    if kind == "torus":
        return BRepPrimAPI_MakeTorus(tilted, 10.0, 3.0).Shape()
    return wq.read_step(fixture_path("sphere_cap")).wrapped


@pytest.mark.parametrize(
    "kind, trims",
    [
        ("holed-plate", {"mated"}),
        ("cylinder", {"seam", "mated"}),
        ("sphere", {"seam", "singular"}),
        ("torus", {"seam"}),
        ("sphere-cap", {"seam", "boundary"}),
    ],
)
def test_faces_with_holes_seams_and_poles_to_3dm(tmp_path, kind, trims):
    """A plate with a hole (an inner loop), a cylinder (a seam; its caps mated to it), a sphere
    (a seam, its poles singular trims), a torus (seams both ways), the sphere cap fixture."""
    tables = _check_written(_primitive(kind), tmp_path / f"{kind}.3dm")
    assert trims <= {tr.type.name for t in tables for tr in t.trims}
    if kind == "holed-plate":
        assert any(lp.type.name == "inner" for t in tables for lp in t.loops)


def test_a_face_that_makes_no_valid_brep_is_refused_in_one_line(tmp_path):
    """A face whose wire does not close (two parallel edges): a one-line ShapeError naming the
    face, nothing written."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace
    from OCP.Geom import Geom_Plane
    from OCP.gp import gp_Pln, gp_Pnt
    from OCP.TopoDS import TopoDS_Wire

    from wrinkle_cq.io.rhino import write_3dm

    b, w = BRep_Builder(), TopoDS_Wire()
    b.MakeWire(w)
    b.Add(w, BRepBuilderAPI_MakeEdge(gp_Pnt(0, 0, 0), gp_Pnt(10, 0, 0)).Edge())
    b.Add(w, BRepBuilderAPI_MakeEdge(gp_Pnt(10, 5, 0), gp_Pnt(0, 5, 0)).Edge())
    face = BRepBuilderAPI_MakeFace(Geom_Plane(gp_Pln()), w, True).Face()
    with pytest.raises(wq.ShapeError, match=r"^face 0 cannot be written to \.3dm: [^\n]*$"):
        write_3dm(face, tmp_path / "bad.3dm")
    assert not (tmp_path / "bad.3dm").exists()


def test_write_3dm_keeps_the_inputs_other_objects_and_layers(tmp_path):
    """A .3dm input in inches with a surface on layer "Uppers", a curve on "Lines" and a point on
    "Marks::Toe" (a sublayer): the output (mm) holds the curve and the point, scaled to mm, on
    the same layers, and the face on its object's layer."""
    from wrinkle_cq.io.rhino import write_3dm

    m = r.File3dm()
    m.Settings.ModelUnitSystem = r.UnitSystem.Inches
    for name in ("Uppers", "Lines", "Marks"):
        layer = r.Layer()
        layer.Name = name
        m.Layers.Add(layer)
    toe = r.Layer()
    toe.Name, toe.ParentLayerId = "Toe", m.Layers[2].Id
    m.Layers.Add(toe)
    att = r.ObjectAttributes()
    att.LayerIndex = 0
    m.Objects.AddSurface(_periodic_rational_surface(), att)
    att = r.ObjectAttributes()
    att.LayerIndex, att.Name = 1, "guide"
    m.Objects.AddCurve(r.LineCurve(r.Point3d(0, 0, 0), r.Point3d(1, 2, 3)), att)
    att = r.ObjectAttributes()
    att.LayerIndex = 3
    m.Objects.AddPoint(r.Point3d(1, 1, 1), att)
    src = _write(m, tmp_path / "in.3dm")
    out = write_3dm(wq.read_3dm(src), tmp_path / "out.3dm", input_path=src)
    back = r.File3dm.Read(str(out))
    layer = {i: back.Layers[i].FullPath for i in range(len(back.Layers))}
    by_type = {type(o.Geometry).__name__: o for o in back.Objects}
    assert set(by_type) == {"Brep", "LineCurve", "Point"}
    assert layer[by_type["LineCurve"].Attributes.LayerIndex] == "Lines"
    assert by_type["LineCurve"].Attributes.Name == "guide"
    assert layer[by_type["Point"].Attributes.LayerIndex] == "Marks::Toe"
    assert layer[by_type["Brep"].Attributes.LayerIndex] == "Uppers"
    end = by_type["LineCurve"].Geometry.PointAtEnd
    assert (end.X, end.Y, end.Z) == pytest.approx((25.4, 50.8, 76.2), abs=1e-12)
    assert by_type["Point"].Geometry.Location.DistanceTo(r.Point3d(25.4, 25.4, 25.4)) <= 1e-12


# --------------------------------------------------------------------------- wrinkle_cq.io.opennurbs: Breps of any topology  # noqa: E501
# (rhino3dm Breps with trimmed curved faces, written as openNURBS archive records and decoded)

REL = 1e-6  # relative area agreement asked for


# ----------------------------------------------------------------------------- helpers


def assert_valid(brep):
    assert brep is not None
    ok, log = brep.IsValidWithLog
    assert ok, f"Brep not valid:\n{log}"


def bent_patch(u0=0.0, u1=1.0, shift=0.0):
    """A bicubic Bezier patch over [u0,u1] x [0,1]: a bilinear square (x = 2u, y = 2v)
    bent into a dome-like shape (z grows towards the middle), non-rational, model units."""
    ns = r.NurbsSurface.Create(3, False, 4, 4, 4, 4)
    for i in range(4):
        for j in range(4):
            x, y = 2.0 * (i / 3.0) + shift, 2.0 * j / 3.0
            z = 0.8 * math.sin(math.pi * (i / 3.0 + shift / 2.0) / 1.0) * math.sin(math.pi * j / 3.0) + 0.15 * x * y
            ns.Points[i, j] = r.Point4d(x, y, z, 1.0)
    for k in range(6):
        ns.KnotsU[k] = u0 if k < 3 else u1
        ns.KnotsV[k] = 0.0 if k < 3 else 1.0
    assert ns.IsValid
    return ns


def uv_circle(cx, cy, radius, reverse=False):
    """A rational quadratic NURBS circle in (u, v), 2D (dimension 2), counter-clockwise
    (clockwise if ``reverse``)."""
    c = r.Circle(r.Point3d(cx, cy, 0.0), radius).ToNurbsCurve()
    assert c.ChangeDimension(2)
    if reverse:
        assert c.Reverse()
    return c


def uv_line(p, q):
    c = r.LineCurve(r.Point3d(p[0], p[1], 0), r.Point3d(q[0], q[1], 0)).ToNurbsCurve()
    assert c.ChangeDimension(2)
    return c


# -- OCCT conversions: the package's own (exact both ways)


def occ_surface(ns):
    from wrinkle_cq.io.rhino import bspline_surface

    return bspline_surface(ns)


def occ_curve2d(nc):
    from wrinkle_cq.io.rhino import _curve2d

    return _curve2d(nc)


def rhino_curve3d(bs):
    from wrinkle_cq.io.rhino import nurbs_curve

    nc = nurbs_curve(bs)
    assert nc.IsValid
    return nc


def occ_edge_on(surf, c2d):
    """The OCCT edge of pcurve ``c2d`` on ``surf`` with a 3D curve built by approximation."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.BRepLib import BRepLib
    from OCP.GeomAbs import GeomAbs_C2

    edge = BRepBuilderAPI_MakeEdge(c2d, surf).Edge()
    assert BRepLib.BuildCurve3d_s(edge, 1e-11, GeomAbs_C2, 9, 400)
    return edge


def edge_curve3d(surf, c2):
    """The 3D edge curve of 2D trim ``c2`` (rhino3dm) on ``surf`` (OCCT): OCCT's approximation
    of surface(c2(t)) as a B-spline, in rhino3dm form, and its maximum deviation from the
    exact composition (checked at 2000 points)."""
    from OCP.BRep import BRep_Tool
    from OCP.GeomConvert import GeomConvert

    c2d = occ_curve2d(c2)
    edge = occ_edge_on(surf, c2d)
    crv = BRep_Tool.Curve_s(edge, 0.0, 0.0)
    bs = GeomConvert.CurveToBSplineCurve_s(crv)
    nc = rhino_curve3d(bs)
    # deviation: same parameter in OCCT (BuildCurve3d keeps the pcurve's parameter)
    dev = 0.0
    for t in np.linspace(c2d.FirstParameter(), c2d.LastParameter(), 2000):
        p2 = c2d.Value(t)
        a = surf.Value(p2.X(), p2.Y())
        b = bs.Value(t)
        dev = max(dev, a.Distance(b))
    return nc, dev


def occ_face(surf, loops_2d, reversed_=False):
    """The face of ``surf`` bounded by wires of edges made of 2D curves (rhino3dm) on it
    (each loop a list of (curve2d, reversed)); outer loop first."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire
    from OCP.BRepLib import BRepLib
    from OCP.ShapeFix import ShapeFix_Face
    from OCP.TopoDS import TopoDS

    wires = []
    for loop in loops_2d:
        mk = BRepBuilderAPI_MakeWire()
        for c2, rev in loop:
            e = occ_edge_on(surf, occ_curve2d(c2))
            mk.Add(TopoDS.Edge_s(e.Reversed()) if rev else e)
        assert mk.IsDone()
        wires.append(mk.Wire())
    mf = BRepBuilderAPI_MakeFace(surf, wires[0], True)
    for w in wires[1:]:
        mf.Add(w)
    face = mf.Face()
    BRepLib.BuildCurves3d_s(face)
    fix = ShapeFix_Face(face)
    fix.Perform()
    return fix.Face()


def area(shape):
    return float(_areas(shape).sum())


def face_areas(shape):
    return list(_areas(shape))


def write_read(tmp_path, breps, name="t.3dm"):
    """Write Breps to a version 7 .3dm (mm) and read them back with r."""
    model = r.File3dm()
    model.Settings.ModelUnitSystem = r.UnitSystem.Millimeters
    for b in breps:
        assert model.Objects.AddBrep(b) is not None
    path = tmp_path / name
    assert model.Write(str(path), 7)
    back = r.File3dm.Read(str(path))
    assert back is not None
    got = [o.Geometry for o in back.Objects]
    assert len(got) == len(breps)
    for g in got:
        assert isinstance(g, r.Brep)
        assert_valid(g)
    return path, got


def sample_consistency(brep_tables, n=200):
    """Largest 3D distance between surface(trim2d(t)) at n points of every trim and the trim's
    edge curve (OCCT projection onto the edge's curve, converted exactly)."""
    from OCP.GeomAPI import GeomAPI_ProjectPointOnCurve
    from OCP.gp import gp_Pnt

    from wrinkle_cq.io.rhino import bspline_curve

    t = brep_tables
    worst = 0.0
    for tr in t.trims:
        if tr.edge < 0:
            continue
        face = next(f for f in t.faces if tr.loop in f.loops)
        s = t.surfaces[face.surface]
        c2 = t.curves2d[tr.curve]
        c3 = bspline_curve(t.curves3d[t.edges[tr.edge].curve])
        d2 = c2.Domain
        for x in np.linspace(d2.T0, d2.T1, n):
            uv = c2.PointAt(x)
            p = s.PointAt(uv.X, uv.Y)
            proj = GeomAPI_ProjectPointOnCurve(gp_Pnt(p.X, p.Y, p.Z), c3)
            worst = max(worst, proj.LowerDistance())
    return worst


# ----------------------------------------------------------------------------- 1. round trip


def _roundtrip(brep):
    t = on.parse_brep(brep)
    assert (
        on.check_parts(t.surfaces, t.curves3d, t.curves2d, t.vertices, t.edges, t.trims, t.loops, t.faces, 1e-12) == []
    )
    b2 = on.build_brep(t.surfaces, t.curves3d, t.curves2d, t.vertices, t.edges, t.trims, t.loops, t.faces)
    assert_valid(b2)
    assert (len(b2.Faces), len(b2.Edges), len(b2.Vertices), len(b2.Surfaces)) == (
        len(brep.Faces),
        len(brep.Edges),
        len(brep.Vertices),
        len(brep.Surfaces),
    )
    for fi in range(len(brep.Faces)):
        f0, f1 = brep.Faces[fi], b2.Faces[fi]
        assert len(f0.Loops) == len(f1.Loops)
        assert f0.OrientationIsReversed == f1.OrientationIsReversed
        for li in range(len(f0.Loops)):
            assert f0.Loops[li].LoopType == f1.Loops[li].LoopType
            assert len(f0.Loops[li].Trims) == len(f1.Loops[li].Trims)
        du, dv = f0.Domain(0), f0.Domain(1)
        for a in (0.1, 0.37, 0.5, 0.9):
            for c in (0.2, 0.5, 0.77):
                u, v = du.T0 + a * (du.T1 - du.T0), dv.T0 + c * (dv.T1 - dv.T0)
                p0, p1 = f0.PointAt(u, v), f1.PointAt(u, v)
                assert p0.DistanceTo(p1) == 0.0
    for vi in range(len(brep.Vertices)):
        assert brep.Vertices[vi].Location.DistanceTo(b2.Vertices[vi].Location) == 0.0
    # the iso flags build_brep computes are those rhino3dm wrote
    for tr in t.trims:
        face = next(f for f in t.faces if tr.loop in f.loops)
        assert on._iso(t.curves2d[tr.curve], t.surfaces[face.surface]) == tr.iso
    # so are the trim types computed from the topology; and dicts work as parts
    b3 = on.build_brep(
        t.surfaces,
        t.curves3d,
        t.curves2d,
        [v.__dict__ for v in t.vertices],
        t.edges,
        [Trim(**{**tr.__dict__, "iso": None, "type": None}) for tr in t.trims],
        t.loops,
        t.faces,
    )
    assert_valid(b3)
    t3 = on.parse_brep(b3)
    assert [(tr.iso, tr.type) for tr in t3.trims] == [(tr.iso, tr.type) for tr in t.trims]
    # and the tables read back from the rebuilt Brep are the same
    t2 = on.parse_brep(b2)
    assert (t2.vertices, t2.edges, t2.trims, t2.loops, t2.faces) == (t.vertices, t.edges, t.trims, t.loops, t.faces)
    return t, b2


def test_roundtrip_trimmed_plane_bytes():
    """CreateTrimmedPlane re-encoded from its parsed parts: valid, same counts, same points;
    the record differs from rhino3dm's own only in the trims' legacy tolerances (we write 0,
    rhino3dm ON_UNSET_VALUE here), their CRC and the bounding box (recomputed on reading)."""
    c = r.Circle(r.Point3d(1, -2, 0), 2.0).ToNurbsCurve()
    brep = r.Brep.CreateTrimmedPlane(r.Plane.WorldXY(), c)
    t, b2 = _roundtrip(brep)
    assert len(t.trims) == 1 and t.trims[0].type == TrimType.boundary
    d = brep.Encode()
    raw = base64.b64decode(d["data"])
    rec = on.brep_record(
        t.surfaces, t.curves3d, t.curves2d, t.vertices, t.edges, t.trims, t.loops, t.faces, archive3dm=d["archive3dm"]
    )
    assert len(rec) == len(raw)
    diff = [i for i in range(len(raw)) if raw[i] != rec[i]]
    # the differing bytes lie in: trim legacy tolerances + trim table CRC, and the bbox
    assert len(diff) <= 40, diff


@pytest.mark.parametrize(
    "make",
    [
        lambda: r.Brep.CreateFromSurface(bent_patch()),
        lambda: r.Brep.CreateFromSphere(r.Sphere(r.Point3d(1, 2, 3), 2.5)),
        lambda: r.Brep.CreateFromBoundingBox(r.BoundingBox(r.Point3d(0, 0, 0), r.Point3d(1, 2, 3))),
        lambda: r.Brep.CreateFromCylinder(r.Cylinder(r.Circle(2.0), 3.0), True, True),
    ],
    ids=["surface", "sphere", "box", "capped-cylinder"],
)
def test_roundtrip_other_breps(make):
    """Seam, singular and mated trims, closed edges, several faces: parsed and rebuilt."""
    brep = make()
    assert_valid(brep)
    _roundtrip(brep)


# ----------------------------------------------------------------------------- 2. trimmed curved face


def disk_brep(reversed_face=False):
    """A bent bicubic patch trimmed by a uv circle (centre (0.5, 0.5), radius 0.3)."""
    ns = bent_patch()
    surf = occ_surface(ns)
    c2 = uv_circle(0.5, 0.5, 0.3)
    c3, dev = edge_curve3d(surf, c2)
    assert dev < 1e-9
    p = c3.PointAtStart
    brep = on.build_brep(
        surfaces=[ns],
        curves3d=[c3],
        curves2d=[c2],
        vertices=[Vertex((p.X, p.Y, p.Z), 0.0)],
        edges=[Edge(0, 0, 0, 1e-9)],
        trims=[Trim(0, 0, False, 0, TrimType.boundary)],
        loops=[Loop(0, LoopType.outer, [0])],
        faces=[Face(0, [0], reversed_face)],
        check_tolerance=1e-9,
    )
    return brep, ns, c2


def test_trimmed_curved_face(tmp_path):
    brep, ns, c2 = disk_brep()
    assert_valid(brep)
    assert len(brep.Faces) == 1 and len(brep.Faces[0].Loops) == 1
    assert len(brep.Edges) == 1 and len(brep.Vertices) == 1
    assert not brep.IsSurface  # trimmed
    assert str(brep.Faces[0].Loops[0].LoopType).endswith("Outer")
    # the face's surface is ours, the edge lies on it at the trim
    t = on.parse_brep(brep)
    assert t.trims[0].iso == Iso.not_iso
    assert sample_consistency(t) < 1e-8
    # into a version 7 .3dm and back
    _, (back,) = write_read(tmp_path, [brep])
    assert len(back.Faces) == 1 and len(back.Faces[0].Loops) == 1
    assert back.Faces[0].PointAt(0.5, 0.5).DistanceTo(brep.Faces[0].PointAt(0.5, 0.5)) == 0.0


def test_reversed_face_flag():
    brep, _, _ = disk_brep(reversed_face=True)
    assert_valid(brep)
    assert brep.Faces[0].OrientationIsReversed


# ----------------------------------------------------------------------------- 3. hole


def holed_brep():
    """A bent patch: outer loop its four sides (iso trims), inner loop a uv circle (clockwise
    2D curve, running against its counter-clockwise edge: reversed trim)."""
    ns = bent_patch()
    surf = occ_surface(ns)
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    sides2d = [uv_line(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    sides3d = []
    for c in sides2d:
        c3, dev = edge_curve3d(surf, c)
        assert dev < 1e-9
        sides3d.append(c3)
    hole_ccw = uv_circle(0.5, 0.5, 0.2)
    hole3d, dev = edge_curve3d(surf, hole_ccw)
    assert dev < 1e-9
    hole_cw = uv_circle(0.5, 0.5, 0.2, reverse=True)
    pts = [ns.PointAt(*c) for c in corners]
    ph = hole3d.PointAtStart
    vertices = [Vertex((p.X, p.Y, p.Z)) for p in pts] + [Vertex((ph.X, ph.Y, ph.Z))]
    edges = [Edge(i, i, (i + 1) % 4, 1e-9) for i in range(4)] + [Edge(4, 4, 4, 1e-9)]
    trims = [Trim(i, i, False, 0, TrimType.boundary) for i in range(4)] + [Trim(4, 4, True, 1, TrimType.boundary)]
    brep = on.build_brep(
        surfaces=[ns],
        curves3d=sides3d + [hole3d],
        curves2d=sides2d + [hole_cw],
        vertices=vertices,
        edges=edges,
        trims=trims,
        loops=[Loop(0, LoopType.outer, [0, 1, 2, 3]), Loop(0, LoopType.inner, [4])],
        faces=[Face(0, [0, 1])],
        check_tolerance=1e-9,
    )
    return brep, ns, sides2d, hole_ccw


@pytest.mark.quick
def test_face_with_hole(tmp_path):
    brep, _, _, _ = holed_brep()
    assert_valid(brep)
    f = brep.Faces[0]
    assert len(f.Loops) == 2
    assert [str(lp.LoopType).split(".")[-1] for lp in f.Loops] == ["Outer", "Inner"]
    assert len(brep.Edges) == 5 and len(brep.Vertices) == 5
    t = on.parse_brep(brep)
    assert [tr.iso for tr in t.trims] == [Iso.S_iso, Iso.E_iso, Iso.N_iso, Iso.W_iso, Iso.not_iso]
    assert t.trims[4].reversed
    assert sample_consistency(t) < 1e-8
    write_read(tmp_path, [brep])


# ----------------------------------------------------------------------------- 4. shared edge


def two_face_brep(skewed=False):
    """Two bent patches side by side (the second's first control column is the first's last),
    one face each; their common side is one edge with two mated trims. Face 0 is the whole
    of its surface; face 1 is trimmed: its outer loop is the shared side, two sides of the
    surface and a diagonal-ish uv line cutting off a corner. ``skewed``: face 1's trim of the
    shared side runs at its own uneven speed over its own domain (a quadratic on [0, 3]), as a
    third-party file may have it: not the edge's parameter."""
    s0 = bent_patch(0.0, 1.0, 0.0)
    s1 = bent_patch(0.0, 1.0, 2.0)
    for j in range(4):  # make them share the column exactly
        s1.Points[0, j] = s0.Points[3, j]
    g0, g1 = occ_surface(s0), occ_surface(s1)
    sq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    # face 0: S, E (shared), N, W of s0
    c2 = [uv_line(sq[i], sq[(i + 1) % 4]) for i in range(4)]
    # face 1 on s1 (ccw): W side reversed (v 1 -> 0) is the shared edge, then S side,
    # then a line from (1, 0) to (0.6, 1)... made simple: S side (0,0)->(1,0),
    # cut (1,0)->(0.5,1), N part (0.5,1)->(0,1), W side (0,1)->(0,0)
    f1_2d = [uv_line((0, 0), (1, 0)), uv_line((1, 0), (0.5, 1)), uv_line((0.5, 1), (0, 1)), uv_line((0, 1), (0, 0))]
    if skewed:
        f1_2d[3] = r.NurbsCurve.Create(False, 2, [r.Point3d(0, 1, 0), r.Point3d(0, 0.8, 0), r.Point3d(0, 0, 0)])
        assert f1_2d[3].ChangeDimension(2)
        f1_2d[3].Domain = r.Interval(0.0, 3.0)
    c3 = []
    for c in c2:
        e, dev = edge_curve3d(g0, c)
        assert dev < 1e-9
        c3.append(e)
    for c in f1_2d[:3]:
        e, dev = edge_curve3d(g1, c)
        assert dev < 1e-9
        c3.append(e)
    # 3D curves: 0..3 face 0 sides (1 = shared, running v 0 -> 1), 4..6 face 1's own
    pts0 = [s0.PointAt(*c) for c in sq]
    p_cut = s1.PointAt(0.5, 1.0)
    p_s1e = s1.PointAt(1.0, 0.0)
    vertices = [Vertex((p.X, p.Y, p.Z)) for p in pts0] + [
        Vertex((p_s1e.X, p_s1e.Y, p_s1e.Z)),
        Vertex((p_cut.X, p_cut.Y, p_cut.Z)),
    ]
    # s1's (0,0) is s0's (1,0) = vertex 1; s1's (0,1) is s0's (1,1) = vertex 2
    edges = [
        Edge(0, 0, 1, 1e-9),
        Edge(1, 1, 2, 1e-9),
        Edge(2, 2, 3, 1e-9),
        Edge(3, 3, 0, 1e-9),
        Edge(4, 1, 4, 1e-9),
        Edge(5, 4, 5, 1e-9),
        Edge(6, 5, 2, 1e-9),
    ]
    trims = [
        Trim(0, 0, False, 0, TrimType.boundary),
        Trim(1, 1, False, 0, TrimType.mated),
        Trim(2, 2, False, 0, TrimType.boundary),
        Trim(3, 3, False, 0, TrimType.boundary),
        Trim(4, 4, False, 1, TrimType.boundary),
        Trim(5, 5, False, 1, TrimType.boundary),
        Trim(6, 6, False, 1, TrimType.boundary),
        Trim(7, 1, True, 1, TrimType.mated),
    ]  # s1's W side, v 1 -> 0: against edge 1
    brep = on.build_brep(
        surfaces=[s0, s1],
        curves3d=c3,
        curves2d=c2 + f1_2d,
        vertices=vertices,
        edges=edges,
        trims=trims,
        loops=[Loop(0, LoopType.outer, [0, 1, 2, 3]), Loop(1, LoopType.outer, [4, 5, 6, 7])],
        faces=[Face(0, [0]), Face(1, [1])],
        check_tolerance=1e-9,
    )
    loops_occ = [[[(c, False) for c in c2]], [[(c, False) for c in f1_2d]]]
    return brep, (g0, g1), loops_occ


def test_two_faces_shared_edge(tmp_path):
    brep, _, _ = two_face_brep()
    assert_valid(brep)
    assert len(brep.Faces) == 2 and len(brep.Edges) == 7 and len(brep.Vertices) == 6
    assert brep.IsManifold and not brep.IsSolid
    t = on.parse_brep(brep)
    assert t.extra["edge_raw"][1]["trims"] == [1, 7]
    assert [tr.type for tr in t.trims].count(TrimType.mated) == 2
    assert t.trims[7].iso == Iso.W_iso and t.trims[1].iso == Iso.E_iso
    assert t.trims[5].iso == Iso.not_iso and t.trims[6].iso == Iso.N_iso
    assert sample_consistency(t) < 1e-8
    write_read(tmp_path, [brep])


@pytest.mark.parametrize("skewed", [False, True], ids=["same-parameter", "own-parameter"])
def test_the_reader_keeps_a_breps_shared_edge(tmp_path, skewed):
    """Issue 24, row 16: read without sewing, the Brep's mated edge is one OCCT edge of both
    faces (one body, its other 6 edges free), valid; its pcurve on each face meets its 3D curve at equal
    parameters within the edge's tolerance: 1e-7 mm when the trims run over the edge's parameter
    (the files this project writes), at most 1e-6 mm when the second trim ran at its own speed
    (re-approximated)."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Curve2d
    from OCP.BRepCheck import BRepCheck_Analyzer

    brep, _, _ = two_face_brep(skewed)
    assert_valid(brep)
    path, _ = write_read(tmp_path, [brep])
    shape = wq.read_model(path, sew_tolerance=0).shape
    assert BRepCheck_Analyzer(shape).IsValid()
    sh = wq.Shell(shape)
    shared = [e for e in range(sh.n_edges) if len(set(sh.edge_info(e).faces)) == 2]
    assert (len(shared), len(sh.free_edges), len(sh.components)) == (1, 6, 1)
    edge = sh.edges[shared[0]]
    tol = BRep_Tool.Tolerance_s(edge)
    assert tol <= (1e-6 if skewed else 1e-7)
    c3 = BRepAdaptor_Curve(edge)
    for fi in range(2):
        face, srf = sh.faces[fi], BRep_Tool.Surface_s(sh.faces[fi])
        c2 = BRepAdaptor_Curve2d(edge, face)
        for t in np.linspace(c3.FirstParameter(), c3.LastParameter(), 101):
            uv = c2.Value(t)
            assert c3.Value(t).Distance(srf.Value(uv.X(), uv.Y())) <= tol


def test_bad_topology_is_reported():
    """A mated trim whose edge has one trim: decoded, but IsValid says no, with a log."""
    brep, ns, c2 = disk_brep()
    t = on.parse_brep(brep)
    t.trims[0].type = TrimType.mated
    b = on.build_brep(t.surfaces, t.curves3d, t.curves2d, t.vertices, t.edges, t.trims, t.loops, t.faces)
    ok, log = b.IsValidWithLog
    assert not ok and "mated" in log


# ----------------------------------------------------------------------------- 5. project reader


def test_project_reader_areas(tmp_path):
    """The .3dm read by wrinkle_cq.io.rhino.read_3dm_raw (faces from our edges' 3D curves, pcurves
    projected): face areas equal those of the same trimmed surfaces built in OCCT from the 2D
    curves, to 1e-6 relative."""
    from wrinkle_cq.io.rhino import read_3dm_raw

    disk, ns, c2 = disk_brep()
    holed, ns_h, sides2d, hole_ccw = holed_brep()
    two, (g0, g1), loops_occ = two_face_brep()
    path, _ = write_read(tmp_path, [disk, holed, two], "reader.3dm")
    shape = read_3dm_raw(path)
    got = face_areas(shape)
    assert len(got) == 4

    want = [
        area(occ_face(occ_surface(ns), [[(c2, False)]])),
        area(occ_face(occ_surface(ns_h), [[(c, False) for c in sides2d], [(hole_ccw, True)]])),
        area(occ_face(g0, loops_occ[0])),
        area(occ_face(g1, loops_occ[1])),
    ]
    # sanity: the hole is a hole, the disk a disk
    full = area(occ_face(occ_surface(ns_h), [[(c, False) for c in sides2d]]))
    assert want[1] < full and abs(want[1] + want[0] * (0.2 / 0.3) ** 2 - full) / full < 0.2
    for g, w in zip(got, want):
        assert abs(g - w) / w < REL, (got, want)


def test_check_parts_finds_problems():
    """A clockwise outer loop and a vertex off its edge's end are reported before writing."""
    ns = bent_patch()
    c2 = uv_circle(0.5, 0.5, 0.3, reverse=True)  # clockwise: wrong for an outer loop
    c3, _ = edge_curve3d(occ_surface(ns), uv_circle(0.5, 0.5, 0.3))
    parts = dict(
        surfaces=[ns],
        curves3d=[c3],
        curves2d=[c2],
        vertices=[Vertex((9.0, 9.0, 9.0))],
        edges=[Edge(0, 0, 0)],
        trims=[Trim(0, 0, True, 0)],
        loops=[Loop(0, LoopType.outer, [0])],
        faces=[Face(0, [0])],
    )
    problems = on.check_parts(**parts, tolerance=1e-9)
    assert any("clockwise" in p for p in problems)
    assert any("edge 0" in p for p in problems) and any("trim 0" in p for p in problems)
    with pytest.raises(ValueError, match="do not fit"):
        on.build_brep(**parts, check_tolerance=1e-9)


def test_third_party_hull_to_3dm(tmp_path):
    """goteborg.iges (../shared/external: loose trimmed IGES faces, sewn on read) written to .3dm
    and read back: every Brep valid, each face's area to 1e-6, surfaces to 1e-9 mm."""
    from conftest import external

    from wrinkle_cq.io.shapes import read_model

    shape = read_model(external("goteborg.iges")).shape
    breps = _check_written(shape, tmp_path / "goteborg.3dm")
    assert sum(len(t.faces) for t in breps) == len(wq.faces_of(shape))
