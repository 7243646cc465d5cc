"""Compiled (numba) per-point kernels of :mod:`wrinkle_cq.geometry.nurbs`: span search (A2.1), basis
function derivatives (A2.3) and derivatives of rational curves and surfaces from their
homogeneous form (A4.2, A4.4) of Piegl & Tiller, *The NURBS Book* (2nd ed., 1997).

Kept apart from the data classes so that what only reads a model (``wrinkle-cq inspect``)
does not import numba; the geodesic kernels call these from their own compiled code.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# --------------------------------------------------------------------------- kernels
# Compiled per-point kernels (numba, which cadquery already depends on): a Python
# loop of numpy calls costs microseconds per point, these cost tens of nanoseconds.


@njit(cache=True, error_model="numpy")
def find_span(knots, degree, n_ctrl, t, side):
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
def basis_ders(knots, p, t, span, nder, ders, ndu, left, right, a):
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
def binom(n, k):
    r = 1.0
    for i in range(1, k + 1):
        r = r * (n - k + i) / i
    return r


@njit(cache=True, error_model="numpy")
def curve_kernel(knots, p, pw, t, side, nder, rational, out):
    n_ctrl = pw.shape[0]
    ders = np.zeros((nder + 1, p + 1))
    ndu = np.zeros((p + 1, p + 1))
    left = np.zeros(p + 1)
    right = np.zeros(p + 1)
    a = np.zeros((2, p + 1))
    A = np.zeros((nder + 1, 4))
    for m in range(t.shape[0]):
        span = find_span(knots, p, n_ctrl, t[m], side[m])
        basis_ders(knots, p, t[m], span, nder, ders, ndu, left, right, a)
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
                        val -= binom(k, i) * A[i, 3] * out[k - i, m, c]
                    val /= A[0, 3]
                out[k, m, c] = val


@njit(cache=True, error_model="numpy")
def alloc_scratch(p, q, nder):
    """Work arrays of :func:`point_derivs` (allocated once per kernel call)."""
    return (
        np.zeros((nder + 1, p + 1)),
        np.zeros((nder + 1, q + 1)),
        np.zeros((p + 1, p + 1)),
        np.zeros((q + 1, q + 1)),
        np.zeros(p + 1),
        np.zeros(p + 1),
        np.zeros((2, p + 1)),
        np.zeros(q + 1),
        np.zeros(q + 1),
        np.zeros((2, q + 1)),
        np.zeros((nder + 1, p + 1, 4)),
        np.zeros((nder + 1, nder + 1, 4)),
    )


@njit(cache=True, error_model="numpy")
def point_derivs(uk, vk, p, q, pw, u, v, su, sv, nder, rational, scratch, D):
    """Derivatives D[k, l, :] (k + l <= nder) of the surface at one (u, v) in knot spans
    (su, sv): homogeneous sums (A3.6 in tensor form), then the rational quotient rule (A4.4)."""
    Nu, Nv, ndu_u, ndu_v, lu, ru, au, lv, rv, av, T, A = scratch
    basis_ders(uk, p, u, su, nder, Nu, ndu_u, lu, ru, au)
    basis_ders(vk, q, v, sv, nder, Nv, ndu_v, lv, rv, av)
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
                        val -= binom(l, j) * A[0, j, 3] * D[k, l - j, c]
                    for i in range(1, k + 1):
                        val -= binom(k, i) * A[i, 0, 3] * D[k - i, l, c]
                        v2 = 0.0
                        for j in range(1, l + 1):
                            v2 += binom(l, j) * A[i, j, 3] * D[k - i, l - j, c]
                        val -= binom(k, i) * v2
                    val /= A[0, 0, 3]
                D[k, l, c] = val
    D[0, 0, 0] += r0
    D[0, 0, 1] += r1
    D[0, 0, 2] += r2


@njit(cache=True, error_model="numpy")
def _surface_points(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out, start, stop):
    """Points start..stop-1 of :func:`surface_kernel`."""
    nu, nv = pw.shape[0], pw.shape[1]
    scratch = alloc_scratch(p, q, nder)
    D = np.zeros((nder + 1, nder + 1, 3))
    for m in range(start, stop):
        su = uspan[m] if uspan[m] >= 0 else find_span(uk, p, nu, u[m], us[m])
        sv = vspan[m] if vspan[m] >= 0 else find_span(vk, q, nv, v[m], vs[m])
        point_derivs(uk, vk, p, q, pw, u[m], v[m], su, sv, nder, rational, scratch, D)
        for k in range(nder + 1):
            for l in range(nder + 1 - k):
                for c in range(3):
                    out[k, l, m, c] = D[k, l, c]


@njit(cache=True, error_model="numpy")
def surface_kernel(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out):
    """Derivatives of a (rational) B-spline surface at every (u, v) into out[k, l, m, :]."""
    _surface_points(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out, 0, u.shape[0])


@njit(cache=True, error_model="numpy", parallel=True)
def surface_kernel_parallel(uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out):
    """:func:`surface_kernel` over chunks of 8192 points on all cores (large batches)."""
    n = u.shape[0]
    nchunk = (n + 8191) // 8192
    for c in prange(nchunk):
        _surface_points(
            uk, vk, p, q, pw, u, v, us, vs, uspan, vspan, nder, rational, out, c * 8192, min(n, (c + 1) * 8192)
        )
