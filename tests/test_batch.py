"""Job files, batch runs and the bad-input corpus (tests/bad_inputs/)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import tomllib
from conftest import fixture_path
from exchange_compare import differences

from wrinkle_cq.apps.batch import run_batch
from wrinkle_cq.apps.execute import is_up_to_date, run_job
from wrinkle_cq.apps.jobs import Job, JobFileError, load_jobs

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "bad_inputs"
CASES = tomllib.loads((BAD / "cases.toml").read_text())["case"]
DEFAULT = {
    "parametric": {"amplitude": 1.0, "extent": 5.0, "count": 4},
    "flatten": {},
    "offset": {"distance": 5.0},
    "energy": {"extent": 10.0, "beta": 0.05, "threshold": 0.1},
}


def _case_job(c, out_dir, i):
    inp = c["input"]
    inp = ROOT / "fixtures" / "step" / inp[4:] if inp.startswith("FIX/") else BAD / inp
    op = c.get("operator", "parametric")
    curve = c.get("curve")
    if curve and "curve" in curve:
        curve = {"curve": str(BAD / curve["curve"])}
    return Job(
        c["name"],
        inp,
        op,
        [] if curve or op == "flatten" else c.get("edges", [1]),
        out_dir / f"case{i}{'.dxf' if op == 'flatten' else '.step'}",
        c.get("parameters", DEFAULT[op]),
        index=i,
        curve=curve,
    )


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "wrinkle_cq", *map(str, args)], capture_output=True, text=True, **kw)


def _write(path, text):
    path.write_text(text)
    return path


def test_the_corpus_is_reproducible_and_large_enough(tmp_path):
    """The committed files are what the script makes: STEP files as what they are (structure
    exactly, reals to 1e-9 of the file's size, no time stamp: tests/exchange_compare.py), the
    others byte for byte."""
    assert len(CASES) >= 30
    r = subprocess.run([sys.executable, str(BAD / "make_bad_inputs.py"), str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    made = sorted(p.name for p in tmp_path.iterdir())
    assert made == sorted(
        p.name for p in BAD.iterdir() if p.name not in ("make_bad_inputs.py", "cases.toml", "__pycache__")
    )
    for name in made:
        if (tmp_path / name).is_file():
            if name.endswith(".step"):
                assert differences(tmp_path / name, BAD / name) is None
            else:
                assert (tmp_path / name).read_bytes() == (BAD / name).read_bytes(), name


@pytest.mark.parametrize("i", range(len(CASES)), ids=[c["name"] for c in CASES])
def test_bad_input_gives_one_line_naming_the_cause(i, tmp_path):
    c = CASES[i]
    r = run_job(_case_job(c, tmp_path, i))
    assert r.status == "failed" and not r.error.startswith("internal error"), r.error
    assert c["expect"].lower() in r.error.lower() and "\n" not in r.error
    assert not any(tmp_path.iterdir())  # nothing written, no partial file


def test_a_batch_with_the_bad_inputs_finishes_the_good_jobs(tmp_path):
    jobs = [_case_job(c, tmp_path, i) for i, c in enumerate(CASES)]
    good = [
        Job(
            "good-cap",
            fixture_path("sphere_cap"),
            "parametric",
            [1],
            tmp_path / "good_cap.step",
            {"amplitude": 1.0, "extent": 5.0, "count": 4},
            index=len(jobs),
        ),
        Job(
            "good-offset",
            fixture_path("shoe_last"),
            "offset",
            [0, 1],
            tmp_path / "good_offset.step",
            {"distance": 10.0, "side": "left"},
            index=len(jobs) + 1,
        ),
    ]
    res = run_batch(jobs + good, workers=2, progress=False)
    assert [r.status for r in res[-2:]] == ["done", "done"]
    assert all(r.status == "failed" for r in res[:-2])
    assert (tmp_path / "good_cap.step").exists() and (tmp_path / "good_offset.step.wq.json").exists()
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize(
    "body,field",
    [
        ('operator = "bend"', "operator"),
        ('operator = "parametric"\nedges = []', "edges"),
        (
            'operator = "parametric"\nedges = [1]\nparameters = { amplitude = nan, extent = 5.0, count = 4 }',
            "parameters.amplitude",
        ),
        (
            'operator = "parametric"\nedges = [1]\nparameters = { amplitude = 1.0, extent = -5.0, count = 4 }',
            "parameters.extent",
        ),
        ('operator = "parametric"\nedges = [1]\nparameters = { amplitude = 1.0, count = 4 }', "parameters.extent"),
        (
            'operator = "parametric"\nedges = [1]\nparameters = { amplitude = 1.0, extent = 5.0, count = 4, wobble = 1 }',  # noqa: E501
            "parameters.wobble",
        ),
        (
            'operator = "energy"\nedges = [1]\nparameters = { extent = 5.0, beta = 0.1, threshold = 0.1, strips = 0 }',
            "parameters.strips",
        ),
        (
            'operator = "energy"\nedges = [1]\nparameters = { extent = 5.0, beta = 0.1, threshold = 0.1, '
            'amplitude_model = "exact" }',
            "parameters.amplitude_model",
        ),
        ('operator = "offset"\nedges = [1]\nparameters = { distance = 5.0 }\ncolour = "red"', "colour"),
    ],
)
def test_job_file_errors_name_file_job_and_field(tmp_path, body, field):
    jf = _write(
        tmp_path / "j.toml", f'name = "cap"\ninput = "{fixture_path("sphere_cap")}"\noutput = "o.step"\n{body}\n'
    )
    with pytest.raises(JobFileError) as ei:
        load_jobs(jf)
    msg = str(ei.value)
    assert str(jf) in msg and "'cap'" in msg and repr(field) in msg
    p = _cli("run", jf)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


@pytest.mark.quick
def test_job_file_structure_errors(tmp_path):
    cap = fixture_path("sphere_cap")
    with pytest.raises(JobFileError, match="not valid TOML"):
        load_jobs(_write(tmp_path / "a.toml", "[[job]\n"))
    with pytest.raises(JobFileError, match="no file matches"):
        load_jobs(_write(tmp_path / "b.toml", 'input = "nothing*.step"\noperator = "flatten"\noutput = "x.dxf"\n'))
    with pytest.raises(JobFileError, match="overwrite an input"):
        load_jobs(_write(tmp_path / "c.toml", f'input = "{cap}"\noperator = "flatten"\noutput = "{cap}"\n'))
    with pytest.raises(JobFileError, match="also the output"):
        load_jobs(
            _write(
                tmp_path / "d.toml",
                f'[[job]]\ninput = "{cap}"\noperator = "flatten"\noutput = "x.dxf"\n'
                f'[[job]]\ninput = "{cap}"\noperator = "flatten"\noutput = "x.dxf"\n',
            )
        )
    with pytest.raises(JobFileError, match="stem"):
        load_jobs(
            _write(
                tmp_path / "e.toml", f'input = "{ROOT}/fixtures/step/*.step"\noperator = "flatten"\noutput = "x.dxf"\n'
            )
        )
    jobs = load_jobs(
        _write(
            tmp_path / "f.toml",
            f'input = "{ROOT}/fixtures/step/s*.step"\noperator = "flatten"\noutput = "out/{{stem}}.dxf"\n',
        )
    )
    assert sorted(j.output.name for j in jobs) == ["shoe_last.dxf", "shoe_upper.dxf", "sphere_cap.dxf"]


def test_readme_example_job_file_runs_and_resumes(tmp_path):
    jobs = load_jobs(ROOT / "examples" / "jobs.toml")
    assert {j.operator for j in jobs} == {"parametric", "energy", "offset", "flatten"}
    for j in jobs:  # the same jobs, written here
        j.output = tmp_path / j.output.name
        j.report = None if j.report is None else tmp_path / j.report.name
    res = run_batch(jobs, workers=2, progress=False)
    assert [r.status for r in res] == ["done"] * 4, [r.error for r in res]
    assert all(r.timings["worker_startup"] >= 0 for r in res)  # measured (the benchmark compares it to a job)
    again = run_batch(jobs, workers=2, progress=False, skip_existing=True)
    assert [r.status for r in again] == ["skipped"] * 4
    jobs[0].parameters = {**jobs[0].parameters, "amplitude": 1.5}  # stale: redone
    assert not is_up_to_date(jobs[0])
    third = run_batch(jobs, workers=1, progress=False, skip_existing=True)
    assert [r.status for r in third] == ["done", "skipped", "skipped", "skipped"]


def _long_job(tmp_path, i, name="upper"):
    return Job(
        f"{name}{i}",
        fixture_path("shoe_upper"),
        "parametric",
        [3, 6, 9, 11],
        tmp_path / f"{name}{i}.step",
        {"amplitude": 2.0, "extent": 10.0, "count": 10},
        index=i,
    )


@pytest.mark.quick
def test_timeout_kills_a_job_and_the_batch_goes_on(tmp_path):
    jobs = [
        _long_job(tmp_path, 0),
        Job(
            "cap",
            fixture_path("sphere_cap"),
            "parametric",
            [1],
            tmp_path / "cap.step",
            {"amplitude": 1.0, "extent": 5.0, "count": 4},
            index=1,
        ),
    ]
    res = run_batch(jobs, workers=1, timeout=0.3, progress=False)
    assert res[0].status == "timeout" and "timeout" in res[0].error
    assert not (tmp_path / "upper0.step").exists() and not list(tmp_path.glob(".*.tmp"))
    assert res[1].status in ("done", "timeout")  # a replacement worker takes the next job


@pytest.mark.xdist_group("signals")  # (timed: one at a time in a parallel run)
def test_a_crashed_worker_fails_one_job_not_the_batch(tmp_path):
    """The worker of the first job is killed as a segfault inside OCCT would kill it, once it
    holds the job (told by ``on_start``: a kill while a worker starts loses no job and is
    another case, a worker replaced). That job is "crashed", the others done on a new worker."""
    jobs = [_long_job(tmp_path, i) for i in range(3)]
    killed = []

    def kill_the_first(job, pid):
        if not killed:
            os.kill(pid, signal.SIGKILL)
            killed.append(job.name)

    res = run_batch(jobs, workers=2, progress=False, on_start=kill_the_first)
    assert killed == ["upper0"]
    st = {r.name: r.status for r in res}
    assert st == {"upper0": "crashed", "upper1": "done", "upper2": "done"}, [(r.status, r.error) for r in res]
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.xdist_group("signals")  # (timed: one at a time in a parallel run)
def test_sigterm_leaves_no_partial_files_and_reports(tmp_path):
    lines = "\n".join(
        f'[[job]]\nname = "u{i}"\ninput = "{fixture_path("shoe_upper")}"\noperator = "parametric"\n'
        f'edges = [3, 6, 9, 11]\noutput = "o/u{i}.step"\n'
        'parameters = { amplitude = 2.0, extent = 10.0, count = 10 }\n'
        for i in range(6)
    )
    jf = _write(tmp_path / "jobs.toml", lines)
    p = subprocess.Popen(
        [sys.executable, "-m", "wrinkle_cq", "batch", str(jf), "--workers", "2", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.monotonic()  # signal while the batch is under way: once its first job has finished
    while not list((tmp_path / "o").glob("u*.step")) and time.monotonic() - t0 < 120 and p.poll() is None:
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 1 and "interrupted" in err
    rep = json.loads((tmp_path / "batch-report.json").read_text())
    assert len(rep) == 6 and any(r["status"] == "interrupted" for r in rep)
    assert not list((tmp_path / "o").glob(".*.tmp"))
    for r in rep:
        if r["status"] == "done":
            assert Path(r["output"]).exists()


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    from wrinkle_cq.apps.cluster import run_dask

    jobs = [
        Job(
            "cap",
            fixture_path("sphere_cap"),
            "parametric",
            [1],
            tmp_path / "cap.step",
            {"amplitude": 1.0, "extent": 5.0, "count": 4},
            index=0,
        ),
        Job(
            "bad",
            BAD / "empty.step",
            "parametric",
            [1],
            tmp_path / "bad.step",
            {"amplitude": 1.0, "extent": 5.0, "count": 4},
            index=1,
        ),
    ]
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        res = run_dask(jobs, cluster.scheduler_address, progress=False)
    assert [r.status for r in res] == ["done", "failed"] and (tmp_path / "cap.step").exists()


def test_names_colours_and_unit_survive(tmp_path):
    """An inch STEP file with a named shape and named, coloured faces: the wrinkled output keeps
    them on every face outside the region (pieces of cut faces included), and the patch takes
    the name and colour of the face it was cut from (io.metadata.face_owners)."""
    import wrinkle_cq as wq
    from wrinkle_cq.geometry.shell import surface_area as _area
    from wrinkle_cq.geometry.topology import faces_of
    from wrinkle_cq.io.formats import read_metadata
    from wrinkle_cq.io.metadata import FaceMeta, Metadata
    from wrinkle_cq.io.step import write_step_with_metadata

    up = wq.read_step(fixture_path("shoe_upper"))
    colours = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 0.0)]
    src = tmp_path / "styled.step"
    write_step_with_metadata(
        up,
        src,
        Metadata("Style42 upper", "INCH", [FaceMeta(f, f"quarter{i}", colours[i]) for i, f in enumerate(faces_of(up))]),
    )
    assert "INCH" in src.read_text()
    out = tmp_path / "w.step"
    r = run_job(Job("styled", src, "parametric", [3, 6, 9, 11], out, {"amplitude": 2.0, "extent": 10.0, "count": 10}))
    assert r.status == "done", r.error
    meta = read_metadata(out)
    assert meta.name == "Style42 upper" and meta.unit == "INCH" and "INCH" in out.read_text()
    direct = wq.parametric_wrinkle(up, [3, 6, 9, 11], 2.0, 10.0, 10)
    assert _area(wq.read_step(out)) == pytest.approx(_area(direct.shape), rel=1e-6)  # mm after the round trip
    # every face keeps its name and colour, and the patch takes those of the face it was cut from
    assert all(f.color is not None for f in meta.faces) and len(meta.faces) >= 4 + len(direct.patch.Faces())
    assert {f.color for f in meta.faces} == set(colours) and all(f.name.startswith("quarter") for f in meta.faces)
    names = {f.name: f.color for f in meta.faces}
    assert all(names[f"quarter{i}"] == c for i, c in enumerate(colours))


def test_jobs_cannot_overwrite_each_other(tmp_path):
    cap = fixture_path("sphere_cap")
    a = tmp_path / "a.step"
    a.write_bytes(cap.read_bytes())
    body = (
        f'[[job]]\nname = "one"\ninput = "{a}"\noperator = "flatten"\noutput = "p.dxf"\nreport = "p.dxf.json"\n'
        f'[[job]]\nname = "two"\ninput = "{cap}"\noperator = "offset"\nedges = [1]\noutput = "{a}"\n'
        'parameters = { distance = 5.0 }\n'
    )
    with pytest.raises(JobFileError, match="input of job 'one'"):
        load_jobs(_write(tmp_path / "j.toml", body))
    with pytest.raises(JobFileError, match="also written"):
        load_jobs(
            _write(tmp_path / "k.toml", f'input = "{cap}"\noperator = "flatten"\noutput = "p.dxf"\nreport = "p.dxf"\n')
        )
    with pytest.raises(JobFileError, match="bad template"):
        load_jobs(_write(tmp_path / "l.toml", f'input = "{cap}"\noperator = "flatten"\noutput = "{{stem.x}}.dxf"\n'))
    with pytest.raises(JobFileError, match="cut"):
        load_jobs(
            _write(
                tmp_path / "m.toml",
                f'input = "{cap}"\noperator = "flatten"\noutput = "x.dxf"\nparameters = {{ cut = [] }}\n',
            )
        )


def test_a_failed_rerun_never_leaves_a_certified_stale_output(tmp_path):
    out = tmp_path / "cap.step"
    good = Job("cap", fixture_path("sphere_cap"), "parametric", [1], out, {"amplitude": 1.0, "extent": 5.0, "count": 4})
    assert run_job(good).status == "done" and is_up_to_date(good)
    bad = Job("cap", fixture_path("sphere_cap"), "parametric", [1], out, {"amplitude": 1.0, "extent": 60.0, "count": 4})
    assert run_job(bad).status == "failed"
    assert not is_up_to_date(good)  # the sidecar went first: the old output is no longer vouched for
