"""Compiled tracing of geodesics across the B-spline and plane faces of a shell.

The fast path of ``method="rk"`` (:class:`wrinkle_cq.geodesics.tracer.Tracer`): the same
algorithm as the lockstep numpy tracer in :mod:`wrinkle_cq.geodesics.tracer`, step for step,
compiled with numba and run over the geodesics of a fan on all cores:

* DOP853 steps (coefficients from SciPy) with the tracer's error norm in mm and step
  control; the surface is evaluated in the knot spans the step starts in;
* a step that leaves its knot span is cut back to the knot line with the step's own
  7th-order dense output (Illinois regula falsi on the crossing component);
* a step that leaves the face's trim is cut back to the boundary edge (Illinois on the
  signed uv distance to the edge's pcurve, bisection on the trim test at corners), and
  the geodesic moves to the neighbouring face with the direction rule of paper Fig. 7
  (:func:`wrinkle_cq.geodesics.seams.cross_edge`, whose per-point OCP form is the reference).

Everything it needs is packed once per shell into flat numpy arrays
(:func:`wrinkle_cq.geodesics.pack.shell_arrays`):
the faces' B-spline surfaces (a periodic direction unrolled exactly over the face's uv box,
a plane as the exact degree-1 B-spline of its affine parametrisation), their boundary chords, and each face's edge pcurves as 2D B-splines
(a ``Geom2d_Line`` as the exact degree-1 B-spline over its range). A face that cannot be
packed exactly (analytic surfaces other than planes, conic or offset pcurves) is not
"fast": a geodesic that reaches it or a non-manifold edge is handed back to the numpy
tracer at the exact crossing point (status ``HANDOFF``), which goes on from there; one that
comes within the pole radius of a pole, or lands on a degenerated edge, stops with status ``POLE``: the caller
hops over the pole (:mod:`wrinkle_cq.geodesics.poles`) and starts the kernel again on the far side. The trim test is exact: an even-odd test against the boundary chords, and
near the boundary (within the chords' sag band) the signed distance to the nearest
edge's pcurve, with the angle-bisector pseudo-normal where the nearest point is a vertex.

No OCP call is made inside the compiled loop; OCP is used only to read the data.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit
from ..geometry.nurbs_kernels import alloc_scratch, basis_ders, find_span, point_derivs
from ..geometry.shell import Shell
from . import dop853 as _dop
from .kernels import geodesic_acceleration_point
from .pack import shell_arrays
from .tracer import Tracer


_NS = _dop.N_STAGES  # 12
_NX = _dop.N_STAGES_EXTENDED  # 16
_AX = np.ascontiguousarray(_dop.A, dtype=float)  # (16, 16)
_B = np.ascontiguousarray(_dop.B, dtype=float)
_E3 = np.ascontiguousarray(_dop.E3, dtype=float)
_E5 = np.ascontiguousarray(_dop.E5, dtype=float)
_DD = np.ascontiguousarray(_dop.D, dtype=float)  # (4, 16)

# statuses of a traced geodesic
RUNNING, DONE, FREE, SINGULAR, HANDOFF, OVERFLOW, TOO_MANY, POLE = 0, 1, 2, 3, 4, 5, 6, 7
MAX_STEPS = _dop.MAX_STEPS
_SAFETY, _EXPONENT, _FAC0 = _dop.SAFETY, _dop.EXPONENT, _dop.FAC_NO_ERROR  # (numba: global constants)
_REJ_MIN, _REJ_MAX, _ACC_MIN, _ACC_MAX, _H_MIN = (_dop.REJECT_MIN, _dop.REJECT_MAX, _dop.ACCEPT_MIN, _dop.ACCEPT_MAX,
                                                  _dop.H_MIN)
#: the per-geodesic state arrays the kernel takes, as one tuple in this order (G rows each)
FAN_STATE = ("face", "y", "s", "h", "hint", "L", "d3", "status", "es_out", "t_out", "kst", "pst", "nst")
#: the record buffers, one tuple: points per geodesic, then (n, cap) faces, uv, P, T, N, s
RECORDS = ("count", "rf", "ruv", "rP", "rT", "rN", "rs")
THREADS: int | None = None  # threads per fan (None: the cores this process may use): configure()
_MAXCAND = 8

def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds the tracer kernel for this version of its source
    (False: the next compiled trace would compile it, about 30 s). Reads numba's cache index
    (internal attributes); True if they are not there."""
    try:
        return bool(trace_kernel._cache._cache_file._load_index())
    except AttributeError:
        return True
    except Exception:  # noqa: BLE001 - an unreadable index: numba will rebuild it
        return False


