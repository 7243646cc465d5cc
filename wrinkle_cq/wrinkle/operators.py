"""The wrinkle operators end to end (Python way in): shape in, :class:`WrinkleResult` out.

``parametric_wrinkle`` is the paper's §3 operator, ``energy_wrinkle`` its §4 operator. Both
start from a :class:`~wrinkle_cq.wrinkle.setup.Setup` (the shell component holding C, the
boundary, the sides: :mod:`~wrinkle_cq.wrinkle.setup`), describe their displacement as a
:class:`~wrinkle_cq.wrinkle.patch.Wave` and hand it to the shared back end
(:func:`wrinkle_cq.wrinkle.patch.build`: fan of geodesics, (s, t) grid, displacement, B-spline
patch and, unless ``patch_only``, the shell with the region replaced by the patch); the report
is :func:`wrinkle_cq.wrinkle.report.common_report` plus each operator's own fields.

Size: both operators' pipelines end to end (about 540 lines under ``ruff format``); issue 27
lists them to split (the energy operator's material model and report as their own module).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..geodesics.tracer import Tracer
from ..validation import check_count, check_number, positive
from .checks import check_memory, checked_fan, curvature_limit
from .energy import pave, sine_amplitude
from .material import MODELS, closed_grid, flipped, measured_increase, piece_areas, solve_amplitude, zero_pieces
from .parametric import WaveProfile, check_parameters, displace
from .parametric import taper as taper_window
from .patch import FitOptions, Grid, Log, Spliced, Wave, build, side_fans, side_regions, trace_fan
from .rebuild import fit_patch_breaks, split_at_breaks
from .report import WrinkleResult, common_report, curve_of, result
from .setup import prepare
from .strips import strips_from_fan

# A fit that misses the tolerance is rebuilt on a finer grid before it is refused: factors
# (along C, along the geodesics) of the first grid, tried in this order. The bound is the last
# one: 4x the samples along C, 2x along the geodesics (2M - 1 keeps the first grid's rows).
REFINEMENTS = ((1, 1), (2, 1), (2, 2), (4, 2))


def _refined_build(setup, wave, N: int, M: int, opts: FitOptions, log: Log):
    """:func:`~wrinkle_cq.wrinkle.patch.build` on the grid N x M (N along C, M along the
    geodesics), refined by :data:`REFINEMENTS` while the fit misses ``opts.tolerance`` (mm); a
    finer grid than the machine's memory holds is not tried. Returns ``(spliced, (N, M) used,
    [[N, M], ...] tried)``; a miss on the last grid is refused
    (:class:`~wrinkle_cq.errors.GeometryError`) naming what else to change."""
    closed, sides = setup.b.closed, len(setup.sides)
    grids = []
    for fc, fm in REFINEMENTS:
        Nr, Mr = (N if closed else N - 1) * fc + (0 if closed else 1), (M - 1) * fm + 1
        try:
            check_memory(Nr, Mr, sides)
        except ParameterError:
            if not grids:
                raise
            break
        grids.append((Nr, Mr, fc, fm))
    for level, (Nr, Mr, fc, fm) in enumerate(grids):
        last = level == len(grids) - 1
        bound = (
            "the finest grid this machine's memory holds"
            if len(grids) < len(REFINEMENTS)
            else f"{fc}x and {fm}x the first grid, the bound"
        )
        o = FitOptions(
            opts.tolerance,
            opts.patch_only,
            opts.method,
            opts.surface_fit,
            opts.split,
            samples_hint=f"raise the tolerance, or lower the amplitude or count (the samples were refined up "
            f"to {Nr} along C and {Mr} along the geodesics, {bound})",
        )
        spliced = build(setup, wave, Grid(Nr, Mr), o, log, raise_on_fit=last)
        if spliced is not None:
            if level:
                log.warnings.append(f"the fit missed the tolerance on {N} x {M} samples: refined to {Nr} x {Mr}")
            return spliced, (Nr, Mr), [list(g[:2]) for g in grids[: level + 1]]
    raise AssertionError("unreachable: the last grid raises on a miss")


def parametric_wrinkle(
    shape: Any,
    edges: Any,
    amplitude: float,
    extent: float,
    count: int,
    *,
    side: str = "auto",
    decay: str = "linear",
    phase: float = 0.0,
    tolerance: float = 0.01,
    samples_per_wave: int = 16,
    samples_t: int | None = None,
    patch_only: bool = False,
    method: str = "rk",
    curve_tolerance: float = 1.0,
    taper: float | None = None,
    amplitude_variation: float = 0.0,
    spacing_variation: float = 0.0,
    seed: int = 0,
) -> WrinkleResult:
    """Wrinkles ``w = decay(t/e) a sin(2 pi n s / L + phase) N`` along C.

    Parameters
    ----------
    shape : CadQuery/build123d/OCP shape with the faces carrying C
    edges : C: edge indices (``wrinkle-cq inspect``) or edge objects of the shape; or a curve
        (an edge or wire not of the shape, a STEP/IGES/BREP file of curves,
        :class:`~wrinkle_cq.geometry.curves.Through` points, a :class:`~wrinkle_cq.geometry.curves.Section`),
        projected onto the shape and imprinted (:mod:`wrinkle_cq.wrinkle.imprint`)
    amplitude, extent : a and e in mm (> 0); count : n, wrinkles along C (integer on a loop)
    side : ``auto`` (into the surface from a free edge; both sides for a curve), ``left``,
        ``right``, or ``both`` (an interior curve: wrinkles on both sides, two patches sewn
        along C)
    decay : ``linear`` (the paper) or ``smooth`` (C2, meets the surface tangentially)
    tolerance : mm; the fitted patch must be within it at check points not used for fitting
    samples_per_wave : samples along C per wavelength L/n (>= 16 by default)
    patch_only : return the patch face alone instead of the spliced shell
    method : geodesics by ``rk`` (lockstep DOP853) or the paper's ``euler`` (baseline, for benchmarks)
    curve_tolerance : mm; a curve C farther than this from the shell is refused
    taper : mm, the length at each open end of C over which the wrinkles fade in
        (:func:`~wrinkle_cq.wrinkle.parametric.taper`: value, slope and curvature 0 at the end). None
        (default): one wavelength L/n at an end that lies inside the surface (a curve that
        stops short of the free boundary), half a wavelength at an end pulled back off the free
        boundary (:mod:`wrinkle_cq.wrinkle.imprint`), none at an end on the free boundary
    amplitude_variation, spacing_variation : per-wrinkle random variation of the amplitude
        (fraction, <= 0.9) and of the wavelength (fraction, <= 0.5), drawn with ``seed``
        (:class:`~wrinkle_cq.wrinkle.parametric.WaveProfile`); listed wrinkle by wrinkle in the report

    Returns
    -------
    WrinkleResult
    """
    t0 = time.perf_counter()
    log = Log()
    setup = prepare(shape, edges, side, decay, tolerance, method, curve_tolerance, patch_only, extent)
    b = setup.b
    a, e, n = check_parameters(amplitude, extent, count, b.closed)
    tapers = setup.tapers(taper, b.length / n)
    wave_ = WaveProfile(
        b.length,
        n,
        a,
        b.closed,
        phase,
        tapers,
        check_number("amplitude_variation", amplitude_variation),
        check_number("spacing_variation", spacing_variation),
        check_number("seed", seed),
    )
    # a loop given as a curve: the wave starts where the user's curve does, not at the chain's vertex
    s0 = setup.curve.get("start_offset", 0.0) if setup.curve else 0.0

    def profile(x):
        return wave_(np.asarray(x, dtype=float) - s0)

    wavelength = b.length / n
    samples_per_wave = check_count("samples_per_wave", samples_per_wave, 2)
    M = check_count("samples_t", samples_t, 2) if samples_t else max(11, int(np.ceil(e / 1.0)) + 1)
    if wavelength / samples_per_wave <= tolerance:
        raise ParameterError(
            f"count {n:g} gives a wavelength of {wavelength:.4g} mm: its {samples_per_wave} samples "
            f"would be {wavelength / samples_per_wave:.3g} mm apart, below the tolerance {tolerance} "
            "mm; use fewer wrinkles (or fewer samples_per_wave)"
        )
    N = int(np.ceil(samples_per_wave * n)) + (0 if b.closed else 1)
    N = max(N, int(np.ceil(b.length / max(wavelength / samples_per_wave, 0.25))))
    spliced, (N, M), tried = _refined_build(
        setup, Wave(profile, wave_.max_amplitude, e, decay), N, M, FitOptions(tolerance, patch_only, method), log
    )
    log.timings["total"] = time.perf_counter() - t0
    params = {
        "amplitude": a,
        "extent": e,
        "count": n,
        "side": side,
        "decay": decay,
        "phase": phase,
        "tolerance": tolerance,
        "samples": [N, M],
        "samples_tried": tried,
        "patch_only": patch_only,
        **wave_.report(s0),
    }
    report = common_report("parametric", params, setup, spliced, log.timings, log.warnings)
    return result(spliced, report, setup, patch_only)


KSTARS = ("gauss-bonnet", "quadrature", "absolute")
SIGNS = ("alternate", "outward", "inward")


def _half_waves(s, L, closed, bounds, amps, signs):
    """Signed profile (mm) at arc lengths ``s``: on paving p (C from ``bounds[p]`` to
    ``bounds[p+1]``) the half-wave ``sign_p a_p sin(pi (s - S_p) / L_p)``."""
    s = np.mod(s, L) if closed else np.asarray(s, dtype=float)
    p = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(amps) - 1)
    x = (s - bounds[p]) / (bounds[p + 1] - bounds[p])
    return signs[p] * amps[p] * np.sin(np.pi * np.clip(x, 0.0, 1.0))


def _strip_sums(per_side):
    """K (Gauss-Bonnet), K by quadrature, ∬|K|, LG, LO and areas per strip; for both sides of C
    the union of the two sides' strips (K summed, LO the mean of the two offsets)."""
    st = per_side[0]
    if len(per_side) == 2:
        o = per_side[1]
        return (
            st.K + o.K,
            st.K_quadrature + o.K_quadrature,
            st.K_abs + o.K_abs,
            st.LG,
            0.5 * (st.LO + o.LO),
            st.area + o.area,
        )
    return st.K, st.K_quadrature, st.K_abs, st.LG, st.LO, st.area


