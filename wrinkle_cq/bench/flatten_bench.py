"""``flatten``: the shoe upper (cut along a seam) flattened at three mesh densities by ARAP from
the LSCM start, beside the LSCM start alone (the baseline): time and max length error."""

from __future__ import annotations

import time

from . import FIXTURES


def bench_flatten() -> list[dict]:
    import wrinkle_cq as wq

    from ..pattern.flatten import flatten

    shape = wq.read_step(FIXTURES / "shoe_upper.step")
    flatten(shape, cut="auto", deflection=0.5)  # warm up
    rows = []
    for defl in (0.08, 0.03, 0.015):
        t = time.perf_counter()
        p = flatten(shape, cut="auto", deflection=defl)
        t_arap = time.perf_counter() - t
        t = time.perf_counter()
        q = flatten(shape, cut="auto", deflection=defl, iterations=0)
        t_lscm = time.perf_counter() - t
        r = p.report
        rows.append(
            {
                "name": f"flatten shoe upper ({r['triangles']} triangles)",
                "size": r["triangles"],
                "ours_s": t_arap,
                "baseline": "LSCM alone (no ARAP)",
                "baseline_s": t_lscm,
                "ratio": t_lscm / t_arap,
                "error_ours": r["length_error"]["max"],
                "error_baseline": q.report["length_error"]["max"],
                "note": f"deflection {defl} mm; error = max length error |sigma - 1|; mean ours "
                f"{r['length_error']['mean']:.4f} vs LSCM {q.report['length_error']['mean']:.4f}; flat area "
                f"{r['area']['flat']:.1f} vs exact 3D {r['area']['exact']:.1f} mm2",
            }
        )
    return rows
