"""Batch runs: many jobs (:mod:`wrinkle_cq.apps.jobs`) in isolated worker processes.

Running (:func:`run_batch`): jobs go to ``workers`` persistent worker processes (forked from
this process when it is safe to, else from a fork server that has wrinkle_cq imported, then
warmed once); a crash or a hang inside OCCT takes down one worker, which is replaced, and its
job is reported failed; ``timeout`` seconds per job kill a hung one. Each worker runs
:func:`wrinkle_cq.apps.execute.run_job`: outputs are written to temporary files and renamed when
complete (output folders created as needed); a killed job's temporary files are removed. STEP
outputs keep the input's shape name, the names and colours of the faces outside the wrinkle
region and its length unit (:mod:`wrinkle_cq.io.metadata`). The same jobs on a Dask cluster:
:mod:`wrinkle_cq.apps.cluster`.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path

from ..errors import ParameterError, WrinkleError
from .execute import is_up_to_date, run_job
from .jobs import Job, JobResult


def _native_threads() -> set[str] | None:
    """The ids of this process's threads (Linux ``/proc``), None where unknown."""
    try:
        return set(os.listdir("/proc/self/task"))
    except OSError:
        return None


def _base_threads() -> set[str]:
    """The threads any warm wrinkle_cq process has, all safe to fork: the main thread, numpy's
    BLAS pool (numpy is imported above) and the thread numba's first compiled call starts
    (a kernel loaded from numba's cache here)."""
    from ..geometry.nurbs_kernels import binom

    binom(3, 1)
    return _native_threads() or set()


_IMPORT_THREADS = _base_threads()


class WorkerStartError(WrinkleError):
    """Worker processes cannot be started on this machine."""


WORKER_THREADS = 1  # tracer threads per worker: the pool already spreads the jobs over the cores
STARTUP_LIMIT = 300.0  # s a worker may take to start


def _remove_partials(job: Job) -> None:
    """Temporary files a killed job left (its worker is gone: :func:`wrinkle_cq.io.paths.sweep`
    removes those of dead processes) in the folders of its output, sidecar and report."""
    from ..io.paths import sweep

    folders = {os.path.dirname(os.path.realpath(t)) for t in [job.output] + ([job.report] if job.report else [])}
    for folder in folders:
        sweep(folder)


def single_threaded(threads: int = WORKER_THREADS) -> None:
    """This process traces on ``threads`` threads and numba's parallel surface kernel runs on
    one (the pool's processes, or a cluster's, are the parallelism: threads of each would fight
    for the same cores)."""
    from ..geodesics.compiled import configure

    configure(threads=threads)
    try:
        import numba

        numba.set_num_threads(1)
    except (ImportError, ValueError, RuntimeError):
        pass


def _die_with_parent() -> None:
    """End this worker when its parent dies (SIGKILL, a crash), also in the middle of a job: the
    kernel's parent-death signal (Linux), else a thread that watches the parent's process id. A
    fork server's child: the fork server exits when the batch does, and the signal follows.
    What the job was writing is a temporary file the next write in that folder removes
    (:func:`wrinkle_cq.io.paths.sweep`)."""
    parent = os.getppid()
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        armed = False
    if os.getppid() != parent:  # (the parent died before the signal was armed)
        os._exit(1)
    if armed:
        return
    import threading

    def watch():
        while os.getppid() == parent:
            time.sleep(0.2)
        from ..io.paths import remove_live

        remove_live()
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _worker_loop(conn, threads: int) -> None:
    # the parent decides (it kills a worker when it must, and stops cleanly on SIGINT, SIGTERM
    # and SIGHUP, which a terminal sends to the whole process group); a worker dies with it
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_IGN)
    _die_with_parent()
    _warm_up()  # a no-op cost when forked from a warm parent
    single_threaded(threads)
    conn.send({"ready": True})
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        conn.send(run_job(msg).__dict__)


class _Worker:
    """A worker process; ``startup`` is the time from its start to ready (imports and the
    compiled kernels loaded: a fork of the pre-loaded fork server, or a fresh process)."""

    def __init__(self, ctx, threads: int = WORKER_THREADS):
        self.conn, child = ctx.Pipe()
        self.t_start = time.perf_counter()
        self.proc = ctx.Process(target=_worker_loop, args=(child, threads), daemon=True)
        self.proc.start()
        child.close()
        self.ready = False
        self.startup = None
        self.job: Job | None = None
        self.started = 0.0

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)
        self.conn.close()


def _warm_up() -> None:
    """Load the compiled numba kernels (from numba's cache, or compiled here and now: a batch
    compiles once, before its workers fork) so a worker's first job does not pay for them."""
    from ..geodesics.compiled import compile_now, configure

    configure(wait=True)
    compile_now()


