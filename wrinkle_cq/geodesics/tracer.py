"""Geodesics on B-rep shells: traced in lockstep over numpy arrays, across trimmed seams.

Two methods (paper §3):

* ``"rk"`` (default): the geodesic equation in the face's own (u, v),
  ``x_k'' + Gamma^k_ij x_i' x_j' = 0`` with arc length as the parameter, integrated by
  the embedded Runge-Kutta pair of Dormand & Prince (DOP853, order 8 with 5th/3rd
  order error estimators; coefficients from SciPy) with per-geodesic adaptive steps
  and error control in mm. Many geodesics advance together: every stage evaluates
  the Christoffel symbols of all geodesics on a face in one vectorised call. Steps
  stop and restart exactly on knot lines where the surface is less than C2 (the
  double knots of converted analytic surfaces: second derivatives jump there) and
  on trim boundaries, where the geodesic moves on to the neighbouring face.
* ``"euler"``: the paper's algorithm, kept as the baseline: step along the tangent,
  project back with Newton (``ShapeAnalysis_Surface.NextValueOfUV``), new direction
  ``N x (N x (C_i - C_{i-1}))``, halve the step while the projection distance exceeds
  the tolerance. It is **first order** and per point (OCP calls in a Python loop).

Crossing a seam (paper Fig. 7): the exit point on the boundary edge is located by
regula falsi on the step length (signed uv distance to the edge's pcurve), the
point moves to the face on the other side of that edge, and the direction keeps
its component along the edge tangent ``t`` (so the angle with the edge is kept)
while the rest turns into the neighbour's tangent plane, heading into it:
``d2 = (d1.t) t + sqrt(1 - (d1.t)^2) b2`` with ``b2`` the unit vector of the
neighbour's tangent plane orthogonal to ``t`` that points into the neighbour.
On a C1 seam this is the exact continuation; on a G0 seam it unfolds the seam.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from OCP.BRep import BRep_Tool
from ..errors import GeometryError, ParameterError
from ..geometry import differential as dg
from ..geometry.boundary import make_boundary
from ..geometry.shell import Shell
from ..validation import check_length
from . import dop853 as _dop
from .euler import trace_euler
from .fan import Fan, Geodesic, STOP_FREE, STOP_LENGTH, STOP_SINGULAR, fold_distance
from .kernels import bspline_stages, geodesic_acceleration
from .poles import hop, shell_poles, step_limit
from .seams import chord_intersections, cross_edge, first_crossing, metric_solve, pcurve_foot


_NS = _dop.N_STAGES  # 12
_A = np.ascontiguousarray(_dop.A[:_NS, :_NS])
_B = np.ascontiguousarray(_dop.B)
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)
_AX = np.ascontiguousarray(_dop.A)  # (16, 16): the 12 stages, f(y1), and the 3 dense-output stages

# =============================================================================== helpers


class _Log:
    """Accepted points of many geodesics, stored as blocks of arrays (no per-point Python)."""

    def __init__(self):
        self.blocks = []

    def add(self, ii, faces, y, P, Su, Sv, s):
        T = y[:, 2:3] * Su + y[:, 3:4] * Sv
        T = T / np.linalg.norm(T, axis=1)[:, None]
        self.blocks.append((np.asarray(ii).copy(), np.asarray(faces).copy(), y[:, :2].copy(), P.copy(), T, np.asarray(s).copy()))

    def geodesics(self, tracer, G, stop) -> list:
        geo = np.concatenate([b[0] for b in self.blocks])
        order = np.argsort(geo, kind="stable")  # blocks are in time order: stable keeps it
        geo = geo[order]
        faces = np.concatenate([b[1] for b in self.blocks])[order]
        uv = np.concatenate([b[2] for b in self.blocks])[order]
        P = np.concatenate([b[3] for b in self.blocks])[order]
        T = np.concatenate([b[4] for b in self.blocks])[order]
        s = np.concatenate([b[5] for b in self.blocks])[order]
        N = np.empty_like(P)
        for fv in np.unique(faces):
            m = faces == fv
            N[m] = tracer._surf(int(fv)).sample(uv[m, 0], uv[m, 1]).normal
        cuts = np.searchsorted(geo, np.arange(G + 1))
        return [Geodesic(P[a:b], s[a:b], uv[a:b], faces[a:b], T[a:b], N[a:b], str(stop[i]))
                for i, (a, b) in enumerate(zip(cuts[:-1], cuts[1:]))]


def _dense(F, y0, theta):
    """DOP853 dense output (7th order) of one step at fractions theta (n,): states (n, 4)."""
    x = theta[:, None]
    y = np.zeros_like(y0)
    for i, f in enumerate(F[::-1]):
        y = y + f
        y = y * (x if i % 2 == 0 else 1.0 - x)
    return y + y0


def _root_on_dense(F, y0, comp, target, iters: int = 60):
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


class Tracer:
    """Lockstep DOP853 integration of many geodesics on one shell.

    Every step of a geodesic on a B-spline face evaluates the polynomial piece of
    the knot span it starts in (``uspan``/``vspan`` fixed for all stages), so the
    right-hand side is smooth within a step and the method keeps its order. A step
    that leaves its span, or the face's trim, is cut back to the crossing with the
    step's own 7th-order dense output: the state lands exactly on the knot line
    (then the next piece is used) or on the boundary edge (then the neighbour face).
    """

    def __init__(self, shell: Shell, tol: float, max_step: float, compiled: bool = True):
        self.shell = shell
        self.tol = float(tol)
        self.max_step = float(max_step)
        self.compiled = compiled
        self._surfaces: dict = {}
        self.hint = None  # (G, 2) span-side overrides after a knot event at a turning point

    def _surf(self, f: int):
        fs = self._surfaces.get(f)
        if fs is None:
            fs = self._surfaces[f] = self.shell.surface(f)
        return fs

    # -- right-hand side ------------------------------------------------------------

    def rhs(self, faces, y, us, vs, su=None, sv=None):
        """f(y) of the geodesic ODE for states y = (u, v, u', v') (n, 4); also P, Su, Sv.
        ``su``/``sv``: knot spans to evaluate (B-spline faces; -1 = by position)."""
        n = y.shape[0]
        out = np.empty_like(y)
        P, Su, Sv = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        out[:, :2] = y[:, 2:]
        groups = [(faces[0], slice(None))] if n and np.all(faces == faces[0]) else \
            [(f, faces == f) for f in np.unique(faces)]
        acc = np.empty((n, 2))
        for f, m in groups:
            fs = self._surf(int(f))
            if fs.evaluator.bspline is not None and su is not None:
                D = fs.evaluator.bspline.derivatives(y[m, 0], y[m, 1], 2, us[m], vs[m], su[m], sv[m])
            else:
                D = fs.derivatives(y[m, 0], y[m, 1], 2, us[m], vs[m])
            a = np.empty((D.shape[2], 2))
            geodesic_acceleration(D[1, 0], D[0, 1], D[2, 0], D[1, 1], D[0, 2],
                                     np.ascontiguousarray(y[m, 2]), np.ascontiguousarray(y[m, 3]), a)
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
            for c, (sp, knots, deg, ncp, per) in enumerate(((a, bs.uknots, bs.udegree, nu, bs.uperiod),
                                                             (b, bs.vknots, bs.vdegree, nv, bs.vperiod))):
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
        compiled call each (:mod:`wrinkle_cq.geodesic_kernels`), others through :meth:`rhs`.
        Returns P, Su, Sv of the last stage."""
        n = y0.shape[0]
        P, Su, Sv = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        groups = [(faces[0], slice(None))] if n and np.all(faces == faces[0]) else \
            [(f, faces == f) for f in np.unique(faces)]
        for f, m in groups:
            bs = self._surf(int(f)).evaluator.bspline
            if bs is not None:
                Km = np.ascontiguousarray(K[:, m])
                Pm, Sum, Svm = np.empty((Km.shape[1], 3)), np.empty((Km.shape[1], 3)), np.empty((Km.shape[1], 3))
                bspline_stages(bs.uknots, bs.vknots, bs.udegree, bs.vdegree, bs.poles_w, bs.rational,
                               bs.uperiod or 0.0, bs.vperiod or 0.0, _AX, np.ascontiguousarray(y0[m]),
                               np.ascontiguousarray(h[m]), Km, np.ascontiguousarray(spu[m]),
                               np.ascontiguousarray(spv[m]), s_from, s_to, Pm, Sum, Svm)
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
        e5 = np.tensordot(_E5, K[:_NS + 1], axes=(0, 0))
        e3 = np.tensordot(_E3, K[:_NS + 1], axes=(0, 0))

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

    def restart(self, ii, f, y, k, Su, Sv):
        """Recompute f(y) (and Su, Sv) of geodesics ii with the spans they move into."""
        spu, spv, _ = self.spans(f[ii], y[ii], self.hint[ii] if self.hint is not None else None)
        kk, _, su, sv = self.rhs(f[ii], y[ii], np.where(y[ii, 2] >= 0, 1, -1), np.where(y[ii, 3] >= 0, 1, -1), spu, spv)
        yn, kn = self.normalise(y[ii], kk, su, sv)
        y[ii], k[ii], Su[ii], Sv[ii] = yn, kn, su, sv

    # -- the main loop ----------------------------------------------------------------

    def trace(self, faces, uv, d3, lengths) -> list[Geodesic]:
        """Geodesics from faces/uv (G,) (G, 2) with unit 3D directions d3 (G, 3), lengths (G,) mm.

        With ``compiled`` (default), geodesics on B-spline and plane faces run in the compiled
        kernel of :mod:`wrinkle_cq.geodesic_compiled` (the same steps, on all cores); one that
        reaches a pole hops over it (:func:`wrinkle_cq.poles.hop`, as in :meth:`trace_numpy`)
        and goes on in the kernel; the others, and those it hands back at a face it cannot
        pack, continue in :meth:`trace_numpy`.
        """
        faces = np.asarray(faces, dtype=int)
        uv, d3 = np.asarray(uv, dtype=float).reshape(-1, 2), np.asarray(d3, dtype=float).reshape(-1, 3)
        L = np.asarray(lengths, dtype=float)
        G = len(faces)
        if not self.compiled or G == 0:
            return self.trace_numpy(faces, uv, d3, L)
        from . import compiled as gc

        if not gc.WAIT_FOR_KERNELS and not gc.kernels_cached():
            # the first run after installing: the kernel compiles in the background (about a
            # minute, once) while this run traces with the numpy tracer, the same algorithm
            gc.compile_in_background()
            return self.trace_numpy(faces, uv, d3, L)

        fast_face = gc.shell_arrays(self.shell).f_fast
        out: list = [None] * G
        heads: list = [[] for _ in range(G)]  # recorded blocks before the current segment
        s0 = np.zeros(G)  # arc length where the current segment starts
        cur_f, cur_uv, cur_d = faces.copy(), uv.copy(), d3.copy()
        rest: dict = {}  # i -> numpy continuation from (face, uv, d3) at s0
        names = {gc.DONE: STOP_LENGTH, gc.FREE: STOP_FREE, gc.SINGULAR: STOP_SINGULAR}
        todo = np.flatnonzero(fast_face[faces] != 0)
        rest.update({int(i): None for i in np.setdiff1d(np.arange(G), todo)})
        while todo.size:
            pieces, status, (face, y, s, es, te) = gc.trace(self.shell, cur_f[todo], cur_uv[todo], cur_d[todo],
                                                           L[todo] - s0[todo], self.tol, self.max_step)
            if np.any(status == gc.TOO_MANY):
                raise GeometryError("geodesic tracing did not finish (too many steps)")
            again = []
            for j, i in enumerate(todo):
                blocks = [np.concatenate(col) for col in zip(*pieces[j])]
                blocks[5] = blocks[5] + s0[i]
                self._fill_normals(blocks)
                heads[i].append(blocks)
                st = int(status[j])
                if st in names:
                    out[i] = self._geodesic(heads[i], names[st])
                    continue
                s_here = s0[i] + float(s[j])
                if st == gc.POLE:
                    res = self._compiled_hop(int(face[j]), blocks, L[i] - s_here)
                    if res is None:
                        out[i] = self._geodesic(heads[i], STOP_SINGULAR)
                        continue
                    gi, uvg, dg_, length = res
                    s0[i], cur_f[i], cur_uv[i], cur_d[i] = s_here + length, gi, uvg, dg_
                    if s0[i] >= L[i] - 1e-9:  # it ended inside the pole's ball
                        heads[i].append(self._point_block(gi, uvg, dg_, s0[i]))
                        out[i] = self._geodesic(heads[i], STOP_LENGTH)
                    elif fast_face[gi]:
                        again.append(i)
                    else:
                        rest[int(i)] = (s0[i], gi, uvg, dg_)
                    continue
                crossed = cross_edge(self.shell, int(face[j]), blocks[1][-1], blocks[3][-1],
                                     gc.edge_side_object(self.shell, int(es[j])), float(te[j]))
                if crossed is None:
                    out[i] = self._geodesic(heads[i], STOP_FREE)
                else:
                    rest[int(i)] = (s_here, crossed[0], crossed[1], crossed[2])
            todo = np.array(again, dtype=int)
        if rest:
            idx = sorted(rest)
            fs_, uvs, ds, ls = [], [], [], []
            for i in idx:
                r = rest[i]
                if r is None:
                    fs_.append(faces[i]); uvs.append(uv[i]); ds.append(d3[i]); ls.append(L[i])
                else:
                    fs_.append(r[1]); uvs.append(r[2]); ds.append(r[3]); ls.append(max(L[i] - r[0], 0.0))
            cont = self.trace_numpy(np.array(fs_), np.array(uvs), np.array(ds), np.array(ls))
            for i, g in zip(idx, cont):
                r = rest[i]
                if r is None:
                    out[i] = g
                else:
                    head = self._geodesic(heads[i], g.stop)
                    g.arclength = g.arclength + r[0]
                    out[i] = Geodesic(*(np.concatenate([getattr(head, k), getattr(g, k)])
                                        for k in ("points", "arclength", "uv", "faces", "tangents", "normals")), g.stop)
        return out

    def _compiled_hop(self, face: int, blocks, max_length: float):
        """The hop of a geodesic the compiled kernel stopped at a pole (its last record)."""
        poles = shell_poles(self.shell)
        P, T = blocks[2][-1], blocks[3][-1]
        pk = poles.near(face, P)
        if pk < 0:
            return None
        return hop(self.shell, P, T, pk, max_length=max_length)

    def _point_block(self, f: int, uv, d, s: float):
        """One recorded point (faces, uv, P, T, N, s) at uv on face f with tangent d."""
        smp = self._surf(int(f)).sample(uv[:1], uv[1:])
        return [np.array([f]), np.asarray(uv, dtype=float)[None], smp.point, np.asarray(d, dtype=float)[None],
                smp.normal, np.array([s])]

    def _fill_normals(self, blocks) -> None:
        """The normals of degenerate points, left NaN by the compiled tracer, from
        :meth:`FaceSurface.sample` (its limit normal), in place."""
        faces, uv, N = blocks[0], blocks[1], blocks[4]
        bad = np.flatnonzero(~np.isfinite(N[:, 0]))
        for fv in np.unique(faces[bad]):
            m = bad[faces[bad] == fv]
            N[m] = self._surf(int(fv)).sample(uv[m, 0], uv[m, 1]).normal

    @staticmethod
    def _geodesic(heads, stop: str) -> Geodesic:
        """A :class:`Geodesic` from the compiled tracer's records (lists of blocks: faces, uv,
        P, T, N, s), joined in order."""
        faces, uv, P, T, N, s = (np.concatenate(col) for col in zip(*heads))
        return Geodesic(P, s, uv, faces.astype(int), T, N, stop)

    def trace_numpy(self, faces, uv, d3, lengths) -> list[Geodesic]:
        """The lockstep numpy tracer (the reference of the compiled one; any face kind)."""
        G = len(faces)
        self.hint = np.zeros((G, 2), dtype=np.int64)
        self._hopped = []
        poles = shell_poles(self.shell)
        f = np.asarray(faces, dtype=int).copy()
        y = np.zeros((G, 4))
        y[:, :2] = uv
        ones = np.ones(G, dtype=int)
        _, P, Su, Sv = self.rhs(f, y, ones, ones)
        y[:, 2:] = metric_solve(Su, Sv, d3)
        k = np.empty_like(y)
        self.restart(np.arange(G), f, y, k, Su, Sv)
        L = np.asarray(lengths, dtype=float)
        s = np.zeros(G)
        h = np.minimum(np.full(G, min(1.0, self.max_step)), np.maximum(L, 1e-12))
        stop = np.array([STOP_LENGTH] * G, dtype=object)
        active = L > 0
        logs = _Log()
        logs.add(np.arange(G), f, y, P, Su, Sv, s)
        self._Pc = P.copy()  # the current point of each geodesic (mm)
        n_iter = 0
        while np.any(active):
            n_iter += 1
            if n_iter > _dop.MAX_STEPS:
                raise GeometryError("geodesic tracing did not finish (too many steps)")
            idx = np.flatnonzero(active)
            hi = np.minimum(np.minimum(h[idx], L[idx] - s[idx]), self.max_step)
            if poles.items:  # no step into a pole's ball (wrinkle_cq.poles)
                hi = np.minimum(hi, [step_limit(poles, f[i], self._Pc[i]) for i in idx])
            spu, spv, box = self.spans(f[idx], y[idx], self.hint[idx])
            y1, err, K, P1, Su1, Sv1 = self.step(f[idx], y[idx], hi, k[idx], Su[idx], Sv[idx], spu, spv)
            ok = np.isfinite(err) & (err <= 1.0) & np.all(np.isfinite(y1), axis=1)
            fac = np.where(np.isfinite(err) & (err > 0), _dop.SAFETY * np.power(np.maximum(err, 1e-300), _dop.EXPONENT),
                           _dop.FAC_NO_ERROR)
            rej = idx[~ok]
            if rej.size:
                h[rej] = hi[~ok] * np.clip(fac[~ok], _dop.REJECT_MIN, _dop.REJECT_MAX)
                for i in rej[h[rej] < _dop.H_MIN]:
                    stop[i], active[i] = STOP_SINGULAR, False
            acc = np.flatnonzero(ok)
            if acc.size == 0:
                continue
            ia = idx[acc]
            self.hint[ia] = 0
            ya = y1[acc]
            h_next = hi[acc] * np.clip(fac[acc], _dop.ACCEPT_MIN, _dop.ACCEPT_MAX)
            # events: leaving the knot span (u or v), leaving the trim
            bx = box[acc]
            out_u = (ya[:, 0] < bx[:, 0]) | (ya[:, 0] > bx[:, 1])
            out_v = (ya[:, 1] < bx[:, 2]) | (ya[:, 1] > bx[:, 3])
            inside = np.ones(acc.size, dtype=bool)
            for fv in np.unique(f[ia]):
                m = f[ia] == fv
                inside[m] = self._surf(int(fv)).inside(ya[m, 0], ya[m, 1])
            plain = inside & ~out_u & ~out_v
            js = np.flatnonzero(plain)
            if js.size:
                ii = ia[js]
                yn, kn = self.normalise(ya[js], K[_NS][acc][js], Su1[acc][js], Sv1[acc][js])
                y[ii], k[ii], Su[ii], Sv[ii] = yn, kn, Su1[acc][js], Sv1[acc][js]
                s[ii] += hi[acc][js]
                self._wrap(f[ii], y, ii)
                logs.add(ii, f[ii], y[ii], P1[acc][js], Su[ii], Sv[ii], s[ii])
                self._Pc[ii] = P1[acc][js]
                h[ii] = h_next[js]
                self._near_poles(ii, P1[acc][js], f, y, k, Su, Sv, s, L, logs, stop, active)
            je = np.flatnonzero(~plain)
            if je.size:
                sel = acc[je]
                self._events(idx[sel], y[idx[sel]], y1[sel], hi[sel], K[:, sel], spu[sel], spv[sel], box[sel],
                             out_u[je], out_v[je], ~inside[je], f, y, k, Su, Sv, s, L, logs, stop, active)
                h[idx[sel]] = np.maximum(h_next[je], 1e-6)
            if self._hopped:  # after a hop the step starts afresh (as the compiled kernel restarts)
                hop_i = np.array(self._hopped)
                h[hop_i] = np.minimum(min(1.0, self.max_step), np.maximum(L[hop_i] - s[hop_i], 1e-12))
                self._hopped = []
            done = active & (s >= L - 1e-9)
            active[done] = False
        return logs.geodesics(self, G, stop)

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

    def _events(self, ii, y0, y1, hs, K, spu, spv, box, out_u, out_v, out_trim, f, y, k, Su, Sv, s, L, logs, stop,
                active):
        """Cut steps back to their first event (knot line or trim boundary) with the dense output."""
        faces = f[ii].copy()
        F = self.dense(faces, y0, y1, hs, K, spu, spv)
        n = len(ii)
        theta = np.ones(n)
        kind = np.full(n, -1)  # 0: u knot line, 1: v knot line, 2: trim
        target = np.zeros(n)
        for c, out in ((0, out_u), (1, out_v)):
            m = np.flatnonzero(out)
            if m.size:
                lo_b, hi_b = box[m, 2 * c], box[m, 2 * c + 1]
                tgt = np.where(y1[m, c] > hi_b, hi_b, lo_b)
                th = _root_on_dense(F[:, m], y0[m], np.full(m.size, c), tgt)
                better = (th < theta[m]) | (kind[m] < 0)
                theta[m[better]], kind[m[better]], target[m[better]] = th[better], c, tgt[better]
        edges_info = {}
        m = np.flatnonzero(out_trim)
        for fv in np.unique(faces[m]):
            g = m[faces[m] == fv]
            th, info = self._trim_crossing(int(fv), F[:, g], y0[g], y1[g])
            for j, (tj, inf) in enumerate(zip(th, info)):
                if tj < theta[g[j]] or kind[g[j]] < 0:
                    theta[g[j]], kind[g[j]] = tj, 2
                    edges_info[g[j]] = inf
        ys = _dense(F, y0, theta)
        rows = np.flatnonzero((kind == 0) | (kind == 1))
        ys[rows, kind[rows]] = target[rows]  # exactly on the knot line
        # landing where the step started: the geodesic turns back across the line here, so
        # the next span is the one the step moved into, not the one the velocity points to
        turn = rows[theta[rows] * hs[rows] <= 1e-9]
        self.hint[ii[turn], kind[turn]] = np.sign(y1[turn, kind[turn]] - y0[turn, kind[turn]]).astype(np.int64)
        y[ii] = ys
        s[ii] += theta * hs
        # into the face's period first (a landing on a periodic surface's seam knot moves to the
        # start of the period), then f(y), Su, Sv, P with the spans the states move into: the
        # next step's first stage and its spans then belong to the same polynomial piece
        self._wrap(f[ii], y, ii)
        self.restart(ii, f, y, k, Su, Sv)
        P = np.empty((n, 3))
        for fv in np.unique(faces):
            mm = faces == fv
            P[mm] = self._surf(int(fv)).point(y[ii[mm], 0], y[ii[mm], 1])
        logs.add(ii, f[ii], y[ii], P, Su[ii], Sv[ii], s[ii])
        self._Pc[ii] = P
        for j in np.flatnonzero(kind == 2):
            i = ii[j]
            edge, tfoot = edges_info[j]
            if BRep_Tool.Degenerated_s(edge):  # on a pole: over it (poles.hop)
                pk = shell_poles(self.shell).near(f[i], P[j])
                if pk < 0 or not self._hop(i, pk, P[j], f, y, k, Su, Sv, s, L, logs):
                    stop[i], active[i] = STOP_SINGULAR, False
            elif not self._transfer(i, edge, tfoot, f, y, k, Su, Sv, logs, s):
                stop[i], active[i] = STOP_FREE, False
        self._near_poles(ii[kind != 2], P[kind != 2], f, y, k, Su, Sv, s, L, logs, stop, active)

    # -- poles ----------------------------------------------------------------------------

    def _near_poles(self, ii, P, f, y, k, Su, Sv, s, L, logs, stop, active) -> None:
        """Geodesics ii (points P) that came within the pole radius of a pole of their face hop
        over it (:func:`wrinkle_cq.poles.hop`); one that cannot stops as singular."""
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
            if not active[i] or s[i] >= L[i] - 1e-9:
                continue
            pk = poles.near(f[i], P[j])
            if not self._hop(i, pk, P[j], f, y, k, Su, Sv, s, L, logs):
                stop[i], active[i] = STOP_SINGULAR, False

    def _hop(self, i, pk, P, f, y, k, Su, Sv, s, L, logs) -> bool:
        """Geodesic i, at P in the ball of pole pk, carried across it (False: it cannot be)."""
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
        self.restart(ii, f, y, k, Su, Sv)
        logs.add(ii, f[ii], y[ii], D[0, 0], Su[ii], Sv[ii], s[ii])
        self._Pc[i] = D[0, 0, 0]
        self._hopped.append(i)
        return True

    def _crossed_edge(self, fs, fv, p0, p1, a_seg, b_seg, e_seg, ta_seg, tb_seg, edges):
        """The boundary edge a step p0 -> p1 (uv) leaves the face through: among the edges the
        chord crosses, the first one that p1 lies outside of (robust when p0 is on several
        edges, at a vertex). Returns (edge, pcurve, first, last, t guess, inside sign)."""
        lam, mu, ok = chord_intersections(p0, p1, a_seg, b_seg)
        ok = np.flatnonzero(ok)
        order = ok[np.argsort(lam[ok])] if ok.size else np.array([], dtype=int)
        fallback = None
        for seg in order:
            edge = edges[e_seg[seg]]
            c2 = BRep_Tool.CurveOnSurface_s(edge, fs.face, 0.0, 0.0)
            first, last = BRep_Tool.Range_s(edge, fs.face)
            t0 = ta_seg[seg] + float(np.clip(mu[seg], 0, 1)) * (tb_seg[seg] - ta_seg[seg])
            side_in = self.shell.interior_side(self.shell.edge_index(edge), fv, edge.Orientation())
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
        side_in = self.shell.interior_side(self.shell.edge_index(edge), fv, edge.Orientation())
        return edge, c2, first, last, ta_seg[seg] + m * (tb_seg[seg] - ta_seg[seg]), side_in

    def _trim_crossing(self, fv, F, y0, y1):
        """Step fraction at which each step (dense output F) meets the face boundary, and
        (edge, edge parameter) there. Illinois on the signed uv distance to the crossed
        edge's pcurve; bisection on the exact trim test where that fails (corners)."""
        fs = self._surf(fv)
        a_seg, b_seg, e_seg, ta_seg, tb_seg, edges = fs.boundary_segments()
        n = len(y0)
        u0w, v0w = fs.wrap_uv(y0[:, 0], y0[:, 1])
        shift = np.column_stack([u0w - y0[:, 0], v0w - y0[:, 1]])
        p0 = np.column_stack([u0w, v0w])
        p1 = y1[:, :2] + shift
        ub0, ub1, vb0, vb1 = fs.uv_bounds
        uvtol = 1e-13 * max(1.0, ub1 - ub0, vb1 - vb0)
        thetas, infos = np.empty(n), []
        for j in range(n):
            edge, c2, first, last, t0, side_in = self._crossed_edge(fs, fv, p0[j], p1[j], a_seg, b_seg, e_seg,
                                                                  ta_seg, tb_seg, edges)
            Fj, yj = F[:, j:j + 1], y0[j:j + 1]

            def phi(th, t_guess):
                uvj = _dense(Fj, yj, np.array([th]))[0, :2] + shift[j]
                t, q, dq = pcurve_foot(c2, uvj, t_guess, first, last)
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
                uvl = _dense(Fj, yj, np.array([lo]))[0, :2] + shift[j]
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
                    uvm = _dense(Fj, yj, np.array([mid]))[0]
                    if fs.inside([uvm[0]], [uvm[1]])[0]:
                        lo = mid
                    else:
                        hi = mid
                uvj = _dense(Fj, yj, np.array([lo]))[0, :2] + shift[j]
                t, _, _ = pcurve_foot(c2, uvj, t0, first, last)
                thetas[j] = lo
                infos.append((edge, t))
        return thetas, infos

    def _transfer(self, i, edge, t, f, y, k, Su, Sv, logs, s) -> bool:
        """Move geodesic i across ``edge`` (edge parameter t) onto the neighbouring face."""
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
        self.restart(ii, f, y, k, Su, Sv)
        logs.add(ii, f[ii], y[ii], D[0, 0], Su[ii], Sv[ii], s[ii])
        self._Pc[i] = D[0, 0, 0]
        return True