WAIT_FOR_KERNELS = os.environ.get("WRINKLE_CQ_COMPILE", "") == "wait"  # compile in this process, now: configure()


def configure(*, threads=..., wait=...) -> None:
    """This process's tracer choices (a batch worker's: one thread; a batch: kernels compiled in
    this process before it forks); an argument left out keeps its value. ``threads``: threads
    per fan (None: the cores this process may use); ``wait``: a cold kernel compiles in this
    process when first needed (True), or in the background while the numpy tracer traces."""
    global THREADS, WAIT_FOR_KERNELS
    if threads is not ...:
        THREADS = threads
    if wait is not ...:
        WAIT_FOR_KERNELS = bool(wait)


def _lock_path() -> str:
    try:
        folder = os.path.dirname(trace_kernel._cache._cache_file._index_path)
    except AttributeError:
        import tempfile

        folder = tempfile.gettempdir()
    return os.path.join(folder, ".wrinkle_cq-compiling")


_said: list = []  # the one notice per process


def compile_in_background() -> bool:
    """Start compiling the tracer kernel into numba's cache in a detached process (once: a lock
    file beside the cache, stale after 10 minutes or when its process is gone), so that this
    run goes on with the numpy tracer (the same algorithm) and the next runs load the kernel in
    a fraction of a second. Returns True when a compilation is under way."""
    import subprocess
    import sys
    import time

    lock = _lock_path()
    try:
        with open(lock) as fh:
            pid, started = fh.read().split()
        alive = os.path.exists(f"/proc/{int(pid)}") if os.path.isdir("/proc") else True
        if alive and time.time() - float(started) < 600:
            return True
    except (OSError, ValueError):
        pass
    if not _said:
        _said.append(True)
        # a logging warning: one line on stderr from the command line (Python's last-resort
        # handler), a line in CQ-editor's log viewer (it redirects logging there)
        import logging

        logging.getLogger("wrinkle_cq").warning(
            "wrinkle_cq: compiling the geodesic kernel in the background (once after installing, about 40 s on "
            "2 cores); until it is ready geodesics are traced by the numpy tracer (the same steps, slower)")
    try:
        proc = subprocess.Popen([sys.executable, "-c", "import wrinkle_cq.geodesics.compiled as g; g._compile_and_unlock()"],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True, env={**os.environ, "WRINKLE_CQ_COMPILE": "wait"})
        # reaped when it ends: a long-running host (CQ-editor) would keep it <defunct> until it exits
        import threading

        threading.Thread(target=proc.wait, name="wrinkle_cq compile reaper", daemon=True).start()
        with open(lock, "w") as fh:
            fh.write(f"{proc.pid} {time.time()}")
    except OSError:
        return False
    return True


def compile_now() -> None:
    """Compile (or load from numba's cache) the tracer kernel in this process: one geodesic on a
    small B-spline face through the compiled path."""
    import numpy as np

    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.GeomAPI import GeomAPI_PointsToBSplineSurface
    from OCP.TColgp import TColgp_Array2OfPnt
    from OCP.gp import gp_Pnt

    arr = TColgp_Array2OfPnt(1, 5, 1, 5)
    for i in range(5):
        for j in range(5):
            arr.SetValue(i + 1, j + 1, gp_Pnt(10.0 * i, 10.0 * j, 0.2 * i * j))
    shell = Shell(BRepBuilderAPI_MakeFace(GeomAPI_PointsToBSplineSurface(arr).Surface(), 1e-7).Face())
    fs = shell.surface(0)
    tracer = Tracer(shell, 1e-9, 5.0)
    d = fs.sample([0.5], [0.5]).su
    trace(shell, np.array([0]), np.array([[0.5, 0.5]]), d / np.linalg.norm(d), np.array([5.0]), tracer.tol,
          tracer.max_step)


# =============================================================================== compiled kernels


