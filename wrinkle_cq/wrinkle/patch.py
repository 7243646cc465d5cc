"""The back end both wrinkle operators share: region, displacement, fit, check, splice.

:func:`build` displaces the region of each side of C by ``profile(s) * decay(t/e) * N``, fits one
B-spline patch per side through the displaced grid, measures it at points not used for fitting
and, unless ``patch_only``, splices it into the shell (:mod:`wrinkle_cq.wrinkle.splice`). What
varies between the operators comes in as bundles: the :class:`Wave` (what to displace), the
:class:`Grid` (how densely) and the :class:`FitOptions` (how to fit and what to give back).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_Sewing

from ..errors import GeometryError
from ..geodesics.euler import trace_euler
from ..geodesics.fan import Fan
from ..geodesics.tracer import Tracer
from ..geometry.curves import edge_through
from .checks import check_amplitude, check_memory, checked_fan, crease_bisectors
from .offset import geodesic_offset_curve
from .parametric import displace
from .rebuild import fit_patch, fit_patch_breaks, max_deviation
from .region import region_from_fan
from .splice import splice
from .strips import cell_areas


@dataclass(frozen=True)
class Wave:
    """What to displace: ``profile`` maps arc lengths on C (mm) to a signed amplitude (mm),
    ``a_max`` is its largest magnitude, ``extent`` e (mm) and ``decay`` the profile across."""

    profile: Callable[[np.ndarray], np.ndarray]
    a_max: float
    extent: float
    decay: str


@dataclass(frozen=True)
class Grid:
    """Samples of the region: ``N`` along C, ``M`` along each geodesic."""

    N: int
    M: int


@dataclass(frozen=True)
class FitOptions:
    """How to fit and what to give back. ``tolerance`` (mm) the fit must meet at check points;
    ``patch_only``: the patch alone, not spliced; ``method``: the geodesics (``rk``/``euler``);
    ``surface_fit(grid, region)``: the surface through the displaced grid, parameterised by
    (s, t) (None: :func:`~wrinkle_cq.wrinkle.rebuild.fit_patch`); ``split(surface)``: the faces
    to sew (None: one face); ``samples_hint``: what to change when the fit misses."""

    tolerance: float
    patch_only: bool
    method: str
    surface_fit: Callable | None = None
    split: Callable | None = None
    samples_hint: str = ""


@dataclass
class Log:
    """Timings (s, by phase) and warnings collected along a run, for the report."""

    timings: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)


@dataclass
class Spliced:
    """The result of :func:`build`: ``out`` the wrinkled shell (or the patch with
    ``patch_only``), ``patches`` the patch faces, ``fans`` one per side, ``fit`` the fit report
    (None when nothing was fitted) and ``removed`` the number of faces replaced."""

    out: object
    patches: list
    fans: list
    fit: dict | None
    removed: int


def trace_fan(shell, tracer, method: str, frames, e: float) -> list:
    """The geodesics from C's start ``frames`` to length ``e`` (mm): the DOP853 tracer (``rk``)
    or the paper's first-order baseline (``euler``)."""
    if method == "rk":
        return tracer.trace(frames.face, frames.uv, frames.direction, np.full(len(frames.face), e))
    return [
        trace_euler(shell, int(f), uv, d, e, step=0.1) for f, uv, d in zip(frames.face, frames.uv, frames.direction)
    ]


def _interpolation_guess(surf, n_mid: int, M: int, closed: bool):
    """uv of the check points on an interpolating fit whose knots are the grid's parameters
    (one knot per grid row and column): midway between rows, at and midway between columns;
    None for another knot layout (the projection then seeds itself)."""
    uk = np.array([surf.UKnot(i) for i in range(1, surf.NbUKnots() + 1)])
    vk = np.array([surf.VKnot(j) for j in range(1, surf.NbVKnots() + 1)])
    if len(uk) != n_mid + 1 or len(vk) != M:
        return None
    u_mid = 0.5 * (uk[:-1] + uk[1:])
    v2 = np.empty(2 * M - 1)
    v2[0::2], v2[1::2] = vk, 0.5 * (vk[:-1] + vk[1:])
    return np.column_stack([np.repeat(u_mid, len(v2)), np.tile(v2, n_mid)])


def crease_blend(reg, bisector):
    """The region with its displacement directions blended from the bisector of the two
    sides' normals on C (t = 0) to the face normal at the extent:
    ``normalize(N(P) + (1 - t/e) (N_bis(s) - N_C(s)))``. Both patches of an interior C then
    move C the same way (no tear at a crease); on a smooth C (N_bis = N_C) nothing changes."""
    w = (1.0 - np.clip(reg.tt / reg.extent, 0.0, 1.0))[..., None]
    d = reg.normals + w * (bisector - reg.normals[:, 0])[:, None, :]
    return replace(reg, normals=d / np.linalg.norm(d, axis=2)[..., None])


