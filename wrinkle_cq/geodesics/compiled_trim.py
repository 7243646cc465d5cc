"""The compiled kernel's geometry of one face and its seams (numba, on the packed arrays of
:func:`wrinkle_cq.geodesics.pack.shell_arrays`): a face's surface and its edges' pcurves
evaluated, the exact trim test, the edge a step leaves its face through, and the crossing into
the neighbouring face (paper Fig. 7).

The trim test is exact: an even-odd test against the boundary chords, and near the boundary
(within the chords' sag band) the signed distance to the nearest edge's pcurve, with the
angle-bisector pseudo-normal where the nearest point is a vertex. ``cs`` is the pcurve scratch
(:func:`pcurve_scratch`), ``C`` (3, 2) a pcurve's point and first two derivatives, ``scratch``
and ``D`` (3, 3, 3) the surface's (:func:`wrinkle_cq.geometry.nurbs_kernels.point_derivs`).
No OCP call is made here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry.nurbs_kernels import basis_ders, find_span, point_derivs

_MAXCAND = 8  # edges within the sag band the trim test keeps (the nearest ones)
_TRIM_SLACK = 1e-9  # uv slack of the trim test (boundary included, as the numpy path)


@njit(cache=True, error_model="numpy")
def pcurve_scratch(md):
    """Work arrays of :func:`pcurve_at` for pcurves of degree at most md."""
    return (
        np.zeros((3, md + 1)),
        np.zeros((md + 1, md + 1)),
        np.zeros(md + 1),
        np.zeros(md + 1),
        np.zeros((2, md + 1)),
        np.zeros((3, 3)),
    )


@njit(cache=True, error_model="numpy")
def face_of(S, f):
    """Face f's surface as (uknots, vknots, p, q, poles_w (nu, nv, 4), rational): the hot
    functions take these, not the whole :class:`~wrinkle_cq.geodesics.pack.ShellArrays`."""
    nu, nv = S.f_ncp[f, 0], S.f_ncp[f, 1]
    return (
        S.uk[S.f_uk_off[f] : S.f_uk_off[f + 1]],
        S.vk[S.f_vk_off[f] : S.f_vk_off[f + 1]],
        S.f_deg[f, 0],
        S.f_deg[f, 1],
        S.pw[S.f_pw_off[f] : S.f_pw_off[f] + nu * nv * 4].reshape((nu, nv, 4)),
        S.f_rat[f] != 0,
    )


@njit(cache=True, error_model="numpy")
def surface_at(fc, u, v, su, sv, nder, scratch, D):
    """Derivatives D[k, l] (k + l <= nder) of face fc at (u, v) in spans (su, sv); a negative
    span is found by position (from the right)."""
    uk, vk, p, q, pw, rat = fc
    if su < 0:
        su = find_span(uk, p, pw.shape[0], u, 1)
    if sv < 0:
        sv = find_span(vk, q, pw.shape[1], v, 1)
    point_derivs(uk, vk, p, q, pw, u, v, su, sv, nder, rat, scratch, D)


@njit(cache=True, error_model="numpy")
def pcurve_at(S, e, t, C, cs):
    """Point and first two derivatives C[0..2] (3, 2) of edge-side e's pcurve at t."""
    ders, ndu, left, right, a, A = cs
    p = S.e_deg[e]
    kn = S.e_kn[S.e_kn_off[e] : S.e_kn_off[e + 1]]
    pw = S.e_pw[S.e_pw_off[e] : S.e_pw_off[e + 1]]
    span = find_span(kn, p, pw.shape[0], t, 1)
    basis_ders(kn, p, t, span, 2, ders, ndu, left, right, a)
    for k in range(3):
        A[k, 0] = 0.0
        A[k, 1] = 0.0
        A[k, 2] = 0.0
        for r in range(p + 1):
            b = ders[k, r]
            A[k, 0] += b * pw[span - p + r, 0]
            A[k, 1] += b * pw[span - p + r, 1]
            A[k, 2] += b * pw[span - p + r, 2]
    w0 = A[0, 2]
    for c in range(2):
        C[0, c] = A[0, c] / w0
        C[1, c] = (A[1, c] - A[1, 2] * C[0, c]) / w0
        C[2, c] = (A[2, c] - 2.0 * A[1, 2] * C[1, c] - A[2, 2] * C[0, c]) / w0