@njit(cache=True, error_model="numpy")
def _face(S, f):
    """Face f's surface as (uknots, vknots, p, q, poles_w (nu, nv, 4), rational): the hot
    functions take these, not the whole :class:`~wrinkle_cq.geodesics.pack.ShellArrays`."""
    nu, nv = S.f_ncp[f, 0], S.f_ncp[f, 1]
    return (S.uk[S.f_uk_off[f]:S.f_uk_off[f + 1]], S.vk[S.f_vk_off[f]:S.f_vk_off[f + 1]], S.f_deg[f, 0],
            S.f_deg[f, 1], S.pw[S.f_pw_off[f]:S.f_pw_off[f] + nu * nv * 4].reshape((nu, nv, 4)), S.f_rat[f] != 0)


@njit(cache=True, error_model="numpy")
def _surface(fc, u, v, su, sv, nder, scratch, D):
    """Derivatives D[k, l] (k + l <= nder) of face fc at (u, v) in spans (su, sv); a negative
    span is found by position (from the right)."""
    uk, vk, p, q, pw, rat = fc
    if su < 0:
        su = find_span(uk, p, pw.shape[0], u, 1)
    if sv < 0:
        sv = find_span(vk, q, pw.shape[1], v, 1)
    point_derivs(uk, vk, p, q, pw, u, v, su, sv, nder, rat, scratch, D)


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
def _pcurve(S, e, t, C, cs):
    """Point and first two derivatives C[0..2] (3, 2) of edge-side e's pcurve at t."""
    ders, ndu, left, right, a, A = cs
    p = S.e_deg[e]
    kn = S.e_kn[S.e_kn_off[e]:S.e_kn_off[e + 1]]
    pw = S.e_pw[S.e_pw_off[e]:S.e_pw_off[e + 1]]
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
def _foot(S, e, pu, pv, t0, C, cs):
    """Parameter of the pcurve point nearest (pu, pv) by Newton from t0 (clipped to the range);
    C holds the point and derivatives there. Returns (t, clamped end: -1 none, 0 first, 1 last)."""
    first, last = S.e_range[e, 0], S.e_range[e, 1]
    t = min(max(t0, first), last)
    for _ in range(30):
        _pcurve(S, e, t, C, cs)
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
    _pcurve(S, e, t, C, cs)
    end = -1
    if t <= first:
        end = 0
    elif t >= last:
        end = 1
    return t, end


@njit(cache=True, error_model="numpy")
def _signed(C, pu, pv):
    """Cross product of the pcurve tangent with (p - foot), divided by |tangent|."""
    nd = max(np.sqrt(C[1, 0] * C[1, 0] + C[1, 1] * C[1, 1]), 1e-300)
    return (C[1, 0] * (pv - C[0, 1]) - C[1, 1] * (pu - C[0, 0])) / nd


@njit(cache=True, error_model="numpy")
def _inward(S, e, t, C, cs):
    """Unit inward normal (in uv) of edge-side e at parameter t."""
    _pcurve(S, e, t, C, cs)
    nd = max(np.sqrt(C[1, 0] * C[1, 0] + C[1, 1] * C[1, 1]), 1e-300)
    return -S.e_side[e] * C[1, 1] / nd, S.e_side[e] * C[1, 0] / nd


