"""``startup``: whole processes, as a user starts them, against the imports they cannot avoid,
measured in the same run (issue 14's targets):

* ``wrinkle-cq inspect`` against ``import OCP + numpy`` (time <= 1.5x, peak memory <= 1.3x);
* a warm ``wrinkle-cq demo`` against ``import OCP + numpy + numba + VTK`` (time <= 2x, memory
  <= +150 MB);
* a cold ``wrinkle-cq demo`` (an empty numba cache: ``NUMBA_CACHE_DIR`` pointed at a new folder)
  against the warm one (<= 4x);
* an error message (a missing input) against ``import OCP + numpy``.

Each row is the best of 3 (the cold run: once); peak memory is the process's max RSS.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time

from . import FIXTURES, REPO


def _run(args, env=None, repeat=3):
    """Best wall time (s) and the largest peak RSS (MB) of a child process, over ``repeat`` runs."""
    best, peak = None, 0.0
    for _ in range(repeat):
        t = time.perf_counter()
        proc = subprocess.Popen(
            args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO, env={**os.environ, **(env or {})}
        )
        _, status, usage = os.wait4(proc.pid, 0)
        dt = time.perf_counter() - t
        best = dt if best is None else min(best, dt)
        peak = max(peak, usage.ru_maxrss / 1024.0)
    return best, peak


def _py(code):
    return [sys.executable, "-c", code]


def _cli(*args):
    return [sys.executable, "-m", "wrinkle_cq_launcher", *map(str, args)]


def _row(name, ours, base, base_name, target, mem=None, mem_base=None, mem_target=""):
    note = f"target {target}"
    if mem is not None:
        note += (
            f"; peak memory {mem:.0f} MB vs {mem_base:.0f} MB ({mem / mem_base:.2f}x, {mem - mem_base:+.0f} MB; "
            f"target {mem_target})"
        )
    return {
        "name": name,
        "size": None,
        "ours_s": ours,
        "baseline": base_name,
        "baseline_s": base,
        "ratio": ours / base,
        "error_ours": None,
        "error_baseline": None,
        "note": note,
    }


def _stop_background_compilers() -> None:
    for pid in os.listdir("/proc") if os.path.isdir("/proc") else []:
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                if b"_compile_and_unlock" in fh.read():
                    os.kill(int(pid), signal.SIGKILL)
        except (OSError, ValueError):
            pass


def _inspect_row(floor1) -> dict:
    """``wrinkle-cq inspect`` against ``import OCP + numpy`` (``floor1``: its time, memory)."""
    ins = _run(_cli("inspect", FIXTURES / "shoe_upper.step"))
    return _row(
        "inspect (whole process)",
        ins[0],
        floor1[0],
        "import OCP + numpy",
        "<= 1.5x time",
        ins[1],
        floor1[1],
        "<= 1.3x",
    )


def _warm_demo_row(floor2, floor3) -> dict:
    """A warm ``wrinkle-cq demo`` against ``import OCP + numpy + numba + VTK`` (``floor2``), and
    against what it really imports, OCP + numpy + numba (``floor3``)."""
    with tempfile.TemporaryDirectory() as out:
        warm = _run(_cli("demo", "--out", out))
    row = _row(
        "warm demo (whole process)",
        warm[0],
        floor2[0],
        "import OCP+numpy+numba+VTK",
        "<= 2x time",
        warm[1],
        floor2[1],
        "<= +150 MB",
    )
    row["note"] += (
        f"; the demo imports no VTK (previews are drawn in numpy): against import OCP+numpy+numba "
        f"({floor3[0]:.2f} s, {floor3[1]:.0f} MB) {warm[0] / floor3[0]:.2f}x time, "
        f"{warm[1] - floor3[1]:+.0f} MB"
    )
    return row


def _cold_demo_row(warm_s: float) -> dict:
    """A cold ``wrinkle-cq demo`` (an empty numba cache) against the warm one (``warm_s`` s)."""
    with tempfile.TemporaryDirectory() as out, tempfile.TemporaryDirectory() as cache:
        cold = _run(_cli("demo", "--out", out), env={"NUMBA_CACHE_DIR": cache}, repeat=1)
        _stop_background_compilers()  # (the cold run's compiler writes into the temporary cache)
    return {
        "name": "cold demo (empty numba cache)",
        "size": None,
        "ours_s": cold[0],
        "baseline": "warm demo",
        "baseline_s": warm_s,
        "ratio": cold[0] / warm_s,
        "error_ours": None,
        "error_baseline": None,
        "note": "target <= 4x; the tracer kernel compiles in a background process meanwhile "
        f"(peak memory {cold[1]:.0f} MB)",
    }


def _error_row(floor1) -> dict:
    """An error message (a missing input) against ``import OCP + numpy`` (``floor1``)."""
    x = os.path.join(tempfile.gettempdir(), "x.step")
    err = _run(
        _cli("parametric", "missing.step", "-o", x, "--edges", "1", "--amplitude", "1", "--extent", "5", "--count", "4")
    )
    return _row(
        "an error message (missing input)",
        err[0],
        floor1[0],
        "import OCP + numpy",
        "as inspect",
        err[1],
        floor1[1],
        "as inspect",
    )


def bench_startup() -> list[dict]:
    floor1 = _run(_py("import OCP.BRep, OCP.STEPControl, numpy"))
    floor2 = _run(_py("import OCP.BRep, OCP.STEPControl, numpy, numba, vtk"))
    floor3 = _run(_py("import OCP.BRep, OCP.STEPControl, numpy, numba"))  # (what the demo really imports)
    _run(_cli("demo", "--out", tempfile.mkdtemp()), repeat=1)  # (make sure the kernels are cached)
    rows = [_inspect_row(floor1), _warm_demo_row(floor2, floor3)]
    rows.append(_cold_demo_row(rows[-1]["ours_s"]))
    rows.append(_error_row(floor1))
    return rows
