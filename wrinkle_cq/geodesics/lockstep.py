"""The lockstep DOP853 tracer over numpy arrays: the reference the compiled kernel follows step
for step, and the tracer of every face kind the kernel does not pack.

Many geodesics advance together; every Runge-Kutta stage evaluates the Christoffel symbols of all
geodesics on a face in one vectorised call (:mod:`wrinkle_cq.geodesics.kernels` for B-spline
faces). A step on a B-spline face uses the knot span it starts in; a step that leaves its span or
the face's trim is cut back to the crossing on its dense output (:mod:`wrinkle_cq.geodesics.events`)
and goes on in the next span, or across the seam into the neighbour (paper Fig. 7,
:mod:`wrinkle_cq.geodesics.seams`); a geodesic that reaches a pole hops over it
(:mod:`wrinkle_cq.geodesics.poles`). The step policy is :mod:`wrinkle_cq.geodesics.dop853`'s.

Size: under 600 lines, one algorithm: the fan's state, the step loop and its events
stay together, as the reference the compiled kernel (:mod:`wrinkle_cq.geodesics.compiled_kernel`)
is read against step for step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from OCP.BRep import BRep_Tool

from ..errors import GeometryError
from ..geometry import differential as dg
from ..geometry.shell import Shell
from . import dop853 as _dop
from .defaults import FIRST_STEP, LENGTH_SLACK
from .events import dense_states, root_on_dense, trim_crossing
from .fan import STOP_FREE, STOP_LENGTH, STOP_SINGULAR, Geodesic
from .kernels import bspline_stages, geodesic_acceleration
from .poles import hop, shell_poles, step_limit
from .seams import cross_edge, metric_solve

_NS = _dop.N_STAGES  # 12
_B = np.ascontiguousarray(_dop.B)
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)
_AX = np.ascontiguousarray(_dop.A)  # (16, 16): the 12 stages, f(y1), and the 3 dense-output stages


class _Log:
    """Accepted points of many geodesics, stored as blocks of arrays (no per-point Python)."""

    def __init__(self):
        self.blocks = []

    def add(self, ii, faces, y, P, Su, Sv, s):
        T = y[:, 2:3] * Su + y[:, 3:4] * Sv
        T = T / np.linalg.norm(T, axis=1)[:, None]
        self.blocks.append(
            (np.asarray(ii).copy(), np.asarray(faces).copy(), y[:, :2].copy(), P.copy(), T, np.asarray(s).copy())
        )

    def geodesics(self, tracer, G, stop) -> list:
        geo = np.concatenate([b[0] for b in self.blocks])
        order = np.argsort(geo, kind="stable")  # blocks are in time order: stable keeps it
        geo = geo[order]
        faces = np.concatenate([b[1] for b in self.blocks])[order]
        uv = np.concatenate([b[2] for b in self.blocks])[order]
        P = np.concatenate([b[3] for b in self.blocks])[order]
        T = np.concatenate([b[4] for b in self.blocks])[order]
        s = np.concatenate([b[5] for b in self.blocks])[order]
        N = tracer.normals(faces, uv)
        cuts = np.searchsorted(geo, np.arange(G + 1))
        return [
            Geodesic(P[a:b], s[a:b], uv[a:b], faces[a:b], T[a:b], N[a:b], str(stop[i]))
            for i, (a, b) in enumerate(zip(cuts[:-1], cuts[1:]))
        ]


@dataclass
class _FanState:
    """The state of a fan being traced, one row per geodesic, changed in place: face ``f``,
    state ``y`` = (u, v, u', v') and its ``k`` = f(y), ``Su``/``Sv``, arc length ``s`` of
    ``L`` (mm), ``stop``, ``active``, the recorded points (``logs``), the current point ``P``
    (mm), the span sides ``hint`` after a knot event at a turning point, and the geodesics
    that hopped over a pole in this step (``hopped``), the next step's length ``h`` (mm)."""

    f: np.ndarray
    y: np.ndarray
    k: np.ndarray
    Su: np.ndarray
    Sv: np.ndarray
    s: np.ndarray
    L: np.ndarray
    stop: np.ndarray
    active: np.ndarray
    logs: _Log
    P: np.ndarray
    hint: np.ndarray
    h: np.ndarray
    hopped: list = field(default_factory=list)


