"""The compiled DOP853 kernel (numba): one geodesic traced per call of :func:`trace_kernel`'s
loop, step for step as the lockstep numpy tracer (:mod:`wrinkle_cq.geodesics.lockstep`):

* a DOP853 step (:func:`_trial_step`; coefficients from SciPy) with the numpy tracer's error norm
  in mm and step control; the surface is evaluated in the knot spans the step starts in;
* a step that leaves its knot span or the face's trim is cut back (:func:`_knot_cut`,
  :func:`_cut_back`) to the knot line with the step's own 7th-order dense output (Illinois regula
  falsi on the crossing component), or to the boundary edge (:func:`~wrinkle_cq.geodesics.compiled_trim.trim_root`: Illinois on the signed uv distance to
  the edge's pcurve, bisection on the trim test at corners);
* at the boundary the geodesic crosses the seam into the neighbouring face (:func:`_cross_seam`,
  paper Fig. 7, :func:`wrinkle_cq.geodesics.compiled_trim.transfer`), or stops (free edge, pole,
  a face the kernel cannot pack: statuses of :mod:`wrinkle_cq.geodesics.compiled_state`).

The batch's state and record buffers are the named tuples :class:`~wrinkle_cq.geodesics.compiled_state.FanState`
and :class:`~wrinkle_cq.geodesics.compiled_state.Records`, changed in place. Per geodesic the
kernel carries ``yv`` = (u, v, u', v'), ``k0`` = f(yv), ``PSS`` (3, 3) = P, Su, Sv at yv and the
span sides ``hv`` (2,); its work arrays are those of :data:`Work`, passed as arrays.

Numba and speed: the kernel's parts are compiled functions inlined by numba
(``inline="always"``), except where that costs time (measured on the geodesics bench's fan,
CPU time): the plain step stays written out in :func:`_trace_one`'s loop, and the shell's packed
arrays ``S`` (36 arrays) go only to functions that are called, not inlined (an inlined
function's tuple arguments are reference-counted at each call: about 5 % for ``S`` per event).
"""  # noqa: E501

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ..geometry.nurbs_kernels import alloc_scratch, find_span, point_derivs
from . import dop853 as _dop
from .compiled_state import DONE, FREE, HANDOFF, OVERFLOW, POLE, RUNNING, SINGULAR, TOO_MANY
from .compiled_trim import dense_eval, face_of, in_trim, metric_solve, pcurve_scratch, surface_at, transfer, trim_root
from .defaults import LENGTH_SLACK
from .kernels import geodesic_acceleration_point

_NS = _dop.N_STAGES  # 12
_NX = _dop.N_STAGES_EXTENDED  # 16
_AX = np.ascontiguousarray(_dop.A, dtype=float)  # (16, 16)
_B = np.ascontiguousarray(_dop.B, dtype=float)
_E3 = np.ascontiguousarray(_dop.E3, dtype=float)
_E5 = np.ascontiguousarray(_dop.E5, dtype=float)
_DD = np.ascontiguousarray(_dop.D, dtype=float)  # (4, 16)
MAX_STEPS = _dop.MAX_STEPS
_SAFETY, _EXPONENT, _FAC0 = _dop.SAFETY, _dop.EXPONENT, _dop.FAC_NO_ERROR  # (numba: global constants)
_REJ_MIN, _REJ_MAX, _ACC_MIN, _ACC_MAX, _H_MIN = (
    _dop.REJECT_MIN,
    _dop.REJECT_MAX,
    _dop.ACCEPT_MIN,
    _dop.ACCEPT_MAX,
    _dop.H_MIN,
)
_H_AFTER_EVENT = 1e-6  # the least trial step after a cut-back step, mm (as the numpy tracer)
_TURN = 1e-9  # a cut-back step shorter than this (mm) is a turning point on the knot line

