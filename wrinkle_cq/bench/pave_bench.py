"""``pave``: the exact DP beside the paper's 0/1 programme (MILP, HiGHS) and simulated annealing,
on random strip data of n = 30, 200, 1000, 10^4 strips: time and cost ratio to the optimum."""

from __future__ import annotations

import time

import numpy as np


def bench_pave() -> list[dict]:
    from ..wrinkle.energy import pave

    rows = []
    for n in (30, 200, 1000, 10_000):
        rng = np.random.default_rng(n)
        K, LG, LO = rng.uniform(0, 0.05, n), rng.uniform(2, 6, n), rng.uniform(1, 5, n)
        thr = 0.2
        t = time.perf_counter()
        dp = pave(K, LG, LO, 0.5, thr)
        t_dp = time.perf_counter() - t
        for solver, limit in (("milp", 200), ("anneal", 200)):
            if n > limit:
                rows.append(
                    {
                        "name": f"pave n={n}",
                        "size": n,
                        "ours_s": t_dp,
                        "baseline": f"{solver} (not run: n > {limit})",
                        "baseline_s": None,
                        "ratio": None,
                        "error_ours": 0.0,
                        "error_baseline": None,
                    }
                )
                continue
            t = time.perf_counter()
            other = pave(K, LG, LO, 0.5, thr, solver=solver)
            t_o = time.perf_counter() - t
            rows.append(
                {
                    "name": f"pave n={n}",
                    "size": n,
                    "ours_s": t_dp,
                    "baseline": solver,
                    "baseline_s": t_o,
                    "ratio": t_o / t_dp,
                    "error_ours": 0.0,
                    "error_baseline": (other.cost / dp.cost - 1.0) if other.feasible else float("inf"),
                    "note": f"{len(dp.segments)} pavings; error = cost / optimum - 1",
                }
            )
    return rows
