"""Compiled Runge-Kutta stages of the geodesic equation on B-spline faces.

One call evaluates Runge-Kutta stages ``s_from..s_to-1`` for every geodesic of a batch on one
B-spline face, each stage ``K[s] = f(y0 + h sum_j A[s, j] K[j])`` with
``f(u, v, u', v') = (u', v', -Gamma^u_ij x_i' x_j', -Gamma^v_ij x_i' x_j')``. The surface is
evaluated in the knot spans given per geodesic (the polynomial piece the step started in), as
:meth:`wrinkle_cq.geometry.nurbs.BSplineSurfaceData.derivatives` does with forced spans. It is the same
arithmetic as :meth:`wrinkle_cq.geodesics.tracer.Tracer.rhs` (which the tests compare it with),
without a Python call per stage.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry.nurbs_kernels import alloc_scratch, point_derivs


@njit(cache=True, error_model="numpy")
def geodesic_acceleration_point(su, sv, suu, suv, svv, p, q):
    """``(-Gamma^u_ij x_i' x_j', -Gamma^v_ij x_i' x_j')`` at one point (vectors of length 3):
    the uv acceleration of the geodesic with uv velocity (p, q) (compiled)."""
    E = su[0] * su[0] + su[1] * su[1] + su[2] * su[2]
    F = su[0] * sv[0] + su[1] * sv[1] + su[2] * sv[2]
    G = sv[0] * sv[0] + sv[1] * sv[1] + sv[2] * sv[2]
    det = E * G - F * F
    # acceleration of the 3D curve with zero uv acceleration: S_ij x_i' x_j'
    ax = suu[0] * p * p + 2.0 * suv[0] * p * q + svv[0] * q * q
    ay = suu[1] * p * p + 2.0 * suv[1] * p * q + svv[1] * q * q
    az = suu[2] * p * p + 2.0 * suv[2] * p * q + svv[2] * q * q
    au = ax * su[0] + ay * su[1] + az * su[2]
    av = ax * sv[0] + ay * sv[1] + az * sv[2]
    return -(G * au - F * av) / det, -(E * av - F * au) / det


@njit(cache=True, error_model="numpy")
def geodesic_acceleration(su, sv, suu, suv, svv, p, q, out):
    """``out[:, k] = -Gamma^k_ij x_i' x_j'`` for uv velocities (p, q) (n,): the geodesic
    equation's right-hand side (compiled; the same formula as :func:`christoffel`)."""
    for m in range(p.shape[0]):
        out[m, 0], out[m, 1] = geodesic_acceleration_point(su[m], sv[m], suu[m], suv[m], svv[m], p[m], q[m])


@njit(cache=True, error_model="numpy")
def bspline_stages(uk, vk, p, q, pw, rational, uper, vper, A, y0, h, K, su, sv, s_from, s_to, P, Su, Sv):
    """Fill K[s_from:s_to] (stages, (S, n, 4)) for states y0 (n, 4) and steps h (n,) on one
    B-spline face; P, Su, Sv (n, 3) receive the point and first derivatives of the last stage.
    ``uper``/``vper``: periods (0 if none); parameters are moved to the copy nearest their span."""
    scratch = alloc_scratch(p, q, 2)
    D = np.zeros((3, 3, 3))
    ys = np.zeros(4)
    for m in range(y0.shape[0]):
        umid = 0.5 * (uk[su[m]] + uk[su[m] + 1])
        vmid = 0.5 * (vk[sv[m]] + vk[sv[m] + 1])
        for s in range(s_from, s_to):
            for c in range(4):
                acc = 0.0
                for j in range(s):
                    acc += A[s, j] * K[j, m, c]
                ys[c] = y0[m, c] + h[m] * acc
            u, v = ys[0], ys[1]
            if uper > 0.0:
                u += uper * np.round((umid - u) / uper)
            if vper > 0.0:
                v += vper * np.round((vmid - v) / vper)
            point_derivs(uk, vk, p, q, pw, u, v, su[m], sv[m], 2, rational, scratch, D)
            a_u, a_v = geodesic_acceleration_point(D[1, 0], D[0, 1], D[2, 0], D[1, 1], D[0, 2], ys[2], ys[3])
            K[s, m, 0] = ys[2]
            K[s, m, 1] = ys[3]
            K[s, m, 2] = a_u
            K[s, m, 3] = a_v
        for c in range(3):
            P[m, c] = D[0, 0, c]
            Su[m, c] = D[1, 0, c]
            Sv[m, c] = D[0, 1, c]