@njit(cache=True, error_model="numpy")
def foot(S, e, pu, pv, t0, C, cs):
    """Parameter of the pcurve point nearest (pu, pv) by Newton from t0 (clipped to the range);
    C holds the point and derivatives there. Returns (t, clamped end: -1 none, 0 first, 1 last)."""
    first, last = S.e_range[e, 0], S.e_range[e, 1]
    t = min(max(t0, first), last)
    for _ in range(30):
        pcurve_at(S, e, t, C, cs)
        rx, ry = C[0, 0] - pu, C[0, 1] - pv
        g = rx * C[1, 0] + ry * C[1, 1]
        hess = C[1, 0] * C[1, 0] + C[1, 1] * C[1, 1] + rx * C[2, 0] + ry * C[2, 1]
        if hess <= 0:
            hess = C[1, 0] * C[1, 0] + C[1, 1] * C[1, 1]
        t_new = min(max(t - g / max(hess, 1e-300), first), last)
        if abs(t_new - t) <= 1e-15 * max(1.0, abs(t)):
            t = t_new
            break
        t = t_new
    pcurve_at(S, e, t, C, cs)
    end = -1
    if t <= first:
        end = 0
    elif t >= last:
        end = 1
    return t, end


@njit(cache=True, error_model="numpy")
def signed_distance(C, pu, pv):
    """Cross product of the pcurve tangent with (p - foot), divided by |tangent|."""
    nd = max(np.sqrt(C[1, 0] * C[1, 0] + C[1, 1] * C[1, 1]), 1e-300)
    return (C[1, 0] * (pv - C[0, 1]) - C[1, 1] * (pu - C[0, 0])) / nd


@njit(cache=True, error_model="numpy")
def _inward(S, e, t, C, cs):
    """Unit inward normal (in uv) of edge-side e at parameter t."""
    pcurve_at(S, e, t, C, cs)
    nd = max(np.sqrt(C[1, 0] * C[1, 0] + C[1, 1] * C[1, 1]), 1e-300)
    return -S.e_side[e] * C[1, 1] / nd, S.e_side[e] * C[1, 0] / nd


@njit(cache=True, error_model="numpy")
def in_trim(S, f, u, v, C, cs):
    """Exact trim test of face f at (u, v) (boundary included, 1e-9 slack as the numpy path)."""
    tol = _TRIM_SLACK
    u0, u1, v0, v1 = S.f_bounds[f, 0], S.f_bounds[f, 1], S.f_bounds[f, 2], S.f_bounds[f, 3]
    if not (u >= u0 - tol and u <= u1 + tol and v >= v0 - tol and v <= v1 + tol):
        return False
    if S.f_rect[f] != 0:
        return True
    band = S.f_band[f] + tol
    parity = False
    cand_e = np.full(_MAXCAND, -1, dtype=np.int64)
    cand_t = np.zeros(_MAXCAND)
    cand_d = np.full(_MAXCAND, np.inf)
    for k in range(S.f_seg_off[f], S.f_seg_off[f + 1]):
        ax, ay, bx, by = S.seg_a[k, 0], S.seg_a[k, 1], S.seg_b[k, 0], S.seg_b[k, 1]
        if (ay > v) != (by > v):
            if u < (bx - ax) * (v - ay) / (by - ay) + ax:
                parity = not parity
        ex, ey = bx - ax, by - ay
        ll = ex * ex + ey * ey
        mu = 0.0 if ll <= 0 else min(max(((u - ax) * ex + (v - ay) * ey) / ll, 0.0), 1.0)
        dx, dy = ax + mu * ex - u, ay + mu * ey - v
        d = np.sqrt(dx * dx + dy * dy)
        if d <= band:
            e = S.seg_e[k]
            slot, far = -1, 0
            for c in range(_MAXCAND):
                if cand_e[c] == e or cand_e[c] < 0:
                    slot = c
                    break
                if cand_d[c] > cand_d[far]:
                    far = c
            if slot < 0 and d < cand_d[far]:  # full: the nearest _MAXCAND edges are kept
                slot = far
            if slot >= 0 and (cand_e[slot] != e or d < cand_d[slot]):
                cand_e[slot], cand_d[slot] = e, d
                cand_t[slot] = S.seg_ta[k] + mu * (S.seg_tb[k] - S.seg_ta[k])
    if cand_e[0] < 0:
        return parity
    best, best_e, best_t, best_end = np.inf, -1, 0.0, -1
    for c in range(_MAXCAND):
        e = cand_e[c]
        if e < 0:
            continue
        t, end = foot(S, e, u, v, cand_t[c], C, cs)
        dx, dy = u - C[0, 0], v - C[0, 1]
        d = np.sqrt(dx * dx + dy * dy)
        if d < best:
            best, best_e, best_t, best_end = d, e, t, end
    foot(S, best_e, u, v, best_t, C, cs)
    if best_end < 0:
        return S.e_side[best_e] * signed_distance(C, u, v) >= -tol
    # nearest point is a vertex: the bisector of the two edges' inward normals decides
    vx, vy = C[0, 0], C[0, 1]
    n1x, n1y = _inward(S, best_e, best_t, C, cs)
    e2 = S.e_adj[best_e, best_end]
    if e2 >= 0:
        t2 = S.e_range[e2, S.e_adjend[best_e, best_end]]
        n2x, n2y = _inward(S, e2, t2, C, cs)
        n1x, n1y = n1x + n2x, n1y + n2y
    return (u - vx) * n1x + (v - vy) * n1y >= -tol


