"""Exact, vectorised evaluation of B-spline and NURBS curves and surfaces in numpy.

Pure numpy on arrays of parameters; no OCP here. The algorithms are those of
Piegl & Tiller, *The NURBS Book* (2nd ed., 1997): span search (A2.1), basis
function derivatives (A2.3), and derivatives of rational curves and surfaces
from their homogeneous form (A4.2, A4.4).

Knot-span convention
--------------------
At a knot of multiplicity ``p`` (a C0 line of a converted analytic surface) the
derivatives from the left and from the right differ. ``side=+1`` (default) takes
the span to the right of the knot, ``side=-1`` the span to the left; at the ends
of the knot vector the only non-empty span is used. The choice is made
consistently for every point, so the same ``(u, side)`` always gives the same
one-sided derivative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

PARALLEL_MIN = 32768  # batches at least this large are evaluated on all cores


# --------------------------------------------------------------------------- kernels
# Compiled per-point kernels (numba, which cadquery already depends on): a Python
# loop of numpy calls costs microseconds per point, these cost tens of nanoseconds.


@njit(cache=True, error_model="numpy")
def _span(knots, degree, n_ctrl, t, side):
    """Knot span of t (A2.1): knots[i] <= t < knots[i+1] (side >= 0) or knots[i] < t <= knots[i+1]."""
    lo, hi = degree, n_ctrl - 1
    if side >= 0:
        # largest i with knots[i] <= t
        a, b = 0, knots.shape[0]
        while a < b:
            mid = (a + b) // 2
            if knots[mid] <= t:
                a = mid + 1
            else:
                b = mid
        i = a - 1
    else:
        # largest i with knots[i] < t
        a, b = 0, knots.shape[0]
        while a < b:
            mid = (a + b) // 2
            if knots[mid] < t:
                a = mid + 1
            else:
                b = mid
        i = a - 1
    if i < lo:
        i = lo
    if i > hi:
        i = hi
    return i


@njit(cache=True, error_model="numpy")
def _basis_ders(knots, p, t, span, nder, ders, ndu, left, right, a):
    """Basis functions and derivatives at one t (A2.3) into ders[k, r] (k <= nder)."""
    ndu[0, 0] = 1.0
    for j in range(1, p + 1):
        left[j] = t - knots[span + 1 - j]
        right[j] = knots[span + j] - t
        saved = 0.0
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    for k in range(nder + 1):
        for r in range(p + 1):
            ders[k, r] = 0.0
    for r in range(p + 1):
        ders[0, r] = ndu[r, p]
    kmax = min(nder, p)
    for r in range(p + 1):
        s1, s2 = 0, 1
        a[0, 0] = 1.0
        for k in range(1, kmax + 1):
            d = 0.0
            rk, pk = r - k, p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d += a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] / ndu[pk + 1, r]
                d += a[s2, k] * ndu[r, pk]
            ders[k, r] = d
            s1, s2 = s2, s1
    fac = float(p)
    for k in range(1, kmax + 1):
        for r in range(p + 1):
            ders[k, r] *= fac
        fac *= p - k


@njit(cache=True, error_model="numpy")
def _binom(n, k):
    r = 1.0
    for i in range(1, k + 1):
        r = r * (n - k + i) / i
    return r


@njit(cache=True, error_model="numpy")
def _curve_kernel(knots, p, pw, t, side, nder, rational, out):
    n_ctrl = pw.shape[0]
    ders = np.zeros((nder + 1, p + 1))
    ndu = np.zeros((p + 1, p + 1))
    left = np.zeros(p + 1)
    right = np.zeros(p + 1)
    a = np.zeros((2, p + 1))
    A = np.zeros((nder + 1, 4))
    for m in range(t.shape[0]):
        span = _span(knots, p, n_ctrl, t[m], side[m])
        _basis_ders(knots, p, t[m], span, nder, ders, ndu, left, right, a)
        for k in range(nder + 1):
            for c in range(4):
                A[k, c] = 0.0
            for r in range(p + 1):
                b = ders[k, r]
                for c in range(4):
                    A[k, c] += b * pw[span - p + r, c]
        for k in range(nder + 1):
            for c in range(3):
                val = A[k, c]
                if rational:
                    for i in range(1, k + 1):
                        val -= _binom(k, i) * A[i, 3] * out[k - i, m, c]
                    val /= A[0, 3]
                out[k, m, c] = val


@njit(cache=True, error_model="numpy")
def _scratch(p, q, nder):
    """Work arrays of :func:`_point_derivs` (allocated once per kernel call)."""
    return (np.zeros((nder + 1, p + 1)), np.zeros((nder + 1, q + 1)), np.zeros((p + 1, p + 1)),
            np.zeros((q + 1, q + 1)), np.zeros(p + 1), np.zeros(p + 1), np.zeros((2, p + 1)),
            np.zeros(q + 1), np.zeros(q + 1), np.zeros((2, q + 1)), np.zeros((nder + 1, p + 1, 4)),
            np.zeros((nder + 1, nder + 1, 4)))


@njit(cache=True, error_model="numpy")
def _point_derivs(uk, vk, p, q, pw, u, v, su, sv, nder, rational, scratch, D):
    """Derivatives D[k, l, :] (k + l <= nder) of the surface at one (u, v) in knot spans
    (su, sv): homogeneous sums (A3.6 in tensor form), then the rational quotient rule (A4.4)."""
    Nu, Nv, ndu_u, ndu_v, lu, ru, au, lv, rv, av, T, A = scratch
    _basis_ders(uk, p, u, su, nder, Nu, ndu_u, lu, ru, au)
    _basis_ders(vk, q, v, sv, nder, Nv, ndu_v, lv, rv, av)
    # the sums are taken about the local pole with the largest basis function (ref), added back
    # to the point at the end: derivatives then do not come from differences of O(|P|) terms
    # (near a collapsed row of poles, a pole of a sphere, Su is O(distance): about the origin it
    # would carry an error of 1e-16 |P| / distance)
    iu, jv = 0, 0
    for i in range(1, p + 1):
        if Nu[0, i] > Nu[0, iu]:
            iu = i
    for j in range(1, q + 1):
        if Nv[0, j] > Nv[0, jv]:
            jv = j
    wr = pw[su - p + iu, sv - q + jv, 3]
    r0 = pw[su - p + iu, sv - q + jv, 0] / wr
    r1 = pw[su - p + iu, sv - q + jv, 1] / wr
    r2 = pw[su - p + iu, sv - q + jv, 2] / wr
    for l in range(nder + 1):  # T[l, i] = sum_j Nv[l, j] (Pw[su-p+i, sv-q+j] - w ref)
        for i in range(p + 1):
            for c in range(4):
                T[l, i, c] = 0.0
            for j in range(q + 1):
                b = Nv[l, j]
                pij = pw[su - p + i, sv - q + j]
                w = pij[3]
                T[l, i, 0] += b * (pij[0] - w * r0)
                T[l, i, 1] += b * (pij[1] - w * r1)
                T[l, i, 2] += b * (pij[2] - w * r2)
                T[l, i, 3] += b * w
    for k in range(nder + 1):
        for l in range(nder + 1 - k):
            for c in range(4):
                A[k, l, c] = 0.0
            for i in range(p + 1):
                b = Nu[k, i]
                for c in range(4):
                    A[k, l, c] += b * T[l, i, c]
    for k in range(nder + 1):
        for l in range(nder + 1 - k):
            for c in range(3):
                val = A[k, l, c]
                if rational:
                    for j in range(1, l + 1):
                        val -= _binom(l, j) * A[0, j, 3] * D[k, l - j, c]
                    for i in range(1, k + 1):
                        val -= _binom(k, i) * A[i, 0, 3] * D[k - i, l, c]
                        v2 = 0.0
                        for j in range(1, l + 1):
                            v2 += _binom(l, j) * A[i, j, 3] * D[k - i, l - j, c]
                        val -= _binom(k, i) * v2
                    val /= A[0, 0, 3]
                D[k, l, c] = val
    D[0, 0, 0] += r0
    D[0, 0, 1] += r1
    D[0, 0, 2] += r2


@njit(cache=True, error_model="numpy")
def _surface_points(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out, start, stop):
    """Points start..stop-1 of :func:`_surface_kernel`."""
    nu, nv = pw.shape[0], pw.shape[1]
    scratch = _scratch(p, q, nder)
    D = np.zeros((nder + 1, nder + 1, 3))
    for m in range(start, stop):
        su = uspan[m] if uspan[m] >= 0 else _span(uk, p, nu, u[m], us[m])
        sv = vspan[m] if vspan[m] >= 0 else _span(vk, q, nv, v[m], vs[m])
        _point_derivs(uk, vk, p, q, pw, u[m], v[m], su, sv, nder, rational, scratch, D)
        for k in range(nder + 1):
            for l in range(nder + 1 - k):
                for c in range(3):
                    out[k, l, m, c] = D[k, l, c]


@njit(cache=True, error_model="numpy")
def _surface_kernel(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out):
    """Derivatives of a (rational) B-spline surface at every (u, v) into out[k, l, m, :]."""
    _surface_points(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out, 0, u.shape[0])


@njit(cache=True, error_model="numpy", parallel=True)
def _surface_kernel_parallel(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out):
    """:func:`_surface_kernel` over chunks of 8192 points on all cores (large batches)."""
    n = u.shape[0]
    nchunk = (n + 8191) // 8192
    for c in prange(nchunk):
        _surface_points(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out,
                        c * 8192, min(n, (c + 1) * 8192))


def find_span(knots: np.ndarray, degree: int, n_ctrl: int, t: np.ndarray, side=1) -> np.ndarray:
    """Vectorised knot span (A2.1, the rule of the compiled kernels): ``knots[i] <= t <
    knots[i+1]`` for side >= 0, ``knots[i] < t <= knots[i+1]`` for side < 0, clipped to
    ``[degree, n_ctrl - 1]``."""
    t = np.asarray(t, dtype=float)
    right = np.searchsorted(knots, t, side="right") - 1
    left = np.searchsorted(knots, t, side="left") - 1
    span = np.where(np.asarray(side) < 0, left, right)
    return np.clip(span, degree, n_ctrl - 1)


def _wrap(t: np.ndarray, first: float, period: float) -> np.ndarray:
    """Parameters of a periodic curve/surface brought into [first, first + period]; values
    already inside are left bit-exact (so a parameter on a knot stays on it)."""
    out = (t < first) | (t > first + period)
    return np.where(out, first + np.mod(t - first, period), t)


def _sides(side, n: int) -> np.ndarray:
    if isinstance(side, np.ndarray) and side.dtype == np.int64 and side.shape == (n,) and side.flags.c_contiguous:
        return side
    return np.ascontiguousarray(np.broadcast_to(np.asarray(side, dtype=np.int64), (n,)))


def extend_periodic(knots: np.ndarray, poles: np.ndarray, degree: int, n_periodic: int, period: float,
                    lo: float, hi: float, axis: int = 0):
    """Flat knots and poles of a periodic B-spline direction, unrolled to cover ``[lo, hi]``.

    ``knots``/``poles`` are the non-periodic form OCCT's ``SetNotPeriodic`` gives (an unclamped
    flat knot vector and the poles along ``axis``), ``n_periodic`` the number of poles of the
    periodic form. Periodicity means ``knot[i + n] = knot[i] + period`` and ``pole[j + n] =
    pole[j]``; the returned spline uses knot indices ``i0 .. i1 + degree + 1`` and poles ``i0
    .. i1`` of that infinite sequence, so that ``knot[i0 + degree] <= lo`` and ``knot[i1 + 1]
    >= hi``: every span is the periodic spline's own span (same polynomial), no wrapping needed.
    """
    n, p = int(n_periodic), int(degree)
    base = np.asarray(knots, dtype=float)[:n]

    def t(i):
        q, r = divmod(int(i), n)
        return float(base[r] + q * period)

    i0 = 0
    while t(i0 + p) > lo:
        i0 -= 1
    while t(i0 + p + 1) <= lo:
        i0 += 1
    i1 = i0 + p
    while t(i1 + 1) < hi:
        i1 += 1
    kn = np.array([t(i) for i in range(i0, i1 + p + 2)])
    take = np.mod(np.arange(i0, i1 + 1), n)
    return kn, np.take(np.asarray(poles), take, axis=axis)


@dataclass(frozen=True)
class BSplineCurveData:
    """A (rational) B-spline curve: flat knot vector, degree, homogeneous poles (n, 4)."""

    knots: np.ndarray
    degree: int
    poles_w: np.ndarray  # (n, dim + 1): (w*x, w*y, w*z, w)
    rational: bool
    period: float | None = None  # not None: parameters are wrapped into [first, first + period)
    first: float = 0.0

    def derivatives(self, t, nder: int = 2, side=1) -> np.ndarray:
        """``D[k]`` = k-th derivative at ``t``; shape (nder + 1, n, 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float)).ravel()
        if self.period is not None:
            t = _wrap(t, self.first, self.period)
        out = np.zeros((nder + 1, t.size, 3))
        _curve_kernel(self.knots, self.degree, self.poles_w, np.ascontiguousarray(t), _sides(side, t.size),
                      nder, self.rational, out)
        return out


