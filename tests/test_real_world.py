"""Files as other CAD systems write them (issue 12): loose IGES faces sewn on read, several
bodies in one file, a lofted u-periodic last, chains with corners, negative vector options."""

from __future__ import annotations

import json

import cli_fork
import numpy as np
import pytest
from conftest import IGES_FIXTURES, ROOT, external, fixture_path
from OCP.BRepCheck import BRepCheck_Analyzer

import wrinkle_cq as wq
from wrinkle_cq.io.shapes import read_model

LOOSE = IGES_FIXTURES / "loose_upper.igs"


def _cli(*args, cwd=None):
    return cli_fork.run(*args, cwd=cwd, text=True, timeout=600)  # python -m wrinkle_cq ARGS, forked warm


def _areas(shape):
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    out = []
    for f in wq.faces_of(shape):
        p = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, p)
        out.append(p.Mass())
    return np.array(out)


# ------------------------------------------------------------------------------- sewing


@pytest.mark.quick
def test_loose_iges_faces_are_sewn_on_read_in_the_files_order():
    """The upper's 4 faces written as loose IGES faces (16 free edges, 4 bodies as read) come back
    as one shell with the upper's 8 free edges; faces keep the file's order; 0 keeps the file."""
    raw = read_model(LOOSE, sew_tolerance=0)
    sh = wq.Shell(raw.shape)
    assert (sh.n_faces, len(sh.free_edges), len(sh.components)) == (4, 16, 4)
    assert raw.sewing.tolerance == 0 and not raw.sewing.sewn
    model = read_model(LOOSE)
    sewn = wq.Shell(model.shape)
    assert model.sewing.sewn and model.sewing.free_edges_before == 16 and model.sewing.free_edges_after == 8
    assert abs(model.sewing.relative - 1e-4) < 1e-12
    assert (sewn.n_faces, sewn.n_edges, len(sewn.free_edges), len(sewn.components)) == (4, 12, 8, 1)
    assert np.allclose(_areas(raw.shape), _areas(model.shape), rtol=1e-6)  # the same faces, same order
    step = _areas(wq.read_step(fixture_path("shoe_upper")))
    assert np.allclose(np.sort(_areas(model.shape)), np.sort(step), rtol=1e-4)
    assert all(c.closed for c in sewn.chains()) and len(sewn.chains()) == 2
    # an already connected file is returned untouched (its edge indices stay the file's)
    up = read_model(fixture_path("shoe_upper"))
    assert not up.sewing.sewn and up.sewing.free_edges_before == 8


def test_sew_tolerance_is_checked():
    with pytest.raises(wq.ParameterError, match="sew tolerance"):
        read_model(LOOSE, sew_tolerance=-1)
    with pytest.raises(wq.ParameterError, match="sew tolerance"):
        read_model(LOOSE, sew_tolerance=float("nan"))