#: one geodesic's work arrays: the surface's ``scratch`` and derivatives ``D`` (3, 3, 3), the
#: pcurve's ``cs`` and ``C`` (3, 2), the stages ``K`` (16, 4), the dense output ``F`` (7, 4),
#: P, Su, Sv ``PSS1`` (3, 3) at the step's end, the span ``box`` (lo_u, hi_u, lo_v, hi_v), a stage
#: state ``ys``, the step's end ``y1``, a dense state ``w`` and the error estimates ``e5``, ``e3``
Work = namedtuple("Work", ["scratch", "D", "cs", "C", "K", "F", "PSS1", "box", "ys", "y1", "w", "e5", "e3"])


@njit(cache=True, error_model="numpy", inline="always")
def _workspace(md):
    """The work arrays of one geodesic of a shell of maximum degree md (:data:`Work`)."""
    return Work(
        alloc_scratch(md, md, 2),
        np.zeros((3, 3, 3)),
        pcurve_scratch(md),
        np.zeros((3, 2)),
        np.zeros((_NX, 4)),
        np.zeros((7, 4)),
        np.zeros((3, 3)),
        np.zeros(4),
        np.zeros(4),
        np.zeros(4),
        np.zeros(4),
        np.zeros(4),
        np.zeros(4),
    )


@njit(cache=True, error_model="numpy")
def _spans_at(fc, u, v, du, dv, hu, hv, box):
    """Knot spans by position and direction of motion (hint hu, hv overrides when non-zero),
    and the span box (lo_u, hi_u, lo_v, hi_v), infinite at the ends."""
    uk, vk, p, q, pw, _ = fc
    nu, nv = pw.shape[0], pw.shape[1]
    sdu = hu if hu != 0 else (1 if du >= 0 else -1)
    sdv = hv if hv != 0 else (1 if dv >= 0 else -1)
    su = find_span(uk, p, nu, u, sdu)
    sv = find_span(vk, q, nv, v, sdv)
    box[0] = -np.inf if su <= p else uk[su]
    box[1] = np.inf if su >= nu - 1 else uk[su + 1]
    box[2] = -np.inf if sv <= q else vk[sv]
    box[3] = np.inf if sv >= nv - 1 else vk[sv + 1]
    return su, sv


@njit(cache=True, error_model="numpy")
def _pole_step_limit(S, f, P) -> float:
    """The longest step from P that stays half the pole radius outside face f's pole balls
    (as :func:`wrinkle_cq.geodesics.poles.step_limit`)."""
    lim = np.inf
    for k in range(S.f_pole_off[f], S.f_pole_off[f + 1]):
        dx, dy, dz = P[0] - S.pole_xyz[k, 0], P[1] - S.pole_xyz[k, 1], P[2] - S.pole_xyz[k, 2]
        d = np.sqrt(dx * dx + dy * dy + dz * dz)
        if d > S.pole_r:
            lim = min(lim, d - 0.5 * S.pole_r)
    return lim


@njit(cache=True, error_model="numpy")
def _near_pole(S, f, P) -> bool:
    """Whether point P (3,) is within the pole radius of a pole of face f."""
    r2 = S.pole_r * S.pole_r
    for k in range(S.f_pole_off[f], S.f_pole_off[f + 1]):
        dx, dy, dz = P[0] - S.pole_xyz[k, 0], P[1] - S.pole_xyz[k, 1], P[2] - S.pole_xyz[k, 2]
        if dx * dx + dy * dy + dz * dz < r2:
            return True
    return False


@njit(cache=True, error_model="numpy")
def _rhs(fc, y, su, sv, k, PSS, scratch, D):
    """f(y) of the geodesic ODE into k (4,), and P, Su, Sv into PSS (3, 3)."""
    surface_at(fc, y[0], y[1], su, sv, 2, scratch, D)
    au, av = geodesic_acceleration_point(D[1, 0], D[0, 1], D[2, 0], D[1, 1], D[0, 2], y[2], y[3])
    k[0], k[1], k[2], k[3] = y[2], y[3], au, av
    for c in range(3):
        PSS[0, c], PSS[1, c], PSS[2, c] = D[0, 0, c], D[1, 0, c], D[0, 1, c]


