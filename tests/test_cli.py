"""The wrinkle-cq command line: inspect and the error contract."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import external, fixture_path


def run(*args):
    return subprocess.run([sys.executable, "-m", "wrinkle_cq", *map(str, args)], capture_output=True, text=True)


@pytest.mark.quick
def test_inspect_json_schema():
    r = run("inspect", fixture_path("patchwork"), "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert set(info) >= {"faces", "edges"}
    for i, f in enumerate(info["faces"]):
        assert f["index"] == i and set(f) >= {"index", "type", "area", "trimmed", "uv_bounds"}
        assert f["type"] == "bspline" and f["area"] > 0 and len(f["uv_bounds"]) == 4
    for i, e in enumerate(info["edges"]):
        assert e["index"] == i and set(e) >= {"index", "length", "free", "faces", "start", "end", "midpoint"}
        assert len(e["start"]) == 3 and e["length"] >= 0
    assert any(e["free"] for e in info["edges"]) and any(not e["free"] for e in info["edges"])


def test_inspect_table_on_external_iges():
    r = run("inspect", external("impeller.igs"), "--sew-tolerance", "0")
    assert r.returncode == 0, r.stderr
    assert "277 faces" in r.stdout and "not sewn" in r.stdout
    assert r.stdout.count("\n") > 277
    r = run("inspect", external("goteborg.iges"))
    assert r.returncode == 0, r.stderr
    assert "3 faces" in r.stdout and "free boundary chains" in r.stdout


@pytest.mark.parametrize("make", ["missing", "empty", "text", "truncated"])
def test_bad_input_exit_2_one_line(tmp_path, make):
    path = tmp_path / "in.step"
    if make == "empty":
        path.write_bytes(b"")
    elif make == "text":
        path.write_text("just some words\n")
    elif make == "truncated":
        path.write_bytes(fixture_path("sphere_cap").read_bytes()[:1500])
    r = run("inspect", path)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stderr.startswith("wrinkle-cq: error:")
    assert r.stdout == ""


@pytest.mark.quick
def test_usage_error_exit_2():
    r = run("inspect")
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_demo_runs_the_quickstart_job(tmp_path):
    """`wrinkle-cq demo` (the README Quickstart's first command): the paper's Fig. 9 case on the
    bundled upper, written as STEP, report and preview."""
    import wrinkle_cq as wq

    out = tmp_path / "demo"
    r = run("demo", "--out", out)
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["boundary"]["edges"] == [3, 6, 9, 11]
    assert (rep["parameters"]["count"], rep["parameters"]["extent"], rep["parameters"]["amplitude"]) == (10, 10.0, 2.0)
    assert rep["fit"]["max_deviation"] <= rep["fit"]["tolerance"]
    assert (out / "preview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = wq.Shell(wq.read_step(out / "shoe_upper_wrinkled.step"))
    assert back.n_faces > 4 and not back.non_manifold_edges()
