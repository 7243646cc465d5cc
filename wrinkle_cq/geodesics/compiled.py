"""Compiled tracing of geodesics across the B-spline and plane faces of a shell: the driver.

The fast path of ``method="rk"`` (:class:`wrinkle_cq.geodesics.tracer.Tracer`): the same
algorithm as the lockstep numpy tracer (:mod:`wrinkle_cq.geodesics.lockstep`), step for step,
compiled with numba and run over the geodesics of a fan on all cores. Three modules by concern:

* :mod:`wrinkle_cq.geodesics.compiled_kernel`: the DOP853 kernel, one geodesic per loop iteration
  (step, cut-back to a knot line or the trim, crossing a seam, the records);
* :mod:`wrinkle_cq.geodesics.compiled_trim`: a face's surface and pcurves, the exact trim test,
  the edge a step leaves through and the crossing into the neighbour (paper Fig. 7, whose
  per-point OCP form :func:`wrinkle_cq.geodesics.seams.cross_edge` is the reference);
* this module: the batches, threads and record buffers around the kernel (:func:`trace`), and
  its compilation (in the background on a cold numba cache, :func:`compile_in_background`).

Everything the kernel needs is packed once per shell into flat numpy arrays
(:func:`wrinkle_cq.geodesics.pack.shell_arrays`): the faces' B-spline surfaces (a periodic
direction unrolled exactly over the face's uv box, a plane as the exact degree-1 B-spline of its
affine parametrisation), their boundary chords, and each face's edge pcurves as 2D B-splines (a
``Geom2d_Line`` as the exact degree-1 B-spline over its range). A face that cannot be packed
exactly (analytic surfaces other than planes, conic or offset pcurves) is not "fast": a geodesic
that reaches it or a non-manifold edge is handed back to the numpy tracer at the exact crossing
point (status ``HANDOFF``), which goes on from there; one that comes within the pole radius of a
pole, or lands on a degenerated edge, stops with status ``POLE``: the caller hops over the pole
(:mod:`wrinkle_cq.geodesics.poles`) and starts the kernel again on the far side (statuses:
:mod:`wrinkle_cq.geodesics.compiled_state`).

No OCP call is made inside the compiled loop; OCP is used only to read the data.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..geometry.shell import Shell
from .compiled_kernel import trace_kernel
from .compiled_state import OVERFLOW, Block, FanState, Records
from .defaults import FIRST_STEP, MAX_STEP, TOL
from .pack import shell_arrays

THREADS: int | None = None  # threads per fan (None: the cores this process may use): configure()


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
            "2 cores); until it is ready geodesics are traced by the numpy tracer (the same steps, slower)"
        )
    try:
        proc = subprocess.Popen(
            [sys.executable, "-c", "import wrinkle_cq.geodesics.compiled as g; g._compile_and_unlock()"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
            env={**os.environ, "WRINKLE_CQ_COMPILE": "wait"},
        )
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
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.GeomAPI import GeomAPI_PointsToBSplineSurface
    from OCP.gp import gp_Pnt
    from OCP.TColgp import TColgp_Array2OfPnt

    arr = TColgp_Array2OfPnt(1, 5, 1, 5)
    for i in range(5):
        for j in range(5):
            arr.SetValue(i + 1, j + 1, gp_Pnt(10.0 * i, 10.0 * j, 0.2 * i * j))
    shell = Shell(BRepBuilderAPI_MakeFace(GeomAPI_PointsToBSplineSurface(arr).Surface(), 1e-7).Face())
    fs = shell.surface(0)
    d = fs.sample([0.5], [0.5]).su
    trace(shell, np.array([0]), np.array([[0.5, 0.5]]), d / np.linalg.norm(d), np.array([5.0]), TOL, MAX_STEP)


# =============================================================================== driver


SLICE = 256  # geodesics per call of the kernel at most (a stop waits for one call per thread)


def trace(shell, faces, uv, d3, lengths, tol: float, max_step: float, cap: int = 512, threads: int | None = None):
    """Trace geodesics from fast faces with the compiled kernel, on ``threads`` threads
    (default: the cores this process may use, at most 8; at least 16 geodesics per thread).

    Returns ``(pieces, status, state)``: per geodesic the list of recorded blocks
    (:class:`~wrinkle_cq.geodesics.compiled_state.Block`) and the final status; ``state = (face, y, s, edge_side,
    edge_t)`` holds, per geodesic, where it stopped: the face (G,), the ODE state y (G, 4) =
    (u, v, u', v'), the arc length s (G,) mm, and for ``HANDOFF`` the packed edge side and the
    edge parameter the caller crosses at (the point and tangent are the last block's).
    """
    S = shell_arrays(shell)
    G = len(faces)
    if threads is None:
        threads = THREADS
    if threads is None:
        threads = max(
            1,
            min(8, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1, G // 16),
        )
    face = np.asarray(faces, dtype=np.int64).copy()
    y = np.zeros((G, 4))
    y[:, :2] = uv
    s = np.zeros(G)
    h = np.minimum(np.full(G, min(FIRST_STEP, max_step)), np.maximum(np.asarray(lengths, dtype=float), 1e-12))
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
        state = FanState(face, y, s, h, hint, L, d3, status, es, te, kst, pst, nst)
        sub = [a[todo].copy() for a in state]
        args = (S, float(tol), float(max_step), fresh, FanState(*sub), Records(count, rf, ruv, rP, rT, rN, rs))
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
                list(pool.map(lambda ab: trace_kernel(*args, ab[0], ab[1]), zip(cuts[:-1], cuts[1:])))  # noqa: B023
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
        for a, b in zip(state, sub):
            a[todo] = b
        for j, i in enumerate(todo):
            c = count[j]
            if c:
                pieces[i].append(Block(rf[j, :c], ruv[j, :c], rP[j, :c], rT[j, :c], rN[j, :c], rs[j, :c]))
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
