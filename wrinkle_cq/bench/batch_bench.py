"""``batch``: 16 jobs on the fixtures (parametric, energy, offset, flatten) with 1 and 2 worker
processes: throughput (jobs/s), the speed-up, and the workers' start-up against a job."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from . import FIXTURES


def _jobs(out: Path):
    from ..apps.jobs import Job

    kinds = [
        ("shoe_upper", "parametric", [3, 6, 9, 11], {"amplitude": 2.0, "extent": 10.0, "count": 10}),
        ("ellipsoid_mold", "energy", [2, 5, 8, 11], {"extent": 15.0, "strips": 30, "beta": 0.05, "threshold": 0.1}),
        ("shoe_last", "offset", [0, 1], {"distance": 16.0, "side": "left"}),
        ("shoe_upper", "flatten", [], {"cut": "auto"}),
    ]
    jobs = []
    for i in range(16):
        stem, op, edges, params = kinds[i % 4]
        jobs.append(
            Job(
                f"{op}{i}",
                FIXTURES / f"{stem}.step",
                op,
                edges,
                out / f"j{i}{'.dxf' if op == 'flatten' else '.step'}",
                dict(params),
                index=i,
            )
        )
    return jobs


def bench_batch() -> list[dict]:
    from ..apps.batch import run_batch

    times, startup, per_job = {}, {}, {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as d:
            jobs = _jobs(Path(d))
            t = time.perf_counter()
            res = run_batch(jobs, workers=workers, progress=False)
            times[workers] = time.perf_counter() - t
            assert all(r.status == "done" for r in res), [r.error for r in res if r.status != "done"]
            startup[workers] = max(r.timings["worker_startup"] for r in res)
            per_job[workers] = sum(r.timings["total"] for r in res) / len(res)
    return [
        {
            "name": "batch of 16 jobs (2 workers vs 1)",
            "size": 16,
            "ours_s": times[2],
            "baseline": "1 worker",
            "baseline_s": times[1],
            "ratio": times[1] / times[2],
            "error_ours": None,
            "error_baseline": None,
            "note": f"throughput {16 / times[2]:.2f} jobs/s (2 workers) vs {16 / times[1]:.2f} (1); worker start-up "
            f"{startup[2] * 1000:.0f} ms = {100 * startup[2] / per_job[2]:.1f} % of a mean job "
            f"({per_job[2]:.2f} s)",
        }
    ]