@njit(cache=True, error_model="numpy")
def _inside(S, f, u, v, C, cs):
    """Exact trim test of face f at (u, v) (boundary included, 1e-9 slack as the numpy path)."""
    tol = 1e-9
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
        t, end = _foot(S, e, u, v, cand_t[c], C, cs)
        dx, dy = u - C[0, 0], v - C[0, 1]
        d = np.sqrt(dx * dx + dy * dy)
        if d < best:
            best, best_e, best_t, best_end = d, e, t, end
    _foot(S, best_e, u, v, best_t, C, cs)
    if best_end < 0:
        return S.e_side[best_e] * _signed(C, u, v) >= -tol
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
    _surface(fc, y[0], y[1], su, sv, 2, scratch, D)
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
def _metric_solve(su, sv, d, out):
    """uv vector whose image Su a + Sv b is the tangential part of 3D d."""
    E = su[0] * su[0] + su[1] * su[1] + su[2] * su[2]
    F = su[0] * sv[0] + su[1] * sv[1] + su[2] * sv[2]
    G = sv[0] * sv[0] + sv[1] * sv[1] + sv[2] * sv[2]
    r1 = su[0] * d[0] + su[1] * d[1] + su[2] * d[2]
    r2 = sv[0] * d[0] + sv[1] * d[1] + sv[2] * d[2]
    det = E * G - F * F
    out[0], out[1] = (G * r1 - F * r2) / det, (E * r2 - F * r1) / det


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
def _dense_eval(F, y0, th, out):
    """DOP853 dense output (7th order) at step fraction th: state into out (4,)."""
    for c in range(4):
        y = 0.0
        for i in range(7):
            y = (y + F[6 - i, c]) * (th if i % 2 == 0 else 1.0 - th)
        out[c] = y + y0[c]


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
def _crossed_edge(S, f, p0u, p0v, p1u, p1v, C, cs):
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
        _foot(S, e, p1u, p1v, t0, C, cs)
        if S.e_side[e] * _signed(C, p1u, p1v) < 0:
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
def _trim_root(S, f, F, y0, y1, C, cs, w):
    """Step fraction where a step (dense output F) meets face f's boundary, the edge-side and
    its parameter there (Illinois on the signed distance to the pcurve; bisection on the trim
    test where that brackets nothing, as the numpy path)."""
    e, t0 = _crossed_edge(S, f, y0[0], y0[1], y1[0], y1[1], C, cs)
    side = S.e_side[e]
    ub0, ub1, vb0, vb1 = S.f_bounds[f, 0], S.f_bounds[f, 1], S.f_bounds[f, 2], S.f_bounds[f, 3]
    uvtol = 1e-13 * max(1.0, ub1 - ub0, vb1 - vb0)
    _dense_eval(F, y0, 0.0, w)
    t_lo, _ = _foot(S, e, w[0], w[1], t0, C, cs)
    f_lo = _signed(C, w[0], w[1])
    _dense_eval(F, y0, 1.0, w)
    _foot(S, e, w[0], w[1], t0, C, cs)
    f_hi = _signed(C, w[0], w[1])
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
            _dense_eval(F, y0, th, w)
            tg, _ = _foot(S, e, w[0], w[1], t_last, C, cs)
            t_last = tg
            ph = _signed(C, w[0], w[1])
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
        _dense_eval(F, y0, lo, w)
        _, end = _foot(S, e, w[0], w[1], t_best, C, cs)
        if end < 0 or np.hypot(w[0] - C[0, 0], w[1] - C[0, 1]) <= 1e3 * uvtol:
            return lo, e, t_best
        lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        _dense_eval(F, y0, mid, w)
        if _inside(S, f, w[0], w[1], C, cs):
            lo = mid
        else:
            hi = mid
    _dense_eval(F, y0, lo, w)
    t, _ = _foot(S, e, w[0], w[1], t0, C, cs)
    return lo, e, t


@njit(cache=True, error_model="numpy")
def _project(S, g, px, py, pz, u, v, scratch, D):
    """Newton projection of a 3D point onto face g's surface from (u, v), kept inside the
    face's uv box (as :meth:`wrinkle_cq.geometry.surface.FaceSurface.project` with ``classify=False``:
    on an edge whose two pcurves are a gap apart the foot stays on the face)."""
    fc = _face(S, g)
    u0, u1, v0, v1 = S.f_bounds[g, 0], S.f_bounds[g, 1], S.f_bounds[g, 2], S.f_bounds[g, 3]
    lim_u, lim_v = 0.25 * max(u1 - u0, 1e-12), 0.25 * max(v1 - v0, 1e-12)
    u, v = min(max(u, u0), u1), min(max(v, v0), v1)
    for _ in range(60):
        _surface(fc, u, v, -1, -1, 2, scratch, D)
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
def _transfer(S, f, e, t, y, scratch, D, C, cs):
    """Carry state y (on face f, on edge-side e at parameter t) across the edge (paper Fig. 7,
    as :func:`wrinkle_cq.geodesics.seams.cross_edge`): returns the neighbour face (y now on it, with
    its uv velocity for unit speed along d2), -1 at a free edge, -2 to hand off, -3 at a
    degenerated edge."""
    twin = S.e_twin[e]
    if twin < 0:
        return twin
    g = S.e_face[twin]
    _surface(_face(S, f), y[0], y[1], -1, -1, 1, scratch, D)
    P = D[0, 0].copy()
    d1 = y[2] * D[1, 0] + y[3] * D[0, 1]
    _unit(d1)
    _pcurve(S, e, t, C, cs)
    T = C[1, 0] * D[1, 0] + C[1, 1] * D[0, 1]
    _unit(T)
    _pcurve(S, twin, t, C, cs)
    qx, qy, dqx, dqy = C[0, 0], C[0, 1], C[1, 0], C[1, 1]
    ug, vg = _project(S, g, P[0], P[1], P[2], qx, qy, scratch, D)
    _surface(_face(S, g), ug, vg, -1, -1, 1, scratch, D)
    sug, svg = D[1, 0].copy(), D[0, 1].copy()
    n2 = np.empty(3)
    _cross(sug, svg, n2)
    _unit(n2)
    b2 = np.empty(3)
    _cross(n2, T, b2)
    _unit(b2)
    duv = np.empty(2)
    _metric_solve(sug, svg, b2, duv)
    side = S.e_side[twin]
    if duv[0] * (-side * dqy) + duv[1] * (side * dqx) < 0:
        b2 = -b2
    tc = min(max(d1[0] * T[0] + d1[1] * T[1] + d1[2] * T[2], -1.0), 1.0)
    d2 = tc * T + np.sqrt(max(0.0, 1.0 - tc * tc)) * b2
    _unit(d2)
    _metric_solve(sug, svg, d2, duv)
    y[0], y[1], y[2], y[3] = ug, vg, duv[0], duv[1]
    return g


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
    _, rf, ruv, rP, rT, rN, rs = rec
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
    _surface(fc, y[0], y[1], -1, -1, 0, scratch, D)
    PSS1[0] = D[0, 0]
    PSS1[1], PSS1[2] = PSS[1], PSS[2]
    _record(flip, f, y, PSS1, s, m, n, rec)


