"""The parametric wrinkle operator end to end: closed forms, whole-shell output, three ways in."""

from __future__ import annotations

import json
import runpy

import cadquery as cq
import cli_fork
import numpy as np
import pytest
from conftest import ROOT, fixture_path
from OCP.BRepCheck import BRepCheck_Analyzer

import wrinkle_cq as wq
from wrinkle_cq.wrinkle.rebuild import max_deviation

R, A, E, NW = 50.0, 2.0, 20.0, 10


@pytest.fixture(scope="module")
def sphere_result():
    return wq.parametric_wrinkle(wq.read_step(fixture_path("sphere_cap")), [1], A, E, NW)


def _patch_surface(result):
    from OCP.BRep import BRep_Tool

    return BRep_Tool.Surface_s(result.patch.wrapped)


@pytest.mark.quick
def test_sphere_matches_closed_form_and_is_untouched_beyond_e(sphere_result):
    r = sphere_result
    rng = np.random.default_rng(2)
    lon, t = rng.uniform(0, 2 * np.pi, 4000), rng.uniform(0, E, 4000)
    rad = R + (1 - t / E) * A * np.sin(NW * lon)  # C = the equator from (50, 0, 0): s = R lon
    pts = np.column_stack([rad * np.cos(t / R) * np.cos(lon), rad * np.cos(t / R) * np.sin(lon), rad * np.sin(t / R)])
    assert max_deviation(_patch_surface(r), pts) <= 0.01
    assert r.report["fit"]["max_deviation"] <= 0.01 and r.report["fit"]["check_points"] > 1000
    shell = wq.Shell(r.shape)
    assert BRepCheck_Analyzer(r.shape.wrapped).IsValid()
    untouched = [fi for fi in range(shell.n_faces) if shell.surface(fi).kind == "Sphere"]
    assert untouched
    for fi in untouched:  # beyond e the surface is exactly the sphere
        fs = shell.surface(fi)
        u0, u1, v0, v1 = fs.uv_bounds
        uu, vv = np.meshgrid(np.linspace(u0, u1, 30), np.linspace(v0, v1, 30))
        keep = fs.inside(uu.ravel(), vv.ravel())
        p = fs.point(uu.ravel()[keep], vv.ravel()[keep])
        assert np.abs(np.linalg.norm(p, axis=1) - R).max() <= 1e-9
        assert np.arcsin(p[:, 2] / R).min() >= E / R - 1e-6
    assert len(shell.free_edges) == 2  # the wrinkled rim and the 60 deg rim: no new free edges


@pytest.mark.quick
def test_cylinder_rulings_closed_form(fixture_shapes):
    Rc = 30.0
    r = wq.parametric_wrinkle(fixture_shapes["cylinder"], [1], 1.5, 25.0, 6)  # bottom rim, upwards
    rng = np.random.default_rng(3)
    th, z = rng.uniform(0, 2 * np.pi, 3000), rng.uniform(0, 25.0, 3000)
    start = wq.Shell(fixture_shapes["cylinder"]).edge_info(1).start
    th0 = np.arctan2(start[1], start[0])
    b = wq.Boundary(wq.Shell(fixture_shapes["cylinder"]), [1])
    direction = np.sign(np.cross(start, b.sample([1.0]).tangent[0])[2])  # the rim's sense of rotation
    rad = Rc + (1 - z / 25.0) * 1.5 * np.sin(6 * direction * (th - th0))
    pts = np.column_stack([rad * np.cos(th), rad * np.sin(th), z])
    assert max_deviation(_patch_surface(r), pts) <= 0.01
    assert BRepCheck_Analyzer(r.shape.wrapped).IsValid()