def _context():
    """How workers start: a fork of this process once it is warm when it has no threads beyond
    those it had on import (numpy's BLAS pool, which re-initialises itself in a forked child):
    the CLI's case, workers ready in milliseconds. With other threads alive (OCCT's mesher pool,
    numba's parallel pool: a fork could copy a lock one of them holds, or a pool whose threads
    the child does not have and waits for) a fork server, a clean process with wrinkle_cq
    imported, forks them. Threads are told by id, not counted: OCCT's pool thread may stand where
    a thread of the import has ended (forked workers then waited forever inside BRepMesh)."""
    import multiprocessing as mp

    methods = mp.get_all_start_methods()
    _warm_up()
    threads = _native_threads()
    if "fork" in methods and threads is not None and threads <= _IMPORT_THREADS:
        return mp.get_context("fork")
    if "forkserver" in methods:
        ctx = mp.get_context("forkserver")
        # (the heavy modules loaded once in the fork server: each worker forks warm)
        ctx.set_forkserver_preload(
            [
                "wrinkle_cq.apps.batch",
                "wrinkle_cq.wrinkle.operators",
                "wrinkle_cq.geodesics.compiled",
                "wrinkle_cq.pattern.flatten",
                "wrinkle_cq.io.formats",
                "wrinkle_cq.wrinkle.offset",
            ]
        )
        return ctx
    return mp.get_context("spawn")


class _Pool:
    """The worker processes of one batch and the jobs they hold (:func:`run_batch`)."""

    def __init__(self, ctx, size: int, timeout: float | None):
        self.ctx, self.timeout = ctx, timeout
        self.workers = [_Worker(ctx) for _ in range(size)]
        self.restarts = 0

    def busy(self) -> bool:
        return any(w.job for w in self.workers)

    def hand_out(self, queue: list, on_start=None) -> None:
        for w in self.workers:
            if w.ready and w.job is None and queue:
                w.job, w.started = queue.pop(0), time.perf_counter()
                w.conn.send(w.job.to_dict())
                if on_start:
                    on_start(w.job, w.proc.pid)

    def poll(self):
        """Wait up to 0.2 s; yields ``(job, result)`` for every job that ended (done, failed,
        crashed, timed out); starting workers become ready or are replaced."""
        from multiprocessing.connection import wait

        busy = [w for w in self.workers if w.job is not None or not w.ready]
        ready = wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=0.2)
        now = time.perf_counter()
        for i, w in enumerate(self.workers):
            if not w.ready:
                self._starting(i, w, ready, now)
                continue
            if w.job is None:
                continue
            status = self._ended(w, ready, now)
            if status is None:
                continue
            job = w.job
            if status.status in ("crashed", "timeout"):
                status.timings["total"] = now - w.started
                w.kill()
                _remove_partials(job)
                self.workers[i] = _Worker(self.ctx)  # a fresh worker for the rest of the queue
            else:
                w.job = None
            yield job, status

    def _starting(self, i: int, w: _Worker, ready, now: float) -> None:
        died = False
        if w.conn in ready:
            try:
                w.conn.recv()
                w.ready, w.startup = True, now - w.t_start
            except (EOFError, OSError):
                died = True
        elif not w.proc.is_alive():
            died = True
        elif now - w.t_start > STARTUP_LIMIT:
            raise WorkerStartError(f"a worker process did not start within {STARTUP_LIMIT:g} s")
        if died:  # killed while starting (no job lost): a new one, a few times at most
            self.restarts += 1
            if self.restarts > 2 * len(self.workers) + 2:
                raise WorkerStartError(f"worker processes keep dying while they start (exit code {w.proc.exitcode})")
            w.kill()
            self.workers[i] = _Worker(self.ctx)

    def _ended(self, w: _Worker, ready, now: float) -> JobResult | None:
        if w.conn in ready:
            try:
                res = JobResult(**w.conn.recv())
                res.timings["worker_startup"] = w.startup
                return res
            except (EOFError, OSError):
                return JobResult(
                    w.job.name, "crashed", str(w.job.output), f"the worker process died (exit code {w.proc.exitcode})"
                )
        if w.proc.sentinel in ready or not w.proc.is_alive():
            w.proc.join(1)
            return JobResult(
                w.job.name,
                "crashed",
                str(w.job.output),
                f"the worker process died (exit code {w.proc.exitcode}, e.g. a crash in OCCT)",
            )
        if self.timeout is not None and now - w.started > self.timeout:
            return JobResult(w.job.name, "timeout", str(w.job.output), f"killed after the {self.timeout:g} s timeout")
        return None

    def interrupted(self, queue: list) -> list:
        """Ctrl-C: the running jobs killed (their partial files removed); ``(job, result)`` for
        them and for those not started."""
        out = []
        for w in self.workers:
            if w.job is not None:
                out.append(
                    (w.job, JobResult(w.job.name, "interrupted", str(w.job.output), "the batch was interrupted"))
                )
                w.kill()
                _remove_partials(w.job)
        return out + [
            (jb, JobResult(jb.name, "interrupted", str(jb.output), "not started: the batch was interrupted"))
            for jb in queue
        ]

    def close(self) -> None:
        for w in self.workers:
            if w.proc.is_alive():
                try:
                    w.conn.send(None)
                except OSError:
                    pass
                w.proc.join(2)
                if w.proc.is_alive():
                    w.proc.kill()


