"""The wrinkle operators end to end (Python way in): shape in, :class:`WrinkleResult` out.

``parametric_wrinkle`` is the paper's §3 operator, ``energy_wrinkle`` its §4 operator. Both
start from a :class:`~wrinkle_cq.wrinkle.setup.Setup` (the shell component holding C, the
boundary, the sides: :mod:`~wrinkle_cq.wrinkle.setup`), describe their displacement as a
:class:`~wrinkle_cq.wrinkle.patch.Wave` and hand it to the shared back end
(:func:`wrinkle_cq.wrinkle.patch.build`: fan of geodesics, (s, t) grid, displacement, B-spline
patch and, unless ``patch_only``, the shell with the region replaced by the patch); the report
is :func:`wrinkle_cq.wrinkle.report.common_report` plus each operator's own fields.

The energy operator
-------------------
How many wrinkles a flat, inelastic sheet forms over the region beside C, and how tall:

1. ``strips + 1`` geodesics of length e from equispaced points of C cut the region into
   strips; each gets ``K*`` (dimensionless), LG and LO (mm), see :mod:`wrinkle_cq.wrinkle.strips`.
   ``K*`` is by default |∬K dA| per strip by Gauss-Bonnet (the paper's method), else by
   quadrature, or ∬|K| dA. Per strip |∬K| equals ∬|K| wherever K keeps its sign across the
   strip; Gauss-Bonnet needs only points and tangents on the strip's boundary, so it does not
   depend on the faces' parametrisations or second derivatives.
2. :func:`~wrinkle_cq.wrinkle.energy.pave` merges contiguous strips into pavings of least total
   ``F = beta K* (LG + LO)`` with ``K* >= threshold`` each.
3. Each paving gets one half-wave ``a_p sin(pi s / L_G,p)`` along C (:mod:`~wrinkle_cq.wrinkle.pavings`),
   decaying along the geodesics as in :func:`parametric_wrinkle`; then the same rebuild and
   splice. Its amplitude (``amplitude_model``): ``material`` (default) the least one whose
   piece of the rebuilt patch grows by the paving's extra material ``beta K* A`` (mm²;
   :mod:`~wrinkle_cq.wrinkle.material`); ``paper`` the paper's, whose half-wave along C has the
   arc length ``L'_G = beta K* (L_G + L_O) + L_G`` (:func:`~wrinkle_cq.wrinkle.energy.sine_amplitude`).
   ``material`` with ``sign="alternate"``: a paving whose side cannot take up its target below
   the amplitude limit bulges the other way (listed in ``sign_flipped``); one neither side
   serves (only then, or with ``outward``/``inward``) takes the amplitude closest to its target
   and is listed in ``unreachable``; both named in one warning line.
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import numpy as np

from ..errors import ParameterError
from ..geodesics.tracer import Tracer
from ..validation import check_count, check_number, positive
from .checks import check_memory, checked_fan
from .energy import pave
from .material import MODELS, closed_grid
from .parametric import WaveProfile, check_parameters
from .patch import FitOptions, Grid, Log, Spliced, Wave, build, side_fans, side_regions, trace_fan
from .pavings import amplitudes, energy_fields, measure, paving_records, paving_tapers, strip_sums, wave_profile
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
    a, e, n = check_parameters(amplitude, extent, count, setup.b.closed)
    wave_ = _wave_profile(setup, a, n, phase, taper, amplitude_variation, spacing_variation, seed)
    # a loop given as a curve: the wave starts where the user's curve does, not at the chain's vertex
    s0 = setup.curve.get("start_offset", 0.0) if setup.curve else 0.0
    N, M = _parametric_grid(setup.b, n, e, tolerance, samples_per_wave, samples_t)
    wave = Wave(_shifted(wave_, s0), wave_.max_amplitude, e, decay)
    spliced, (N, M), tried = _refined_build(setup, wave, N, M, FitOptions(tolerance, patch_only, method), log)
    log.timings["total"] = time.perf_counter() - t0
    params = {"amplitude": a, "extent": e, "count": n, "side": side, "decay": decay, "phase": phase}
    params.update(tolerance=tolerance, samples=[N, M], samples_tried=tried, patch_only=patch_only)
    report = common_report("parametric", {**params, **wave_.report(s0)}, setup, spliced, log.timings, log.warnings)
    return result(spliced, report, setup, patch_only)


def _wave_profile(setup, a: float, n: float, phase, taper, amplitude_variation, spacing_variation, seed) -> WaveProfile:
    """The parametric wave along C (checked parameters ``a`` mm, ``n`` wrinkles), its ends
    tapered by :meth:`~wrinkle_cq.wrinkle.setup.Setup.tapers` (default one wavelength)."""
    b = setup.b
    tapers = setup.tapers(taper, b.length / n)
    return WaveProfile(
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


def _shifted(wave_: WaveProfile, s0: float):
    """``wave_`` as a profile of the arc length on the boundary, started at ``s0`` mm."""

    def profile(x):
        return wave_(np.asarray(x, dtype=float) - s0)

    return profile


def _parametric_grid(b, n: float, e: float, tolerance: float, samples_per_wave, samples_t) -> tuple[int, int]:
    """The first rebuild grid ``(N, M)``: ``samples_per_wave`` per wavelength and at least one
    per 0.25 mm along C, ``samples_t`` (default one per mm, at least 11) along the geodesics;
    :class:`~wrinkle_cq.errors.ParameterError` when samples along C would lie closer than the
    tolerance (mm)."""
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
    return N, M


KSTARS = ("gauss-bonnet", "quadrature", "absolute")
SIGNS = ("alternate", "outward", "inward")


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
    """Surface-energy wrinkles (paper §4; the steps: the module docstring) over ``extent`` mm beside C.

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
    kstar : which integral drives the paving (step 1): ``gauss-bonnet`` (default, |∬K dA| per
        strip by Gauss-Bonnet), ``quadrature`` (|∬K dA| by quadrature) or ``absolute`` (∬|K| dA)
    sub : geodesics per strip (even; refine the polylines and the rebuild grid)
    decay, tolerance, patch_only, method, curve_tolerance : as in :func:`parametric_wrinkle`;
        ``edges`` too takes any curve
    taper : mm at each open end of C (as in :func:`parametric_wrinkle`); None (default): the
        first (last) paving's length at an end inside the surface, none on the free boundary
    amplitude_model : ``material`` or ``paper`` (step 3). Either way each paving reports its
        target (``area_increase_predicted``, mm²), both amplitudes (``amplitude_paper``,
        ``amplitude``, mm) and ``area_increase_measured`` (mm²), OCCT's area of its output face(s)
        less that of the same spline through the unmoved grid. ``wrinkles`` stays the paper's
        count (two pavings per wrinkle with alternating signs)

    Returns
    -------
    WrinkleResult ; with no feasible paving (the whole region's K* below ``threshold``) the
    region drapes without wrinkles: ``shape`` is the input shell, ``patch`` None, and the
    report says so (``wrinkles`` 0).
    """
    t0, log = time.perf_counter(), Log()
    x = _energy_input(
        extent,
        strips,
        beta,
        threshold,
        side,
        sign,
        solver,
        kstar,
        decay,
        tolerance,
        sub,
        patch_only,
        method,
        taper,
        amplitude_model,
    )
    setup = prepare(shape, edges, side, decay, tolerance, method, curve_tolerance, patch_only, x.e)
    fans, per_side, (N, M, q) = _strip_fans(setup, x, samples_t, log)
    sums, Kstar, paving, pavings = _paving(per_side, x, setup.b.closed, log)
    params, energy = x.params(N, M), energy_fields(sums, Kstar, paving, pavings, x.sign)
    if not pavings:
        return _draped(setup, params, energy, fans, float(Kstar.sum()), x.threshold, log, t0)
    spliced, regs, bounds = _wrinkled(setup, x, params, pavings, fans, sums.s, q, M, log)
    measure(pavings, spliced.patches, regs, bounds, setup.b, x.model, log.warnings)
    return _energy_result(setup, params, energy, pavings, spliced, x.patch_only, log, t0)


class _Energy(NamedTuple):
    """The energy operator's parameters, checked: ``e`` the extent (mm), ``model`` the amplitude model."""

    e: float
    strips: int
    beta: float
    threshold: float
    side: str
    sign: str
    solver: str
    kstar: str
    decay: str
    tolerance: float
    sub: int
    patch_only: bool
    method: str
    taper: float | None
    model: str

    def params(self, N: int, M: int) -> dict:
        """The report's ``parameters`` (``samples`` the first grid, N along C, M along the geodesics)."""
        return {
            "extent": self.e,
            "strips": self.strips,
            "beta": self.beta,
            "threshold": self.threshold,
            "side": self.side,
            "sign": self.sign,
            "solver": self.solver,
            "kstar": self.kstar,
            "amplitude_model": self.model,
            "decay": self.decay,
            "tolerance": self.tolerance,
            "sub": self.sub,
            "samples": [N, M],
            "patch_only": self.patch_only,
        }


def _energy_input(
    extent, strips, beta, threshold, side, sign, solver, kstar, decay, tolerance, sub, patch_only, method, taper, model
) -> _Energy:
    """:func:`energy_wrinkle`'s own parameters checked (the rest, checked by
    :func:`~wrinkle_cq.wrinkle.setup.prepare`, as given)."""
    e = positive("extent", extent)
    if beta is None or threshold is None:
        raise ParameterError("beta (material coefficient) and threshold (least K* of a paving) are required")
    beta, threshold = positive("beta", beta), positive("threshold", threshold, allow_zero=True)
    strips = check_count("strips", strips, 1)
    if sign not in SIGNS:
        raise ParameterError(f"sign must be one of {', '.join(SIGNS)}, got {sign!r}")
    if model not in MODELS:
        raise ParameterError(f"amplitude_model must be one of {', '.join(MODELS)}, got {model!r}")
    if kstar not in KSTARS:
        raise ParameterError(f"kstar must be one of {', '.join(KSTARS)}, got {kstar!r}")
    if int(sub) != sub or sub < 2 or sub % 2:
        raise ParameterError(f"sub must be an even integer >= 2, got {sub}")
    sub = int(sub)
    return _Energy(
        e, strips, beta, threshold, side, sign, solver, kstar, decay, tolerance, sub, patch_only, method, taper, model
    )


def _strip_fans(setup, x: _Energy, samples_t, log: Log):
    """Step 1: one fan per side of C (``q`` geodesics per strip, at most 2 mm apart along C), its
    strips (:func:`~wrinkle_cq.wrinkle.strips.strips_from_fan`) and the first rebuild grid.
    Returns ``(fans, per_side strips, (N, M, q))``: N stations along C, M (odd) along the
    geodesics."""
    shell, b, sides, e = setup.shell, setup.b, setup.sides, x.e
    M = check_count("samples_t", samples_t, 3) if samples_t else max(11, int(np.ceil(e / 1.0)) + 1)
    M += 1 - M % 2  # odd: the strips' quadrature halves the grid (Richardson)
    # one fan per side serves the strips and, when dense enough along C, the rebuild grid
    q = max(x.sub, 2 * int(np.ceil(b.length / x.strips / 2.0 / 2.0)))  # <= 2 mm along C
    N = x.strips * q + (0 if b.closed else 1)
    check_memory(N, M, len(sides))
    s = b.equispaced(N)
    tracer = Tracer(shell)
    fans, per_side = [], []
    for sd in sides:
        t1 = time.perf_counter()
        frames = b.start_frames(s, sd)
        fan = checked_fan(trace_fan(shell, tracer, x.method, frames, e), s, sd, b, e, False, log.warnings)
        log.timings[f"fan {sd}"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        per_side.append(strips_from_fan(fan, frames, x.strips, q, e, M))
        log.timings[f"strips {sd}"] = time.perf_counter() - t2
        fans.append(fan)
    return fans, per_side, (N, M, q)


def _paving(per_side: list, x: _Energy, closed: bool, log: Log):
    """Step 2: the strips of the sides summed, their K* (``x.kstar``), their paving and its
    records (:func:`~wrinkle_cq.wrinkle.pavings.paving_records`): ``(sums, Kstar, paving, pavings)``."""
    sums = strip_sums(per_side)
    Kstar = {"gauss-bonnet": np.abs(sums.K), "quadrature": np.abs(sums.K_quadrature), "absolute": sums.K_abs}[x.kstar]
    t3 = time.perf_counter()
    paving = pave(Kstar, sums.LG, sums.LO, x.beta, x.threshold, solver=x.solver)
    log.timings["pave"] = time.perf_counter() - t3
    pavings = paving_records(paving, Kstar, sums.LG, sums.LO, sums.area, x.beta, x.sign)
    if x.sign == "alternate" and closed and len(pavings) % 2 == 1 and len(pavings) > 1:
        log.warnings.append(f"{len(pavings)} pavings on a closed loop: the first and the last bulge to the same side")
    return sums, Kstar, paving, pavings


def _draped(setup, params: dict, energy: dict, fans, total: float, threshold: float, log: Log, t0: float):
    """The result with no feasible paving (``total`` K* of the region below ``threshold``): the
    input shape unchanged, the report saying so."""
    log.timings["total"] = time.perf_counter() - t0
    log.warnings.append(
        f"no paving reaches the threshold {threshold:g} (total K* {total:.4g}): "
        "the region drapes without wrinkles; the shape is returned unchanged"
    )
    spliced = Spliced(setup.shell.shape, [], fans, None, 0)
    report = common_report("energy", params, setup, spliced, log.timings, log.warnings)
    report.update(energy)
    report["area"]["increase_measured"] = report["area_increase_measured"] = 0.0
    report["unreachable"], report["sign_flipped"] = [], []
    return WrinkleResult(setup.full.shape, None, report, setup.full.shape, curve_of(setup))


def _break_fit(b, bounds, x: _Energy, M: int) -> FitOptions:
    """The fit of the energy patch: the half-waves meet with a kink where neighbouring pavings
    differ, so the patch is C0 there (knots of multiplicity 3 at the paving ``bounds``) and C2
    elsewhere, split into one face per piece."""

    def fit_breaks(grid, reg):
        return fit_patch_breaks(*closed_grid(grid, reg.s, b.closed, b.length), reg.t, bounds)

    return FitOptions(
        x.tolerance,
        x.patch_only,
        x.method,
        surface_fit=fit_breaks,
        split=lambda sf: split_at_breaks(sf, bounds),
        samples_hint=f"raise samples_t (now {M}, along the geodesics; along C the samples were "
        f"doubled twice already) or the tolerance",
    )


def _wrinkled(setup, x: _Energy, params: dict, pavings: list, fans, s, q: int, M: int, log: Log):
    """Step 3: each paving's half-wave sized (:func:`~wrinkle_cq.wrinkle.pavings.amplitudes`),
    rebuilt and spliced; the grid along C (``s`` the strips' stations, ``q`` per strip) is
    refined x2, up to x4, while the check points miss the tolerance. Returns ``(spliced,
    regions, bounds)``; sets ``params`` ``taper`` and ``samples`` (the grid used)."""
    b, e = setup.b, x.e
    bounds = np.array([s[pv["first"]] for pv in pavings] + [s[pavings[-1]["last"] + 1]])
    sgn = np.array([pv["sign"] for pv in pavings], dtype=float)
    tapers = paving_tapers(setup, x.taper, bounds)
    params["taper"] = list(tapers)
    unit = wave_profile(b, bounds, tapers, np.ones(len(pavings)), sgn)  # every paving at 1 mm, with its sign
    opts = _break_fit(b, bounds, x, M)
    spliced = None
    for level in range(3):
        Nr = x.strips * q * 2**level + (0 if b.closed else 1)
        fans_l = fans if level == 0 else side_fans(setup, Nr, e, x.method, x.patch_only, log)
        t4 = time.perf_counter()
        regs = side_regions(setup, fans_l, e, M)
        amps, used = amplitudes(x.model, pavings, regs, bounds, unit, sgn, x.decay, setup, e, x.sign == "alternate")
        log.timings["amplitudes"] = time.perf_counter() - t4
        wave = Wave(wave_profile(b, bounds, tapers, amps, used), float(amps.max()), e, x.decay)
        spliced = build(setup, wave, Grid(Nr, M), opts, log, fans=fans_l, regions=regs, raise_on_fit=level == 2)
        if spliced is not None:
            break
    params["samples"] = [Nr, M]
    return spliced, regs, bounds


def _energy_result(setup, params: dict, energy: dict, pavings: list, spliced, patch_only: bool, log: Log, t0: float):
    """The wrinkled result and its report: the common fields, the energy fields and the extra
    material measured (mm², per paving by :func:`~wrinkle_cq.wrinkle.pavings.measure`)."""
    energy["area_increase_measured"] = float(sum(p["area_increase_measured"] for p in pavings))
    energy["unreachable"] = [p for p, pv in enumerate(pavings) if not pv.get("reachable", True)]
    energy["sign_flipped"] = [p for p, pv in enumerate(pavings) if pv.get("sign_flipped", False)]
    log.timings["total"] = time.perf_counter() - t0
    report = common_report("energy", params, setup, spliced, log.timings, log.warnings)
    report.update(energy)
    if not patch_only:
        report["area"]["increase_measured"] = report["area"]["after"] - report["area"]["before"]
    return result(spliced, report, setup, patch_only)
