"""A size run straight from Rhino (issue 22): graded lasts made by examples/size_run/make_lasts.py,
one job file for all of them (C and faces picked in words), every job done, three Rhino
objects out of three in; and the pieces: the offset's end-point refinement against the traced
truth, the fit's own refinement, selection by name and direction, inspect's names."""

from __future__ import annotations

import json
import shutil
import sys
from types import SimpleNamespace

import cli_fork
import numpy as np
import pytest
from conftest import ROOT, fixture_path

import wrinkle_cq as wq

sys.path.insert(0, str(ROOT / "examples" / "size_run"))
import make_lasts  # noqa: E402

RUN_SIZES = (36, 40)  # 36: a lady's last (narrow heel top: its cut once failed), 40: the bundled last graded


@pytest.fixture(scope="module")
def lasts(tmp_path_factory):
    folder = tmp_path_factory.mktemp("size_run")
    return {s: make_lasts.write_last(s, folder / f"last_{s}.3dm") for s in RUN_SIZES}


def _top_line(path):
    from wrinkle_cq.apps.selectors import ChainSelection
    from wrinkle_cq.io.formats import read_metadata

    shape = wq.read_model(path).shape
    return shape, ChainSelection(">Z", "Last Upper R").edges(shape, read_metadata(path))


def test_the_lasts_are_three_rhino_objects_on_their_layer(lasts):
    import rhino3dm

    for path in lasts.values():
        m = rhino3dm.File3dm.Read(str(path))
        assert [o.Attributes.Name for o in m.Objects] == list(make_lasts.NAMES)
        assert all(m.Layers[o.Attributes.LayerIndex].Name == make_lasts.LAYER for o in m.Objects)
        assert all(o.Attributes.ColorSource == rhino3dm.ObjectColorSource.ColorFromLayer for o in m.Objects)
        assert all(o.Geometry.IsValid for o in m.Objects)


def test_inspect_names_the_objects(lasts):
    out = cli_fork.run("inspect", lasts[36], "--json", text=True, check=True).stdout
    d = json.loads(out)
    assert [f["name"] for f in d["faces"]] == list(make_lasts.NAMES)
    assert {f["layer"] for f in d["faces"]} == {make_lasts.LAYER}
    assert [s["names"] for s in d["shells"]] == [[n] for n in make_lasts.NAMES]
    table = cli_fork.run("inspect", lasts[36], text=True, check=True).stdout
    assert "Last Upper R / 05 LD Last R" in table


def test_the_offset_of_the_top_line_lies_on_the_upper_where_the_cubic_alone_left_it(lasts):
    """The lady's last: behind the heel the 10 mm offset of the top line turns sharply. Without
    refinement (accuracy = inf) the cubic through the traced end points leaves the surface by
    more than the splitter's fuzzy value (1e-3 mm: the cut missed the seam); refined, it stays
    within OFFSET_ACCURACY."""
    from wrinkle_cq.wrinkle.offset import OFFSET_ACCURACY, geodesic_offset_curve

    shape, top = _top_line(lasts[36])
    coarse = geodesic_offset_curve(shape, top, 10.0, accuracy=np.inf)
    fine = geodesic_offset_curve(shape, top, 10.0)
    assert coarse.max_deviation > 1e-3
    assert fine.max_deviation <= OFFSET_ACCURACY
    assert fine.length == pytest.approx(coarse.length, rel=1e-3)


@pytest.mark.quick
def test_refine_ends_meets_the_accuracy_against_the_traced_truth():
    """Pure function, exact truth: end points on a closed curve with a near-corner (a rounded
    square, corner radius 0.5 mm); after refinement the cubic through every four neighbours
    predicts each traced midpoint within the accuracy, and intervals were only added."""
    from wrinkle_cq.wrinkle.offset import _cubic_midpoints, refine_ends

    L = 2 * np.pi

    def curve(s):
        th = np.asarray(s) * 2 * np.pi / L
        c, sn = np.cos(th), np.sin(th)
        r = 1.0 / (np.abs(c) ** 8 + np.abs(sn) ** 8) ** (1 / 8)  # a squircle: sharp turns at 45 deg
        return np.stack([20 * r * c, 20 * r * sn, np.zeros_like(c)], axis=-1)

    def trace(s):
        return [SimpleNamespace(end=p, stop="length") for p in curve(np.atleast_1d(s))]

    s0 = np.linspace(0, L, 48, endpoint=False)
    x, pred = _cubic_midpoints(s0, curve(s0), L, True)
    assert np.linalg.norm(curve(np.mod(x, L)) - pred, axis=1).max() > 1e-2  # the start misses
    s, geos = refine_ends(s0, trace(s0), trace, L, True, accuracy=1e-4)
    assert set(np.round(s0, 12)) <= set(np.round(s, 12)) and np.all(np.diff(s) > 0)
    x, pred = _cubic_midpoints(s, np.array([g.end for g in geos]), L, True)
    assert np.linalg.norm(curve(np.mod(x, L)) - pred, axis=1).max() <= 1e-4


