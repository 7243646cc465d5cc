"""Benchmarks: ``python -m wrinkle_cq.bench [NAME...] [--json]``.

Each benchmark measures ours and the baseline in the same run and prints a
table; ``--json`` prints a list of ``{name, ours_s, baseline, baseline_s, ratio,
error_ours, error_baseline, size}`` rows (DESIGN.md). Benchmarks are not tests:
no wall-clock limits live in the test suite.

The registry is declared here, :data:`BENCHMARKS`: a new benchmark is a module of this package
with a function ``fn() -> list[row]`` and one line below; :mod:`wrinkle_cq.bench.runner` loads
the modules by name (no module imports the runner's registry back).
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "fixtures" / "step"

#: the benchmarks by name: ``"module:function"`` of this package, ``function() -> list[row]``
BENCHMARKS: dict[str, str] = {
    "batch": "batch_bench:bench_batch",
    "curve": "curve_bench:bench_curve",
    "energy": "energy_bench:bench_energy",
    "flatten": "flatten_bench:bench_flatten",
    "geodesics": "geodesic_bench:bench_geodesics",
    "parametric": "parametric_bench:bench_parametric",
    "pave": "pave_bench:bench_pave",
    "sizerun": "sizerun_bench:bench_sizerun",
    "startup": "startup_bench:bench_startup",
    "surface": "surface_bench:bench_surface",
}

__all__ = ["BENCHMARKS", "FIXTURES", "REPO"]