def side_fans(setup, N: int, e: float, method: str, patch_only: bool, log: Log) -> list:
    """One checked fan per side of C at ``N`` equispaced stations, geodesics of length ``e`` mm."""
    b, tracer, s = setup.b, Tracer(setup.shell), setup.b.equispaced(N)
    fans = []
    for sd in setup.sides:
        t0 = time.perf_counter()
        fans.append(
            checked_fan(
                trace_fan(setup.shell, tracer, method, b.start_frames(s, sd), e), s, sd, b, e, patch_only, log.warnings
            )
        )
        log.timings[f"fan {sd}"] = time.perf_counter() - t0
    return fans


def side_regions(setup, fans: list, e: float, M: int) -> list:
    """The (s, t) grid of each side's fan with ``M`` samples along the geodesics; on an
    interior C wrinkled on both sides, with the displacement directions blended from the
    crease's bisector (:func:`crease_blend`)."""
    regs = [region_from_fan(fan, e, M) for fan in fans]
    bis = crease_bisectors(setup.b, setup.sides, {"grid": np.asarray(fans[0].s, dtype=float)})
    return [crease_blend(r, bis["grid"]) for r in regs] if bis else regs


def _st_guess(reg_mid) -> np.ndarray:
    """The check points' (s, t): the parameters of a fit parameterised by (s, t) itself."""
    return np.column_stack([np.repeat(reg_mid.s, reg_mid.tt.shape[1]), reg_mid.tt.ravel()])


def _checked_fit(surf, grid, reg, reg_mid, wave: Wave, opts: FitOptions, closed: bool, n_mid: int, M: int):
    """The fitted patch ``surf`` of one side measured against the wrinkle at the check points
    ``reg_mid``: the patch (or a better refit), its largest deviation (mm), how it was fitted (for
    the report) and the number of check points."""
    chk = (reg_mid.points + displace(reg_mid, wave.profile(reg_mid.s), wave.decay)).reshape(-1, 3)
    tol = opts.tolerance
    # only points that could fail the tolerance need the slow exact recheck
    if opts.surface_fit is not None:  # the break-aware fit is parameterised by (s, t) itself
        return surf, max_deviation(surf, chk, _st_guess(reg_mid), recheck_above=0.5 * tol), "(s, t) breaks", len(chk)
    dev = max_deviation(surf, chk, _interpolation_guess(surf, n_mid, M, closed), recheck_above=0.5 * tol)
    if dev <= tol or closed:
        return surf, dev, "interpolate", len(chk)
    # OCCT's grid interpolation (GeomAPI_PointsToBSplineSurface) can overshoot 1 mm in an end span
    # of a smooth, regular grid (seen beside C's ends on the bundled upper); the not-a-knot
    # interpolant at the grid's own (s, t) then fits it: take the better
    alt = fit_patch_breaks(
        grid,
        np.asarray(reg.s, dtype=float),
        np.asarray(reg.t, dtype=float),
        np.array([reg.s[0], reg.s[-1]], dtype=float),
    )
    dev_alt = max_deviation(alt, chk, _st_guess(reg_mid), recheck_above=0.5 * tol)
    if dev_alt < dev:
        return alt, dev_alt, "not-a-knot (s, t)", len(chk)
    return surf, dev, "interpolate", len(chk)


def _cut_and_splice(setup, fans, patches, e: float, tolerance: float, region_area: float):
    """The shell with the region cut out along its offset curves (and end geodesics) and the
    patches sewn in; and the number of faces replaced."""
    shell, b = setup.shell, setup.b
    cuts = []
    for sd, fan in zip(setup.sides, fans):
        cuts += geodesic_offset_curve(shell, b, e, sd, fan=fan).edges
        if not b.closed:
            for g in (fan[0], fan[-1]):
                cuts.append(edge_through(g.at(np.linspace(0, e, 60))[0]))
    # a curve kept on the surface (not an edge): the region is found from points of C
    seeds = None if setup.chain else b.sample(np.linspace(0.1, 0.9, 5) * b.length).point
    return splice(shell, setup.chain, cuts, patches, tolerance, region_area=region_area, seed_points=seeds)


