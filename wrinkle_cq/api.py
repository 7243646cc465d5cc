"""The wrinkle operators end to end (Python way in): shape in, :class:`WrinkleResult` out.

``parametric_wrinkle`` is the paper's §3 operator: fan of geodesics from C (``geodesics``),
(s, t) grid (``region``), displacement (``parametric``), B-spline patch (``rebuild``) and,
unless ``patch_only``, the shell with the region replaced by the patch (``splice``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps

from .errors import GeometryError, ParameterError
from .geodesics import Fan, _Tracer, _shell_of
from .io import to_cq
from .parametric import DECAYS, check_parameters, displacement
from .rebuild import fit_patch, max_deviation
from .region import region_from_fan


@dataclass
class WrinkleResult:
    """``shape``: the wrinkled shell (CadQuery shape; the patch alone with ``patch_only``),
    ``patch``: the wrinkled B-spline face (CadQuery Face), ``report``: a dict in the
    DESIGN.md report schema."""

    shape: Any
    patch: Any
    report: dict = field(default_factory=dict)


def _area(shape) -> float:
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(getattr(shape, "wrapped", shape), props)
    return float(props.Mass())


def _curve_through(points):
    import cadquery as cq

    pts = [cq.Vector(*p) for p in points]
    keep = [pts[0]] + [q for p, q in zip(pts, pts[1:]) if (q - p).Length > 1e-9]
    return cq.Edge.makeSpline(keep)


def parametric_wrinkle(shape, edges, amplitude, extent, count, *, side: str = "auto", decay: str = "linear",
                       phase: float = 0.0, tolerance: float = 0.01, samples_per_wave: int = 16,
                       samples_t: int | None = None, patch_only: bool = False, method: str = "rk") -> WrinkleResult:
    """Wrinkles ``w = decay(t/e) a sin(2 pi n s / L + phase) N`` along the edge chain ``edges``.

    Parameters
    ----------
    shape : CadQuery/build123d/OCP shape with the faces carrying C
    edges : edge indices (``wrinkle-cq inspect``), edge objects, or a curve to project
    amplitude, extent : a and e in mm (> 0); count : n, wrinkles along C (integer on a loop)
    side : ``auto`` (into the surface from a free edge), ``left``, ``right``, or ``both`` (an
        interior curve: wrinkles on both sides, two patches sewn along C)
    decay : ``linear`` (the paper) or ``smooth`` (C2, meets the surface tangentially)
    tolerance : mm; the fitted patch must be within it at check points not used for fitting
    samples_per_wave : samples along C per wavelength L/n (>= 16 by default)
    patch_only : return the patch face alone instead of the spliced shell
    method : geodesics by ``rk`` (lockstep DOP853) or the paper's ``euler`` (baseline, for benchmarks)

    Returns
    -------
    WrinkleResult
    """
    t0 = time.perf_counter()
    timings = {}
    shell = _shell_of(shape)
    if decay not in DECAYS:
        raise ParameterError(f"decay must be one of {', '.join(DECAYS)}, got {decay!r}")
    from .boundary import make_boundary

    b = make_boundary(shell, edges)
    a, e, n = check_parameters(amplitude, extent, count, b.closed)
    if not np.isfinite(tolerance) or tolerance <= 0:
        raise ParameterError(f"tolerance must be > 0 mm, got {tolerance}")
    chain = list(b.chain.edges) if hasattr(b, "chain") else []
    interior = [ei for ei in chain if len(shell.edge_faces[ei]) > 1]
    if interior and side != "both":
        raise ParameterError(
            f"edge {interior[0]} is interior (faces {shell.edge_faces[interior[0]]}): a one-sided wrinkle there would "
            "tear the surface; use side='both'")
    if side == "both" and not interior:
        raise ParameterError("side='both' is for interior curves; this boundary is a free edge: use side='auto'")
    if side == "both" and not chain:
        raise ParameterError("side='both' needs C as edges of the shell (a projected curve does not cut it)")
    sides = ["left", "right"] if side == "both" else [side]
    wavelength = b.length / n
    N = int(np.ceil(samples_per_wave * n)) + (0 if b.closed else 1)
    N = max(N, int(np.ceil(b.length / max(wavelength / samples_per_wave, 0.25))))
    M = int(samples_t) if samples_t else max(11, int(np.ceil(e / 1.0)) + 1)
    if wavelength / samples_per_wave <= tolerance:
        raise ParameterError(f"count {n:g} gives a wavelength of {wavelength:.4g} mm: below the tolerance "
                             f"{tolerance} mm x {samples_per_wave} samples; use fewer wrinkles")
    if method not in ("rk", "euler"):
        raise ParameterError(f"method must be 'rk' or 'euler', got {method!r}")
    tracer = _Tracer(shell, 1e-9, 5.0)

    def trace(fr, count):
        if method == "rk":
            return tracer.trace(fr.face, fr.uv, fr.direction, np.full(count, e))
        from .geodesic_euler import trace_euler

        return [trace_euler(shell, int(f), uv, d, e, step=0.1) for f, uv, d in zip(fr.face, fr.uv, fr.direction)]

    from .geodesics import fold_distance

    s = b.equispaced(N)
    ds = b.length / N if b.closed else b.length / (N - 1)
    s_mid = (s + 0.5 * ds)[: N if b.closed else N - 1]
    fans, surfs, devs, nchk = [], [], [], 0
    warnings: list[str] = []
    for sd in sides:
        t0s = time.perf_counter()
        fan = Fan(trace(b.start_frames(s, sd), N), s=s, side=sd, boundary=b)
        fan.fold_distance, fan.fold_pair = fold_distance(fan, closed=b.closed)
        timings[f"fan {sd}"] = time.perf_counter() - t0s
        if fan.fold_distance is not None and fan.fold_distance < e:
            raise GeometryError(f"extent {e:g} mm folds at {fan.fold_distance:.1f} mm on this surface "
                                f"(neighbouring geodesics cross); use <= {np.floor(fan.fold_distance * 10) / 10:g} mm")
        short = [(si, g) for si, g in zip(s, fan) if g.length < e - 1e-9]
        if short:
            si, g = min(short, key=lambda x: x[1].length)
            msg = (f"{len(short)} geodesic(s) from C reach a free boundary before the extent {e:g} mm (the shortest, "
                   f"from s = {si:.1f} mm, at {g.length:.2f} mm)")
            if not patch_only:
                raise GeometryError(f"{msg}: the region cannot be cut out of the shell there; use extent <= "
                                    f"{np.floor(g.length * 10) / 10:g} mm, or patch_only (--patch-only)")
            warnings.append(f"{msg}; the decay is kept as (1 - t/e), so the patch does not meet zero there")
        t1 = time.perf_counter()
        reg = region_from_fan(fan, e, M)
        # amplitude against the local radius of curvature (a larger bulge would self-intersect)
        kmax = 0.0
        for fv in np.unique(reg.faces):
            m = reg.faces == fv
            smp = shell.surface(int(fv)).sample(reg.uv[m][:, 0], reg.uv[m][:, 1])
            kmax = max(kmax, float(np.max(np.abs(smp.H) + np.sqrt(np.maximum(smp.H ** 2 - smp.K, 0.0)))))
        if kmax > 0 and a >= 1.0 / kmax:
            raise GeometryError(f"amplitude {a:g} mm exceeds the smallest radius of curvature in the region "
                                f"({1.0 / kmax:.2f} mm): the wrinkled surface would intersect itself")
        grid = reg.points + displacement(reg, a, n, phase=phase, kind=decay)
        timings[f"region+displace {sd}"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        surf = fit_patch(grid, tolerance, closed=b.closed)
        timings[f"fit {sd}"] = time.perf_counter() - t2
        # check points not used for fitting: midway along C and along the geodesics (always rk: the truth)
        t3 = time.perf_counter()
        frm = b.start_frames(s_mid, sd)
        fan_mid = Fan(tracer.trace(frm.face, frm.uv, frm.direction, np.full(len(s_mid), e)), s=s_mid, boundary=b)
        reg_mid = region_from_fan(fan_mid, e, 2 * M - 1)
        chk = (reg_mid.points + displacement(reg_mid, a, n, phase=phase, kind=decay)).reshape(-1, 3)
        devs.append(max_deviation(surf, chk))
        nchk += len(chk)
        timings[f"check {sd}"] = time.perf_counter() - t3
        fans.append(fan)
        surfs.append(surf)
    dev = max(devs)
    if dev > tolerance:
        raise GeometryError(f"the fitted patch deviates {dev:.3g} mm from the wrinkle at check points "
                            f"(tolerance {tolerance} mm): use more samples_per_wave or a larger tolerance")
    patches = [BRepBuilderAPI_MakeFace(sf, 1e-7).Face() for sf in surfs]
    area_before = _area(shell.shape)
    t4 = time.perf_counter()
    if patch_only and len(patches) == 1:
        out, removed = patches[0], 0
    elif patch_only:
        from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing

        sew = BRepBuilderAPI_Sewing(max(2.0 * tolerance, 1e-4))
        for pf in patches:
            sew.Add(pf)
        sew.Perform()
        out, removed = sew.SewedShape(), 0
    else:
        from .offset import geodesic_offset_curve
        from .splice import splice

        cuts = []
        for sd, fan in zip(sides, fans):
            cuts += list(geodesic_offset_curve(shell, chain, e, sd, fan=fan).wire.Edges())
            if not b.closed:
                for g in (fan[0], fan[-1]):
                    cuts.append(_curve_through(g.at(np.linspace(0, e, 60))[0]))
        out, removed = splice(shell, chain, cuts, patches, tolerance)
    timings["splice+sew"] = time.perf_counter() - t4
    timings["total"] = time.perf_counter() - t0
    report = {
        "operator": "parametric",
        "parameters": {"amplitude": a, "extent": e, "count": n, "side": side, "decay": decay, "phase": phase,
                       "tolerance": tolerance, "samples": [N, M], "patch_only": patch_only},
        "boundary": {"length": b.length, "edges": chain, "closed": b.closed},
        "geodesics": [{"s": float(si), "side": f.side, "points": g.points.tolist(), "arclength": g.arclength.tolist(),
                       "faces": [int(x) for x in g.faces], "stop": g.stop} for f in fans for si, g in zip(f.s, f)],
        "fit": {"max_deviation": dev, "tolerance": tolerance, "check_points": int(nchk),
                "poles": [[sf.NbUPoles(), sf.NbVPoles()] for sf in surfs]},
        "area": {"before": area_before, "after": _area(out), "patch": sum(_area(pf) for pf in patches)},
        "faces_replaced": removed,
        "fold_distance": min([f.fold_distance for f in fans if f.fold_distance is not None], default=None),
        "warnings": warnings,
        "timings": timings,
    }
    patch_shape = patches[0] if len(patches) == 1 else _compound(patches)
    return WrinkleResult(to_cq(out), to_cq(patch_shape), report)


def _compound(shapes):
    from .io import make_compound

    return make_compound(shapes)
