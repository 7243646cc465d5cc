"""``energy``: the energy job on the shoe last (feather line, both sides, 30 strips) with its
phases timed, beside the same job with the ``euler`` geodesic baseline; then the ``pave``
table (dp beside milp and anneal) as the issue asks."""

from __future__ import annotations

from . import FIXTURES
from .runner import timed_step_job


def bench_energy() -> list[dict]:
    import wrinkle_cq as wq

    from .pave_bench import bench_pave

    src = FIXTURES / "shoe_last.step"
    kw = dict(beta=0.05, threshold=0.05, side="both")
    wq.energy_wrinkle(
        wq.read_step(FIXTURES / "ellipsoid_mold.step"), [2, 5, 8, 11], 10.0, 6, beta=0.05, threshold=0.1
    )  # warm the compiled kernels
    totals, notes, devs = {}, {}, {}
    for method in ("rk", "euler"):
        totals[method], notes[method], r = timed_step_job(
            src,
            lambda shape: wq.energy_wrinkle(shape, [0, 1], 15.0, 30, method=method, **kw),  # noqa: B023
        )
        devs[method] = r.report["fit"]["max_deviation"]
        wr = r.report["wrinkles"]
    rows = [
        {
            "name": "energy job (shoe last feather line, both sides, 30 strips, e=15)",
            "size": 30,
            "ours_s": totals["rk"],
            "baseline": "same job, euler geodesics",
            "baseline_s": totals["euler"],
            "ratio": totals["euler"] / totals["rk"],
            "error_ours": devs["rk"],
            "error_baseline": devs["euler"],
            "note": f"{wr:g} wrinkles; phases s (rk): {notes['rk']}; (euler): {notes['euler']}; "
            f"error = fit deviation at check points (mm)",
        }
    ]
    return rows + bench_pave()
