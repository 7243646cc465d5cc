"""``surface``: vectorised point+D1+D2 on the shoe-last faces vs the per-point OCP loop."""

from __future__ import annotations

import time

import numpy as np

from . import FIXTURES


def _ocp_loop(fs, u, v):
    """The baseline: one ``BRepAdaptor_Surface.D2`` call per point, results into numpy."""
    return fs.reference_derivatives(u, v, 2)


def bench_surface() -> list[dict]:
    import wrinkle_cq as wq

    from ..geometry.surface import FaceSurface

    shape = wq.read_step(FIXTURES / "shoe_last.step")
    faces = [FaceSurface(f) for f in wq.faces_of(shape)]
    rng = np.random.default_rng(0)
    rows = []
    # warm the compiled kernels (numba cache) outside the timing
    for fs in faces:
        fs.derivatives(np.array([fs.uv_bounds[0]]), np.array([fs.uv_bounds[2]]), 2)
        fs.derivatives(np.full(40000, fs.uv_bounds[0]), np.full(40000, fs.uv_bounds[2]), 2)  # parallel kernel
    n_ref = 20000
    for n in (10**4, 10**5, 10**6):
        per_face = n // len(faces)
        uvs = []
        for fs in faces:
            u0, u1, v0, v1 = fs.uv_bounds
            uvs.append((rng.uniform(u0, u1, per_face), rng.uniform(v0, v1, per_face)))
        ours = np.inf
        for _ in range(3):  # best of three (first-touch memory and dispatch effects)
            t = time.perf_counter()
            outs = [fs.derivatives(u, v, 2) for fs, (u, v) in zip(faces, uvs)]
            ours = min(ours, time.perf_counter() - t)
        m = min(per_face, n_ref // len(faces))
        t = time.perf_counter()
        refs = [_ocp_loop(fs, u[:m], v[:m]) for fs, (u, v) in zip(faces, uvs)]
        base = (time.perf_counter() - t) / (m * len(faces)) * (per_face * len(faces))  # scaled to n points
        err = 0.0
        for D, R in zip(outs, refs):
            for i in range(3):
                for j in range(3 - i):
                    err = max(err, float(np.abs(D[i, j, :m] - R[i, j]).max()))
        rows.append(
            {
                "name": f"surface point+D1+D2 ({len(faces)} faces)",
                "size": per_face * len(faces),
                "ours_s": ours,
                "baseline": "per-point OCP D2 loop",
                "baseline_s": base,
                "ratio": base / ours,
                "error_ours": err,
                "error_baseline": 0.0,
                "note": f"ours {ours / (per_face * len(faces)) * 1e6:.3f} us/pt, baseline {base / (per_face * len(faces)) * 1e6:.3f} us/pt "  # noqa: E501
                f"(baseline timed on {m * len(faces)} points and scaled, ours best of 3); error = max abs difference "
                f"of point, D1, D2 (mm per parameter unit^k)",
            }
        )
    return rows