@dataclass
class _Step:
    """Accepted steps that met an event: start ``y0``, end ``y1``, length ``h``, the stages
    ``K``, the knot spans ``spu``/``spv`` and span boxes ``box`` they used, and which event
    each may have met (``out_u``/``out_v``: left the span; ``out_trim``: left the trim)."""

    y0: np.ndarray
    y1: np.ndarray
    h: np.ndarray
    K: np.ndarray
    spu: np.ndarray
    spv: np.ndarray
    box: np.ndarray
    out_u: np.ndarray
    out_v: np.ndarray
    out_trim: np.ndarray

    def rows(self, j) -> _Step:
        """The steps j of these."""
        return _Step(
            self.y0[j],
            self.y1[j],
            self.h[j],
            self.K[:, j],
            self.spu[j],
            self.spv[j],
            self.box[j],
            self.out_u[j],
            self.out_v[j],
            self.out_trim[j],
        )


class Lockstep:
    """Lockstep DOP853 integration of many geodesics on one shell (``tol`` mm per step, steps
    of at most ``max_step`` mm).

    Every step of a geodesic on a B-spline face evaluates the polynomial piece of
    the knot span it starts in (``uspan``/``vspan`` fixed for all stages), so the
    right-hand side is smooth within a step and the method keeps its order. A step
    that leaves its span, or the face's trim, is cut back to the crossing with the
    step's own 7th-order dense output: the state lands exactly on the knot line
    (then the next piece is used) or on the boundary edge (then the neighbour face).
    """

    def __init__(self, shell: Shell, tol: float, max_step: float):
        self.shell = shell
        self.tol = float(tol)
        self.max_step = float(max_step)
        self._surfaces: dict = {}

    def _surf(self, f: int):
        fs = self._surfaces.get(f)
        if fs is None:
            fs = self._surfaces[f] = self.shell.surface(f)
        return fs

    def normals(self, faces, uv) -> np.ndarray:
        """Unit normals (n, 3) at uv (n, 2) on faces (n,), one vectorised call per face (the limit
        normal at a degenerate point, :meth:`FaceSurface.sample`)."""
        N = np.empty((len(faces), 3))
        for fv in np.unique(faces):
            m = faces == fv
            N[m] = self._surf(int(fv)).sample(uv[m, 0], uv[m, 1]).normal
        return N

    # -- right-hand side ------------------------------------------------------------

    def rhs(self, faces, y, us, vs, su=None, sv=None):
        """f(y) of the geodesic ODE for states y = (u, v, u', v') (n, 4); also P, Su, Sv.
        ``su``/``sv``: knot spans to evaluate (B-spline faces; -1 = by position)."""
        n = y.shape[0]
        out = np.empty_like(y)
        P, Su, Sv = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        out[:, :2] = y[:, 2:]
        groups = (
            [(faces[0], slice(None))]
            if n and np.all(faces == faces[0])
            else [(f, faces == f) for f in np.unique(faces)]
        )
        acc = np.empty((n, 2))
        for f, m in groups:
            fs = self._surf(int(f))
            if fs.evaluator.bspline is not None and su is not None:
                D = fs.evaluator.bspline.derivatives(y[m, 0], y[m, 1], 2, us[m], vs[m], su[m], sv[m])
            else:
                D = fs.derivatives(y[m, 0], y[m, 1], 2, us[m], vs[m])
            a = np.empty((D.shape[2], 2))
            geodesic_acceleration(
                D[1, 0],
                D[0, 1],
                D[2, 0],
                D[1, 1],
                D[0, 2],
                np.ascontiguousarray(y[m, 2]),
                np.ascontiguousarray(y[m, 3]),
                a,
            )
            acc[m] = a
            P[m], Su[m], Sv[m] = D[0, 0], D[1, 0], D[0, 1]
        out[:, 2:] = acc
        return out, P, Su, Sv

    def spans(self, faces, y, hint=None):
        """Knot spans (su, sv) of each state on its face, by position and direction of
        motion (a state on a knot line takes the span it moves into; ``hint`` (n, 2) of
        +-1 overrides that direction where non-zero); -1 off B-splines. Also the span
        boxes (lo_u, hi_u, lo_v, hi_v), infinite at the ends."""
        n = len(faces)
        su, sv = np.full(n, -1, dtype=np.int64), np.full(n, -1, dtype=np.int64)
        box = np.tile(np.array([-np.inf, np.inf, -np.inf, np.inf]), (n, 1))
        for fv in np.unique(faces):
            bs = self._surf(int(fv)).evaluator.bspline
            if bs is None:
                continue
            m = np.flatnonzero(faces == fv)
            side = [np.where(y[m, 2] >= 0, 1, -1), np.where(y[m, 3] >= 0, 1, -1)]
            if hint is not None:
                side = [np.where(hint[m, c] != 0, hint[m, c], side[c]) for c in (0, 1)]
            w = [y[m, 0].copy(), y[m, 1].copy()]
            for c, (per, first) in enumerate(((bs.uperiod, bs.ufirst), (bs.vperiod, bs.vfirst))):
                if per is not None:  # into [first, first + period]; moving down from `first` = from the end
                    raw = w[c]
                    wc = np.where((raw < first) | (raw > first + per), first + np.mod(raw - first, per), raw)
                    w[c] = np.where((side[c] < 0) & (wc <= first), first + per, wc)
            a, b = bs.spans(w[0], w[1], side[0], side[1])
            su[m], sv[m] = a, b
            nu, nv = bs.poles_w.shape[:2]
            for c, (sp, knots, deg, ncp, per) in enumerate(
                ((a, bs.uknots, bs.udegree, nu, bs.uperiod), (b, bs.vknots, bs.vdegree, nv, bs.vperiod))
            ):
                lo, hi = knots[sp], knots[sp + 1]
                if per is None:
                    lo = np.where(sp <= deg, -np.inf, lo)
                    hi = np.where(sp >= ncp - 1, np.inf, hi)
                else:  # the box in the frame of the unwrapped parameter
                    lo, hi = lo + (y[m, c] - w[c]), hi + (y[m, c] - w[c])
                box[m, 2 * c], box[m, 2 * c + 1] = lo, hi
        return su, sv, box

    def _stages(self, faces, y0, h, K, s_from, s_to, spu, spv, us, vs):
        """Fill Runge-Kutta stages K[s_from:s_to] (K: (16, n, 4)); B-spline faces in one
        compiled call each (:mod:`wrinkle_cq.geodesics.kernels`), others through :meth:`rhs`.
        Returns P, Su, Sv of the last stage."""
        n = y0.shape[0]
        P, Su, Sv = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        groups = (
            [(faces[0], slice(None))]
            if n and np.all(faces == faces[0])
            else [(f, faces == f) for f in np.unique(faces)]
        )
        for f, m in groups:
            bs = self._surf(int(f)).evaluator.bspline
            if bs is not None:
                Km = np.ascontiguousarray(K[:, m])
                Pm, Sum, Svm = np.empty((Km.shape[1], 3)), np.empty((Km.shape[1], 3)), np.empty((Km.shape[1], 3))
                bspline_stages(
                    bs.uknots,
                    bs.vknots,
                    bs.udegree,
                    bs.vdegree,
                    bs.poles_w,
                    bs.rational,
                    bs.uperiod or 0.0,
                    bs.vperiod or 0.0,
                    _AX,
                    np.ascontiguousarray(y0[m]),
                    np.ascontiguousarray(h[m]),
                    Km,
                    np.ascontiguousarray(spu[m]),
                    np.ascontiguousarray(spv[m]),
                    s_from,
                    s_to,
                    Pm,
                    Sum,
                    Svm,
                )
                K[:, m] = Km
                P[m], Su[m], Sv[m] = Pm, Sum, Svm
            else:
                hm = h[m][:, None]
                for s in range(s_from, s_to):
                    dy = hm * np.tensordot(_AX[s, :s], K[:s, m], axes=(0, 0))
                    K[s, m], P[m], Su[m], Sv[m] = self.rhs(faces[m], y0[m] + dy, us[m], vs[m])
        return P, Su, Sv

    def step(self, faces, y0, h, k0, su0, sv0, spu, spv):
        """One DOP853 step of length h (n,) from y0 with f(y0) = k0, knot spans fixed.
        Returns y1, error ratio (<= 1: accept), the stages K (16, n, 4; 13 filled), P1, Su1, Sv1."""
        n = y0.shape[0]
        us = np.where(y0[:, 2] >= 0, 1, -1).astype(np.int64)
        vs = np.where(y0[:, 3] >= 0, 1, -1).astype(np.int64)
        K = np.zeros((_dop.N_STAGES_EXTENDED, n, 4))
        K[0] = k0
        # stage 12 of DOP853 is f(y1) (A[12, :12] = B): first-same-as-last
        with np.errstate(invalid="ignore", over="ignore"):  # (a step that overflows is rejected below)
            P1, Su1, Sv1 = self._stages(faces, y0, h, K, 1, _NS + 1, spu, spv, us, vs)
        y1 = y0 + h[:, None] * np.tensordot(_B, K[:_NS], axes=(0, 0))
        e5 = np.tensordot(_E5, K[: _NS + 1], axes=(0, 0))
        e3 = np.tensordot(_E3, K[: _NS + 1], axes=(0, 0))

        def mm(e, su, sv):
            pos = e[:, :1] * su + e[:, 1:2] * sv
            vel = e[:, 2:3] * su + e[:, 3:4] * sv  # x 1 mm
            return dg.dot(pos, pos) + dg.dot(vel, vel)

        # the uv error measured in mm with the metric at both ends of the step: near a pole the
        # metric of one parameter grows from 0 along the step, so the start alone misjudges it
        n5 = np.maximum(mm(e5, su0, sv0), mm(e5, Su1, Sv1))
        n3 = np.maximum(mm(e3, su0, sv0), mm(e3, Su1, Sv1))
        denom = np.sqrt(np.maximum(n5 + 0.01 * n3, 1e-300))
        err = np.abs(h) * n5 / denom / self.tol
        return y1, err, K, P1, Su1, Sv1

    def dense(self, faces, y0, y1, h, K, spu, spv):
        """Coefficients F (7, n, 4) of the step's dense output (3 more stages, spans fixed)."""
        us = np.where(y0[:, 2] >= 0, 1, -1).astype(np.int64)
        vs = np.where(y0[:, 3] >= 0, 1, -1).astype(np.int64)
        K = K.copy()
        self._stages(faces, y0, h, K, _NS + 1, _dop.N_STAGES_EXTENDED, spu, spv, us, vs)
        hh = h[:, None]
        F = np.empty((_dop.INTERPOLATOR_POWER, y0.shape[0], 4))
        dy = y1 - y0
        F[0] = dy
        F[1] = hh * K[0] - dy
        F[2] = 2 * dy - hh * (K[_NS] + K[0])
        F[3:] = hh * np.tensordot(_dop.D, K, axes=(1, 0))
        return F

    @staticmethod
    def normalise(y, k, su, sv):
        """Rescale (u', v') to unit 3D speed (arc-length drift), and f(y) consistently."""
        vel = y[:, 2:3] * su + y[:, 3:4] * sv
        speed = np.linalg.norm(vel, axis=1)
        y = y.copy()
        k = k.copy()
        y[:, 2:] /= speed[:, None]
        k[:, :2] /= speed[:, None]
        k[:, 2:] /= (speed * speed)[:, None]
        return y, k

    def restart(self, ii, f, y, k, Su, Sv, hint=None):
        """Recompute f(y) (and Su, Sv) of geodesics ii with the spans they move into (``hint``:
        the span sides set after a knot event at a turning point, see :meth:`spans`)."""
        spu, spv, _ = self.spans(f[ii], y[ii], hint[ii] if hint is not None else None)
        kk, _, su, sv = self.rhs(f[ii], y[ii], np.where(y[ii, 2] >= 0, 1, -1), np.where(y[ii, 3] >= 0, 1, -1), spu, spv)
        yn, kn = self.normalise(y[ii], kk, su, sv)
        y[ii], k[ii], Su[ii], Sv[ii] = yn, kn, su, sv

    def trace_numpy(self, faces, uv, d3, lengths) -> list[Geodesic]:
        """The lockstep numpy tracer (the reference of the compiled one; any face kind)."""
        poles = shell_poles(self.shell)
        st = self._start(faces, uv, d3, lengths)
        n_iter = 0
        while np.any(st.active):
            n_iter += 1
            if n_iter > _dop.MAX_STEPS:
                raise GeometryError("geodesic tracing did not finish (too many steps)")
            if not self._advance(st, poles):
                continue
            done = st.active & (st.s >= st.L - LENGTH_SLACK)
            st.active[done] = False
        return st.logs.geodesics(self, len(st.f), st.stop)

    def _start(self, faces, uv, d3, lengths) -> _FanState:
        """The fan at its start points uv on ``faces``, directions d3 (3D), lengths (mm)."""
        G = len(faces)
        hint = np.zeros((G, 2), dtype=np.int64)
        f = np.asarray(faces, dtype=int).copy()
        y = np.zeros((G, 4))
        y[:, :2] = uv
        ones = np.ones(G, dtype=int)
        _, P, Su, Sv = self.rhs(f, y, ones, ones)
        y[:, 2:] = metric_solve(Su, Sv, d3)
        k = np.empty_like(y)
        self.restart(np.arange(G), f, y, k, Su, Sv, hint)
        L = np.asarray(lengths, dtype=float)
        s = np.zeros(G)
        h = np.minimum(np.full(G, min(FIRST_STEP, self.max_step)), np.maximum(L, 1e-12))
        stop = np.array([STOP_LENGTH] * G, dtype=object)
        active = L > 0
        logs = _Log()
        logs.add(np.arange(G), f, y, P, Su, Sv, s)
        return _FanState(f, y, k, Su, Sv, s, L, stop, active, logs, P.copy(), hint, h)

    def _advance(self, st: _FanState, poles) -> bool:
        """One lockstep step of every active geodesic: the rejected ones shrink their next
        step (or stop as singular below ``H_MIN``), the accepted ones land (:meth:`_land`).
        False: none was accepted."""
        f, y, h, idx = st.f, st.y, st.h, np.flatnonzero(st.active)
        hi = np.minimum(np.minimum(h[idx], st.L[idx] - st.s[idx]), self.max_step)
        if poles.items:  # no step into a pole's ball (wrinkle_cq.geodesics.poles)
            hi = np.minimum(hi, [step_limit(poles, f[i], st.P[i]) for i in idx])
        spu, spv, box = self.spans(f[idx], y[idx], st.hint[idx])
        y1, err, K, P1, Su1, Sv1 = self.step(f[idx], y[idx], hi, st.k[idx], st.Su[idx], st.Sv[idx], spu, spv)
        ok = np.isfinite(err) & (err <= 1.0) & np.all(np.isfinite(y1), axis=1)
        fac = np.where(
            np.isfinite(err) & (err > 0),
            _dop.SAFETY * np.power(np.maximum(err, 1e-300), _dop.EXPONENT),
            _dop.FAC_NO_ERROR,
        )
        rej = idx[~ok]
        if rej.size:
            h[rej] = hi[~ok] * np.clip(fac[~ok], _dop.REJECT_MIN, _dop.REJECT_MAX)
            for i in rej[h[rej] < _dop.H_MIN]:
                st.stop[i], st.active[i] = STOP_SINGULAR, False
        acc = np.flatnonzero(ok)
        if acc.size == 0:
            return False
        ia = idx[acc]
        st.hint[ia] = 0
        ya, bx = y1[acc], box[acc]
        # events: leaving the knot span (u or v), leaving the trim
        out_u = (ya[:, 0] < bx[:, 0]) | (ya[:, 0] > bx[:, 1])
        out_v = (ya[:, 1] < bx[:, 2]) | (ya[:, 1] > bx[:, 3])
        inside = np.ones(acc.size, dtype=bool)
        for fv in np.unique(f[ia]):
            m = f[ia] == fv
            inside[m] = self._surf(int(fv)).inside(ya[m, 0], ya[m, 1])
        step = _Step(y[ia], ya, hi[acc], K[:, acc], spu[acc], spv[acc], bx, out_u, out_v, ~inside)
        h_next = hi[acc] * np.clip(fac[acc], _dop.ACCEPT_MIN, _dop.ACCEPT_MAX)
        self._land(ia, step, P1[acc], Su1[acc], Sv1[acc], h_next, st)
        if st.hopped:  # after a hop the step starts afresh (as the compiled kernel restarts)
            hop_i = np.array(st.hopped)
            h[hop_i] = np.minimum(min(FIRST_STEP, self.max_step), np.maximum(st.L[hop_i] - st.s[hop_i], 1e-12))
            st.hopped.clear()
        return True

    def _land(self, ia, step: _Step, P1, Su1, Sv1, h_next, st: _FanState) -> None:
        """The accepted steps of geodesics ia (end points P1, Su1, Sv1; next steps h_next): one
        that met no event moves to its end, the others are cut back to the event (:meth:`_events`)."""
        plain = ~step.out_trim & ~step.out_u & ~step.out_v
        js = np.flatnonzero(plain)
        if js.size:
            ii = ia[js]
            yn, kn = self.normalise(step.y1[js], step.K[_NS][js], Su1[js], Sv1[js])
            st.y[ii], st.k[ii], st.Su[ii], st.Sv[ii] = yn, kn, Su1[js], Sv1[js]
            st.s[ii] += step.h[js]
            self._wrap(st.f[ii], st.y, ii)
            st.logs.add(ii, st.f[ii], st.y[ii], P1[js], st.Su[ii], st.Sv[ii], st.s[ii])
            st.P[ii] = P1[js]
            st.h[ii] = h_next[js]
            self._near_poles(ii, P1[js], st)
        je = np.flatnonzero(~plain)
        if je.size:
            self._events(ia[je], step.rows(je), st)
            st.h[ia[je]] = np.maximum(h_next[je], 1e-6)

    @staticmethod
    def _tangent(yi, su, sv):
        t = yi[2] * su + yi[3] * sv
        return t / np.linalg.norm(t)

    def _wrap(self, faces, y, ii):
        for fv in np.unique(faces):
            fs = self._surf(int(fv))
            if fs.u_period or fs.v_period:
                m = ii[faces == fv]
                y[m, 0], y[m, 1] = fs.wrap_uv(y[m, 0], y[m, 1])

    # -- events ---------------------------------------------------------------------------

    def _events(self, ii, step: _Step, st: _FanState):
        """Cut the steps of geodesics ii back to their first event (knot line or trim boundary)
        with the dense output (:mod:`wrinkle_cq.geodesics.events`), and carry on from there."""
        y0, y1, hs, K, spu, spv, box = step.y0, step.y1, step.h, step.K, step.spu, step.spv, step.box
        f, y, k, Su, Sv, s, logs, stop, active = st.f, st.y, st.k, st.Su, st.Sv, st.s, st.logs, st.stop, st.active
        faces = f[ii].copy()
        F = self.dense(faces, y0, y1, hs, K, spu, spv)
        n = len(ii)
        theta = np.ones(n)
        kind = np.full(n, -1)  # 0: u knot line, 1: v knot line, 2: trim
        target = np.zeros(n)
        for c, out in ((0, step.out_u), (1, step.out_v)):
            m = np.flatnonzero(out)
            if m.size:
                lo_b, hi_b = box[m, 2 * c], box[m, 2 * c + 1]
                tgt = np.where(y1[m, c] > hi_b, hi_b, lo_b)
                th = root_on_dense(F[:, m], y0[m], np.full(m.size, c), tgt)
                better = (th < theta[m]) | (kind[m] < 0)
                theta[m[better]], kind[m[better]], target[m[better]] = th[better], c, tgt[better]
        edges_info = {}
        m = np.flatnonzero(step.out_trim)
        for fv in np.unique(faces[m]):
            g = m[faces[m] == fv]
            th, info = trim_crossing(self.shell, self._surf(int(fv)), int(fv), F[:, g], y0[g], y1[g])
            for j, (tj, inf) in enumerate(zip(th, info)):
                if tj < theta[g[j]] or kind[g[j]] < 0:
                    theta[g[j]], kind[g[j]] = tj, 2
                    edges_info[g[j]] = inf
        ys = dense_states(F, y0, theta)
        rows = np.flatnonzero((kind == 0) | (kind == 1))
        ys[rows, kind[rows]] = target[rows]  # exactly on the knot line
        # landing where the step started: the geodesic turns back across the line here, so
        # the next span is the one the step moved into, not the one the velocity points to
        turn = rows[theta[rows] * hs[rows] <= 1e-9]
        st.hint[ii[turn], kind[turn]] = np.sign(y1[turn, kind[turn]] - y0[turn, kind[turn]]).astype(np.int64)
        y[ii] = ys
        s[ii] += theta * hs
        # into the face's period first (a landing on a periodic surface's seam knot moves to the
        # start of the period), then f(y), Su, Sv, P with the spans the states move into: the
        # next step's first stage and its spans then belong to the same polynomial piece
        self._wrap(f[ii], y, ii)
        self.restart(ii, f, y, k, Su, Sv, st.hint)
        P = np.empty((n, 3))
        for fv in np.unique(faces):
            mm = faces == fv
            P[mm] = self._surf(int(fv)).point(y[ii[mm], 0], y[ii[mm], 1])
        logs.add(ii, f[ii], y[ii], P, Su[ii], Sv[ii], s[ii])
        st.P[ii] = P
        for j in np.flatnonzero(kind == 2):
            i = ii[j]
            edge, tfoot = edges_info[j]
            if BRep_Tool.Degenerated_s(edge):  # on a pole: over it (poles.hop)
                pk = shell_poles(self.shell).near(f[i], P[j])
                if pk < 0 or not self._hop(i, pk, P[j], st):
                    stop[i], active[i] = STOP_SINGULAR, False
            elif not self._transfer(i, edge, tfoot, st):
                stop[i], active[i] = STOP_FREE, False
        self._near_poles(ii[kind != 2], P[kind != 2], st)

    # -- poles ----------------------------------------------------------------------------

    def _near_poles(self, ii, P, st: _FanState) -> None:
        """Geodesics ii (points P) that came within the pole radius of a pole of their face hop
        over it (:func:`wrinkle_cq.geodesics.poles.hop`); one that cannot stops as singular."""
        f, s, L, stop, active = st.f, st.s, st.L, st.stop, st.active
        poles = shell_poles(self.shell)
        if not poles.items or len(ii) == 0:
            return
        near = np.zeros(len(ii), dtype=bool)
        for fv, ks in poles.of_face.items():
            m = f[ii] == fv
            for kk in ks:
                near[m] |= np.linalg.norm(P[m] - poles.items[kk].point, axis=1) < poles.radius
        for j in np.flatnonzero(near):
            i = ii[j]
            if not active[i] or s[i] >= L[i] - LENGTH_SLACK:
                continue
            pk = poles.near(f[i], P[j])
            if not self._hop(i, pk, P[j], st):
                stop[i], active[i] = STOP_SINGULAR, False

    def _hop(self, i, pk, P, st: _FanState) -> bool:
        """Geodesic i, at P in the ball of pole pk, carried across it (False: it cannot be)."""
        f, y, k, Su, Sv, s, L, logs = st.f, st.y, st.k, st.Su, st.Sv, st.s, st.L, st.logs
        res = hop(self.shell, P, self._tangent(y[i], Su[i], Sv[i]), pk, max_length=L[i] - s[i])
        if res is None:
            return False
        gi, uvg, d2, length = res
        D = self._surf(gi).derivatives(uvg[:1], uvg[1:], 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            vel = metric_solve(D[1, 0], D[0, 1], d2[None])[0]
        if not np.all(np.isfinite(vel)):  # (landed on a degenerate point after all)
            return False
        f[i] = gi
        y[i, :2] = uvg
        y[i, 2:] = vel
        s[i] += length
        ii = np.array([i])
        self.restart(ii, f, y, k, Su, Sv, st.hint)
        logs.add(ii, f[ii], y[ii], D[0, 0], Su[ii], Sv[ii], s[ii])
        st.P[i] = D[0, 0, 0]
        st.hopped.append(i)
        return True

    def _transfer(self, i, edge, t, st: _FanState) -> bool:
        """Move geodesic i across ``edge`` (edge parameter t) onto the neighbouring face (paper
        Fig. 7, :func:`~wrinkle_cq.geodesics.seams.cross_edge`)."""
        f, y, k, Su, Sv, s, logs = st.f, st.y, st.k, st.Su, st.Sv, st.s, st.logs
        d1 = self._tangent(y[i], Su[i], Sv[i])
        crossed = cross_edge(self.shell, int(f[i]), y[i, :2], d1, edge, t)
        if crossed is None:
            return False
        gi, uvg, d2 = crossed
        f[i] = gi
        y[i, :2] = uvg
        D = self._surf(gi).derivatives(uvg[:1], uvg[1:], 1)
        y[i, 2:] = metric_solve(D[1, 0], D[0, 1], d2[None])[0]
        ii = np.array([i])
        self.restart(ii, f, y, k, Su, Sv, st.hint)
        logs.add(ii, f[ii], y[ii], D[0, 0], Su[ii], Sv[ii], s[ii])
        st.P[i] = D[0, 0, 0]
        return True