def _output(setup, fans, patches, e: float, opts: FitOptions, region_area: float):
    """What :func:`build` gives back and the number of faces replaced: with ``patch_only`` the
    patch face (several sewn into one shape), else the shell with the region replaced
    (:func:`_cut_and_splice`)."""
    if opts.patch_only and len(patches) == 1:
        return patches[0], 0
    if opts.patch_only:
        sew = BRepBuilderAPI_Sewing(max(2.0 * opts.tolerance, 1e-4))
        for pf in patches:
            sew.Add(pf)
        sew.Perform()
        return sew.SewedShape(), 0
    return _cut_and_splice(setup, fans, patches, e, opts.tolerance, region_area)


def build(
    setup, wave: Wave, grid: Grid, opts: FitOptions, log: Log, *, fans=None, regions=None, raise_on_fit: bool = True
) -> Spliced | None:
    """Displace, fit, check and splice the wrinkle region on each of ``setup.sides``.

    ``fans``: the fans already traced at ``grid.N`` stations (one per side), else traced here;
    ``regions``: their :func:`side_regions` (else made here).
    Returns the :class:`Spliced` result, or None when the fit misses the tolerance and not
    ``raise_on_fit`` (the caller refines the grid)."""
    shell, b, sides, e, N, M = setup.shell, setup.b, setup.sides, wave.extent, grid.N, grid.M
    check_memory(N, M, len(sides))
    tracer = Tracer(shell)
    timings = log.timings
    s = b.equispaced(N)
    ds = b.length / N if b.closed else b.length / (N - 1)
    s_mid = (s + 0.5 * ds)[: N if b.closed else N - 1]
    out_fans, surfs, devs, nchk, region_area, fit_methods = [], [], [], 0, 0.0, []
    # both sides of an interior C: one displacement direction on C itself
    bisector = crease_bisectors(b, sides, {"grid": s, "check": s_mid})
    if fans is None:
        fans = side_fans(setup, N, e, opts.method, opts.patch_only, log)
    if regions is None:
        t1 = time.perf_counter()
        regions = side_regions(setup, fans, e, M)
        timings["region"] = time.perf_counter() - t1
    for i, sd in enumerate(sides):
        fan, reg = fans[i], regions[i]
        t1 = time.perf_counter()
        check_amplitude(shell, reg, wave.a_max)
        region_area += float(cell_areas(reg.points).sum())
        displaced = reg.points + displace(reg, wave.profile(reg.s), wave.decay)
        timings[f"region+displace {sd}"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        if opts.surface_fit is not None:
            surf = opts.surface_fit(displaced, reg)
        else:
            surf = fit_patch(displaced, opts.tolerance, closed=b.closed)
        timings[f"fit {sd}"] = time.perf_counter() - t2
        # check points not used for fitting: midway along C and along the geodesics (always rk: the truth)
        t3 = time.perf_counter()
        frm = b.start_frames(s_mid, sd)
        fan_mid = Fan(tracer.trace(frm.face, frm.uv, frm.direction, np.full(len(s_mid), e)), s=s_mid, boundary=b)
        reg_mid = region_from_fan(fan_mid, e, 2 * M - 1)
        if bisector:
            reg_mid = crease_blend(reg_mid, bisector["check"])
        surf, dev_side, how, n_chk = _checked_fit(surf, displaced, reg, reg_mid, wave, opts, b.closed, len(s_mid), M)
        timings[f"check {sd}"] = time.perf_counter() - t3
        fit_methods.append(how)
        devs.append(dev_side)
        nchk += n_chk
        out_fans.append(fan)
        surfs.append(surf)
    dev = max(devs)
    if dev > opts.tolerance and not raise_on_fit:
        return None
    if dev > opts.tolerance:
        raise GeometryError(
            f"the fitted patch deviates {dev:.3g} mm from the wrinkle at check points "
            f"(tolerance {opts.tolerance} mm): {opts.samples_hint or 'raise the samples or the tolerance'}"
        )
    if opts.split is not None:  # one C2 face per piece between the kinks (sewing C0 faces is fragile)
        surfs = [pc for sf in surfs for pc in opts.split(sf)]
    patches = [BRepBuilderAPI_MakeFace(sf, 1e-7).Face() for sf in surfs]
    t4 = time.perf_counter()
    out, removed = _output(setup, out_fans, patches, e, opts, region_area)
    timings["splice+sew"] = time.perf_counter() - t4
    fit = {
        "max_deviation": dev,
        "tolerance": opts.tolerance,
        "check_points": int(nchk),
        "method": fit_methods,
        "poles": [[sf.NbUPoles(), sf.NbVPoles()] for sf in surfs],
    }
    return Spliced(out, patches, out_fans, fit, removed)