@njit(cache=True, error_model="numpy")
def crossed_edge(S, f, p0u, p0v, p1u, p1v, C, cs):
    """Edge-side a step p0 -> p1 (uv) leaves face f through and a parameter guess on it: among
    the chords crossed, in order along the step, the first whose edge p1 lies outside of;
    else the first crossed; else the chord nearest p1 (as the numpy path)."""
    du, dv = p1u - p0u, p1v - p0v
    n_ok = 0
    lams = np.empty(64)
    ks = np.empty(64, dtype=np.int64)
    mus = np.empty(64)
    for k in range(S.f_seg_off[f], S.f_seg_off[f + 1]):
        ax, ay = S.seg_a[k, 0], S.seg_a[k, 1]
        ex, ey = S.seg_b[k, 0] - ax, S.seg_b[k, 1] - ay
        den = du * ey - dv * ex
        if den == 0:
            continue
        wx, wy = ax - p0u, ay - p0v
        lam = (wx * ey - wy * ex) / den
        mu = (wx * dv - wy * du) / den
        if lam >= -1e-9 and lam <= 1 + 1e-9 and mu >= -1e-9 and mu <= 1 + 1e-9 and n_ok < 64:
            j = n_ok  # insertion by lam
            while j > 0 and lams[j - 1] > lam:
                lams[j], ks[j], mus[j] = lams[j - 1], ks[j - 1], mus[j - 1]
                j -= 1
            lams[j], ks[j], mus[j] = lam, k, mu
            n_ok += 1
    fb_e, fb_t = -1, 0.0
    for j in range(n_ok):
        k = ks[j]
        e = S.seg_e[k]
        t0 = S.seg_ta[k] + min(max(mus[j], 0.0), 1.0) * (S.seg_tb[k] - S.seg_ta[k])
        foot(S, e, p1u, p1v, t0, C, cs)
        if S.e_side[e] * signed_distance(C, p1u, p1v) < 0:
            return e, t0
        if fb_e < 0:
            fb_e, fb_t = e, t0
    if fb_e >= 0:
        return fb_e, fb_t
    best, bk, bmu = np.inf, S.f_seg_off[f], 0.0
    for k in range(S.f_seg_off[f], S.f_seg_off[f + 1]):
        ax, ay = S.seg_a[k, 0], S.seg_a[k, 1]
        ex, ey = S.seg_b[k, 0] - ax, S.seg_b[k, 1] - ay
        ll = max(ex * ex + ey * ey, 1e-300)
        mu = min(max(((p1u - ax) * ex + (p1v - ay) * ey) / ll, 0.0), 1.0)
        dx, dy = ax + mu * ex - p1u, ay + mu * ey - p1v
        d = dx * dx + dy * dy
        if d < best:
            best, bk, bmu = d, k, mu
    return S.seg_e[bk], S.seg_ta[bk] + bmu * (S.seg_tb[bk] - S.seg_ta[bk])


