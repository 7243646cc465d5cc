"""Benchmarks: ``python -m wrinkle_cq.bench [NAME...] [--json]``.

Each benchmark measures ours and the baseline in the same run and prints a
table; ``--json`` prints a list of ``{name, ours_s, baseline, baseline_s, ratio,
error_ours, error_baseline, size}`` rows (DESIGN.md). Benchmarks are not tests:
no wall-clock limits live in the test suite.
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "fixtures" / "step"

from .runner import BENCHMARKS, main, register  # noqa: E402

__all__ = ["BENCHMARKS", "main", "register", "FIXTURES"]