@njit(cache=True, error_model="numpy")
def _stages(fc, y0, h, K, s_from, s_to, su, sv, ys, PSS, scratch, D):
    """Runge-Kutta stages K[s_from:s_to] (rows of (16, 4)); PSS: P, Su, Sv of the last one
    (the loop of :func:`wrinkle_cq.geodesics.kernels.bspline_stages` for one geodesic)."""
    uk, vk, p, q, pw, rat = fc
    for s in range(s_from, s_to):
        for c in range(4):
            acc = 0.0
            for j in range(s):
                acc += _AX[s, j] * K[j, c]
            ys[c] = y0[c] + h * acc
        point_derivs(uk, vk, p, q, pw, ys[0], ys[1], su, sv, 2, rat, scratch, D)
        a_u, a_v = geodesic_acceleration_point(D[1, 0], D[0, 1], D[2, 0], D[1, 1], D[0, 2], ys[2], ys[3])
        K[s, 0] = ys[2]
        K[s, 1] = ys[3]
        K[s, 2] = a_u
        K[s, 3] = a_v
    for c in range(3):
        PSS[0, c], PSS[1, c], PSS[2, c] = D[0, 0, c], D[1, 0, c], D[0, 1, c]


@njit(cache=True, error_model="numpy")
def _mm(e, su0, sv0):
    t = 0.0
    for c in range(3):
        a = e[0] * su0[c] + e[1] * sv0[c]
        b = e[2] * su0[c] + e[3] * sv0[c]
        t += a * a + b * b
    return t


@njit(cache=True, error_model="numpy")
def _normalise(y, k, su, sv):
    """Rescale (u', v') to unit 3D speed, and f(y) consistently (in place)."""
    sp = 0.0
    for c in range(3):
        w = y[2] * su[c] + y[3] * sv[c]
        sp += w * w
    sp = np.sqrt(sp)
    y[2] /= sp
    y[3] /= sp
    k[0] /= sp
    k[1] /= sp
    k[2] /= sp * sp
    k[3] /= sp * sp


@njit(cache=True, error_model="numpy")
def _dense_comp(F, y0, c, th):
    y = 0.0
    for i in range(7):
        y = (y + F[6 - i, c]) * (th if i % 2 == 0 else 1.0 - th)
    return y + y0[c]


@njit(cache=True, error_model="numpy")
def _root_comp(F, y0, c, target):
    """Fraction th in [0, 1] with dense(th)[c] = target (Illinois regula falsi, as
    :func:`wrinkle_cq.geodesics.events.root_on_dense`)."""
    lo, hi = 0.0, 1.0
    g_lo = _dense_comp(F, y0, c, lo) - target
    g_hi = _dense_comp(F, y0, c, hi) - target
    if np.sign(g_lo) == np.sign(g_hi):
        return lo if abs(g_lo) <= abs(g_hi) else hi
    kept = 0
    scale = max(1.0, abs(target))
    for _ in range(60):
        den = g_lo - g_hi
        th = lo + (hi - lo) * g_lo / den if den != 0 else 0.5 * (lo + hi)
        if th <= lo or th >= hi or not np.isfinite(th):
            th = 0.5 * (lo + hi)
        gt = _dense_comp(F, y0, c, th) - target
        if np.sign(gt) == np.sign(g_lo):
            if kept == -1:
                g_hi *= 0.5
            lo, g_lo = th, gt
            kept = -1
        else:
            if kept == 1:
                g_lo *= 0.5
            hi, g_hi = th, gt
            kept = 1
        if abs(gt) <= 4e-16 * scale or hi - lo <= 1e-13:
            break
    return lo if abs(_dense_comp(F, y0, c, lo) - target) <= abs(_dense_comp(F, y0, c, hi) - target) else hi