@njit(cache=True, error_model="numpy")
def metric_solve(su, sv, d, out):
    """uv vector whose image Su a + Sv b is the tangential part of 3D d."""
    E = su[0] * su[0] + su[1] * su[1] + su[2] * su[2]
    F = su[0] * sv[0] + su[1] * sv[1] + su[2] * sv[2]
    G = sv[0] * sv[0] + sv[1] * sv[1] + sv[2] * sv[2]
    r1 = su[0] * d[0] + su[1] * d[1] + su[2] * d[2]
    r2 = sv[0] * d[0] + sv[1] * d[1] + sv[2] * d[2]
    det = E * G - F * F
    out[0], out[1] = (G * r1 - F * r2) / det, (E * r2 - F * r1) / det


@njit(cache=True, error_model="numpy")
def _project(S, g, px, py, pz, u, v, scratch, D):
    """Newton projection of a 3D point onto face g's surface from (u, v), kept inside the
    face's uv box (as :meth:`wrinkle_cq.geometry.surface.FaceSurface.project` with ``classify=False``:
    on an edge whose two pcurves are a gap apart the foot stays on the face)."""
    fc = face_of(S, g)
    u0, u1, v0, v1 = S.f_bounds[g, 0], S.f_bounds[g, 1], S.f_bounds[g, 2], S.f_bounds[g, 3]
    lim_u, lim_v = 0.25 * max(u1 - u0, 1e-12), 0.25 * max(v1 - v0, 1e-12)
    u, v = min(max(u, u0), u1), min(max(v, v0), v1)
    for _ in range(60):
        surface_at(fc, u, v, -1, -1, 2, scratch, D)
        r0, r1, r2 = D[0, 0, 0] - px, D[0, 0, 1] - py, D[0, 0, 2] - pz
        gu = r0 * D[1, 0, 0] + r1 * D[1, 0, 1] + r2 * D[1, 0, 2]
        gv = r0 * D[0, 1, 0] + r1 * D[0, 1, 1] + r2 * D[0, 1, 2]
        suu = D[1, 0, 0] * D[1, 0, 0] + D[1, 0, 1] * D[1, 0, 1] + D[1, 0, 2] * D[1, 0, 2]
        suv = D[1, 0, 0] * D[0, 1, 0] + D[1, 0, 1] * D[0, 1, 1] + D[1, 0, 2] * D[0, 1, 2]
        svv = D[0, 1, 0] * D[0, 1, 0] + D[0, 1, 1] * D[0, 1, 1] + D[0, 1, 2] * D[0, 1, 2]
        a = suu + r0 * D[2, 0, 0] + r1 * D[2, 0, 1] + r2 * D[2, 0, 2]
        b = suv + r0 * D[1, 1, 0] + r1 * D[1, 1, 1] + r2 * D[1, 1, 2]
        c = svv + r0 * D[0, 2, 0] + r1 * D[0, 2, 1] + r2 * D[0, 2, 2]
        det = a * c - b * b
        if det <= 1e-14 * (a * a + c * c + 1e-300) or a <= 0 or c <= 0:  # Gauss-Newton
            a, b, c = suu + 1e-12, suv, svv + 1e-12
            det = a * c - b * b
        if det == 0:
            det = 1e-300
        du = min(max(-(c * gu - b * gv) / det, -lim_u), lim_u)
        dv = min(max(-(a * gv - b * gu) / det, -lim_v), lim_v)
        nu, nv = min(max(u + du, u0), u1), min(max(v + dv, v0), v1)
        moved = max(abs(nu - u), abs(nv - v))
        u, v = nu, nv
        if moved <= 1e-10 * max(1.0, abs(u), abs(v)):
            break
    return u, v


@njit(cache=True, error_model="numpy")
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True, error_model="numpy")
def _unit(a):
    n = max(np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), 1e-300)
    a[0] /= n
    a[1] /= n
    a[2] /= n


