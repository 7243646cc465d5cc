"""Exact, vectorised evaluation of B-spline and NURBS curves and surfaces in numpy.

Pure numpy on arrays of parameters; no OCP here. The compiled per-point kernels are in
:mod:`wrinkle_cq.geometry.nurbs_kernels` (numba, imported on the first evaluation). The algorithms are those of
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

PARALLEL_MIN = 32768  # batches at least this large are evaluated on all cores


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


def extend_periodic(
    knots: np.ndarray,
    poles: np.ndarray,
    degree: int,
    n_periodic: int,
    period: float,
    lo: float,
    hi: float,
    axis: int = 0,
):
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
        from .nurbs_kernels import curve_kernel

        out = np.zeros((nder + 1, t.size, 3))
        curve_kernel(
            self.knots,
            self.degree,
            self.poles_w,
            np.ascontiguousarray(t),
            _sides(side, t.size),
            nder,
            self.rational,
            out,
        )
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

    def unwrapped(self, ubounds=None, vbounds=None) -> BSplineSurfaceData:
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
        return BSplineSurfaceData(
            uk, vk, self.udegree, self.vdegree, np.ascontiguousarray(pw), self.rational, uper, vper, uf, vf
        )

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
            out[k, nder + 1 - k :] = 0.0
        us_ = np.full(n, -1, dtype=np.int64) if uspan is None else _sides(uspan, n)
        vs_ = np.full(n, -1, dtype=np.int64) if vspan is None else _sides(vspan, n)
        # a forced span of a periodic surface: take the parameter's copy nearest that span
        if uspan is not None and self.uperiod is not None:
            mid = 0.5 * (self.uknots[np.maximum(us_, 0)] + self.uknots[np.maximum(us_, 0) + 1])
            u = np.where(us_ >= 0, u + self.uperiod * np.round((mid - u) / self.uperiod), u)
        if vspan is not None and self.vperiod is not None:
            mid = 0.5 * (self.vknots[np.maximum(vs_, 0)] + self.vknots[np.maximum(vs_, 0) + 1])
            v = np.where(vs_ >= 0, v + self.vperiod * np.round((mid - v) / self.vperiod), v)
        from .nurbs_kernels import surface_kernel, surface_kernel_parallel

        kernel = surface_kernel_parallel if n >= PARALLEL_MIN else surface_kernel
        kernel(
            self.uknots,
            self.vknots,
            self.udegree,
            self.vdegree,
            self.poles_w,
            np.ascontiguousarray(u),
            np.ascontiguousarray(v),
            _sides(uside, n),
            _sides(vside, n),
            us_,
            vs_,
            nder,
            self.rational,
            out,
        )
        return out
