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
from math import comb, factorial

import numpy as np

CHUNK = 16384  # points per evaluation batch (bounds temporary memory)


def find_span(knots: np.ndarray, degree: int, n_ctrl: int, t: np.ndarray, side=1) -> np.ndarray:
    """Index ``i`` of the knot span ``knots[i] <= t < knots[i+1]`` (A2.1), vectorised.

    ``side=-1`` picks ``knots[i] < t <= knots[i+1]`` (the span on the left of a knot).
    ``side`` may be a scalar or an array of +1/-1. The result is clipped to the
    valid range ``[degree, n_ctrl - 1]``, so parameters outside the knot range
    evaluate the polynomial of the end span (extrapolation).
    """
    t = np.asarray(t, dtype=float)
    right = np.searchsorted(knots, t, side="right") - 1
    if np.ndim(side) == 0 and side >= 0:
        span = right
    else:
        left = np.searchsorted(knots, t, side="left") - 1
        span = np.where(np.asarray(side) < 0, left, right)
    return np.clip(span, degree, n_ctrl - 1)


def basis_derivatives(knots: np.ndarray, degree: int, t: np.ndarray, span: np.ndarray, nder: int) -> np.ndarray:
    """Non-zero B-spline basis functions and their derivatives (A2.3), vectorised.

    Returns
    -------
    ders : ndarray, shape (nder + 1, degree + 1, n)
        ``ders[k, r]`` is the k-th derivative of ``N_{span-degree+r, degree}`` at ``t``.
    """
    p = degree
    t = np.asarray(t, dtype=float)
    n = t.shape[0]
    ndu = np.empty((p + 1, p + 1, n))
    ndu[0, 0] = 1.0
    left = np.empty((p + 1, n))
    right = np.empty((p + 1, n))
    for j in range(1, p + 1):
        left[j] = t - knots[span + 1 - j]
        right[j] = knots[span + j] - t
        saved = np.zeros(n)
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    ders = np.zeros((nder + 1, p + 1, n))
    ders[0] = ndu[:, p]
    kmax = min(nder, p)
    a = np.zeros((2, p + 1, n))
    for r in range(p + 1):
        s1, s2 = 0, 1
        a[0, 0] = 1.0
        for k in range(1, kmax + 1):
            d = np.zeros(n)
            rk, pk = r - k, p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] / ndu[pk + 1, r]
                d = d + a[s2, k] * ndu[r, pk]
            ders[k, r] = d
            s1, s2 = s2, s1
    for k in range(1, kmax + 1):
        ders[k] *= factorial(p) / factorial(p - k)
    return ders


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
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.period is not None:
            t = self.first + np.mod(t - self.first, self.period)
        out = np.empty((nder + 1, t.size, 3))
        for a in range(0, t.size, CHUNK):
            b = min(a + CHUNK, t.size)
            out[:, a:b] = self._derivs(t[a:b], nder, side if np.ndim(side) == 0 else np.asarray(side)[a:b])
        return out

    def _derivs(self, t, nder, side):
        p = self.degree
        span = find_span(self.knots, p, len(self.poles_w), t, side)
        N = basis_derivatives(self.knots, p, t, span, nder)  # (nder+1, p+1, n)
        idx = span[None, :] - p + np.arange(p + 1)[:, None]  # (p+1, n)
        Pw = self.poles_w[idx]  # (p+1, n, 4)
        A = np.einsum("krn,rnc->knc", N, Pw)  # (nder+1, n, 4)
        if not self.rational:
            return A[..., :3]
        w = A[..., 3]
        C = np.empty(A.shape[:2] + (3,))
        for k in range(nder + 1):
            v = A[k, :, :3].copy()
            for i in range(1, k + 1):
                v -= comb(k, i) * w[i][:, None] * C[k - i]
            C[k] = v / w[0][:, None]
        return C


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

    def derivatives(self, u, v, nder: int = 2, uside=1, vside=1) -> np.ndarray:
        """Partial derivatives ``D[i, j]`` = d^(i+j) S / du^i dv^j for i + j <= nder.

        Returns an array of shape (nder + 1, nder + 1, n, 3); entries with
        i + j > nder are left as zeros.
        """
        u = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
        v = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        if self.uperiod is not None:
            u = self.ufirst + np.mod(u - self.ufirst, self.uperiod)
        if self.vperiod is not None:
            v = self.vfirst + np.mod(v - self.vfirst, self.vperiod)
        n = u.size
        out = np.zeros((nder + 1, nder + 1, n, 3))
        us = np.broadcast_to(uside, (n,)) if np.ndim(uside) else uside
        vs = np.broadcast_to(vside, (n,)) if np.ndim(vside) else vside
        for a in range(0, n, CHUNK):
            b = min(a + CHUNK, n)
            out[:, :, a:b] = self._derivs(
                u[a:b], v[a:b], nder,
                us[a:b] if np.ndim(us) else us,
                vs[a:b] if np.ndim(vs) else vs,
            )
        return out

    def _derivs(self, u, v, nder, uside, vside):
        p, q = self.udegree, self.vdegree
        nu, nv = self.poles_w.shape[:2]
        su = find_span(self.uknots, p, nu, u, uside)
        sv = find_span(self.vknots, q, nv, v, vside)
        Nu = basis_derivatives(self.uknots, p, u, su, nder)  # (d+1, p+1, n)
        Nv = basis_derivatives(self.vknots, q, v, sv, nder)  # (d+1, q+1, n)
        iu = su[:, None] - p + np.arange(p + 1)[None, :]  # (n, p+1)
        iv = sv[:, None] - q + np.arange(q + 1)[None, :]  # (n, q+1)
        Pw = self.poles_w[iu[:, :, None], iv[:, None, :]]  # (n, p+1, q+1, 4)
        # contract v first: T[l, n, i, c] = sum_j Nv[l, j, n] Pw[n, i, j, c]
        T = np.einsum("ljn,nijc->lnic", Nv, Pw)
        A = np.einsum("kin,lnic->klnc", Nu, T)  # (d+1, d+1, n, 4)
        m = u.size
        S = np.zeros((nder + 1, nder + 1, m, 3))
        if not self.rational:
            for k in range(nder + 1):
                for l in range(nder + 1 - k):
                    S[k, l] = A[k, l, :, :3]
            return S
        w = A[..., 3]
        for k in range(nder + 1):
            for l in range(nder + 1 - k):
                val = A[k, l, :, :3].copy()
                for j in range(1, l + 1):
                    val -= comb(l, j) * w[0, j][:, None] * S[k, l - j]
                for i in range(1, k + 1):
                    val -= comb(k, i) * w[i, 0][:, None] * S[k - i, l]
                    v2 = np.zeros_like(val)
                    for j in range(1, l + 1):
                        v2 += comb(l, j) * w[i, j][:, None] * S[k - i, l - j]
                    val -= comb(k, i) * v2
                S[k, l] = val / w[0, 0][:, None]
        return S