# =============================================================================== public API


def shell_of(shape) -> Shell:
    return shape if isinstance(shape, Shell) else Shell(shape)


def project_to_shell(shell: Shell, point, max_distance: float = 1.0):
    """Nearest point of the shell (inside a face's trim) to a 3D point: (face, uv, point, distance)."""
    P = np.asarray(point, dtype=float).reshape(1, 3)
    if not np.all(np.isfinite(P)):
        raise ParameterError(f"start point must be finite, got {point}")
    best = None
    for fi in range(shell.n_faces):
        pr = shell.surface(fi).project(P)
        if pr.inside[0] and (best is None or pr.distance[0] < best[3]):
            best = (fi, pr.uv[0], pr.point[0], float(pr.distance[0]))
    if best is None or best[3] > max_distance:
        d = "no face" if best is None else f"{best[3]:.4g} mm"
        where = ", ".join(f"{x:.4g}" for x in P[0])
        raise GeometryError(f"start point ({where}) is not on the shell "
                            f"(nearest: {d}; at most {max_distance} mm allowed)")
    return best


def geodesic(shape, start, direction, length, method: str = "rk", *, tol: float = 1e-9,
             max_step: float = 5.0, step: float = 0.1) -> Geodesic:
    """Trace one geodesic on a shell.

    Parameters
    ----------
    shape : CadQuery/build123d/OCP shape (or a :class:`Shell`)
    start : (3,) mm, projected onto the nearest face (at most 1 mm away)
    direction : (3,), projected into the tangent plane at the start
    length : mm, >= 0
    method : ``"rk"`` (adaptive DOP853, error ``tol`` mm per step) or ``"euler"``
        (the paper's first-order baseline with step ``step`` mm)

    Returns
    -------
    Geodesic, with ``stop`` = ``"length"`` or ``"free-boundary"`` (where it left the shell).
    """
    shell = shell_of(shape)
    L = check_length(length)
    fi, uv, P, _ = project_to_shell(shell, start)
    d = np.asarray(direction, dtype=float).reshape(3)
    if not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
        raise ParameterError(f"direction must be a finite non-zero vector, got {direction}")
    N = shell.surface(fi).normal(uv[:1], uv[1:])[0]
    dt = d - np.dot(d, N) * N
    if np.linalg.norm(dt) <= 1e-9 * np.linalg.norm(d):
        raise ParameterError("direction is parallel to the surface normal at the start: no tangent direction")
    dt /= np.linalg.norm(dt)
    if method == "rk":
        return Tracer(shell, tol, max_step).trace(np.array([fi]), uv[None, :], dt[None, :], np.array([L]))[0]
    if method == "euler":
        return trace_euler(shell, fi, uv, dt, L, step=step)
    raise ParameterError(f"method must be 'rk' or 'euler', got {method!r}")