def test_round_trip_and_whole_shells(tmp_path):
    for name, edges, a, e, n in (("shoe_upper", [3, 6, 9, 11], 2.0, 10.0, 10), ("patchwork", [1], 2.0, 15.0, 4)):
        src = wq.read_step(fixture_path(name))
        r = wq.parametric_wrinkle(src, edges, a, e, n)
        shell, orig = wq.Shell(r.shape), wq.Shell(src)
        assert BRepCheck_Analyzer(r.shape.wrapped).IsValid()
        # no new free edges except where C was: every free edge is on an original free edge
        # (not of C) or is the wrinkled C of the patch (the face with the patch's poles)
        from OCP.BRepExtrema import BRepExtrema_DistShapeShape

        patch_poles = wq.FaceSurface(r.patch.wrapped).evaluator.bspline.poles_w
        others = [orig.edges[e] for e in orig.free_edges if e not in edges]
        for fe in shell.free_edges:
            (fi,) = shell.edge_faces[fe]
            bs = shell.surface(fi).evaluator.bspline
            if bs.poles_w.shape == patch_poles.shape and np.allclose(bs.poles_w, patch_poles):
                continue
            mid = cq.Vertex.makeVertex(*shell.edge_info(fe).midpoint).wrapped
            d = min(BRepExtrema_DistShapeShape(mid, o).Value() for o in others)
            assert d <= 1e-5, (name, fe, d)
        # untouched faces keep their surfaces (only trimmed by the cut)
        poles = [orig.surface(i).evaluator.bspline.poles_w for i in range(orig.n_faces)]
        kept = [
            shell.surface(i).evaluator.bspline.poles_w
            for i in range(shell.n_faces)
            if shell.surface(i).evaluator.bspline.poles_w.shape in [p.shape for p in poles]
        ]
        assert len(kept) >= shell.n_faces - 1
        assert all(any(k.shape == p.shape and np.allclose(k, p) for p in poles) for k in kept)
        out = wq.write_step(r.shape, tmp_path / f"{name}.step")
        back = wq.read_step(out).wrapped
        assert BRepCheck_Analyzer(back).IsValid() and len(wq.faces_of(back)) == shell.n_faces
        assert wq.Shell(back).face_area(0) > 0
        from wrinkle_cq.geometry.shell import surface_area as _area

        assert _area(back) == pytest.approx(r.report["area"]["after"], rel=1e-6)
        assert r.report["area"]["after"] > r.report["area"]["before"]  # wrinkles need more material


def test_workplane_cli_and_python_agree(tmp_path):
    src = wq.read_step(fixture_path("shoe_upper"))
    py = wq.parametric_wrinkle(src, [3, 6, 9, 11], 2.0, 10.0, 10)
    shape = wq.to_cq(src)
    top = [cq.Edge(wq.edges_of(shape)[i]) for i in (3, 6, 9, 11)]
    wp = cq.Workplane().add(shape).newObject(top).wrinkle(2.0, 10.0, 10)
    assert wp.val().Area() == pytest.approx(py.shape.Area(), rel=1e-9)
    out = tmp_path / "w.step"
    r = cli_fork.run(
        "parametric",
        fixture_path("shoe_upper"),
        "-o",
        out,
        "--edges",
        "3,6,9,11",
        "--amplitude",
        "2",
        "--extent",
        "10",
        "--count",
        "10",
        "--report",
        tmp_path / "r.json",
        "--preview",
        tmp_path / "p.png",
        text=True,
    )
    assert r.returncode == 0, r.stderr
    from wrinkle_cq.geometry.shell import surface_area as _area

    assert _area(wq.read_step(out)) == pytest.approx(py.report["area"]["after"], rel=1e-6)
    rep = json.loads((tmp_path / "r.json").read_text())
    assert {
        "operator",
        "input",
        "output",
        "parameters",
        "boundary",
        "geodesics",
        "fit",
        "area",
        "warnings",
        "timings",
    } <= set(rep)
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "args,message",
    [
        (["--amplitude", "0"], "amplitude"),
        (["--extent", "-1"], "extent"),
        (["--count", "0"], "count"),
        (["--count", "2.5"], "integer"),
        (["--edges", "99"], "out of range"),
        (["--extent", "200"], "free boundary|folds"),
    ],
)
def test_cli_bad_input(tmp_path, args, message):
    base = {"--edges": "3,6,9,11", "--amplitude": "2", "--extent": "10", "--count": "10"}
    for k, v in zip(args[::2], args[1::2]):
        base[k] = v
    out = tmp_path / "o.step"
    cmd = ["parametric", fixture_path("shoe_upper"), "-o", out]
    for k, v in base.items():
        cmd += [k, v]
    r = cli_fork.run(*cmd, text=True)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    import re

    assert re.search(message, r.stderr)
    assert list(tmp_path.iterdir()) == []  # never a partial output


def test_cli_refuses_to_overwrite_input_and_unwritable_output(tmp_path):
    src = tmp_path / "in.step"
    src.write_bytes(fixture_path("sphere_cap").read_bytes())
    common = ["--edges", "1", "--amplitude", "2", "--extent", "10", "--count", "10"]
    r = cli_fork.run("parametric", src, "-o", src, *common, text=True)
    assert r.returncode == 2 and "overwrite the input" in r.stderr
    assert src.read_bytes() == fixture_path("sphere_cap").read_bytes()
    r = cli_fork.run("parametric", src, "-o", tmp_path / "no" / "x.step", *common, text=True)
    assert r.returncode == 2 and "does not exist" in r.stderr


# the examples CQ-editor's replay runs three times over (tests/test_cq_editor.py: shown, valid, displayable)
REPLAYED = ("wrinkle_shoe_upper.py", "energy_paper_examples.py")
EXAMPLES = sorted(p.name for p in (ROOT / "examples").glob("*.py") if p.name not in ("make_fixtures.py", *REPLAYED))


