"""Nothing a user has is ever lost (issue 13): one notion of file identity, only regular files
replaced, every writer atomic and checked (full disks on a small tmpfs), names the OS gives,
every parameter validated before work, signals that cannot abort the clean-up, honest resume.
One test per row of the issue's table."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import cli_fork
import pytest
from conftest import fixture_path

CAP = fixture_path("sphere_cap")
WRINKLE = ["--edges", "1", "--amplitude", "1", "--extent", "5", "--count", "4"]


def _cli(*args, cwd=None, timeout=300):
    """``python -m wrinkle_cq ARGS`` (a fork of a warm process: tests/cli_fork.py; the signal, start-up,
    encoding and ulimit tests below start fresh interpreters)."""
    return cli_fork.run(*args, cwd=cwd, timeout=timeout)


def _one_line_exit2(r):
    err = r.stderr.decode("utf-8", "replace")
    assert r.returncode == 2, (r.returncode, err)
    assert err.count("\n") == 1 and "Traceback" not in err and "internal error" not in err, err
    return err


def _tmp_files(folder):
    return [p for p in Path(folder).rglob(".*.tmp")]


def _copy(tmp_path, name="in.step"):
    p = tmp_path / name
    shutil.copy(CAP, p)
    return p


# ------------------------------------------------------------------ one notion of identity


@pytest.mark.parametrize("spell", ["same", "dot", "dotdot", "absolute", "symlink", "hardlink"])
@pytest.mark.parametrize("flag", ["--report", "--preview"])
def test_a_second_output_naming_the_first_is_refused_however_spelt(tmp_path, spell, flag):
    w = tmp_path / "w"
    w.mkdir()
    out = w / "o.step"
    if spell in ("symlink", "hardlink"):
        out.write_bytes(b"previous content")  # (a link needs its target)
        link = w / "link.step"
        (os.symlink if spell == "symlink" else os.link)(out, link)
        other = link
    else:
        other = {"same": "w/o.step", "dot": "./w/o.step", "dotdot": "w/../w/o.step", "absolute": out}[spell]
    before = out.read_bytes() if out.exists() else None
    r = _cli("parametric", CAP, "-o", "w/o.step", *WRINKLE, flag, other, cwd=tmp_path)
    err = _one_line_exit2(r)
    assert "same file" in err
    assert (out.read_bytes() if out.exists() else None) == before and not _tmp_files(tmp_path)


@pytest.mark.quick
def test_outputs_may_not_be_the_input_in_any_spelling(tmp_path):
    inp = _copy(tmp_path)
    data = inp.read_bytes()
    os.link(inp, tmp_path / "hard.step")
    for out in ("in.step", "./in.step", "hard.step", str(inp)):
        _one_line_exit2(_cli("parametric", "in.step", "-o", out, *WRINKLE, cwd=tmp_path))
        r = _cli("parametric", "in.step", "-o", "ok.step", *WRINKLE, "--report", out, cwd=tmp_path)
        assert "overwrite the input" in _one_line_exit2(r)
        assert not (tmp_path / "ok.step").exists()  # refused before any work
    err = _one_line_exit2(
        _cli(
            "geodesic",
            "in.step",
            "--start",
            "50,0,0",
            "--direction",
            "0,1,0",
            "--length",
            "5",
            "-o",
            "in.step",
            cwd=tmp_path,
        )
    )
    assert "--force" in err  # geodesic has --force now
    assert inp.read_bytes() == data


def _batch_file(tmp_path, report_field=None):
    inp = _copy(tmp_path)
    body = (
        f'[[job]]\nname = "a"\ninput = "{inp}"\noperator = "parametric"\nedges = [1]\noutput = "out/a.step"\n'
        + (f'report = "{report_field}"\n' if report_field else "")
        + 'parameters = { amplitude = 1.0, extent = 5.0, count = 4 }\n'
    )
    jf = tmp_path / "jobs.toml"
    jf.write_text(body)
    return jf, inp


@pytest.mark.parametrize("which", ["input", "jobfile", "output"])
def test_batch_report_may_not_be_a_file_of_the_batch(tmp_path, which):
    jf, inp = _batch_file(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "a.step").write_bytes(b"old output")
    target = {"input": inp, "jobfile": jf, "output": tmp_path / "out" / "a.step"}[which]
    before = target.read_bytes()
    _one_line_exit2(_cli("batch", jf, "--report", target, "--quiet", "--workers", "1"))
    assert target.read_bytes() == before


def test_a_job_report_named_like_the_batch_report_is_refused(tmp_path):
    jf, _ = _batch_file(tmp_path, report_field="batch-report.json")
    err = _one_line_exit2(_cli("batch", jf, "--quiet", "--workers", "1"))
    assert "batch report" in err and not (tmp_path / "out" / "a.step").exists()


def test_batch_report_in_a_missing_folder_is_refused_before_any_job(tmp_path):
    jf, _ = _batch_file(tmp_path)
    err = _one_line_exit2(_cli("batch", jf, "--report", tmp_path / "nodir" / "r.json", "--quiet"))
    assert "does not exist" in err and not (tmp_path / "out" / "a.step").exists()


@pytest.mark.parametrize("flag", ["--report", "--preview"])
def test_report_or_preview_in_a_missing_folder_refused_before_the_run(tmp_path, flag):
    r = _cli("parametric", CAP, "-o", tmp_path / "o.step", *WRINKLE, flag, tmp_path / "nodir" / "x")
    assert "does not exist" in _one_line_exit2(r)
    assert not (tmp_path / "o.step").exists()


# --------------------------------------------------------------- only regular files replaced


def test_special_files_are_never_replaced(tmp_path):
    fifo = tmp_path / "fifo.step"
    os.mkfifo(fifo)
    sock_path = tmp_path / "sock.step"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(sock_path))
    targets = [fifo, sock_path, tmp_path]  # a FIFO, a socket, a folder
    with contextlib.suppress(PermissionError, OSError):
        dev = tmp_path / "null.step"
        os.mknod(dev, 0o666 | 0o020000, os.makedev(1, 3))  # a character device (as root: /dev/null's twin)
        targets.append(dev)
    try:
        for t in targets:
            kind = os.stat(t).st_mode
            err = _one_line_exit2(_cli("parametric", CAP, "-o", t, *WRINKLE))
            assert "only regular files" in err or "folder" in err
            assert os.stat(t).st_mode == kind
        # a FIFO as input: refused, not read (reading would block)
        assert "not a regular file" in _one_line_exit2(_cli("inspect", fifo))
    finally:
        s.close()


# ------------------------------------------------------- names as the OS gives them


def test_file_names_that_are_not_utf8(tmp_path):
    d = os.fsencode(str(tmp_path))
    src = d + b"/caf\xe9-in.step"
    out = d + b"/r\xe9sultat.step"
    rep = d + b"/r\xe9port.json"
    shutil.copyfile(CAP, os.fsdecode(src))
    r = subprocess.run(
        [sys.executable, "-m", "wrinkle_cq", "parametric", src, "-o", out, *WRINKLE, "--report", rep],
        capture_output=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr.decode("utf-8", "replace")
    assert os.path.getsize(out) > 1000 and json.loads(open(rep, "rb").read())["fit"]["max_deviation"] <= 0.01
    r = subprocess.run([sys.executable, "-m", "wrinkle_cq", "inspect", src], capture_output=True, timeout=300)
    assert r.returncode == 0 and b"1 faces" in r.stdout
    assert not _tmp_files(tmp_path)


# -------------------------------------------------- every parameter validated, with its range


@pytest.mark.parametrize(
    "args, say",
    [
        (
            ["energy", CAP, "-o", "X", "--edges", "1", "--extent", "5", "--beta", "1e300", "--threshold", "0.1"],
            "<= 100",
        ),
        (
            ["parametric", CAP, "-o", "X", "--edges", "1", "--amplitude", "1e300", "--extent", "5", "--count", "4"],
            "<= 10000",
        ),
        (
            ["parametric", CAP, "-o", "X", "--edges", "1", "--amplitude", "1", "--extent", "inf", "--count", "4"],
            "extent",
        ),
        (["flatten", CAP, "-o", "X", "--cut", "abc"], "indices"),
        (["flatten", CAP, "-o", "X", "--deflection", "-1"], "deflection"),
        (["geodesic", CAP, "--start", "50,0,0", "--direction", "0,1,0", "--length", "1e9"], "<= 1e+06"),
        (["batch", "J", "--workers", "0"], "workers"),
        (["inspect", CAP, "--sew-tolerance", "-1"], "sew_tolerance"),
        # issue 24 rows 7, 8, 17: numbers checked against the model's size
        (["geodesic", CAP, "--start", "1e300,0,0", "--direction", "0,1,0", "--length", "5"], "not on the shell"),
        (["geodesic", CAP, "--start", "50,0,0", "--direction", "0,0,0", "--length", "5"], "zero vector"),
        (["geodesic", CAP, "--start", "50,0,0", "--direction", "0,1,0", "--length", "0"], "zero length"),
        (["flatten", CAP, "-o", "X", "--deflection", "1e-300"], "times the size"),
        (
            [
                "parametric",
                CAP,
                "-o",
                "X",
                "--section",
                "0,0,1e300;0,0,1",
                "--amplitude",
                "1",
                "--extent",
                "5",
                "--count",
                "4",
            ],
            "from the model",
        ),
        (
            [
                "parametric",
                CAP,
                "-o",
                "X",
                "--through",
                "1e300,0,0;0,1e300,0",
                "--amplitude",
                "1",
                "--extent",
                "5",
                "--count",
                "4",
            ],
            "from the model",
        ),
    ],
)
def test_numbers_out_of_range_are_refused_with_the_range(tmp_path, args, say):
    out = tmp_path / ("x.dxf" if args[0] == "flatten" else "x.step")
    args = [out if a == "X" else tmp_path / "j.toml" if a == "J" else a for a in args]
    err = _one_line_exit2(_cli(*args))
    assert say in err, err


@pytest.mark.parametrize(
    "template, say",
    [
        ("{stem.__class__.__base__.__subclasses__}", "no attribute"),
        ("{stem.__len__}", "no attribute"),
        ("{stem!r}", "no conversions"),
        ("{stem[0]}", "no attribute"),
        ("{0}", "no attribute"),
        ("{}", "no attribute"),
        ("{index:{stem}}", "holds a field"),
        ("{home}", "unknown field"),
    ],
)
def test_templates_reach_no_python_object(tmp_path, template, say):
    """Issue 24 row 12: only {stem}, {name}, {operator}, {index}, with format specs."""
    from wrinkle_cq.apps.jobs import JobFileError, load_jobs

    (tmp_path / "j.toml").write_text(
        f'input = "{CAP}"\noperator = "parametric"\nedges = [1]\n'
        f'output = "out/{template}.step"\n'
        'parameters = { amplitude = 1.0, extent = 5.0, count = 4 }\n'
    )
    with pytest.raises(JobFileError, match=say):
        load_jobs(tmp_path / "j.toml")


def test_templates_with_format_specs_still_work(tmp_path):
    from wrinkle_cq.apps.jobs import load_jobs

    (tmp_path / "j.toml").write_text(
        f'input = "{CAP}"\noperator = "parametric"\nedges = [1]\nname = "cap"\n'
        'output = "out/{stem:.6}-{name:>5}-{operator}-{index:03d}.step"\n'
        'parameters = { amplitude = 1.0, extent = 5.0, count = 4 }\n'
    )
    assert load_jobs(tmp_path / "j.toml")[0].output == tmp_path / "out" / "sphere-  cap-parametric-000.step"


def test_huge_and_tiny_vectors_are_normalised_not_overflowed(tmp_path):
    """A direction or a section normal of length 1e300 or 1e-300 is the same direction as of
    length 1 (issue 24 row 8): same geodesic, same section."""
    from wrinkle_cq.geometry.curves import Section

    for n in ((0, 0, 1e300), (0, 0, 1e-300), (0, 0, 1)):
        assert Section((0, 0, 20), n).normal == (0.0, 0.0, 1.0)
    assert Section((0, 0, 20), (1e300, 1e300, 0)).normal == pytest.approx((2**-0.5, 2**-0.5, 0.0), abs=1e-15)
    runs = [
        _cli("geodesic", CAP, "--start", "50,0,0", "--direction", d, "--length", "5", "--json")
        for d in ["0,1,0", "0,1e300,0", "0,1e-300,0"]
    ]
    assert [r.returncode for r in runs] == [0, 0, 0], [r.stderr for r in runs]
    pts = [json.loads(r.stdout)["points"] for r in runs]
    assert pts[1] == pts[0] and pts[2] == pts[0]


def test_job_file_templates_and_numbers_are_bounded(tmp_path):
    from wrinkle_cq.apps.jobs import JobFileError, load_jobs

    for body, say in (
        ('output = "{index:>300000000}.step"', "too wide"),
        ('output = "' + "x" * 300 + '.step"', "bytes long"),
        ('output = "o.step"\nparameters = { amplitude = 1e300, extent = 5.0, count = 4 }', "<= 10000"),
    ):
        if "parameters" not in body:
            body += "\nparameters = { amplitude = 1.0, extent = 5.0, count = 4 }"
        (tmp_path / "j.toml").write_text(f'input = "{CAP}"\noperator = "parametric"\nedges = [1]\n{body}\n')
        with pytest.raises(JobFileError, match=say):
            load_jobs(tmp_path / "j.toml")


def test_a_job_curve_that_is_a_folder_or_a_fifo_gets_the_command_lines_message(tmp_path):
    """Issue 24 row 18: what the command line says of such a curve file, a job file says too."""
    from wrinkle_cq.apps.jobs import JobFileError, load_jobs

    (tmp_path / "somefolder").mkdir()
    os.mkfifo(tmp_path / "fifo.step")
    (tmp_path / "empty.step").write_bytes(b"")
    for name, say in (
        ("somefolder", "is a folder"),
        ("fifo.step", "not a regular file"),
        ("empty.step", "empty"),
        ("missing.step", "no such file"),
    ):
        (tmp_path / "j.toml").write_text(
            f'input = "{CAP}"\noperator = "parametric"\ncurve = "{name}"\n'
            'output = "o.step"\nparameters = { amplitude = 1.0, extent = 5.0, count = 4 }\n'
        )
        with pytest.raises(JobFileError, match=say):
            load_jobs(tmp_path / "j.toml")
        r = _cli(
            "parametric",
            CAP,
            "-o",
            tmp_path / "o.step",
            "--curve",
            tmp_path / name,
            "--amplitude",
            "1",
            "--extent",
            "5",
            "--count",
            "4",
        )
        assert say in _one_line_exit2(r)


# -------------------------------------------------------------------- full disks (tmpfs)


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs (skipped where mounting is not allowed), filled but for ``room(n)`` bytes."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.decode().strip() or 'not permitted'})")

    def room(n: int):
        filler = mnt / "filler"
        filler.unlink(missing_ok=True)
        st = os.statvfs(mnt)
        free = st.f_bavail * st.f_frsize
        with open(filler, "wb") as fh:
            fh.write(b"\0" * max(0, free - n))

    try:
        yield mnt, room
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.mark.parametrize("what", ["preview", "report", "step"])
def test_a_full_disk_is_a_one_line_error_and_leaves_nothing(tmp_path, small_disk, what):
    mnt, room = small_disk
    room(8 * 1024)  # too small for any of them
    out = tmp_path / "o.step" if what != "step" else mnt / "o.step"
    extra = {"preview": ["--preview", mnt / "p.png"], "report": ["--report", mnt / "r.json"], "step": []}[what]
    err = _one_line_exit2(_cli("parametric", CAP, "-o", out, *WRINKLE, *extra))
    assert "no space left" in err or "cannot write" in err
    names = sorted(p.name for p in mnt.iterdir())
    assert names == ["filler"], names  # no truncated file, no temporary file


@pytest.mark.parametrize("what", ["dxf", "svg", "png", "report"])
def test_flatten_outputs_on_a_full_disk(tmp_path, small_disk, what):
    mnt, room = small_disk
    room(0)
    args = {
        "dxf": ["-o", mnt / "p.dxf"],
        "svg": ["-o", tmp_path / "p.dxf", "--svg", mnt / "p.svg"],
        "png": ["-o", tmp_path / "p.dxf", "--png", mnt / "p.png"],
        "report": ["-o", tmp_path / "p.dxf", "--report", mnt / "r.json"],
    }[what]
    _one_line_exit2(_cli("flatten", CAP, "--cut", "auto", *args))
    assert sorted(p.name for p in mnt.iterdir()) == ["filler"]


def test_a_full_disk_after_the_step_was_written_says_what_was_written(tmp_path, small_disk):
    """Issue 24 row 19: the STEP on one disk, the report on a full one: the STEP stays, and the
    message says it was written (not "nothing was written")."""
    mnt, room = small_disk
    room(0)
    err = _one_line_exit2(_cli("parametric", CAP, "-o", tmp_path / "o.step", *WRINKLE, "--report", mnt / "r.json"))
    assert "that file was not written" in err and err.rstrip().endswith("o.step was") and "nothing" not in err, err
    assert (tmp_path / "o.step").stat().st_size > 0
    jf, _ = _batch_file(tmp_path)
    r = _cli("batch", jf, "--report", mnt / "batch.json", "--quiet", "--workers", "1")
    err = _one_line_exit2(r)
    assert "that file was not written, the outputs of the 1 job(s) done (listed above) were" in err, err


def test_energy_plot_and_batch_report_on_a_full_disk(tmp_path, small_disk):
    mnt, room = small_disk
    room(0)
    _one_line_exit2(
        _cli(
            "energy",
            fixture_path("ellipsoid_mold"),
            "-o",
            tmp_path / "e.step",
            "--edges",
            "2,5,8,11",
            "--extent",
            "10",
            "--strips",
            "6",
            "--beta",
            "0.05",
            "--threshold",
            "0.1",
            "--plot",
            mnt / "k.png",
        )
    )
    jf, _ = _batch_file(tmp_path)
    r = _cli("batch", jf, "--report", mnt / "batch.json", "--quiet", "--workers", "1")
    _one_line_exit2(r)
    assert sorted(p.name for p in mnt.iterdir()) == ["filler"]


# ---------------------------------------------------------------------------- signals

# the tests that signal a running command and time its answer run one after another in one worker
# of a parallel run (pytest-xdist's --dist loadgroup): two of them at once load the machine twice
SIGNALS = pytest.mark.xdist_group("signals")


def _batch_of(tmp_path, n=6, small=False):
    """A job file of ``n`` jobs on the shoe upper (seconds each), or on the sphere cap (``small``)."""
    inp, edges, par = (
        (CAP, "[1]", "amplitude = 1.0, extent = 5.0, count = 4")
        if small
        else (fixture_path("shoe_upper"), "[3, 6, 9, 11]", "amplitude = 2.0, extent = 10.0, count = 10")
    )
    lines = "\n".join(
        f'[[job]]\nname = "u{i}"\ninput = "{inp}"\noperator = "parametric"\n'
        f'edges = {edges}\noutput = "o/u{i}.step"\n'
        f'parameters = {{ {par} }}\n'
        for i in range(n)
    )
    jf = tmp_path / "jobs.toml"
    jf.write_text(lines)
    return jf


@SIGNALS
@pytest.mark.parametrize("burst", ["two-sigterms", "sigints-10ms"])
def test_repeated_signals_cannot_abort_the_clean_stop(tmp_path, burst):
    jf = _batch_of(tmp_path, n=12)
    p = subprocess.Popen(
        [sys.executable, "-m", "wrinkle_cq", "batch", str(jf), "--workers", "2", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.monotonic()  # signal while the batch is under way: once its first job has finished
    while not list((tmp_path / "o").glob("u*.step")) and time.monotonic() - t0 < 120 and p.poll() is None:
        time.sleep(0.05)
    if burst == "two-sigterms":
        p.send_signal(signal.SIGTERM)
        p.send_signal(signal.SIGTERM)
    else:
        for _ in range(5):
            p.send_signal(signal.SIGINT)
            time.sleep(0.01)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 1, (p.returncode, err)
    assert "interrupted" in err and "job" in out  # the summary table
    rep = json.loads((tmp_path / "batch-report.json").read_text())
    assert len(rep) == 12 and any(r["status"] == "interrupted" for r in rep)
    assert not _tmp_files(tmp_path)


@SIGNALS
def test_ctrl_c_while_starting_is_one_line(tmp_path):
    """Ctrl-C at any moment of a short command: one line and exit 130, or the command had
    finished (exit 0; a Ctrl-C during the interpreter's shutdown is ignored, not a death by
    SIGINT)."""
    # the console script pip installed beside this interpreter (on PATH there may be a pyenv shim,
    # a shell script that execs pyenv first: a signal in its first 0.1 s kills the shell)
    exe = Path(sys.executable).parent / "wrinkle-cq"
    if not exe.is_file():
        exe = shutil.which("wrinkle-cq")
    if exe is None:
        pytest.skip("the wrinkle-cq console script is not installed (pip install -e .)")
    for delay in (0.05, 0.3, 0.8, 1.0):
        for _ in range(5):
            p = subprocess.Popen(
                [str(exe), "inspect", str(CAP)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
            )
            time.sleep(delay)
            p.send_signal(signal.SIGINT)
            out, err = p.communicate(timeout=60)
            # at 0.05 s the interpreter may not have reached the launcher yet (still importing
            # site: no handler of ours can exist): try again; later a signal death is a failure
            before_launcher = (p.returncode == -signal.SIGINT and err == "") or "init_import_site" in err
            if not (delay < 0.1 and before_launcher):
                break
        if p.returncode == 0 or (delay < 0.1 and before_launcher):  # (finished already / never reached ours:
            continue  # a loaded machine, 5 times over)
        assert p.returncode == 130, (p.returncode, err)
        assert err.count("\n") == 1 and "Traceback" not in err, err


@pytest.mark.slow
@SIGNALS
def test_sigterm_on_a_single_command_leaves_no_temporary_file(tmp_path):
    for delay in (2.5, 3.0, 3.5, 4.0):
        d = tmp_path / f"d{delay}"
        d.mkdir()
        # (the console script's entry: its handlers are in place while the package still loads)
        p = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "wrinkle_cq_launcher",
                "parametric",
                str(fixture_path("shoe_upper")),
                "-o",
                str(d / "o.step"),
                "--edges",
                "3,6,9,11",
                "--amplitude",
                "2",
                "--extent",
                "10",
                "--count",
                "10",
                "--report",
                str(d / "r.json"),
                "--preview",
                str(d / "p.png"),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(delay)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=120)
        # 143: stopped by our handler; -15: the signal came while Python itself was shutting down
        # after the work was done (its handlers are gone by then)
        assert p.returncode in (0, 143, -signal.SIGTERM), err
        assert not _tmp_files(d)
        if p.returncode == 143:
            assert err.count("\n") <= 1 and "Traceback" not in err
        if p.returncode == -signal.SIGTERM:
            assert (d / "o.step").exists() and (d / "r.json").exists()


# ------------------------------------------------------------------------ honest resume


@pytest.mark.parametrize("spoil", ["truncate", "empty", "edit", "delete-report", "move-report"])
def test_skip_existing_redoes_a_spoiled_output(tmp_path, spoil):
    from wrinkle_cq.apps.execute import is_up_to_date
    from wrinkle_cq.apps.jobs import load_jobs

    inp = _copy(tmp_path)
    body = (
        f'input = "{inp}"\noperator = "parametric"\nedges = [1]\noutput = "o.step"\nreport = "{{r}}"\n'
        'parameters = { amplitude = 1.0, extent = 5.0, count = 4 }\n'
    )
    jf = tmp_path / "j.toml"
    jf.write_text(body.replace("{r}", "r.json"))
    r = _cli("batch", jf, "--quiet", "--workers", "1")
    assert r.returncode == 0, r.stderr
    (job,) = load_jobs(jf)
    assert is_up_to_date(job)
    out = tmp_path / "o.step"
    if spoil == "truncate":
        out.write_bytes(out.read_bytes()[:1000])
    elif spoil == "empty":
        out.write_bytes(b"")
    elif spoil == "edit":
        data = bytearray(out.read_bytes())
        data[-20] ^= 1
        out.write_bytes(bytes(data))
    elif spoil == "delete-report":
        (tmp_path / "r.json").unlink()
    else:
        jf.write_text(body.replace("{r}", "r2.json"))
    (job,) = load_jobs(jf)
    assert not is_up_to_date(job)
    r = _cli("batch", jf, "--quiet", "--workers", "1", "--skip-existing")
    assert r.returncode == 0
    rep = json.loads((tmp_path / "batch-report.json").read_text())
    assert rep[0]["status"] == "done"  # redone, not "skipped"
    assert is_up_to_date(load_jobs(jf)[0])


# ================================================================= issue 24: round 2


def _dangling(link, target):
    """A symlink ``link`` to ``target`` (relative to the link's folder), which does not exist."""
    os.symlink(target, link)
    assert os.path.islink(link) and not os.path.exists(link)
    return link


@pytest.mark.parametrize("case", ["report->output", "preview->report", "svg->dxf", "report->input-dir"])
def test_a_dangling_link_to_another_output_is_the_same_file(tmp_path, case):
    (tmp_path / "w").mkdir()
    if case == "svg->dxf":
        _dangling(tmp_path / "w" / "s.svg", "o.dxf")
        args = ["flatten", CAP, "--cut", "auto", "-o", "w/o.dxf", "--svg", "w/s.svg"]
    elif case == "preview->report":
        _dangling(tmp_path / "w" / "p.png", "r.json")
        args = ["parametric", CAP, "-o", "w/o.step", *WRINKLE, "--report", "w/r.json", "--preview", "w/p.png"]
    elif case == "report->input-dir":  # a link through a link to a folder
        os.symlink("w", tmp_path / "alias")
        _dangling(tmp_path / "w" / "d.json", "../alias/o.step")
        args = ["parametric", CAP, "-o", "w/o.step", *WRINKLE, "--report", "w/d.json"]
    else:
        _dangling(tmp_path / "w" / "d.json", "o.step")
        args = ["parametric", CAP, "-o", "w/o.step", *WRINKLE, "--report", "w/d.json"]
    err = _one_line_exit2(_cli(*args, cwd=tmp_path))
    assert "same file" in err
    assert sorted(p.name for p in (tmp_path / "w").iterdir() if not p.is_symlink()) == []  # nothing written


def test_a_dangling_link_that_is_the_only_output_writes_its_target(tmp_path):
    _dangling(tmp_path / "link.step", "real.step")
    r = _cli("parametric", CAP, "-o", "link.step", *WRINKLE, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert os.path.islink(tmp_path / "link.step") and (tmp_path / "real.step").stat().st_size > 1000


@pytest.mark.parametrize("case", ["job-report->job-output", "job-output->batch-report", "batch-report->job-output"])
def test_dangling_links_in_a_batch_are_refused_before_any_job(tmp_path, case):
    inp = _copy(tmp_path)
    (tmp_path / "out").mkdir()
    report = ""
    extra = []
    if case == "job-report->job-output":
        _dangling(tmp_path / "out" / "r.json", "a.step")
        report = 'report = "out/r.json"\n'
    elif case == "job-output->batch-report":
        _dangling(tmp_path / "out" / "a.step", "../batch-report.json")
    else:
        _dangling(tmp_path / "br.json", "out/a.step")
        extra = ["--report", tmp_path / "br.json"]
    jf = tmp_path / "jobs.toml"
    jf.write_text(
        f'input = "{inp}"\noperator = "parametric"\nedges = [1]\noutput = "out/a.step"\n{report}'
        'parameters = { amplitude = 1.0, extent = 5.0, count = 4 }\n'
    )
    _one_line_exit2(_cli("batch", jf, *extra, "--quiet", "--workers", "1"))
    assert not [p for p in tmp_path.rglob("*") if p.is_file() and p.suffix in (".step", ".json") and p != inp]


def _session(sid: int) -> list[int]:
    """The processes of session ``sid`` still running (zombies excluded), from /proc."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            fields = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":  # (state, ppid, pgrp, session, ...)
            out.append(int(d))
    return out


def _wait_for(cond, limit: float, step: float = 0.05) -> float | None:
    """Seconds until ``cond()`` held, or None when it did not within ``limit`` s."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit:
        if cond():
            return time.monotonic() - t0
        time.sleep(step)
    return None


def _ends_within(p, limit: float) -> None:
    """Wait for ``p`` (just signalled) to end, for ``limit`` s at most (then kill it and fail)."""
    try:
        p.wait(timeout=limit)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
        pytest.fail(f"still running {limit:g} s after the signal")


def _start_batch(tmp_path, n=24):
    jf = _batch_of(tmp_path, n=n, small=True)
    p = subprocess.Popen(
        [sys.executable, "-m", "wrinkle_cq", "batch", str(jf), "--workers", "2", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    # under way: the first job has finished and both workers are busy
    assert _wait_for(lambda: list((tmp_path / "o").glob("u*.step")) or p.poll() is not None, 240) is not None
    assert p.poll() is None, p.communicate()
    return p


@SIGNALS
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_workers_die_within_2s_of_a_killed_parent(tmp_path):
    p = _start_batch(tmp_path)
    assert len(_session(p.pid)) >= 3  # the batch and its two workers
    p.kill()
    p.wait()
    gone = _wait_for(lambda: not _session(p.pid), 2.0)
    left = _session(p.pid)
    for pid in left:  # (the test's own clean-up)
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    assert gone is not None, f"processes still running 2 s after the parent's death: {left}"
    # what a killed worker was writing, the next run in that folder removes
    r = _cli("parametric", CAP, "-o", tmp_path / "o" / "next.step", *WRINKLE)
    assert r.returncode == 0, r.stderr
    assert not _tmp_files(tmp_path)


@SIGNALS
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_sighup_stops_a_batch_cleanly(tmp_path):
    p = _start_batch(tmp_path)
    p.send_signal(signal.SIGHUP)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 1, (p.returncode, err)
    assert "interrupted" in err and "job" in out
    rep = json.loads((tmp_path / "batch-report.json").read_text())
    assert len(rep) == 24 and any(r["status"] == "interrupted" for r in rep)
    assert _wait_for(lambda: not _session(p.pid), 2.0) is not None
    assert not _tmp_files(tmp_path)


@SIGNALS
def test_sighup_on_a_single_command_is_a_clean_stop(tmp_path):
    for delay in (3.0, 4.0):
        d = tmp_path / f"d{delay}"
        d.mkdir()
        p = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "wrinkle_cq_launcher",
                "parametric",
                str(fixture_path("shoe_upper")),
                "-o",
                str(d / "o.step"),
                "--edges",
                "3,6,9,11",
                "--amplitude",
                "2",
                "--extent",
                "10",
                "--count",
                "10",
                "--report",
                str(d / "r.json"),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(delay)
        p.send_signal(signal.SIGHUP)
        out, err = p.communicate(timeout=120)
        assert p.returncode in (0, 129, -signal.SIGHUP), err  # (0 / -1: it had finished)
        assert not _tmp_files(d)
        if p.returncode == 129:
            assert err.count("\n") <= 1 and "Traceback" not in err


@SIGNALS
@pytest.mark.parametrize("delay", [7.0])
def test_sigterm_during_long_work_is_answered_within_2s(tmp_path, delay):
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "wrinkle_cq",
            "energy",
            str(fixture_path("ellipsoid_mold")),
            "-o",
            str(tmp_path / "e.step"),
            "--edges",
            "2,5,8,11",
            "--extent",
            "15",
            "--beta",
            "0.05",
            "--threshold",
            "0.1",
            "--strips",
            "5000",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay)
    assert p.poll() is None  # (still working: minutes of it)
    p.send_signal(signal.SIGTERM)
    _ends_within(p, 2.0)
    assert p.returncode == 143, p.stderr.read()
    assert not _tmp_files(tmp_path) and not (tmp_path / "e.step").exists()


_IN_A_C_CALLBACK = """
import ctypes, os, signal, sys, time
from wrinkle_cq.apps import interrupts

interrupts.install()

@ctypes.CFUNCTYPE(None)
def callback():  # as numba's LLVM cache notification, called from C while it compiles
    os.kill(os.getpid(), signal.SIGTERM)
    t = time.monotonic()
    while time.monotonic() - t < 0.2:  # the handler runs here, inside the callback
        pass

try:
    callback()
    print("back", flush=True)
    time.sleep(5)
    print("not stopped", flush=True)
except interrupts.Stop as exc:
    print("stopped", exc.signum, flush=True)
"""


@SIGNALS
@pytest.mark.quick
def test_a_signal_inside_a_callback_from_c_still_stops_and_prints_nothing(tmp_path):
    """A Stop raised inside a ctypes callback (a SIGTERM during numba's first compilation, seen
    in CI: "Exception ignored on calling ctypes callback function ...") is not printed and not
    lost: the signal comes again once the callback has returned."""
    r = subprocess.run([sys.executable, "-c", _IN_A_C_CALLBACK], capture_output=True, text=True, timeout=60)
    assert r.stdout == f"back\nstopped {int(signal.SIGTERM)}\n", (r.stdout, r.stderr)
    assert r.stderr == ""


_LONG_NATIVE = """
import sys
from wrinkle_cq.apps import interrupts, watchdog
from wrinkle_cq.io.paths import write_atomic
import wrinkle_cq as wq
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from wrinkle_cq.geometry.topology import as_topods

interrupts.install()
assert watchdog.start()
shape = as_topods(wq.read_step(sys.argv[1]))

def write_to(tmp):
    open(tmp, "wb").write(b"partial")
    print("in", flush=True)
    BRepMesh_IncrementalMesh(shape, 5e-4, False, 0.1, True)  # one native call of a minute or more
    print("out", flush=True)

write_atomic(sys.argv[2], write_to)
"""


@SIGNALS
@pytest.mark.quick
def test_sigterm_inside_one_long_native_call_ends_the_process_within_2s(tmp_path):
    """Python cannot run its handler while the main thread is inside one OCCT call: the native
    watchdog thread ends the process (143) within about a second, removing the temporary file."""
    p = subprocess.Popen(
        [sys.executable, "-c", _LONG_NATIVE, str(CAP), str(tmp_path / "o.bin")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stdout.readline() == "in\n"
    time.sleep(0.3)
    p.send_signal(signal.SIGTERM)
    _ends_within(p, 2.0)
    assert p.returncode == 143 and p.stdout.read() == "" and p.stderr.read() == "wrinkle-cq: interrupted\n"
    assert not _tmp_files(tmp_path) and not (tmp_path / "o.bin").exists()


def test_temporaries_of_a_killed_run_are_removed_by_the_next_run_in_that_folder(tmp_path):
    from wrinkle_cq.io.paths import sweep, write_text

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # a process id that is gone
    import hashlib

    host = hashlib.sha1(socket.gethostname().encode()).hexdigest()[:8]
    ours_dead = tmp_path / f".o.step.wq-{host}-{dead.pid}-abcd_123.tmp"
    ours_live = tmp_path / f".o.step.wq-{host}-{os.getppid()}-abcd_123.tmp"  # (its writer still runs)
    other_host = tmp_path / f".o.step.wq-{'0' * 8 if host != '0' * 8 else '1' * 8}-{dead.pid}-abcd_123.tmp"
    not_ours = [
        tmp_path / ".o.step.wq-abcd_123.tmp",
        tmp_path / f".o.step.wq-{host}-{dead.pid}-abc.tmp",
        tmp_path / "o.step.tmp",
    ]
    for f in [ours_dead, ours_live, other_host, *not_ours]:
        f.write_bytes(b"partial")
    link = tmp_path / f".p.step.wq-{host}-{dead.pid}-abcd_124.tmp"
    os.symlink(CAP, link)  # a link with our name: not a file we wrote
    r = _cli("parametric", CAP, "-o", "o.step", *WRINKLE, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not ours_dead.exists()
    assert all(f.exists() for f in [ours_live, other_host, *not_ours]) and os.path.islink(link)
    assert sweep(tmp_path) == [] and write_text(tmp_path / "x.json", "{}").exists()


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_a_zombie_or_a_reused_process_id_does_not_keep_a_temporary(tmp_path):
    """A worker killed with its parent stays a zombie until its new parent (init, or a CI
    container's PID 1 that may never reap) waits for it; a process id is reused. Neither writes
    the temporary any more: the sweep removes it. A temporary's name carries its writer's start
    time (clock ticks since boot, the kernel's record): a live process with that id and another
    start time is not its writer."""
    import hashlib

    from wrinkle_cq.io.paths import sweep, write_atomic

    host = hashlib.sha1(socket.gethostname().encode()).hexdigest()[:8]
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])  # exits, not waited for: a zombie
    state = lambda pid: Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()  # noqa: E731
    assert _wait_for(lambda: state(zombie.pid)[0] == "Z", 30) is not None
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        start = int(state(sleeper.pid)[19])
        of_zombie = tmp_path / f".o.step.wq-{host}-{zombie.pid}-t{start}-abcd_123.tmp"
        reused = tmp_path / f".p.step.wq-{host}-{sleeper.pid}-t{start - 1}-abcd_123.tmp"  # an earlier process
        live = tmp_path / f".q.step.wq-{host}-{sleeper.pid}-t{start}-abcd_124.tmp"  # written by it
        live_old_name = tmp_path / f".r.step.wq-{host}-{sleeper.pid}-abcd_125.tmp"  # (no start time: kept)
        for f in (of_zombie, reused, live, live_old_name):
            f.write_bytes(b"partial")
        os.utime(live, (time.time() - 3600, time.time() - 3600))  # (an old file of a live writer: kept)
        assert sorted(sweep(tmp_path)) == sorted([of_zombie.name, reused.name])
        assert live.exists() and live_old_name.exists()
    finally:
        sleeper.kill()
        sleeper.wait()
        zombie.wait()
    # the name write_atomic gives its temporary carries this process's start time
    seen = []

    def _w(tmp):
        seen.append(Path(tmp).name)
        Path(tmp).write_text("{}")

    write_atomic(tmp_path / "x.json", _w)
    assert seen[0].startswith(f".x.json.wq-{host}-{os.getpid()}-t{state(os.getpid())[19]}-"), seen


# ------------------------------------------------------- the output's suffix decides its format


@pytest.mark.parametrize(
    "args",
    [
        ["flatten", CAP, "--cut", "auto", "-o", "f.3dm"],
        ["flatten", CAP, "--cut", "auto", "-o", "f.step"],
        ["parametric", CAP, "-o", "o.stl", *WRINKLE],
        ["parametric", CAP, "-o", "o.step.bak", *WRINKLE],
        ["geodesic", CAP, "--start", "50,0,0", "--direction", "0,1,0", "--length", "5", "-o", "g.3dm"],
        ["offset", CAP, "--edges", "1", "--distance", "5", "-o", "c.dxf"],
    ],
)
def test_an_output_suffix_the_command_cannot_write_is_refused_before_work(tmp_path, args):
    err = _one_line_exit2(_cli(*args, cwd=tmp_path))
    assert "cannot write a ." in err and "suffix deciding the format" in err
    assert not any(tmp_path.iterdir())


def test_a_job_output_suffix_the_operator_cannot_write_is_refused_before_any_job(tmp_path):
    from wrinkle_cq.apps.jobs import JobFileError, load_jobs

    for op, out, par in (
        ("parametric", "o.stl", "amplitude = 1.0, extent = 5.0, count = 4"),
        ("flatten", "f.3dm", ""),
        ("offset", "c.3dm", "distance = 5.0"),
    ):
        (tmp_path / "j.toml").write_text(
            f'input = "{CAP}"\noperator = "{op}"\n'
            + ("" if op == "flatten" else "edges = [1]\n")
            + f'output = "{out}"\nparameters = {{ {par} }}\n'
        )
        with pytest.raises(JobFileError, match="suffix deciding the format"):
            load_jobs(tmp_path / "j.toml")


def test_iges_and_brep_outputs_hold_what_the_step_output_holds(tmp_path):
    """``-o o.iges`` / ``o.brep`` write IGES / BREP (not STEP under another name): read back, the
    same faces with the same area as the STEP output of the same run (issue 24 row 13)."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    import wrinkle_cq as wq
    from wrinkle_cq.geometry.topology import as_topods, faces_of
    from wrinkle_cq.io.formats import sniff

    def area(shape):
        g = GProp_GProps()
        BRepGProp.SurfaceProperties_s(as_topods(shape), g)
        return g.Mass()

    got = {}
    for name, kind in (("o.step", "step"), ("o.iges", "iges"), ("o.brep", "brep")):
        r = _cli("parametric", CAP, "-o", tmp_path / name, *WRINKLE)
        assert r.returncode == 0, r.stderr
        assert sniff(tmp_path / name) == kind
        shape = wq.read_shape(tmp_path / name, sew_tolerance=0)
        got[kind] = (len(faces_of(as_topods(shape))), area(shape))
    assert got["iges"][0] == got["brep"][0] == got["step"][0]
    assert got["iges"][1] == pytest.approx(got["step"][1], rel=1e-6)
    assert got["brep"][1] == pytest.approx(got["step"][1], rel=1e-9)
    r = _cli("flatten", CAP, "--cut", "auto", "-o", tmp_path / "f.svg")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "f.svg").read_bytes().rstrip().endswith(b"</svg>")


# ------------------------------------------------------------- messages whatever the terminal


def test_messages_escape_what_the_terminal_cannot_encode(tmp_path):
    """``PYTHONIOENCODING=ascii`` and a name with é: the file is written and the command says so
    with the é escaped, exit 0 (it was exit 3, UnicodeEncodeError, after writing: row 10)."""
    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    run = lambda *a: subprocess.run(  # noqa: E731
        [sys.executable, "-m", "wrinkle_cq", *map(str, a)],
        capture_output=True,  # noqa: E731
        cwd=tmp_path,
        env=env,
    )
    r = run("parametric", CAP, "-o", "é.step", *WRINKLE)
    assert r.returncode == 0, r.stderr
    assert r.stdout.decode("ascii").rstrip().endswith("-> \\xe9.step") and (tmp_path / "é.step").exists()
    r = run("inspect", "é.step")
    assert r.returncode == 0 and b"\\xe9.step" in r.stdout, r.stderr
    err = _one_line_exit2(run("inspect", "ö.step"))
    assert err.startswith("wrinkle-cq: error: \\xf6.step: no such file")


# ------------------------------------------- report paths and job-file locations before work


def test_a_job_file_from_process_substitution_is_refused_before_any_job(tmp_path):
    """Issue 24 row 14: ``batch <(cat jobs.toml)``: the default report would go to /dev/fd,
    which takes no files: refused before the job runs, with the option that helps."""
    jf, _ = _batch_file(tmp_path)
    text = jf.read_text().replace('output = "out/a.step"', f'output = "{tmp_path}/out/a.step"')
    r = subprocess.run(
        ["bash", "-c", f'"{sys.executable}" -m wrinkle_cq batch <(printf %s "$JOBS") --quiet --workers 1'],
        capture_output=True,
        env={**os.environ, "JOBS": text},
    )
    err = _one_line_exit2(r)
    assert "takes no new files" in err and "give --report PATH" in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("cmd", ["batch", "run"])
def test_hints_name_only_options_the_command_has(tmp_path, cmd):
    """Issue 24 row 15: a batch report that is the job file: no "use --force" (batch has none)."""
    jf, _ = _batch_file(tmp_path)
    err = _one_line_exit2(_cli(cmd, jf, "--report", jf, "--quiet"))
    assert "job file" in err and "--force" not in err, err


# ------------------------------------------------------------------------ --dask addresses


@pytest.fixture
def http_port():
    """A loopback HTTP server (a thread of this process) that is not a Dask scheduler."""
    import http.server
    import threading

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    try:
        yield srv.server_address[1]
    finally:
        srv.shutdown()
        srv.server_close()


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    "address, say",
    [
        ("nonsense", "not an address"),
        ("http://[::1", "not an address"),
        ("ftp://127.0.0.1:8786", "scheme"),
        ("tcp://127.0.0.1:99999", "not an address"),
        ("tcp://127.0.0.1", "not an address"),
        ("CLOSED", "cannot connect"),
        ("HTTP", "no Dask scheduler answered"),
    ],
)
def test_dask_addresses_are_checked_before_any_work(tmp_path, http_port, address, say):
    """Issue 24 row 9: exit 2 with the address named, nothing written (it was exit 3)."""
    pytest.importorskip("distributed")
    address = {"CLOSED": f"127.0.0.1:{_closed_port()}", "HTTP": f"tcp://127.0.0.1:{http_port}"}.get(address, address)
    jf, _ = _batch_file(tmp_path)
    err = _one_line_exit2(_cli("batch", jf, "--dask", address, "--quiet"))
    assert say in err and "--dask" in err, err
    assert not (tmp_path / "out").exists() and not (tmp_path / "batch-report.json").exists()


# ------------------------------------------------------------------ memory under ulimit


def _under_ulimit_v(kib: int):
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (kib * 1024, resource.getrlimit(resource.RLIMIT_AS)[1]))

    return limit


def test_a_grid_too_large_for_ulimit_is_refused_before_allocating(tmp_path):
    """Issue 24 row 11: ``ulimit -v 3000000`` and ``--samples-t 8000``: exit 2 naming the soft
    limit (the check compared with physical memory only: exit 3, MemoryError)."""
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wrinkle_cq",
            "parametric",
            str(CAP),
            "-o",
            str(tmp_path / "o.step"),
            *WRINKLE,
            "--samples-t",
            "8000",
        ],
        capture_output=True,
        preexec_fn=_under_ulimit_v(3000000),
    )
    err = _one_line_exit2(r)
    assert "ulimit -v" in err and "GiB" in err, err
    assert not any(tmp_path.iterdir())


def test_a_memory_error_anywhere_is_exit_2_with_the_size_and_the_limit(tmp_path):
    """A MemoryError the checks did not foresee (here numpy's, under ``ulimit -v``) is one line,
    exit 2, with the size asked and the limit met."""
    code = (
        "import sys, numpy as np\n"
        "from wrinkle_cq.apps import cli\n"
        "class A: debug = False\n"
        "try:\n"
        "    np.ones(2**40, np.uint8)\n"
        "except MemoryError as exc:\n"
        "    sys.exit(cli._failed(A(), exc))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, preexec_fn=_under_ulimit_v(3000000))
    err = _one_line_exit2(r)
    assert "out of memory (Unable to allocate 1.00 TiB" in err and "ulimit -v" in err, err