def run_batch(
    jobs: list[Job],
    *,
    workers: int | None = None,
    timeout: float | None = None,
    skip_existing: bool = False,
    progress: bool = True,
    on_result: Callable[[JobResult], object] | None = None,
    on_start: Callable[[Job, int], object] | None = None,
) -> list[JobResult]:
    """Run the jobs on ``workers`` processes (default: the machine's cores); see the module
    docstring. ``on_result(result)`` is called as each job ends, ``on_start(job, pid)`` as it is
    handed to the worker process ``pid``. Returns one :class:`JobResult` per job, in job order."""
    workers = max(1, int(workers or os.cpu_count() or 1))
    if timeout is not None and not (timeout > 0):
        raise ParameterError(f"timeout must be > 0 s, got {timeout}")
    results: dict[int, JobResult] = {}
    queue = []
    pos = {id(jb): n for n, jb in enumerate(jobs)}  # results by position (hand-made Jobs may share .index)
    for jb in jobs:
        if skip_existing and is_up_to_date(jb):
            results[pos[id(jb)]] = JobResult(jb.name, "skipped", str(jb.output), None, {}, None)
        else:
            queue.append(jb)
    bar = Progress(len(jobs), progress)
    for r in results.values():
        bar.update(r)
    if not queue:
        bar.close()
        return [results[n] for n in range(len(jobs))]
    interrupted = False
    pool = None
    # SIGTERM, SIGINT and SIGHUP: the first stops the batch (workers killed, partial files removed, what
    # finished reported); later ones are ignored until the caller has written its report
    from .interrupts import Stop, install, restore

    install()
    try:
        ctx = _context()
        pool = _Pool(ctx, min(workers, len(queue)), timeout)
        while queue or pool.busy():
            pool.hand_out(queue, on_start)
            for job, status in pool.poll():
                results[pos[id(job)]] = status
                bar.update(status)
                if on_result:
                    on_result(status)
    except (KeyboardInterrupt, Stop):
        interrupted = True
        for job, status in (
            pool.interrupted(queue)
            if pool is not None
            else [
                (jb, JobResult(jb.name, "interrupted", str(jb.output), "not started: the batch was interrupted"))
                for jb in queue
            ]
        ):
            results[pos[id(job)]] = status
    finally:
        if pool is not None:
            pool.close()
        bar.close()
        restore()
    out = [results[n] for n in range(len(jobs))]
    if interrupted:
        raise BatchInterrupted(out)
    return out


class BatchInterrupted(Exception):
    """Ctrl-C / SIGTERM / SIGHUP during a batch: ``results`` has what finished and what did not."""

    def __init__(self, results):
        super().__init__("the batch was interrupted")
        self.results = results


class Progress:
    """tqdm progress bar with done / failed / left (quiet when ``enabled`` is False)."""

    def __init__(self, total, enabled):
        self.done = self.failed = 0
        self.total = total
        self.bar = None
        if enabled:
            import tqdm as _tqdm
            from tqdm import tqdm

            _tqdm.tqdm.monitor_interval = 0  # no monitor thread (the pool may fork this process)
            self.bar = tqdm(total=total, unit="job", dynamic_ncols=True, leave=True)

    def update(self, r: JobResult):
        if r.status in ("done", "skipped"):
            self.done += 1
        else:
            self.failed += 1
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(done=self.done, failed=self.failed, left=self.total - self.done - self.failed)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def summary_table(results: list[JobResult]) -> str:
    """A plain-text table: one line per job (status, time, output or error)."""
    w = max([len(r.name) for r in results] + [4])
    lines = [f"{'job':<{w}}  {'status':<11} {'time s':>7}  output / error", "-" * (w + 40)]
    for r in results:
        t = r.timings.get("total")
        lines.append(
            f"{r.name:<{w}}  {r.status:<11} {'' if t is None else f'{t:7.2f}':>7}  {r.error if r.error else r.output}"
        )
    n = {
        s: sum(1 for r in results if r.status == s)
        for s in ("done", "skipped", "failed", "timeout", "crashed", "interrupted")
    }
    lines.append(", ".join(f"{k} {v}" for k, v in n.items() if v) or "no jobs")
    return "\n".join(lines)


def write_report(path, results: list[JobResult], jobs: list[Job]) -> Path:
    """``batch-report.json``: one entry per job (status, error, timings, output, fingerprint)."""
    from ..io.paths import write_text

    data = [{**r.__dict__, "input": str(j.input), "operator": j.operator} for r, j in zip(results, jobs)]
    return write_text(path, json.dumps(data, indent=1, default=float), what="batch report")
