"""Loading, table and JSON output of the benchmarks declared in :data:`wrinkle_cq.bench.BENCHMARKS`."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable

from . import BENCHMARKS


def load(name: str) -> Callable[[], list[dict]]:
    """The function of benchmark ``name`` (its module imported by name)."""
    module, function = BENCHMARKS[name].split(":")
    return getattr(importlib.import_module(f"{__package__}.{module}"), function)


def _fmt(x, spec):
    if x is None:
        return "-"
    return format(x, spec)


def table(rows: list[dict]) -> str:
    head = f"{'benchmark':<34} {'size':>9} {'ours s':>11} {'baseline':<22} {'baseline s':>11} {'ratio':>8} {'err ours':>10} {'err base':>10}"  # noqa: E501
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['name']:<34} {_fmt(r.get('size'), '>9')} {_fmt(r['ours_s'], '>11.4g')} {r.get('baseline') or '-':<22} "
            f"{_fmt(r.get('baseline_s'), '>11.4g')} {_fmt(r.get('ratio'), '>8.1f')} "
            f"{_fmt(r.get('error_ours'), '>10.2e')} {_fmt(r.get('error_baseline'), '>10.2e')}"
        )
        if r.get("note"):
            lines.append(f"    {r['note']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    functions = {n: load(n) for n in BENCHMARKS}  # every module, as before a run (their imports first)
    p = argparse.ArgumentParser(prog="python -m wrinkle_cq.bench")
    p.add_argument("names", nargs="*", help=f"benchmarks to run (default all): {', '.join(sorted(BENCHMARKS))}")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    names = args.names or sorted(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        print(f"unknown benchmark(s): {', '.join(unknown)}; known: {', '.join(sorted(BENCHMARKS))}", file=sys.stderr)
        return 2
    rows = []
    for n in names:
        rows += functions[n]()
    if args.json:
        json.dump(rows, sys.stdout, indent=1)
        print()
    else:
        print(table(rows))
    return 0


def timed_step_job(src, run) -> tuple[float, str, object]:
    """Read ``src``, call ``run(shape) -> WrinkleResult``, write its shape to a temporary STEP
    file. Returns (total s, the phases as text, the result)."""
    import tempfile
    import time
    from pathlib import Path

    import wrinkle_cq as wq

    t = time.perf_counter()
    shape = wq.read_step(src)
    t_read = time.perf_counter() - t
    r = run(shape)
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        wq.write_step(r.shape, Path(d) / "out.step")
        t_write = time.perf_counter() - t
    tm = dict(r.report["timings"])
    phases = ", ".join(f"{k} {v:.2f}" for k, v in [("read", t_read), *tm.items(), ("write", t_write)] if k != "total")
    return t_read + tm["total"] + t_write, phases, r
