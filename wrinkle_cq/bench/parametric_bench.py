"""``parametric``: the demo job (paper Fig. 9 on the shoe upper) with its phases timed, beside
the same job with the ``euler`` geodesic baseline, and the peak memory of the process."""

from __future__ import annotations

import resource

from . import FIXTURES
from .runner import timed_step_job


def bench_parametric() -> list[dict]:
    import wrinkle_cq as wq

    src = FIXTURES / "shoe_upper.step"
    args = ([3, 6, 9, 11], 2.0, 10.0, 10)
    wq.parametric_wrinkle(wq.read_step(FIXTURES / "sphere_cap.step"), [1], 1.0, 5.0, 4)  # warm the kernels
    rows = []
    totals = {}
    for method in ("rk", "euler"):
        totals[method], phases, r = timed_step_job(
            src,
            lambda shape: wq.parametric_wrinkle(shape, *args, method=method),  # noqa: B023
        )
        rows.append((method, phases, r.report["fit"]["max_deviation"]))
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return [
        {
            "name": "parametric demo (shoe upper, n=10 e=10 a=2)",
            "size": None,
            "ours_s": totals["rk"],
            "baseline": "same job, euler geodesics",
            "baseline_s": totals["euler"],
            "ratio": totals["euler"] / totals["rk"],
            "error_ours": rows[0][2],
            "error_baseline": rows[1][2],
            "note": f"phases s (rk): {rows[0][1]}; (euler): {rows[1][1]}; peak RSS of the process {peak_mb:.0f} MB; "
            f"error = fit deviation at check points (mm)",
        }
    ]
