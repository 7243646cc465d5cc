"""The energy operator's pavings as wrinkles (paper §4): from the strips to one half-wave each.

:func:`strip_sums` joins the strips of the two sides of C; :func:`paving_records` gives each paving
of :func:`~wrinkle_cq.wrinkle.energy.pave` its sums, sign, target and the paper's amplitude;
:func:`wave_profile` is their signed half-waves along C (arc lengths and amplitudes in mm);
:func:`amplitudes` sizes them (the paper's, or the material-exact ones of
:mod:`~wrinkle_cq.wrinkle.material`) and :func:`measure` records the extra material each took up
in the output, with one warning line naming those off their target.
"""

from __future__ import annotations

import numpy as np

from .checks import curvature_limit
from .energy import sine_amplitude
from .material import flipped, measured_increase, piece_areas, solve_amplitude, zero_pieces
from .parametric import displace
from .parametric import taper as taper_window
from .strips import Strips


def strip_sums(per_side: list[Strips]) -> Strips:
    """The strips of C's side (:func:`~wrinkle_cq.wrinkle.strips.strips_from_fan`); for both
    sides the union of the two sides' strips (K summed, LO the mean of the two offsets; ``s``
    the first side's)."""
    st = per_side[0]
    if len(per_side) == 2:
        o = per_side[1]
        return Strips(
            st.K + o.K,
            st.K_quadrature + o.K_quadrature,
            st.K_abs + o.K_abs,
            st.LG,
            0.5 * (st.LO + o.LO),
            st.area + o.area,
            st.s,
            st.closed,
        )
    return st


def strips_report(sums: Strips, Kstar: np.ndarray) -> list[dict]:
    """One report entry per strip: ``K`` (the K* that drove the paving), its three integrals,
    LG, LO (mm) and area (mm²)."""
    return [
        {
            "K": float(Kstar[k]),
            "K_gauss_bonnet": float(sums.K[k]),
            "K_quadrature": float(sums.K_quadrature[k]),
            "K_abs": float(sums.K_abs[k]),
            "LG": float(sums.LG[k]),
            "LO": float(sums.LO[k]),
            "area": float(sums.area[k]),
        }
        for k in range(len(Kstar))
    ]


def paving_records(paving, Kstar, LG, LO, area, beta: float, sign: str) -> list[dict]:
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


def paving_tapers(setup, taper, bounds) -> tuple:
    """Taper lengths (mm) at C's ends: ``taper``, or (None) the first (last) paving's length at
    an end inside the surface."""
    tapers = setup.tapers(taper, 0.0)
    if taper is None:  # an end inside the surface: fade over the paving there
        tapers = tuple(
            float(bounds[1] - bounds[0]) if k == 0 else float(bounds[-1] - bounds[-2]) if t else 0.0
            for k, t in enumerate(setup.open_ends_inside())
        )
    return tapers


def half_waves(s, L, closed, bounds, amps, signs):
    """Signed profile (mm) at arc lengths ``s``: on paving p (C from ``bounds[p]`` to
    ``bounds[p+1]``) the half-wave ``sign_p a_p sin(pi (s - S_p) / L_p)``."""
    s = np.mod(s, L) if closed else np.asarray(s, dtype=float)
    p = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(amps) - 1)
    x = (s - bounds[p]) / (bounds[p + 1] - bounds[p])
    return signs[p] * amps[p] * np.sin(np.pi * np.clip(x, 0.0, 1.0))


def wave_profile(b, bounds, tapers, amps, signs):
    """The profile along the boundary ``b`` (arc lengths to mm): the pavings' half-waves
    (:func:`half_waves`), on an open C faded in over ``tapers`` (mm) at its ends
    (:func:`~wrinkle_cq.wrinkle.parametric.taper`)."""

    def profile(x):
        v = half_waves(x, b.length, b.closed, bounds, amps, signs)
        return v if b.closed else v * taper_window(np.asarray(x, dtype=float), b.length, tapers)

    return profile


def amplitudes(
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


def measure(pavings: list, patches: list, regs: list, bounds, b, model: str, warnings: list) -> None:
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


def energy_fields(sums: Strips, Kstar, paving, pavings: list, sign: str) -> dict:
    """The energy operator's report fields known before the rebuild: strips, pavings, cost,
    wrinkles (the paper's count) and the extra material predicted (mm²)."""
    return {
        "strips": strips_report(sums, Kstar),
        "pavings": pavings,
        "paving_cost": paving.cost,
        "wrinkles": (len(pavings) / 2.0 if sign == "alternate" else float(len(pavings))),
        "area_increase_predicted": float(sum(p["area_increase_predicted"] for p in pavings)),
    }