def test_inspect_reports_sewing_and_shells():
    r = _cli("inspect", LOOSE, "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["sewing"]["sewn"] and info["sewing"]["free_edges_after"] == 8
    assert len(info["shells"]) == 1 and len(info["shells"][0]["free_chains"]) == 2
    r = _cli("inspect", LOOSE, "--sew-tolerance", "0")
    assert r.returncode == 0 and "4 shells" in r.stdout and "not sewn" in r.stdout
    r = _cli("inspect", fixture_path("two_bodies"))
    assert r.returncode == 0 and "2 shells" in r.stdout and "closed" in r.stdout


def test_loose_iges_is_wrinkled_and_flattened(tmp_path):
    """Done-when: an IGES file of loose faces can be wrinkled and flattened."""
    shape = wq.read_shape(LOOSE)
    shell = wq.Shell(shape)
    top = max(shell.chains(), key=lambda c: shell.edge_info(c.edges[0]).midpoint[2])
    r = wq.parametric_wrinkle(shape, list(top.edges), 2.0, 10.0, 10)
    assert r.report["fit"]["max_deviation"] <= 0.01
    assert BRepCheck_Analyzer(r.shape.wrapped).IsValid()
    p = wq.flatten(r, cut="auto")
    assert p.report["length_error"]["mean"] < 0.05 and p.report["area"]["flat"] > 0
    out = tmp_path / "w.step"
    cp = _cli(
        "parametric",
        LOOSE,
        "-o",
        out,
        "--edges",
        ",".join(map(str, top.edges)),
        "--amplitude",
        2,
        "--extent",
        10,
        "--count",
        10,
    )
    assert cp.returncode == 0, cp.stderr
    assert out.exists()
    cp = _cli("flatten", LOOSE, "--cut", "auto", "-o", tmp_path / "p.dxf")
    assert cp.returncode == 0, cp.stderr


def test_goteborg_hull_external(tmp_path):
    """A half ship hull written by another OCCT's IGES writer (3 B-spline patches): its free
    boundary has corners (refused, naming the corner), a wrinkle along the deck line and the
    hull's flat pattern."""
    path = external("goteborg.iges")
    shell = wq.Shell(wq.read_shape(path))
    (loop,) = shell.chains()
    with pytest.raises(wq.GeometryError, match=r"turns by \d+\.\d deg at vertex"):
        wq.parametric_wrinkle(shell, list(loop.edges), 5.0, 100.0, 10)
    # the deck line of the middle patch (edge 6, 171 mm) into the hull
    r = wq.parametric_wrinkle(shell, [6], 2.0, 30.0, 3, patch_only=True)
    assert r.report["fit"]["max_deviation"] <= 0.01
    p = wq.flatten(wq.read_shape(path), cut=None)
    assert p.report["area"]["flat"] > 0


# ------------------------------------------------------------------------ several bodies


def test_two_body_file_keeps_its_second_body_untouched(tmp_path):
    """Done-when: a two-body STEP keeps its second body untouched: the cap is wrinkled, the box
    solid comes out as the very same solid (same TShapes), and the output is valid."""
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    shape = wq.read_step(fixture_path("two_bodies"))
    r = wq.parametric_wrinkle(shape, [1], 1.0, 8.0, 12)
    out = r.shape.wrapped
    assert BRepCheck_Analyzer(out).IsValid()
    assert r.report["boundary"]["edges"] == [1] and r.report["faces_kept_unchanged"] == 6
    exp = TopExp_Explorer(out, TopAbs_SOLID)
    solids = []
    while exp.More():
        solids.append(exp.Current())
        exp.Next()
    box_in = [f for f in wq.faces_of(shape)][1:]
    assert len(solids) == 1
    assert all(any(f.IsSame(g) for g in wq.faces_of(solids[0])) for f in box_in)
    assert r.report["fit"]["max_deviation"] <= 0.01
    # through the CLI and written to STEP: 2 bodies again
    cp = _cli(
        "parametric",
        fixture_path("two_bodies"),
        "-o",
        tmp_path / "w.step",
        "--edges",
        "1",
        "--amplitude",
        1,
        "--extent",
        8,
        "--count",
        12,
    )
    assert cp.returncode == 0, cp.stderr
    back = wq.Shell(wq.read_step(tmp_path / "w.step"))
    assert len(back.components) == 2


def test_two_bodies_keep_names_and_colours_in_a_batch(tmp_path):
    """The batch's metadata path on a two-body file: the untouched box keeps its face names and
    colours, and so do the cap's faces outside the wrinkle region."""
    from wrinkle_cq.apps.execute import run_job
    from wrinkle_cq.apps.jobs import Job
    from wrinkle_cq.io.formats import read_metadata
    from wrinkle_cq.io.metadata import FaceMeta, Metadata
    from wrinkle_cq.io.step import write_step_with_metadata

    shape = wq.read_step(fixture_path("two_bodies"))
    src = tmp_path / "named.step"
    write_step_with_metadata(
        shape,
        src,
        Metadata(
            "pair", "MM", [FaceMeta(f, f"face{i}", (0.2, 0.1 * i, 0.6)) for i, f in enumerate(wq.faces_of(shape))]
        ),
    )
    assert sum(1 for fm in read_metadata(src).faces if fm.name) == 7
    named = wq.Shell(wq.read_step(src))  # (the XCAF writer may order the bodies differently)
    rim = [e for e in named.free_edges if abs(named.edge_info(e).midpoint[2]) < 1.0]
    out = tmp_path / "out.step"
    res = run_job(Job("pair", src, "parametric", rim, out, {"amplitude": 1.0, "extent": 8.0, "count": 12}))
    assert res.status == "done", res.error
    back = read_metadata(out)
    assert back.name == "pair"
    kept = {fm.name: fm.color for fm in back.faces if fm.name}
    for i in range(1, 7):  # the box's six faces, with their colours
        assert kept[f"face{i}"] == pytest.approx((0.2, 0.1 * i, 0.6), abs=1e-3)


def test_edges_from_two_bodies_are_refused():
    shape = wq.read_step(fixture_path("two_bodies"))
    with pytest.raises(wq.ShapeError, match="not connected|different"):
        wq.parametric_wrinkle(shape, [1, 5], 1.0, 8.0, 12)


# -------------------------------------------------------------------------- lofted last


def test_lofted_periodic_last_gets_the_fig9_wrinkles(tmp_path):
    """Done-when: a lofted last whose surface arrives u-periodic from STEP gets the paper's Fig. 9
    wrinkles (n = 10, e = 10 mm, a = 2 mm along its opening): a valid output, fit <= 0.01 mm."""
    shape = wq.read_step(fixture_path("lofted_last")).wrapped
    fs = wq.Shell(shape).surface(0)
    assert fs.u_period and fs.evaluator.bspline.uperiod
    r = wq.parametric_wrinkle(shape, [2], 2.0, 10.0, 10)
    assert r.report["fit"]["max_deviation"] <= 0.01
    assert BRepCheck_Analyzer(r.shape.wrapped).IsValid()
    assert r.report["area"]["after"] > r.report["area"]["before"]
    wq.write_step(r.shape, tmp_path / "w.step")
    back = wq.Shell(wq.read_step(tmp_path / "w.step"))
    assert len(back.components) == 1 and len(back.free_edges) >= 2


@pytest.mark.slow
def test_fan_and_offset_across_the_periodic_seam_match_polyhedral_geodesics():
    """On the lofted last the top line crosses the periodic seam: the fan's end points lie at
    geodesic distance e from it by exact polyhedral distances on a fine mesh (pygeodesic, MMP),
    converging at O(h^2); the offset curve passes the seam (points on both sides of it)."""
    pgd = pytest.importorskip("pygeodesic.geodesic")
    from scipy.spatial import cKDTree
    from test_geodesic_truth import _mesh

    def _interpolate(V, F, values, points):  # on the triangle that holds the point best
        tree = cKDTree(V[F].mean(axis=1))
        out = np.empty(len(points))
        for k, p in enumerate(points):
            best = None
            for j in tree.query(p, 16)[1]:
                a, b, c = V[F[j]]
                lam = np.linalg.lstsq(np.column_stack([b - a, c - a]), p - a, rcond=None)[0]
                w = np.array([1 - lam.sum(), lam[0], lam[1]])
                if best is None or w.min() > best[0]:
                    best = (w.min(), np.clip(w, 0, None) / np.clip(w, 0, None).sum() @ values[F[j]])
            assert best[0] > -1e-3
            out[k] = best[1]
        return out

    shape = wq.read_step(fixture_path("lofted_last")).wrapped
    shell = wq.Shell(shape)
    e = 25.0
    fan = wq.geodesic_fan(shell, [2], e, count=40, tol=1e-10)
    uv = np.array([g.uv[0] for g in fan])
    assert uv[:, 0].min() < 0.1 and uv[:, 0].max() > 0.9  # starts on both sides of the seam
    ends = np.array([g.end for g in fan])
    errs, hs = [], []
    for deflection, angle in ((0.08, 0.08), (0.02, 0.04)):
        V, F, src = _mesh(shape, shell, deflection, angle, [2])
        dist, _ = pgd.PyGeodesicAlgorithmExact(V, F.astype(np.int32)).geodesicDistances(src.astype(np.int32), None)
        d = _interpolate(V, F, dist, ends)
        assert np.all(np.isfinite(d))
        errs.append(np.abs(d - e).max())
        hs.append(np.mean(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1)))
    assert errs[1] <= 0.06
    assert errs[1] <= 1.5 * errs[0] * (hs[1] / hs[0]) ** 2
    oc = wq.geodesic_offset_curve(shell, [2], e)
    assert oc.max_deviation <= 0.01
    u = np.array([shell.surface(0).project(p[None]).uv[0, 0] for p in oc.points[:: max(1, len(oc.points) // 50)]])
    assert u.min() < 0.1 and u.max() > 0.9


# ------------------------------------------------------------------------------ corners


@pytest.mark.quick
def test_chain_with_corners_is_refused_naming_the_corner():
    """The patchwork's outer loop has 90 deg corners: refused with the vertex, the two edges and
    the angle (the fold check said 'use <= 0 mm' before); never a limit of 0 mm."""
    shape = wq.read_step(fixture_path("patchwork"))
    for call in (
        lambda: wq.parametric_wrinkle(shape, [0, 6, 12, 11, 10, 1], 1.0, 5.0, 10),
        lambda: wq.geodesic_offset(shape, [0, 6, 12, 11, 10, 1], 5.0),
    ):
        with pytest.raises(wq.GeometryError) as exc:
            call()
        msg = str(exc.value)
        assert "turns by 8" in msg and "between edges" in msg and "vertex (" in msg and "<= 0 mm" not in msg


def test_corner_refused_from_the_cli(tmp_path):
    cp = _cli("offset", fixture_path("patchwork"), "--edges", "0,6", "--distance", "5", "-o", tmp_path / "o.step")
    assert cp.returncode == 2 and "Traceback" not in cp.stderr and "deg at vertex" in cp.stderr
    assert cp.stderr.count("\n") == 1


# ------------------------------------------------------------------------ vector options


def test_vector_options_take_negative_numbers_without_equals():
    a = _cli(
        "geodesic",
        fixture_path("sphere_cap"),
        "--start",
        "-50,0,0",
        "--direction",
        "-0,-1,1e-1",
        "--length",
        10,
        "--json",
    )
    assert a.returncode == 0, a.stderr
    b = _cli(
        "geodesic", fixture_path("sphere_cap"), "--start=-50,0,0", "--direction=-0,-1,1e-1", "--length", 10, "--json"
    )
    assert json.loads(a.stdout)["points"] == json.loads(b.stdout)["points"]
    bad = _cli("geodesic", fixture_path("sphere_cap"), "--start", "-50,0", "--direction", "0,1,0", "--length", 1)
    assert bad.returncode == 2 and "three" in bad.stderr


def test_readme_mentions_what_works():
    text = (ROOT / "README.md").read_text()
    assert "sew" in text.lower() and "periodic" in text.lower()


def test_flatten_takes_the_faces_of_one_body():
    shape = wq.read_step(fixture_path("two_bodies"))
    with pytest.raises(wq.ShapeError, match="2 bodies"):
        wq.flatten(shape)
    p = wq.flatten(shape, [0], cut="auto")  # the cap alone (a band: cut along its seam)
    assert abs(p.report["area"]["exact"] - 13603.5) < 1.0


def test_job_files_take_a_sew_tolerance(tmp_path):
    from wrinkle_cq.apps.jobs import JobFileError, load_jobs

    body = f'input = "{LOOSE}"\noperator = "flatten"\noutput = "p.dxf"\nsew_tolerance = {{}}\n'
    (tmp_path / "a.toml").write_text(body.format(0.05))
    (job,) = load_jobs(tmp_path / "a.toml")
    assert job.sew_tolerance == 0.05
    (tmp_path / "b.toml").write_text(body.format(-1))
    with pytest.raises(JobFileError, match="sew_tolerance"):
        load_jobs(tmp_path / "b.toml")


def test_periodic_edges_evaluate_in_every_period():
    """A periodic 3D edge curve (a loft's closed section) at parameters outside its period."""
    import periodic_shapes as ps
    from OCP.GeomAdaptor import GeomAdaptor_Curve
    from OCP.gp import gp_Pnt, gp_Vec

    from wrinkle_cq.geometry.curve_eval import CurveEvaluator

    c = ps.ring(10.0, 40.0, 20.0)
    assert c.IsPeriodic()
    ev = CurveEvaluator(GeomAdaptor_Curve(c))
    t = np.linspace(-2.5, 3.5, 61) * c.Period()
    D = ev.derivatives(t, 2)
    p, d1, d2 = gp_Pnt(), gp_Vec(), gp_Vec()
    for k, tk in enumerate(t):
        c.D2(float(tk), p, d1, d2)
        for i, ref in enumerate((p, d1, d2)):
            r = np.array([ref.X(), ref.Y(), ref.Z()])
            assert np.abs(D[i, k] - r).max() <= 1e-9 * max(1.0, np.abs(r).max())