@njit(cache=True, error_model="numpy")
def _restart(fc, y, hint, k, PSS, box, scratch, D):
    """f(y) with the spans the state moves into, speed normalised; returns the spans."""
    su, sv = _spans_at(fc, y[0], y[1], y[2], y[3], hint[0], hint[1], box)
    _rhs(fc, y, su, sv, k, PSS, scratch, D)
    _normalise(y, k, PSS[1], PSS[2])
    return su, sv


@njit(cache=True, error_model="numpy")
def _record(flip, f, y, PSS, s, m, n, rec):
    """Store point n of geodesic m: face, uv, P, unit tangent, unit normal (NaN at a degenerate point, where
    the numpy path's limit normal is filled in later), arc length."""
    rf, ruv, rP, rT, rN, rs = rec.rf, rec.ruv, rec.rP, rec.rT, rec.rN, rec.rs
    su, sv = PSS[1], PSS[2]
    rf[m, n] = f
    ruv[m, n, 0], ruv[m, n, 1] = y[0], y[1]
    t0, t1, t2 = y[2] * su[0] + y[3] * sv[0], y[2] * su[1] + y[3] * sv[1], y[2] * su[2] + y[3] * sv[2]
    tn = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    n0, n1, n2 = su[1] * sv[2] - su[2] * sv[1], su[2] * sv[0] - su[0] * sv[2], su[0] * sv[1] - su[1] * sv[0]
    a = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    e2 = su[0] * su[0] + su[1] * su[1] + su[2] * su[2] + sv[0] * sv[0] + sv[1] * sv[1] + sv[2] * sv[2]
    for c in range(3):
        rP[m, n, c] = PSS[0, c]
    rT[m, n, 0], rT[m, n, 1], rT[m, n, 2] = t0 / tn, t1 / tn, t2 / tn
    if a * a <= 1e-24 * e2 * e2:
        rN[m, n, 0], rN[m, n, 1], rN[m, n, 2] = np.nan, np.nan, np.nan
    else:
        rN[m, n, 0], rN[m, n, 1], rN[m, n, 2] = flip * n0 / a, flip * n1 / a, flip * n2 / a
    rs[m, n] = s


@njit(cache=True, error_model="numpy")
def _land(fc, flip, f, y, hint, k, PSS, PSS1, box, scratch, D, s, m, n, rec):
    """A state placed on face fc (start, knot line, seam): f(y) with the spans it moves into and
    unit speed (:func:`_restart`), then point n recorded with its point evaluated by position."""
    _restart(fc, y, hint, k, PSS, box, scratch, D)
    surface_at(fc, y[0], y[1], -1, -1, 0, scratch, D)
    PSS1[0] = D[0, 0]
    PSS1[1], PSS1[2] = PSS[1], PSS[2]
    _record(flip, f, y, PSS1, s, m, n, rec)


# =============================================================================== one geodesic, by parts


@njit(cache=True, error_model="numpy", inline="always")
def _start(S, f, fc, yv, hv, k0, PSS, PSS1, box, scratch, D, d3, s0, m, rec):
    """A fresh geodesic on face f: its uv velocity from the unit 3D direction d3, then landed
    (:func:`_land`) and recorded as point 0 at arc length s0 mm."""
    _rhs(fc, yv, -1, -1, k0, PSS, scratch, D)
    duv = np.empty(2)
    metric_solve(PSS[1], PSS[2], d3, duv)
    yv[2], yv[3] = duv[0], duv[1]
    _land(fc, S.f_flip[f], f, yv, hv, k0, PSS, PSS1, box, scratch, D, s0, m, 0, rec)