@pytest.mark.quick
def test_a_missed_fit_refines_itself_and_the_report_says_how(fixture_shapes):
    from wrinkle_cq.wrinkle.operators import REFINEMENTS, parametric_wrinkle

    sh = fixture_shapes["sphere_cap"]
    r = parametric_wrinkle(sh, [1], 2.0, 10.0, 10, samples_per_wave=4, tolerance=0.003, patch_only=True).report
    tried = r["parameters"]["samples_tried"]
    assert len(tried) > 1 and r["parameters"]["samples"] == tried[-1]
    assert r["fit"]["max_deviation"] <= 0.003
    assert any("refined to" in w for w in r["warnings"])
    N0, M0 = tried[0]
    with pytest.raises(wq.GeometryError, match="refined up to") as exc:
        parametric_wrinkle(sh, [1], 2.0, 10.0, 10, samples_per_wave=4, tolerance=1e-4, patch_only=True)
    fc, fm = REFINEMENTS[-1]
    assert f"{N0 * fc} along C and {(M0 - 1) * fm + 1} along the geodesics" in str(exc.value)


def test_c_and_faces_in_words(lasts):
    from wrinkle_cq.apps.selectors import ChainSelection, faces_named, free_chain, resolve_words
    from wrinkle_cq.geometry.shell import Shell
    from wrinkle_cq.io.formats import read_metadata

    path = lasts[40]
    shape, top = _top_line(path)
    shell, meta = Shell(shape), read_metadata(path)
    upper = faces_named(shell, meta, "Last Upper R")
    assert faces_named(shell, meta, "  last upper r ") == upper and len(upper) == 1
    feather = ChainSelection("<Z", "Last Upper R").edges(shape, meta)
    assert set(top) | set(feather) <= {e for e in range(shell.n_edges) if upper[0] in shell.edge_faces[e]}
    z = lambda edges: np.mean([shell.edge_info(e).midpoint[2] for e in edges])  # noqa: E731
    assert z(top) > z(feather) + 50
    # the point it passes nearest picks the same chain
    p = tuple(shell.edge_info(top[0]).midpoint + np.array([0.0, 0.0, 2.0]))
    assert ChainSelection(p, "Last Upper R").edges(shape, meta) == top
    assert resolve_words(shape, path, None, None, ["Last Top R", 0])[1] == faces_named(shell, meta, "Last Top R") + [0]
    with pytest.raises(wq.ParameterError, match="no face or body is named 'Upper'.*'Last Upper R'"):
        faces_named(shell, meta, "Upper")
    with pytest.raises(wq.ShapeError, match="no free boundary of their own"):  # a closed solid's face
        free_chain(Shell(wq.read_step(fixture_path("shoe_last")).wrapped), ">Z", [0])