def geodesic_fan(shape, edges: Sequence[Any], length, count: int = 64, side: str = "auto", *,
                 method: str = "rk", tol: float = 1e-9, max_step: float = 5.0, step: float = 0.1) -> Fan:
    """``count`` geodesics of length ``length`` from equispaced points of an edge chain,
    each starting orthogonal to the chain into ``side`` (see :mod:`wrinkle_cq.boundary`),
    traced in lockstep (``rk``) or one by one (``euler`` baseline).

    The result also reports the first fold (neighbouring geodesics crossing).
    """
    shell = shell_of(shape)
    L = check_length(length)
    try:
        count = int(count)
    except (TypeError, ValueError):
        raise ParameterError(f"count must be an integer, got {count!r}") from None
    if count < 1:
        raise ParameterError(f"count must be >= 1, got {count}")
    b = make_boundary(shell, edges)
    frames = b.start_frames(b.equispaced(count), side)
    if method == "rk":
        geos = Tracer(shell, tol, max_step).trace(frames.face, frames.uv, frames.direction, np.full(count, L))
    elif method == "euler":
        geos = [trace_euler(shell, int(fi), uv, d, L, step=step) for fi, uv, d in zip(frames.face, frames.uv, frames.direction)]
    else:
        raise ParameterError(f"method must be 'rk' or 'euler', got {method!r}")
    fold, pair = fold_distance(geos, closed=b.closed)
    return Fan(geos, fold_distance=fold, fold_pair=pair, s=frames.s, side=side, boundary=b)