@njit(cache=True, error_model="numpy", inline="always")
def _error(K, hi, tol, PSS, PSS1, e5, e3):
    """The error of a step of hi mm relative to tol: the numpy tracer's norm, with the metric at
    both ends of the step (PSS at its start, PSS1 at its end)."""
    e5[:] = 0.0
    e3[:] = 0.0
    for c in range(4):
        for j in range(_NS + 1):
            e5[c] += _E5[j] * K[j, c]
            e3[c] += _E3[j] * K[j, c]
    n5 = max(_mm(e5, PSS[1], PSS[2]), _mm(e5, PSS1[1], PSS1[2]))
    n3 = max(_mm(e3, PSS[1], PSS[2]), _mm(e3, PSS1[1], PSS1[2]))
    return abs(hi) * n5 / np.sqrt(max(n5 + 0.01 * n3, 1e-300)) / tol


@njit(cache=True, error_model="numpy", inline="always")
def _trial_step(fc, yv, hv, k0, PSS, hi, tol, K, y1, PSS1, box, ys, e5, e3, scratch, D):
    """One DOP853 step of hi mm from yv in the knot spans it starts in (span box into box): the
    stages into K, the end state into y1 and its P, Su, Sv into PSS1. Returns (accepted, the
    step-size factor, the spans)."""
    su, sv = _spans_at(fc, yv[0], yv[1], yv[2], yv[3], hv[0], hv[1], box)
    K[0] = k0
    _stages(fc, yv, hi, K, 1, _NS + 1, su, sv, ys, PSS1, scratch, D)
    for c in range(4):
        acc = 0.0
        for j in range(_NS):
            acc += _B[j] * K[j, c]
        y1[c] = yv[c] + hi * acc
    err = _error(K, hi, tol, PSS, PSS1, e5, e3)
    finite = np.isfinite(y1[0]) and np.isfinite(y1[1]) and np.isfinite(y1[2]) and np.isfinite(y1[3])
    ok = np.isfinite(err) and err <= 1.0 and finite
    fac = _SAFETY * max(err, 1e-300) ** _EXPONENT if (np.isfinite(err) and err > 0) else _FAC0
    return ok, fac, su, sv


@njit(cache=True, error_model="numpy", inline="always")
def _dense_coefficients(yv, y1, hi, K, F):
    """The step's dense-output coefficients F (7, 4) (DOP853's 7th-order interpolant; K holds
    all 16 stages)."""
    for c in range(4):
        dy = y1[c] - yv[c]
        F[0, c] = dy
        F[1, c] = hi * K[0, c] - dy
        F[2, c] = 2 * dy - hi * (K[_NS, c] + K[0, c])
        for r in range(4):
            acc = 0.0
            for j in range(_NX):
                acc += _DD[r, j] * K[j, c]
            F[3 + r, c] = hi * acc


@njit(cache=True, error_model="numpy", inline="always")
def _knot_cut(fc, yv, hi, su, sv, out_u, out_v, K, F, y1, box, ys, PSS1, scratch, D):
    """A step of hi mm that leaves its knot span or face: its dense output (3 more stages, spans
    fixed) into F, and the first knot line it crosses. Returns (step fraction, kind: 0/1 a knot
    line in u/v, -1 none, the knot value)."""
    _stages(fc, yv, hi, K, _NS + 1, _NX, su, sv, ys, PSS1, scratch, D)
    _dense_coefficients(yv, y1, hi, K, F)
    theta, kind, target = 1.0, -1, 0.0
    for c in range(2):
        if out_u if c == 0 else out_v:
            lo_b, hi_b = box[2 * c], box[2 * c + 1]
            tgt = hi_b if y1[c] > hi_b else lo_b
            th = _root_comp(F, yv, c, tgt)
            if th < theta or kind < 0:
                theta, kind, target = th, c, tgt
    return theta, kind, target


@njit(cache=True, error_model="numpy", inline="always")
def _cut_back(F, yv, y1, hv, hi, theta, kind, target, ys):
    """yv moved back to step fraction theta on the dense output F (a knot line crossed: kind 0/1,
    its coordinate set exactly to target, and at a turning point on it the side it moves to kept
    in hv; kind 2: the face's boundary)."""
    dense_eval(F, yv, theta, ys)
    if kind < 2:
        ys[kind] = target
        if theta * hi <= _TURN:
            hv[kind] = 1 if y1[kind] - yv[kind] > 0 else (-1 if y1[kind] - yv[kind] < 0 else 0)
    yv[:] = ys