def _pavings(paving, Kstar, LG, LO, area, beta: float, sign: str) -> list[dict]:
    """Per paving: its strips, K*, LG, LO (mm), area (mm²), the stretched length
    ``L'_G = beta K* (L_G + L_O) + L_G``, the amplitude of the half-wave of that arc length (the
    paper's, ``amplitude_paper``; ``amplitude`` until the material-exact one replaces it), its
    sign and the extra material it must take up, ``beta K* area`` (the target, mm²)."""
    out = []
    for p, (i, j) in enumerate(paving.segments):
        kp, lg, lo, ar = (float(np.sum(x[i : j + 1])) for x in (Kstar, LG, LO, area))
        stretched = beta * kp * (lg + lo) + lg
        sg = {"alternate": 1 if p % 2 == 0 else -1, "outward": 1, "inward": -1}[sign]
        out.append(
            {
                "first": int(i),
                "last": int(j),
                "K": kp,
                "LG": lg,
                "LO": lo,
                "area": ar,
                "stretched_length": stretched,
                "amplitude_paper": sine_amplitude(lg, stretched),
                "sign": sg,
                "area_increase_predicted": beta * kp * ar,
            }
        )
        out[-1]["amplitude"] = out[-1]["amplitude_paper"]
    return out


def energy_wrinkle(
    shape: Any,
    edges: Any,
    extent: float,
    strips: int = 30,
    beta: float | None = None,
    threshold: float | None = None,
    *,
    side: str = "auto",
    sign: str = "alternate",
    solver: str = "dp",
    kstar: str = "gauss-bonnet",
    decay: str = "linear",
    tolerance: float = 0.01,
    sub: int = 8,
    samples_t: int | None = None,
    patch_only: bool = False,
    method: str = "rk",
    curve_tolerance: float = 1.0,
    taper: float | None = None,
    amplitude_model: str = "material",
) -> WrinkleResult:
    """Surface-energy wrinkles (paper §4): how many wrinkles a flat, inelastic sheet forms over
    the region of extent ``extent`` (mm) beside C, and how tall.

    1. ``strips + 1`` geodesics of length e from equispaced points of C cut the region into
       strips; each gets ``K*`` (dimensionless), LG and LO (mm), see :mod:`wrinkle_cq.wrinkle.strips`.
    2. :func:`~wrinkle_cq.wrinkle.energy.pave` merges contiguous strips into pavings of least total
       ``F = beta K* (LG + LO)`` with ``K* >= threshold`` each.
    3. Each paving gets one half-wave ``a_p sin(pi s / L_G,p)`` along C, decaying along the
       geodesics as in :func:`parametric_wrinkle`; then the same rebuild and splice. Its
       amplitude (``amplitude_model``): ``material`` (default) the least one whose piece of the
       rebuilt patch grows by the paving's extra material ``beta K* A`` (mm²;
       :mod:`~wrinkle_cq.wrinkle.material`); ``paper`` the paper's, whose half-wave along C has
       the arc length ``L'_G = beta K* (L_G + L_O) + L_G`` (:func:`~wrinkle_cq.wrinkle.energy.sine_amplitude`).

    Parameters
    ----------
    strips : number of strips (>= 1)
    beta : material coefficient (> 0): the relative area increase per unit K*
    threshold : least K* of a paving (>= 0; the material's stiffness: higher, fewer wrinkles)
    side : ``auto`` / ``left`` / ``right``, or ``both`` for an interior C: strip k is then the
        union of the strips on the two sides (K* summed, LO the mean of the two offsets)
    sign : ``alternate`` (neighbouring pavings bulge to opposite sides, 2 pavings = 1 wrinkle as
        the paper counts), ``outward`` (all along +N, the face normal: for a solid's shell,
        away from the mold, as leather cannot enter it) or ``inward`` (-N)
    kstar : which integral drives the paving: ``gauss-bonnet`` (default, |∬K dA| per strip by
        Gauss-Bonnet, the paper's method), ``quadrature`` (|∬K dA| by quadrature) or
        ``absolute`` (∬|K| dA by quadrature). Per strip |∬K| equals ∬|K| wherever K keeps its
        sign across the strip; Gauss-Bonnet needs only points and tangents on the strip's
        boundary, so it does not depend on the faces' parametrisations or second derivatives.
    sub : geodesics per strip (even; refine the polylines and the rebuild grid)
    decay, tolerance, patch_only, method, curve_tolerance : as in :func:`parametric_wrinkle`;
        ``edges`` too takes any curve
    taper : mm at each open end of C (as in :func:`parametric_wrinkle`); None (default): the
        first (last) paving's length at an end inside the surface, none on the free boundary
    amplitude_model : ``material`` or ``paper`` (step 3). Either way each paving reports its
        target (``area_increase_predicted``, mm²), both amplitudes (``amplitude_paper``,
        ``amplitude``, mm) and ``area_increase_measured`` (mm²), OCCT's area of its output face(s)
        less that of the same spline through the unmoved grid. ``material`` with ``sign=
        "alternate"``: a paving whose side cannot take up its target below the amplitude limit
        bulges the other way (listed in ``sign_flipped``); one neither side serves (only then,
        or with ``outward``/``inward``) takes the amplitude closest to its target and is listed
        in ``unreachable``; both named in one warning line. ``wrinkles`` stays the paper's count
        (two pavings per wrinkle with alternating signs)

    Returns
    -------
    WrinkleResult ; with no feasible paving (the whole region's K* below ``threshold``) the
    region drapes without wrinkles: ``shape`` is the input shell, ``patch`` None, and the
    report says so (``wrinkles`` 0).
    """
    t0 = time.perf_counter()
    log = Log()
    e = positive("extent", extent)
    if beta is None or threshold is None:
        raise ParameterError("beta (material coefficient) and threshold (least K* of a paving) are required")
    beta, threshold = positive("beta", beta), positive("threshold", threshold, allow_zero=True)
    strips = check_count("strips", strips, 1)
    if sign not in SIGNS:
        raise ParameterError(f"sign must be one of {', '.join(SIGNS)}, got {sign!r}")
    if amplitude_model not in MODELS:
        raise ParameterError(f"amplitude_model must be one of {', '.join(MODELS)}, got {amplitude_model!r}")
    if kstar not in KSTARS:
        raise ParameterError(f"kstar must be one of {', '.join(KSTARS)}, got {kstar!r}")
    if int(sub) != sub or sub < 2 or sub % 2:
        raise ParameterError(f"sub must be an even integer >= 2, got {sub}")
    sub = int(sub)
    setup = prepare(shape, edges, side, decay, tolerance, method, curve_tolerance, patch_only, e)
    shell, b, sides = setup.shell, setup.b, setup.sides
    M = check_count("samples_t", samples_t, 3) if samples_t else max(11, int(np.ceil(e / 1.0)) + 1)
    M += 1 - M % 2  # odd: the strips' quadrature halves the grid (Richardson)
    # one fan per side serves the strips and, when dense enough along C, the rebuild grid
    q = max(sub, 2 * int(np.ceil(b.length / strips / 2.0 / 2.0)))  # <= 2 mm along C
    N = strips * q + (0 if b.closed else 1)
    check_memory(N, M, len(sides))
    s = b.equispaced(N)
    tracer = Tracer(shell)
    fans, per_side = [], []
    for sd in sides:
        t1 = time.perf_counter()
        frames = b.start_frames(s, sd)
        fan = checked_fan(trace_fan(shell, tracer, method, frames, e), s, sd, b, e, False, log.warnings)
        log.timings[f"fan {sd}"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        per_side.append(strips_from_fan(fan, frames, strips, q, e, M))
        log.timings[f"strips {sd}"] = time.perf_counter() - t2
        fans.append(fan)
    st = per_side[0]
    K, Kq, Ka, LG, LO, area = _strip_sums(per_side)
    Kstar = {"gauss-bonnet": np.abs(K), "quadrature": np.abs(Kq), "absolute": Ka}[kstar]
    t3 = time.perf_counter()
    paving = pave(Kstar, LG, LO, beta, threshold, solver=solver)
    log.timings["pave"] = time.perf_counter() - t3
    pavings = _pavings(paving, Kstar, LG, LO, area, beta, sign)
    if sign == "alternate" and b.closed and len(pavings) % 2 == 1 and len(pavings) > 1:
        log.warnings.append(f"{len(pavings)} pavings on a closed loop: the first and the last bulge to the same side")
    params = {
        "extent": e,
        "strips": strips,
        "beta": beta,
        "threshold": threshold,
        "side": side,
        "sign": sign,
        "solver": solver,
        "kstar": kstar,
        "amplitude_model": amplitude_model,
        "decay": decay,
        "tolerance": tolerance,
        "sub": sub,
        "samples": [N, M],
        "patch_only": patch_only,
    }
    energy = {
        "strips": [
            {
                "K": float(Kstar[k]),
                "K_gauss_bonnet": float(K[k]),
                "K_quadrature": float(Kq[k]),
                "K_abs": float(Ka[k]),
                "LG": float(LG[k]),
                "LO": float(LO[k]),
                "area": float(area[k]),
            }
            for k in range(strips)
        ],
        "pavings": pavings,
        "paving_cost": paving.cost,
        "wrinkles": (len(pavings) / 2.0 if sign == "alternate" else float(len(pavings))),
        "area_increase_predicted": float(sum(p["area_increase_predicted"] for p in pavings)),
    }
    if not pavings:
        log.timings["total"] = time.perf_counter() - t0
        log.warnings.append(
            f"no paving reaches the threshold {threshold:g} (total K* {float(Kstar.sum()):.4g}): "
            "the region drapes without wrinkles; the shape is returned unchanged"
        )
        report = common_report(
            "energy", params, setup, Spliced(shell.shape, [], fans, None, 0), log.timings, log.warnings
        )
        report.update(energy)
        report["area"]["increase_measured"] = report["area_increase_measured"] = 0.0
        report["unreachable"], report["sign_flipped"] = [], []
        return WrinkleResult(setup.full.shape, None, report, setup.full.shape, curve_of(setup))
    bounds = np.array([st.s[pv["first"]] for pv in pavings] + [st.s[pavings[-1]["last"] + 1]])
    sgn = np.array([pv["sign"] for pv in pavings], dtype=float)
    tapers = setup.tapers(taper, 0.0)
    if taper is None:  # an end inside the surface: fade over the paving there
        tapers = tuple(
            float(bounds[1] - bounds[0]) if k == 0 else float(bounds[-1] - bounds[-2]) if t else 0.0
            for k, t in enumerate(setup.open_ends_inside())
        )
    params["taper"] = list(tapers)

    def profile_of(amps, signs):
        def profile(x):
            v = _half_waves(x, b.length, b.closed, bounds, amps, signs)
            return v if b.closed else v * taper_window(np.asarray(x, dtype=float), b.length, tapers)

        return profile

    unit = profile_of(np.ones(len(pavings)), sgn)  # every paving at amplitude 1 mm, with its sign

    # the half-waves meet with a kink where neighbouring pavings differ: the patch is C0 there
    # (knots of multiplicity 3 at the paving ends) and C2 elsewhere; refine the grid along C
    # (x2, up to x4) if the check points still miss the tolerance
    def fit_breaks(grid, reg):
        return fit_patch_breaks(*closed_grid(grid, reg.s, b.closed, b.length), reg.t, bounds)

    opts = FitOptions(
        tolerance,
        patch_only,
        method,
        surface_fit=fit_breaks,
        split=lambda sf: split_at_breaks(sf, bounds),
        samples_hint=f"raise samples_t (now {M}, along the geodesics; along C the samples were "
        f"doubled twice already) or the tolerance",
    )
    spliced = None
    for level in range(3):
        Nr = strips * q * 2**level + (0 if b.closed else 1)
        fans_l = fans if level == 0 else side_fans(setup, Nr, e, method, patch_only, log)
        t4 = time.perf_counter()
        regs = side_regions(setup, fans_l, e, M)
        amps, used = _amplitudes(
            amplitude_model, pavings, regs, bounds, unit, sgn, decay, setup, e, sign == "alternate"
        )
        log.timings["amplitudes"] = time.perf_counter() - t4
        wave = Wave(profile_of(amps, used), float(amps.max()), e, decay)
        spliced = build(setup, wave, Grid(Nr, M), opts, log, fans=fans_l, regions=regs, raise_on_fit=level == 2)
        if spliced is not None:
            break
    params["samples"] = [Nr, M]
    _measure(pavings, spliced.patches, regs, bounds, b, amplitude_model, log.warnings)
    energy["area_increase_measured"] = float(sum(p["area_increase_measured"] for p in pavings))
    energy["unreachable"] = [p for p, pv in enumerate(pavings) if not pv.get("reachable", True)]
    energy["sign_flipped"] = [p for p, pv in enumerate(pavings) if pv.get("sign_flipped", False)]
    log.timings["total"] = time.perf_counter() - t0
    report = common_report("energy", params, setup, spliced, log.timings, log.warnings)
    report.update(energy)
    if not patch_only:
        report["area"]["increase_measured"] = report["area"]["after"] - report["area"]["before"]
    return result(spliced, report, setup, patch_only)


def _amplitudes(
    model: str, pavings: list, regs: list, bounds, unit, signs, decay: str, setup, e: float, alternate: bool
):
    """The pavings' amplitudes (mm) and signs: the paper's, or (``material``) each one's least
    amplitude whose piece of the rebuilt patch grows by its target ``beta K* A``
    (:mod:`~wrinkle_cq.wrinkle.material`) below the limit ``min(0.999 x the smallest radius of
    curvature, e)``. With ``alternate`` signs a paving whose sign cannot take up its material
    below the limit bulges the other way (``sign_flipped``); one no amplitude serves takes the
    one closest to its target (``reachable`` False). Updates each paving's entries."""
    if model == "paper":
        return np.array([pv["amplitude_paper"] for pv in pavings]), signs
    b = setup.b
    pieces = [piece_areas(r.points, displace(r, unit(r.s), decay), r.s, r.t, bounds, b.closed, b.length) for r in regs]
    a_lim = min(0.999 * min(curvature_limit(setup.shell, r) for r in regs), e)
    used = np.array(signs, dtype=float)
    for p, pv in enumerate(pavings):
        own = [pc[p] for pc in pieces]
        a, ok = solve_amplitude(own, pv["area_increase_predicted"], a_lim, refine=not alternate)
        flip = False
        if not ok and alternate:
            a2, ok2 = solve_amplitude([flipped(x) for x in own], pv["area_increase_predicted"], a_lim)
            if ok2:
                a, ok, flip = a2, True, True
            else:  # neither side: the closest on its own side
                a, ok = solve_amplitude(own, pv["area_increase_predicted"], a_lim)
        used[p] = -signs[p] if flip else signs[p]
        pv.update(amplitude=a, reachable=ok, sign=int(used[p]), sign_flipped=flip, amplitude_limit=a_lim)
    return np.array([pv["amplitude"] for pv in pavings]), used


def _measure(pavings: list, patches: list, regs: list, bounds, b, model: str, warnings: list) -> None:
    """Each paving's ``area_increase_measured`` (mm²): OCCT's area of its output face(s) less
    that of the same construction through the unmoved grid; one warning line naming the
    pavings the material-exact model could not serve or that miss their target by over 2 %."""
    before = [zero_pieces(r.points, r.s, r.t, bounds, b.closed, b.length) for r in regs]
    inc = measured_increase(patches, before)
    for pv, x in zip(pavings, inc):
        pv["area_increase_measured"] = float(x)
    if model != "material":
        return
    lim = pavings[0]["amplitude_limit"]
    flip = [p for p, pv in enumerate(pavings) if pv["sign_flipped"]]
    far = [p for p, pv in enumerate(pavings) if not pv["reachable"]]
    off = [
        p
        for p, pv in enumerate(pavings)
        if pv["reachable"]
        and pv["area_increase_predicted"] > 0
        and abs(pv["area_increase_measured"] / pv["area_increase_predicted"] - 1.0) > 0.02
    ]

    def ratios(ps):
        return ", ".join(
            f"{p} ({pavings[p]['area_increase_measured'] / pavings[p]['area_increase_predicted']:.3g})" for p in ps
        )

    msg = []
    if flip:
        msg.append(
            f"paving(s) {', '.join(map(str, flip))} cannot take up their extra material on their alternating "
            f"side below {lim:.3g} mm (the amplitude limit) and bulge the other way"
        )
    if far:
        msg.append(
            f"paving(s) {ratios(far)} (measured / target) cannot take up their extra material below {lim:.3g} mm "
            "(the smallest radius of curvature, or the extent): they take the amplitude that comes closest"
        )
    if off:
        msg.append(f"measured / target extra material over 2 % off on paving(s) {ratios(off)}")
    if msg:
        warnings.append("; ".join(msg))