@dataclass(frozen=True)
class BSplineSurfaceData:
    """A (rational) tensor-product B-spline surface with homogeneous poles (nu, nv, 4)."""

    uknots: np.ndarray
    vknots: np.ndarray
    udegree: int
    vdegree: int
    poles_w: np.ndarray  # (nu, nv, 4)
    rational: bool
    uperiod: float | None = None
    vperiod: float | None = None
    ufirst: float = 0.0
    vfirst: float = 0.0
    uperiodic_poles: int | None = None  # poles per period of a periodic direction (OCCT's NbUPoles)
    vperiodic_poles: int | None = None

    def unwrapped(self, ubounds=None, vbounds=None) -> "BSplineSurfaceData":
        """The same surface as a non-periodic B-spline valid (without wrapping) over
        ``ubounds``/``vbounds`` (intervals of any width, e.g. a face's uv box widened by a
        period); directions that are not periodic, or not asked for, are kept as they are.
        Exact: the periodic knots and poles are repeated (:func:`extend_periodic`)."""
        uk, vk, pw = self.uknots, self.vknots, self.poles_w
        uper, vper, uf, vf = self.uperiod, self.vperiod, self.ufirst, self.vfirst
        if uper is not None and ubounds is not None:
            uk, pw = extend_periodic(uk, pw, self.udegree, self.uperiodic_poles, uper, *ubounds, axis=0)
            uper, uf = None, float(uk[self.udegree])
        if vper is not None and vbounds is not None:
            vk, pw = extend_periodic(vk, pw, self.vdegree, self.vperiodic_poles, vper, *vbounds, axis=1)
            vper, vf = None, float(vk[self.vdegree])
        return BSplineSurfaceData(uk, vk, self.udegree, self.vdegree, np.ascontiguousarray(pw), self.rational,
                                  uper, vper, uf, vf)

    def spans(self, u, v, uside=1, vside=1):
        """Knot-span indices (the ``find_span`` rule) of parameters, after periodic wrapping."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        v = np.atleast_1d(np.asarray(v, dtype=float))
        if self.uperiod is not None:
            u = _wrap(u, self.ufirst, self.uperiod)
        if self.vperiod is not None:
            v = _wrap(v, self.vfirst, self.vperiod)
        nu, nv = self.poles_w.shape[:2]
        return (find_span(self.uknots, self.udegree, nu, u, uside), find_span(self.vknots, self.vdegree, nv, v, vside))

    def derivatives(self, u, v, nder: int = 2, uside=1, vside=1, uspan=None, vspan=None) -> np.ndarray:
        """Partial derivatives ``D[i, j]`` = d^(i+j) S / du^i dv^j for i + j <= nder.

        Returns an array of shape (nder + 1, nder + 1, n, 3); entries with
        i + j > nder are zeros. ``uspan``/``vspan`` (int arrays, -1 = by position)
        force the knot span: the polynomial piece of that span is evaluated (and
        continued analytically beyond it), which is what an ODE step that must not
        see the next piece needs.
        """
        u = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
        v = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        if self.uperiod is not None:
            u = _wrap(u, self.ufirst, self.uperiod)
        if self.vperiod is not None:
            v = _wrap(v, self.vfirst, self.vperiod)
        n = u.size
        out = np.empty((nder + 1, nder + 1, n, 3))
        for k in range(nder + 1):  # only i + j <= nder is written by the kernel
            out[k, nder + 1 - k:] = 0.0
        us_ = np.full(n, -1, dtype=np.int64) if uspan is None else _sides(uspan, n)
        vs_ = np.full(n, -1, dtype=np.int64) if vspan is None else _sides(vspan, n)
        # a forced span of a periodic surface: take the parameter's copy nearest that span
        if uspan is not None and self.uperiod is not None:
            mid = 0.5 * (self.uknots[np.maximum(us_, 0)] + self.uknots[np.maximum(us_, 0) + 1])
            u = np.where(us_ >= 0, u + self.uperiod * np.round((mid - u) / self.uperiod), u)
        if vspan is not None and self.vperiod is not None:
            mid = 0.5 * (self.vknots[np.maximum(vs_, 0)] + self.vknots[np.maximum(vs_, 0) + 1])
            v = np.where(vs_ >= 0, v + self.vperiod * np.round((mid - v) / self.vperiod), v)
        kernel = _surface_kernel_parallel if n >= PARALLEL_MIN else _surface_kernel
        kernel(self.uknots, self.vknots, self.udegree, self.vdegree, self.poles_w,
                        np.ascontiguousarray(u), np.ascontiguousarray(v), _sides(uside, n), _sides(vside, n),
                        us_, vs_, nder, self.rational, out)
        return out