@njit(cache=True, error_model="numpy")
def _trace_one(S, tol, max_step, fresh, m, fans, rec):
    """Trace geodesic m from its state until it ends, hands off or fills its buffer (then
    f(y) and P, Su, Sv are kept in kst, pst, so that resuming continues bit for bit).
    ``fans``: the batch's state arrays (:data:`FAN_STATE`), ``rec``: its record buffers
    (:data:`RECORDS`), both changed in place."""
    face, y, s, h, hint, L, d3, status, es_out, t_out, kst, pst, nst = fans
    count, rf, ruv, rP, rT, rN, rs = rec
    md = S.maxdeg
    scratch = alloc_scratch(md, md, 2)
    D = np.zeros((3, 3, 3))
    cs = (np.zeros((3, md + 1)), np.zeros((md + 1, md + 1)), np.zeros(md + 1), np.zeros(md + 1),
          np.zeros((2, md + 1)), np.zeros((3, 3)))
    C = np.zeros((3, 2))
    K = np.zeros((_NX, 4))
    F = np.zeros((7, 4))
    PSS = np.zeros((3, 3))
    PSS1 = np.zeros((3, 3))
    box = np.zeros(4)
    ys = np.zeros(4)
    y1 = np.zeros(4)
    w = np.zeros(4)
    k0 = np.zeros(4)
    yv = y[m].copy()
    hv = hint[m].copy()
    f = face[m]
    fc = _face(S, f)
    rect = S.f_rect[f] != 0
    ub = S.f_bounds[f]
    flip = S.f_flip[f]
    cap = rf.shape[1]
    n = 0
    if fresh:
        _rhs(fc, yv, -1, -1, k0, PSS, scratch, D)
        duv = np.empty(2)
        _metric_solve(PSS[1], PSS[2], d3[m], duv)
        yv[2], yv[3] = duv[0], duv[1]
        _land(fc, flip, f, yv, hv, k0, PSS, PSS1, box, scratch, D, s[m], m, n, rec)
        n += 1
    else:
        k0[:] = kst[m]
        PSS[:] = pst[m]
    sm, hm, Lm = s[m], h[m], L[m]
    st = RUNNING if Lm > 0 and (fresh or sm < Lm - 1e-9) else DONE
    sfu = np.empty(3)
    sfv = np.empty(3)
    e5 = np.zeros(4)
    e3 = np.zeros(4)
    steps = nst[m]  # kept across resumes, so MAX_STEPS bounds the whole geodesic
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
        su, sv = _spans_at(fc, yv[0], yv[1], yv[2], yv[3], hv[0], hv[1], box)
        sfu[:] = PSS[1]
        sfv[:] = PSS[2]
        K[0] = k0
        _stages(fc, yv, hi, K, 1, _NS + 1, su, sv, ys, PSS1, scratch, D)
        for c in range(4):
            acc = 0.0
            for j in range(_NS):
                acc += _B[j] * K[j, c]
            y1[c] = yv[c] + hi * acc
        e5[:] = 0.0
        e3[:] = 0.0
        for c in range(4):
            for j in range(_NS + 1):
                e5[c] += _E5[j] * K[j, c]
                e3[c] += _E3[j] * K[j, c]
        # error norm with the metric at both ends of the step (as the numpy tracer)
        n5 = max(_mm(e5, sfu, sfv), _mm(e5, PSS1[1], PSS1[2]))
        n3 = max(_mm(e3, sfu, sfv), _mm(e3, PSS1[1], PSS1[2]))
        err = abs(hi) * n5 / np.sqrt(max(n5 + 0.01 * n3, 1e-300)) / tol
        finite = np.isfinite(y1[0]) and np.isfinite(y1[1]) and np.isfinite(y1[2]) and np.isfinite(y1[3])
        ok = np.isfinite(err) and err <= 1.0 and finite
        fac = _SAFETY * max(err, 1e-300) ** _EXPONENT if (np.isfinite(err) and err > 0) else _FAC0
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
            inside = (y1[0] >= ub[0] - 1e-9 and y1[0] <= ub[1] + 1e-9 and y1[1] >= ub[2] - 1e-9
                      and y1[1] <= ub[3] + 1e-9)
        else:
            inside = _inside(S, f, y1[0], y1[1], C, cs)
        if inside and not out_u and not out_v:
            yv[:] = y1
            k0[:] = K[_NS]
            PSS[:] = PSS1
            _normalise(yv, k0, PSS[1], PSS[2])
            sm += hi
            _record(flip, f, yv, PSS, sm, m, n, rec)
            n += 1
            hm = h_next
            if sm < Lm - 1e-9 and _near_pole(S, f, PSS[0]):
                st = POLE
        else:
            # the step's dense output (3 more stages, spans fixed)
            _stages(fc, yv, hi, K, _NS + 1, _NX, su, sv, ys, PSS1, scratch, D)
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
            theta, kind, target = 1.0, -1, 0.0
            for c in range(2):
                if (out_u if c == 0 else out_v):
                    lo_b, hi_b = box[2 * c], box[2 * c + 1]
                    tgt = hi_b if y1[c] > hi_b else lo_b
                    th = _root_comp(F, yv, c, tgt)
                    if th < theta or kind < 0:
                        theta, kind, target = th, c, tgt
            es, te = -1, 0.0
            if not inside:
                th, e_, t_ = _trim_root(S, f, F, yv, y1, C, cs, w)
                if th < theta or kind < 0:
                    theta, kind = th, 2
                    es, te = e_, t_
            _dense_eval(F, yv, theta, ys)
            if kind < 2:
                ys[kind] = target
                if theta * hi <= 1e-9:
                    hv[kind] = 1 if y1[kind] - yv[kind] > 0 else (-1 if y1[kind] - yv[kind] < 0 else 0)
            yv[:] = ys
            sm += theta * hi
            _land(fc, flip, f, yv, hv, k0, PSS, PSS1, box, scratch, D, sm, m, n, rec)
            n += 1
            hm = max(h_next, 1e-6)
            if kind < 2 and sm < Lm - 1e-9 and _near_pole(S, f, PSS1[0]):
                st = POLE
            elif kind == 2:
                yt = yv.copy()
                g = _transfer(S, f, es, te, yt, scratch, D, C, cs)
                if g == -1:
                    st = FREE
                elif g == -3:  # on a degenerated edge: the caller hops over its pole
                    st = POLE
                elif g == -2:
                    st = HANDOFF
                    es_out[m], t_out[m] = es, te
                else:
                    f = g
                    fc = _face(S, f)
                    rect = S.f_rect[f] != 0
                    ub = S.f_bounds[f]
                    flip = S.f_flip[f]
                    yv[:] = yt
                    _land(fc, flip, f, yv, hv, k0, PSS, PSS1, box, scratch, D, sm, m, n, rec)
                    n += 1
        if st == RUNNING and sm >= Lm - 1e-9:
            st = DONE
    face[m] = f
    y[m] = yv
    kst[m] = k0
    pst[m] = PSS
    nst[m] = steps
    s[m], h[m] = sm, hm
    hint[m] = hv
    status[m] = st
    count[m] = n


