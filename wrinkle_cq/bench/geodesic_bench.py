"""``geodesics``: a fan of 256 geodesics of 100 mm on the shoe last, ``rk`` (the compiled
tracer) vs the per-point ``euler`` baseline, each against a tight-tolerance ``rk`` reference;
and the same ``rk`` fan by the numpy lockstep tracer (the compiled one's reference)."""

from __future__ import annotations

import time

import numpy as np

from . import FIXTURES


def shoe_last_boundary(shell):
    """The feather line of the shoe last: the closed chain of the bottom face's boundary
    (shared with the sides), and the side to trace up the last."""
    centres = []
    for fi in range(shell.n_faces):
        fs = shell.surface(fi)
        u0, u1, v0, v1 = fs.uv_bounds
        uu, vv = np.meshgrid(np.linspace(u0, u1, 9), np.linspace(v0, v1, 9))
        centres.append(fs.point(uu.ravel(), vv.ravel()).mean(axis=0))
    bottom = int(np.argmin([c[2] for c in centres]))
    edges = [e for e in shell.face_edges[bottom] if not shell.is_degenerated(e) and not shell.is_seam(e)]
    return bottom, edges


def bench_geodesics(count: int = 256, length: float = 100.0) -> list[dict]:
    import wrinkle_cq as wq

    from ..geodesics.euler import trace_euler
    from ..geodesics.tracer import Tracer, geodesic_fan
    from ..geometry.boundary import Boundary

    shell = wq.Shell(wq.read_step(FIXTURES / "shoe_last.step"))
    bottom, edges = shoe_last_boundary(shell)
    b = Boundary(shell, edges)
    side = None
    for cand in ("left", "right"):
        fr = b.start_frames(b.equispaced(8), cand)
        if np.all(fr.face != bottom):
            side = cand
    frames = b.start_frames(b.equispaced(count), side)
    geodesic_fan(shell, edges, 5.0, count=4, side=side)  # warm the compiled kernels (both tracers)
    Tracer(shell, compiled=False).trace(frames.face[:4], frames.uv[:4], frames.direction[:4], np.full(4, 5.0))
    t = time.perf_counter()
    ref = Tracer(shell, 1e-13).trace(frames.face, frames.uv, frames.direction, np.full(count, length))
    t_ref = time.perf_counter() - t
    rows = []
    step = 0.1
    t = time.perf_counter()
    numpy_fan = Tracer(shell, compiled=False).trace(frames.face, frames.uv, frames.direction, np.full(count, length))
    t_np = time.perf_counter() - t
    err_np = max(float(np.linalg.norm(g.end - r.end)) for g, r in zip(numpy_fan, ref))
    t = time.perf_counter()
    eul = [
        trace_euler(shell, int(f), uv, d, length, step=step)
        for f, uv, d in zip(frames.face, frames.uv, frames.direction)
    ]
    t_eu = time.perf_counter() - t
    err_eu = max(float(np.linalg.norm(g.end - r.end)) for g, r in zip(eul, ref))
    for tol in (1e-9, 1e-6):
        times = []
        for _ in range(5):  # the best of five: the fan is short enough for timer noise to show
            t = time.perf_counter()
            fan = geodesic_fan(shell, edges, length, count=count, side=side, tol=tol)
            times.append(time.perf_counter() - t)
        t_rk = min(times)
        err_rk = max(float(np.linalg.norm(g.end - r.end)) for g, r in zip(fan, ref))
        crossings = float(np.mean([np.count_nonzero(np.diff(g.faces) != 0) for g in fan]))
        steps = float(np.mean([len(g.points) for g in fan]))
        rows.append(
            {
                "name": f"geodesic fan {count} x {length:g} mm (rk tol {tol:g})",
                "size": count,
                "ours_s": t_rk,
                "baseline": f"euler step {step} mm",
                "baseline_s": t_eu,
                "ratio": t_eu / t_rk,
                "error_ours": err_rk,
                "error_baseline": err_eu,
                "note": f"shoe last, fan from the feather line (edges {edges}, side {side}); {crossings:.2f} seam crossings "  # noqa: E501
                f"and {steps:.0f} recorded points per geodesic; error = max end-point distance (mm) to rk at tol "
                f"1e-13 (reference traced in {t_ref:.2f} s); error ratio euler/rk = {err_eu / max(err_rk, 1e-300):.3g}; "  # noqa: E501
                f"median of 5 runs {np.median(times):.3f} s",
            }
        )
        if tol == 1e-9:
            t_tr = t_trace(shell, frames, length)
            rows.append(
                {
                    "name": f"  same fan, traced only (rk tol {tol:g})",
                    "size": count,
                    "ours_s": t_tr,
                    "baseline": "numpy lockstep rk",
                    "baseline_s": t_np,
                    "ratio": t_np / t_tr,
                    "error_ours": err_rk,
                    "error_baseline": err_np,
                    "note": "the compiled tracer against the numpy lockstep tracer it mirrors (same steps; "
                    "geodesic_fan adds the start frames and the fold search)",
                }
            )
    return rows


def t_trace(shell, frames, length) -> float:
    """Best of five: the compiled tracer alone on the fan's start frames."""
    from ..geodesics.tracer import Tracer

    best = np.inf
    for _ in range(5):
        t = time.perf_counter()
        Tracer(shell).trace(frames.face, frames.uv, frames.direction, np.full(len(frames.face), length))
        best = min(best, time.perf_counter() - t)
    return best
