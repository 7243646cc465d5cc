"""``sizerun``: the size run of ``examples/size_run`` (the graded lasts of ``make_lasts.py``,
its ``jobs.toml``: parametric on the top line, energy on the feather line, the lasting
allowance, the pattern; written to .3dm) on 2 worker processes against 1, and the time per job
of each operator."""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

from . import REPO

SIZE_RUN = REPO / "examples" / "size_run"


def _make_lasts(folder: Path) -> list[Path]:
    sys.path.insert(0, str(SIZE_RUN))
    try:
        import make_lasts
    finally:
        sys.path.remove(str(SIZE_RUN))
    return [make_lasts.write_last(s, folder / f"last_{s}.3dm") for s in make_lasts.SIZES]


def bench_sizerun() -> list[dict]:
    from ..apps.batch import run_batch
    from ..apps.jobs import load_jobs

    times, per_op = {}, {}
    with tempfile.TemporaryDirectory() as d:
        lasts = Path(d) / "lasts"
        lasts.mkdir()
        n_lasts = len(_make_lasts(lasts))
        for workers in (1, 2):
            run = Path(d) / f"w{workers}"
            shutil.copytree(lasts, run)
            shutil.copy(SIZE_RUN / "jobs.toml", run / "jobs.toml")
            jobs = load_jobs(run / "jobs.toml")
            t = time.perf_counter()
            res = run_batch(jobs, workers=workers, progress=False)
            times[workers] = time.perf_counter() - t
            bad = [(r.name, r.error) for r in res if r.status != "done"]
            if bad:
                raise RuntimeError(f"size run with {workers} worker(s): {len(bad)} job(s) not done: {bad[:3]}")
            for jb, r in zip(jobs, res):
                per_op.setdefault((workers, jb.operator), []).append(r.timings["total"])
    n = len(res)
    ops = sorted({op for _, op in per_op})
    note = "; ".join(f"{op} {sum(per_op[(1, op)]) / len(per_op[(1, op)]):.2f} s/job" for op in ops)
    return [
        {
            "name": f"size run: {n_lasts} lasts x {n // n_lasts} jobs (2 workers vs 1)",
            "size": n,
            "ours_s": times[2],
            "baseline": "1 worker",
            "baseline_s": times[1],
            "ratio": times[1] / times[2],
            "error_ours": None,
            "error_baseline": None,
            "note": f"{n / times[2]:.2f} jobs/s (2 workers) vs {n / times[1]:.2f} (1); per job on 1 worker: {note}",
        }
    ]