def test_cli_words_and_one_line_refusals(lasts, tmp_path):
    def run(*a):
        return cli_fork.run(*a, text=True)  # python -m wrinkle_cq ARGS, forked warm

    r = run(
        "offset",
        lasts[36],
        "-o",
        tmp_path / "o.step",
        "--free-chain",
        "<Z",
        "--body",
        "Last Upper R",
        "--distance",
        "16",
    )
    assert r.returncode == 0, r.stderr
    r = run(
        "parametric",
        lasts[36],
        "-o",
        tmp_path / "w.3dm",
        "--free-chain",
        ">Z",
        "--body",
        "Upper",
        "--amplitude",
        2,
        "--extent",
        10,
        "--count",
        10,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no face or body is named 'Upper'" in r.stderr
    r = run(
        "parametric",
        lasts[36],
        "-o",
        tmp_path / "w.3dm",
        "--edges",
        1,
        "--body",
        "Last Upper R",
        "--amplitude",
        2,
        "--extent",
        10,
        "--count",
        10,
    )
    assert r.returncode == 2 and "--free-chain" in r.stderr
    assert not (tmp_path / "w.3dm").exists()


@pytest.mark.slow
def test_one_job_file_for_the_whole_run(lasts, tmp_path):
    """examples/size_run/jobs.toml as it is, over the graded lasts (the lady's among them):
    every job done with default sampling, every output valid, three named objects out of three
    in, the patch joined into "Last Upper R"; a job whose body is not in a file fails for that
    file only."""
    import rhino3dm
    from OCP.BRepCheck import BRepCheck_Analyzer

    from wrinkle_cq.apps.batch import run_batch
    from wrinkle_cq.apps.jobs import load_jobs

    for p in lasts.values():
        shutil.copy(p, tmp_path / p.name)
    text = (ROOT / "examples" / "size_run" / "jobs.toml").read_text()
    (tmp_path / "jobs.toml").write_text(text)
    results = run_batch(load_jobs(tmp_path / "jobs.toml"), workers=1)
    assert len(results) == 4 * len(RUN_SIZES)
    assert all(r.status == "done" for r in results), [(r.name, r.error) for r in results if r.status != "done"]
    for size in RUN_SIZES:
        for kind in ("top_wrinkled", "feather_energy"):
            out = tmp_path / "out" / f"last_{size}_{kind}.3dm"
            m = rhino3dm.File3dm.Read(str(out))
            assert [o.Attributes.Name for o in m.Objects] == list(make_lasts.NAMES)
            assert all(o.Geometry.IsValid for o in m.Objects)
            assert all(m.Layers[o.Attributes.LayerIndex].Name == make_lasts.LAYER for o in m.Objects)
            assert all(o.Attributes.ColorSource == rhino3dm.ObjectColorSource.ColorFromLayer for o in m.Objects)
            assert len(m.Objects[1].Geometry.Faces) > 1  # the patch is in the upper's polysurface
            assert BRepCheck_Analyzer(wq.read_model(out).shape).IsValid()
            rep = json.loads((tmp_path / "out" / f"last_{size}_{kind}.json").read_text())
            assert rep["fit"]["max_deviation"] <= rep["fit"]["tolerance"]
        assert (tmp_path / "out" / f"last_{size}_pattern.dxf").stat().st_size > 0
    # a body that one file lacks: that file's job fails, in one line, the other's is done
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(lasts[40], other / "last_40.3dm")
    shutil.copy(fixture_path("sphere_cap"), other / "cap.step")
    (other / "jobs.toml").write_text(
        '[[job]]\ninput = "*.*"\noperator = "offset"\nfree_chain = ">Z"\n'
        'body = "Last Upper R"\noutput = "out/{stem}.step"\nparameters = { distance = 5.0 }\n'
    )
    res = {r.name: r for r in run_batch(load_jobs(other / "jobs.toml"), workers=1)}
    assert res["last_40"].status == "done"
    assert res["cap"].status == "failed" and "no face or body is named 'Last Upper R'" in res["cap"].error


def test_the_patch_joins_its_object_with_its_user_text_and_id(lasts, tmp_path):
    """A wrinkled last back in Rhino: the patch is in the polysurface of the object it was cut
    from, which keeps its user text and its id; the other objects keep theirs too."""
    import rhino3dm

    src = tmp_path / "last.3dm"
    m = rhino3dm.File3dm.Read(str(lasts[40]))
    m.Objects[1].Attributes.SetUserString("style", "loafer 42")
    ids = [str(o.Attributes.Id) for o in m.Objects]
    assert m.Write(str(src), 7)
    out = tmp_path / "w.3dm"
    r = cli_fork.run(
        "parametric",
        src,
        "-o",
        out,
        "--free-chain",
        ">Z",
        "--body",
        "Last Upper R",
        "--amplitude",
        "2",
        "--extent",
        "10",
        "--count",
        "10",
        text=True,
    )
    assert r.returncode == 0, r.stderr
    w = rhino3dm.File3dm.Read(str(out))
    assert [o.Attributes.Name for o in w.Objects] == list(make_lasts.NAMES)
    assert [str(o.Attributes.Id) for o in w.Objects] == ids
    assert w.Objects[1].Attributes.GetUserString("style") == "loafer 42"
    assert len(w.Objects[1].Geometry.Faces) == 2 and w.Objects[1].Geometry.IsValid