@njit(cache=True, error_model="numpy")
def transfer(S, f, e, t, y, scratch, D, C, cs):
    """Carry state y (on face f, on edge-side e at parameter t) across the edge (paper Fig. 7,
    as :func:`wrinkle_cq.geodesics.seams.cross_edge`): returns the neighbour face (y now on it, with
    its uv velocity for unit speed along d2), -1 at a free edge, -2 to hand off, -3 at a
    degenerated edge."""
    twin = S.e_twin[e]
    if twin < 0:
        return twin
    g = S.e_face[twin]
    surface_at(face_of(S, f), y[0], y[1], -1, -1, 1, scratch, D)
    P = D[0, 0].copy()
    d1 = y[2] * D[1, 0] + y[3] * D[0, 1]
    _unit(d1)
    pcurve_at(S, e, t, C, cs)
    T = C[1, 0] * D[1, 0] + C[1, 1] * D[0, 1]
    _unit(T)
    pcurve_at(S, twin, t, C, cs)
    qx, qy, dqx, dqy = C[0, 0], C[0, 1], C[1, 0], C[1, 1]
    ug, vg = _project(S, g, P[0], P[1], P[2], qx, qy, scratch, D)
    surface_at(face_of(S, g), ug, vg, -1, -1, 1, scratch, D)
    sug, svg = D[1, 0].copy(), D[0, 1].copy()
    n2 = np.empty(3)
    _cross(sug, svg, n2)
    _unit(n2)
    b2 = np.empty(3)
    _cross(n2, T, b2)
    _unit(b2)
    duv = np.empty(2)
    metric_solve(sug, svg, b2, duv)
    side = S.e_side[twin]
    if duv[0] * (-side * dqy) + duv[1] * (side * dqx) < 0:
        b2 = -b2
    tc = min(max(d1[0] * T[0] + d1[1] * T[1] + d1[2] * T[2], -1.0), 1.0)
    d2 = tc * T + np.sqrt(max(0.0, 1.0 - tc * tc)) * b2
    _unit(d2)
    metric_solve(sug, svg, d2, duv)
    y[0], y[1], y[2], y[3] = ug, vg, duv[0], duv[1]
    return g


@njit(cache=True, error_model="numpy")
def dense_eval(F, y0, th, out):
    """DOP853 dense output (7th order) at step fraction th: state into out (4,)."""
    for c in range(4):
        y = 0.0
        for i in range(7):
            y = (y + F[6 - i, c]) * (th if i % 2 == 0 else 1.0 - th)
        out[c] = y + y0[c]


@njit(cache=True, error_model="numpy")
def trim_root(S, f, F, y0, y1, C, cs, w):
    """Step fraction where a step (dense output F) meets face f's boundary, the edge-side and
    its parameter there (Illinois on the signed distance to the pcurve; bisection on the trim
    test where that brackets nothing, as the numpy path)."""
    e, t0 = crossed_edge(S, f, y0[0], y0[1], y1[0], y1[1], C, cs)
    side = S.e_side[e]
    ub0, ub1, vb0, vb1 = S.f_bounds[f, 0], S.f_bounds[f, 1], S.f_bounds[f, 2], S.f_bounds[f, 3]
    uvtol = 1e-13 * max(1.0, ub1 - ub0, vb1 - vb0)
    dense_eval(F, y0, 0.0, w)
    t_lo, _ = foot(S, e, w[0], w[1], t0, C, cs)
    f_lo = signed_distance(C, w[0], w[1])
    dense_eval(F, y0, 1.0, w)
    foot(S, e, w[0], w[1], t0, C, cs)
    f_hi = signed_distance(C, w[0], w[1])
    lo, hi = 0.0, 1.0
    if f_lo * side < 0 and abs(f_lo) <= uvtol:
        f_lo = 0.0
    if np.sign(f_hi) == -side and f_lo * side >= 0:
        kept = 0
        t_best = t_last = t0  # feet seeded near the crossing (on a closed edge the start's foot may be far)
        for _ in range(100):
            th = lo + (hi - lo) * f_lo / (f_lo - f_hi)
            if not (lo < th < hi):
                th = 0.5 * (lo + hi)
            dense_eval(F, y0, th, w)
            tg, _ = foot(S, e, w[0], w[1], t_last, C, cs)
            t_last = tg
            ph = signed_distance(C, w[0], w[1])
            if ph * side >= 0 or abs(ph) <= uvtol:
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
        # accepted only if the landing is on the edge itself: past an end of the edge the signed
        # distance is to the end's tangent line (zero all along a collinear neighbour)
        dense_eval(F, y0, lo, w)
        _, end = foot(S, e, w[0], w[1], t_best, C, cs)
        if end < 0 or np.hypot(w[0] - C[0, 0], w[1] - C[0, 1]) <= 1e3 * uvtol:
            return lo, e, t_best
        lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        dense_eval(F, y0, mid, w)
        if in_trim(S, f, w[0], w[1], C, cs):
            lo = mid
        else:
            hi = mid
    dense_eval(F, y0, lo, w)
    t, _ = foot(S, e, w[0], w[1], t0, C, cs)
    return lo, e, t
