"""Events inside a DOP853 step of the lockstep tracer: where the step's dense output meets a knot
line (:func:`root_on_dense`) or the face's trim (:func:`trim_crossing`, through the edge the chord
leaves by, :func:`crossed_edge`). Pure functions of the step's dense-output coefficients and of the
face; the tracer (:mod:`wrinkle_cq.geodesics.lockstep`) cuts the step back to the first event.
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool

from .seams import chord_intersections, first_crossing, pcurve_foot


def dense_states(F, y0, theta):
    """DOP853 dense output (7th order) of one step at fractions theta (n,): states (n, 4)."""
    x = theta[:, None]
    y = np.zeros_like(y0)
    for i, f in enumerate(F[::-1]):
        y = y + f
        y = y * (x if i % 2 == 0 else 1.0 - x)
    return y + y0


def root_on_dense(F, y0, comp, target, iters: int = 60):
    """theta in [0, 1] with dense(theta)[comp] = target, for a sign change over the step
    (Illinois regula falsi on the component's polynomial, bisection as the fallback)."""
    n = len(y0)
    rows = np.arange(n)
    Fc = F[:, rows, comp]  # (7, n): only the component that crosses
    yc = y0[rows, comp]

    def g(th):
        y = np.zeros(n)
        for i, f in enumerate(Fc[::-1]):
            y = (y + f) * (th if i % 2 == 0 else 1.0 - th)
        return y + yc - target

    lo, hi = np.zeros(n), np.ones(n)
    g_lo, g_hi = g(lo), g(hi)
    kept = np.zeros(n)
    scale = np.maximum(1.0, np.abs(target))
    done = np.sign(g_lo) == np.sign(g_hi)  # no crossing in the step: nothing to refine
    for _ in range(iters):
        den = g_lo - g_hi
        th = np.where(den != 0, lo + (hi - lo) * g_lo / np.where(den != 0, den, 1.0), 0.5 * (lo + hi))
        th = np.where((th <= lo) | (th >= hi) | ~np.isfinite(th), 0.5 * (lo + hi), th)
        gt = g(th)
        same = np.sign(gt) == np.sign(g_lo)
        g_hi = np.where(same & (kept == -1), 0.5 * g_hi, g_hi)  # Illinois: the kept end twice
        g_lo = np.where(~same & (kept == 1), 0.5 * g_lo, g_lo)
        lo, g_lo = np.where(same, th, lo), np.where(same, gt, g_lo)
        hi, g_hi = np.where(same, hi, th), np.where(same, g_hi, gt)
        kept = np.where(same, -1, 1)
        done |= (np.abs(gt) <= 4e-16 * scale) | (hi - lo <= 1e-13)
        if np.all(done):
            break
    return np.where(np.abs(g(lo)) <= np.abs(g(hi)), lo, hi)


def crossed_edge(shell, fs, fv: int, p0, p1, segments):
    """The boundary edge a step p0 -> p1 (uv) leaves the face through: among the edges the
    chord crosses, the first one that p1 lies outside of (robust when p0 is on several
    edges, at a vertex). ``segments``: the face's ``boundary_segments()``. Returns (edge,
    pcurve, first, last, t guess, inside sign)."""
    a_seg, b_seg, e_seg, ta_seg, tb_seg, edges = segments
    lam, mu, ok = chord_intersections(p0, p1, a_seg, b_seg)
    ok = np.flatnonzero(ok)
    order = ok[np.argsort(lam[ok])] if ok.size else np.array([], dtype=int)
    fallback = None
    for seg in order:
        edge = edges[e_seg[seg]]
        c2 = BRep_Tool.CurveOnSurface_s(edge, fs.face, 0.0, 0.0)
        first, last = BRep_Tool.Range_s(edge, fs.face)
        t0 = ta_seg[seg] + float(np.clip(mu[seg], 0, 1)) * (tb_seg[seg] - ta_seg[seg])
        side_in = shell.interior_side(shell.edge_index(edge), fv, edge.Orientation())
        t, q, dq = pcurve_foot(c2, p1, t0, first, last)
        outside = side_in * (dq[0] * (p1[1] - q[1]) - dq[1] * (p1[0] - q[0])) < 0
        cand = (edge, c2, first, last, t0, side_in)
        if outside:
            return cand
        fallback = fallback or cand
    if fallback is not None:
        return fallback
    seg, _, m = first_crossing(p0, p1, a_seg, b_seg)
    edge = edges[e_seg[seg]]
    c2 = BRep_Tool.CurveOnSurface_s(edge, fs.face, 0.0, 0.0)
    first, last = BRep_Tool.Range_s(edge, fs.face)
    side_in = shell.interior_side(shell.edge_index(edge), fv, edge.Orientation())
    return edge, c2, first, last, ta_seg[seg] + m * (tb_seg[seg] - ta_seg[seg]), side_in


def trim_crossing(shell, fs, fv: int, F, y0, y1):
    """Step fraction at which each step (dense output F) meets the face boundary, and
    (edge, edge parameter) there. Illinois on the signed uv distance to the crossed
    edge's pcurve; bisection on the exact trim test where that fails (corners). ``fs`` is
    the :class:`~wrinkle_cq.geometry.surface.FaceSurface` of face ``fv``."""
    segments = fs.boundary_segments()
    n = len(y0)
    u0w, v0w = fs.wrap_uv(y0[:, 0], y0[:, 1])
    shift = np.column_stack([u0w - y0[:, 0], v0w - y0[:, 1]])
    p0 = np.column_stack([u0w, v0w])
    p1 = y1[:, :2] + shift
    ub0, ub1, vb0, vb1 = fs.uv_bounds
    uvtol = 1e-13 * max(1.0, ub1 - ub0, vb1 - vb0)
    thetas, infos = np.empty(n), []
    for j in range(n):
        edge, c2, first, last, t0, side_in = crossed_edge(shell, fs, fv, p0[j], p1[j], segments)
        Fj, yj = F[:, j : j + 1], y0[j : j + 1]

        def phi(th, t_guess):
            uvj = dense_states(Fj, yj, np.array([th]))[0, :2] + shift[j]  # noqa: B023
            t, q, dq = pcurve_foot(c2, uvj, t_guess, first, last)  # noqa: B023
            return (dq[0] * (uvj[1] - q[1]) - dq[1] * (uvj[0] - q[0])) / max(np.linalg.norm(dq), 1e-300), t

        f_lo, t_lo = phi(0.0, t0)
        f_hi, t_hi = phi(1.0, t0)
        lo, hi = 0.0, 1.0
        if f_lo * side_in < 0 and abs(f_lo) <= uvtol:
            f_lo = 0.0  # starts on the edge (e.g. at a vertex of C)
        landed = False
        if np.sign(f_hi) == -side_in and f_lo * side_in >= 0:
            kept = 0
            t_best = t_last = t0  # feet seeded near the crossing (on a closed edge the start's foot may be far)
            for _ in range(100):
                th = lo + (hi - lo) * f_lo / (f_lo - f_hi)
                if not lo < th < hi:
                    th = 0.5 * (lo + hi)
                ph, tg = phi(th, t_last)
                t_last = tg
                if ph * side_in >= 0 or abs(ph) <= uvtol:
                    lo, f_lo, t_best = th, ph, tg
                    if kept == -1:
                        f_hi *= 0.5
                    kept = -1
                else:
                    hi, f_hi = th, ph
                    if kept == 1:
                        f_lo *= 0.5
                    kept = 1
                if abs(ph) <= uvtol or hi - lo <= 1e-15:
                    break
            # accepted only if the landing is on the edge itself: past an end of the edge the
            # signed distance is to the end's tangent line (zero along a collinear neighbour)
            uvl = dense_states(Fj, yj, np.array([lo]))[0, :2] + shift[j]
            tl, ql, _ = pcurve_foot(c2, uvl, t_best, first, last)
            landed = first < tl < last or np.linalg.norm(uvl - ql) <= 1e3 * uvtol
            if landed:
                thetas[j] = lo
                infos.append((edge, t_best))
            else:
                lo, hi = 0.0, 1.0
        if not landed:  # bisection on the trim test
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                uvm = dense_states(Fj, yj, np.array([mid]))[0]
                if fs.inside([uvm[0]], [uvm[1]])[0]:
                    lo = mid
                else:
                    hi = mid
            uvj = dense_states(Fj, yj, np.array([lo]))[0, :2] + shift[j]
            t, _, _ = pcurve_foot(c2, uvj, t0, first, last)
            thetas[j] = lo
            infos.append((edge, t))
    return thetas, infos