@njit(cache=True, error_model="numpy", nogil=True)
def trace_kernel(S, tol, max_step, fresh, fans, rec, start, stop):
    """Trace geodesics start..stop-1 of a batch (``fans``: the state arrays, :data:`FAN_STATE`,
    updated in place; ``rec``: the record buffers, :data:`RECORDS`). Releases the GIL:
    :func:`trace` runs slices of the batch on several threads."""
    for m in range(start, stop):
        _trace_one(S, tol, max_step, fresh, m, fans, rec)


# =============================================================================== driver


SLICE = 256  # geodesics per call of the kernel at most (a stop waits for one call per thread)


def trace(shell, faces, uv, d3, lengths, tol: float, max_step: float, cap: int = 512, threads: int | None = None):
    """Trace geodesics from fast faces with the compiled kernel, on ``threads`` threads
    (default: the cores this process may use, at most 8; at least 16 geodesics per thread).

    Returns ``(pieces, status, state)``: per geodesic the list of recorded blocks
    ``(faces, uv, P, T, N, s)`` and the final status; ``state = (face, y, s, edge_side,
    edge_t)`` holds, per geodesic, where it stopped: the face (G,), the ODE state y (G, 4) =
    (u, v, u', v'), the arc length s (G,) mm, and for ``HANDOFF`` the packed edge side and the
    edge parameter the caller crosses at (the point and tangent are the last block's).
    """
    S = shell_arrays(shell)
    G = len(faces)
    if threads is None:
        threads = THREADS
    if threads is None:
        threads = max(1, min(8, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1,
                             G // 16))
    face = np.asarray(faces, dtype=np.int64).copy()
    y = np.zeros((G, 4))
    y[:, :2] = uv
    s = np.zeros(G)
    h = np.minimum(np.full(G, min(1.0, max_step)), np.maximum(np.asarray(lengths, dtype=float), 1e-12))
    hint = np.zeros((G, 2), dtype=np.int64)
    L = np.ascontiguousarray(lengths, dtype=float)
    d3 = np.ascontiguousarray(d3, dtype=float)
    status = np.zeros(G, dtype=np.int64)
    es = np.full(G, -1, dtype=np.int64)
    te = np.zeros(G)
    kst, pst = np.zeros((G, 4)), np.zeros((G, 3, 3))
    nst = np.zeros(G, dtype=np.int64)
    pieces = [[] for _ in range(G)]
    todo = np.arange(G)
    fresh = True
    while todo.size:
        n = todo.size
        count = np.zeros(n, dtype=np.int64)
        rf = np.zeros((n, cap), dtype=np.int64)
        ruv, rs = np.zeros((n, cap, 2)), np.zeros((n, cap))
        rP, rT, rN = np.zeros((n, cap, 3)), np.zeros((n, cap, 3)), np.zeros((n, cap, 3))
        state = (face, y, s, h, hint, L, d3, status, es, te, kst, pst, nst)
        sub = [a[todo].copy() for a in state]
        args = (S, float(tol), float(max_step), fresh, tuple(sub), (count, rf, ruv, rP, rT, rN, rs))
        nt = min(threads, n)
        # contiguous blocks (no shared cache lines), several per thread to balance the load, of at
        # most SLICE geodesics: between two blocks Python runs again, so a signal (the CLI's clean
        # stop) is answered within a block's time, and blocks not yet started are dropped
        cuts = np.unique(np.linspace(0, n, max(4 * nt, -(-n // SLICE)) + 1).astype(int))
        if nt <= 1:
            for a, b in zip(cuts[:-1], cuts[1:]):
                trace_kernel(*args, a, b)
        else:
            pool = ThreadPoolExecutor(nt)
            try:
                list(pool.map(lambda ab: trace_kernel(*args, ab[0], ab[1]), zip(cuts[:-1], cuts[1:])))
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
        for a, b in zip(state, sub):
            a[todo] = b
        for j, i in enumerate(todo):
            c = count[j]
            if c:
                pieces[i].append((rf[j, :c], ruv[j, :c], rP[j, :c], rT[j, :c], rN[j, :c], rs[j, :c]))
        todo = todo[status[todo] == OVERFLOW]
        fresh = False
    return pieces, status, (face, y, s, es, te)



def _compile_and_unlock() -> None:
    """The background compiler's body (:func:`compile_in_background`). It runs this module
    imported by name, not as ``__main__``: numba keys its cache on the classes of the
    arguments, and ``__main__.ShellArrays`` would be another class than the one every run uses."""
    try:
        compile_now()
    finally:
        try:
            os.remove(_lock_path())
        except OSError:
            pass