@pytest.mark.slow
@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_run_with_show_object(name):
    shown = []
    runpy.run_path(
        str(ROOT / "examples" / name),
        init_globals={"show_object": lambda obj, name=None, options=None: shown.append((obj, name))},
        run_name="__cq_main__",
    )
    assert shown and all(getattr(o, "isValid", lambda: True)() for o, _ in shown)


def test_the_replayed_examples_are_examples():
    """What test_examples_run_with_show_object leaves to the replay is there (a renamed example
    would otherwise drop out of both)."""
    import test_cq_editor

    assert {case[0] for case in test_cq_editor.CASES} == set(REPLAYED)
    assert all((ROOT / "examples" / name).is_file() for name in REPLAYED) and len(EXAMPLES) >= 3


def test_interior_curve_both_sides(tmp_path):
    """The patchwork's curved seam loop (interior, crossing the plane seam): one side is
    refused (it would tear), both sides give two patches sewn along C into one valid shell."""
    src = wq.read_step(fixture_path("patchwork"))
    with pytest.raises(wq.ParameterError, match="tear"):
        wq.parametric_wrinkle(src, [3, 4, 9, 8], 1.0, 8.0, 6, side="left")
    r = wq.parametric_wrinkle(src, [3, 4, 9, 8], 1.0, 8.0, 6, side="both")
    shell, orig = wq.Shell(r.shape), wq.Shell(src)
    assert BRepCheck_Analyzer(r.shape.wrapped).IsValid()
    assert len(shell.free_edges) == len(orig.free_edges)  # nothing opened along C
    assert len(wq.faces_of(r.patch)) == 2 and r.report["fit"]["max_deviation"] <= 0.01
    assert r.report["area"]["after"] > r.report["area"]["before"]
    with pytest.raises(wq.ParameterError, match="free edge"):
        wq.parametric_wrinkle(wq.read_step(fixture_path("sphere_cap")), [1], 1.0, 5.0, 4, side="both")
    out = tmp_path / "p.png"
    from wrinkle_cq.apps.execute import preview_of as _preview_of

    _preview_of(r, out, "both sides")
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_free_boundary_before_extent_warns_and_keeps_the_decay(fixture_shapes):
    """The sphere cap ends at latitude 60 deg (52.36 mm from the equator): an extent of 60 mm
    cannot be cut out of the shell (a clear error), but the patch alone is built with a warning
    and the honest decay (1 - t/e), not rescaled to the reach."""
    with pytest.raises(wq.GeometryError, match="free boundary.*patch_only"):
        wq.parametric_wrinkle(fixture_shapes["sphere_cap"], [1], A, 60.0, NW)
    r = wq.parametric_wrinkle(fixture_shapes["sphere_cap"], [1], A, 60.0, NW, patch_only=True)
    assert len(r.report["warnings"]) == 1 and "free boundary" in r.report["warnings"][0]
    reach = np.pi / 3 * R
    rng = np.random.default_rng(4)
    lon, t = rng.uniform(0, 2 * np.pi, 2000), rng.uniform(0, reach, 2000)
    rad = R + (1 - t / 60.0) * A * np.sin(NW * lon)
    pts = np.column_stack([rad * np.cos(t / R) * np.cos(lon), rad * np.cos(t / R) * np.sin(lon), rad * np.sin(t / R)])
    assert max_deviation(_patch_surface(r), pts) <= 0.01


def test_geometry_checks_fold_and_amplitude(fixture_shapes):
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
    from OCP.TopTools import TopTools_ListOfShape

    Rs, alpha = 50.0, np.radians(40)
    sphere = wq.faces_of(cq.Workplane().sphere(Rs).val())[0]
    sp = BRepAlgoAPI_Splitter()
    a_, t_ = TopTools_ListOfShape(), TopTools_ListOfShape()
    a_.Append(sphere)
    t_.Append(cq.Face.makePlane(400, 400, basePnt=(0, Rs * np.cos(alpha), 0), dir=(0, 1, 0)).wrapped)
    sp.SetArguments(a_)
    sp.SetTools(t_)
    sp.Build()
    cap = [f for f in wq.faces_of(sp.Shape()) if cq.Face(f).Center().y > Rs * np.cos(alpha)][0]
    with pytest.raises(wq.GeometryError, match=r"extent 45 mm folds at 34\.9 mm on this surface.*use <= 34\.9 mm"):
        wq.parametric_wrinkle(cap, [0], 1.0, 45.0, 6)
    with pytest.raises(wq.GeometryError, match="radius of curvature"):
        wq.parametric_wrinkle(fixture_shapes["cylinder"], [1], 31.0, 20.0, 3)  # R = 30 mm