@njit(cache=True, error_model="numpy", inline="always")
def _cross_seam(S, f, es, te, yv, hv, k0, PSS, PSS1, box, C, cs, scratch, D, sm, m, n, rec):
    """From face f across edge side es at parameter te (paper Fig. 7). Returns (status, face):
    RUNNING and the neighbour, with yv landed on it and recorded as point n at arc length sm mm;
    FREE at a free edge, POLE at a degenerated edge (the caller hops over its pole), HANDOFF
    where the neighbour is not packed (and face f, yv unchanged)."""
    yt = yv.copy()
    g = transfer(S, f, es, te, yt, scratch, D, C, cs)
    if g == -1:
        return FREE, f
    if g == -3:
        return POLE, f
    if g == -2:
        return HANDOFF, f
    yv[:] = yt
    _land(face_of(S, g), S.f_flip[g], g, yv, hv, k0, PSS, PSS1, box, scratch, D, sm, m, n, rec)
    return RUNNING, g


@njit(cache=True, error_model="numpy")
def _trace_one(S, tol, max_step, fresh, m, fans, rec):
    """Trace geodesic m from its state until it ends, hands off or fills its buffer (then
    f(y) and P, Su, Sv are kept in ``kst``, ``pst``, so that resuming continues bit for bit).
    ``fans``: the batch's :class:`~wrinkle_cq.geodesics.compiled_state.FanState`, ``rec``: its
    :class:`~wrinkle_cq.geodesics.compiled_state.Records`, both changed in place.

    Size: about 95 lines, a documented exception: the plain step (the step size, the test
    whether it stays in its span and face, accepting it) and the trim's cut-back are written out
    in the loop, not called: as compiled functions, even inlined by numba (``inline="always"``),
    they made the kernel 10-20 % slower (CPU time of the geodesics bench's fan, one thread,
    numba 0.68). The other parts are functions: :func:`_start`, :func:`_trial_step`,
    :func:`_knot_cut`, :func:`_cut_back`, :func:`_cross_seam` (once per seam), :func:`_keep`."""
    scratch, D, cs, C, K, F, PSS1, box, ys, y1, w, e5, e3 = _workspace(S.maxdeg)
    yv, hv = fans.y[m].copy(), fans.hint[m].copy()
    k0, PSS = np.zeros(4), np.zeros((3, 3))
    f = fans.face[m]
    fc = face_of(S, f)
    rect = S.f_rect[f] != 0
    ub = S.f_bounds[f]
    flip = S.f_flip[f]
    n = 0
    if fresh:
        _start(S, f, fc, yv, hv, k0, PSS, PSS1, box, scratch, D, fans.d3[m], fans.s[m], m, rec)
        n = 1
    else:
        k0[:] = fans.kst[m]
        PSS[:] = fans.pst[m]
    sm, hm, Lm = fans.s[m], fans.h[m], fans.L[m]
    st = RUNNING if Lm > 0 and (fresh or sm < Lm - LENGTH_SLACK) else DONE
    steps = fans.nst[m]  # kept across resumes, so MAX_STEPS bounds the whole geodesic
    cap = rec.rf.shape[1]
    while st == RUNNING:
        steps += 1
        if steps > MAX_STEPS:
            st = TOO_MANY
            break
        if n + 3 > cap:
            st = OVERFLOW
            break
        hi = min(min(hm, Lm - sm), max_step)
        if S.f_pole_off[f + 1] > S.f_pole_off[f]:  # no step into a pole's ball
            hi = min(hi, _pole_step_limit(S, f, PSS[0]))
        ok, fac, su, sv = _trial_step(fc, yv, hv, k0, PSS, hi, tol, K, y1, PSS1, box, ys, e5, e3, scratch, D)
        if not ok:
            hm = hi * min(max(fac, _REJ_MIN), _REJ_MAX)
            if hm < _H_MIN:
                st = SINGULAR
            continue
        hv[0], hv[1] = 0, 0
        h_next = hi * min(max(fac, _ACC_MIN), _ACC_MAX)
        out_u = y1[0] < box[0] or y1[0] > box[1]
        out_v = y1[1] < box[2] or y1[1] > box[3]
        if rect:
            inside = y1[0] >= ub[0] - 1e-9 and y1[0] <= ub[1] + 1e-9 and y1[1] >= ub[2] - 1e-9 and y1[1] <= ub[3] + 1e-9
        else:
            inside = in_trim(S, f, y1[0], y1[1], C, cs)
        if inside and not out_u and not out_v:
            sm += hi
            yv[:] = y1
            k0[:] = K[_NS]
            PSS[:] = PSS1
            _normalise(yv, k0, PSS[1], PSS[2])
            _record(flip, f, yv, PSS, sm, m, n, rec)
            n += 1
            hm = h_next
            if sm < Lm - LENGTH_SLACK and _near_pole(S, f, PSS[0]):
                st = POLE
        else:
            theta, kind, target = _knot_cut(fc, yv, hi, su, sv, out_u, out_v, K, F, y1, box, ys, PSS1, scratch, D)
            es, te = -1, 0.0
            if not inside:  # the trim's crossing (S to a called function, see the module docstring)
                th, e_, t_ = trim_root(S, f, F, yv, y1, C, cs, w)
                if th < theta or kind < 0:
                    theta, kind, es, te = th, 2, e_, t_
            _cut_back(F, yv, y1, hv, hi, theta, kind, target, ys)
            sm += theta * hi
            _land(fc, flip, f, yv, hv, k0, PSS, PSS1, box, scratch, D, sm, m, n, rec)
            n += 1
            hm = max(h_next, _H_AFTER_EVENT)
            if kind < 2 and sm < Lm - LENGTH_SLACK and _near_pole(S, f, PSS1[0]):
                st = POLE
            elif kind == 2:
                st, f = _cross_seam(S, f, es, te, yv, hv, k0, PSS, PSS1, box, C, cs, scratch, D, sm, m, n, rec)
                if st == HANDOFF:
                    fans.es_out[m], fans.t_out[m] = es, te
                elif st == RUNNING:
                    fc = face_of(S, f)
                    rect = S.f_rect[f] != 0
                    ub = S.f_bounds[f]
                    flip = S.f_flip[f]
                    n += 1
        if st == RUNNING and sm >= Lm - LENGTH_SLACK:
            st = DONE
    _keep(fans, rec, m, f, yv, k0, PSS, steps, sm, hm, hv, st, n)


@njit(cache=True, error_model="numpy")
def _keep(fans, rec, m, f, yv, k0, PSS, steps, sm, hm, hv, st, n):
    """Geodesic m's state into row m of the batch's state, and its number of records."""
    fans.face[m] = f
    fans.y[m] = yv
    fans.kst[m] = k0
    fans.pst[m] = PSS
    fans.nst[m] = steps
    fans.s[m], fans.h[m] = sm, hm
    fans.hint[m] = hv
    fans.status[m] = st
    rec.count[m] = n


@njit(cache=True, error_model="numpy", nogil=True)
def trace_kernel(S, tol, max_step, fresh, fans, rec, start, stop):
    """Trace geodesics start..stop-1 of a batch (``fans``: its
    :class:`~wrinkle_cq.geodesics.compiled_state.FanState`, ``rec``: its
    :class:`~wrinkle_cq.geodesics.compiled_state.Records`, both changed in place). Releases the
    GIL: :func:`wrinkle_cq.geodesics.compiled.trace` runs slices of the batch on several threads."""
    for m in range(start, stop):
        _trace_one(S, tol, max_step, fresh, m, fans, rec)
