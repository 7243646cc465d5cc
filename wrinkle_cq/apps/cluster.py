"""The jobs of a job file on an existing Dask cluster (``dask.distributed``, the ``[dask]`` extra):
``wrinkle-cq batch --dask ADDRESS``."""

from __future__ import annotations

import time

from ..errors import ParameterError
from .batch import Progress, single_threaded
from .execute import is_up_to_date, run_job
from .jobs import Job, JobResult


def _run_job_one_thread(job: dict) -> JobResult:
    """:func:`~wrinkle_cq.apps.execute.run_job` with the geodesic tracer on one thread (a Dask
    worker: the cluster already spreads the jobs over the cores)."""
    single_threaded()
    return run_job(job)


DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")


def check_dask_address(address: str, probe: float = 3.0) -> str:
    """A Dask scheduler's address (``[scheme://]host:port``, scheme tcp by default) checked before
    any work: a known scheme, a host, a port in 1..65535; for plain tcp, a scheduler must answer
    there within ``probe`` s (it speaks first: a length-prefixed handshake), so that a closed
    port, an HTTP server or anything else is one line naming the address. Returns the address
    with its scheme."""
    import socket
    import struct
    from urllib.parse import urlsplit

    text = str(address).strip()
    full = text if "://" in text else f"tcp://{text}"
    try:
        u = urlsplit(full)
        host, port = u.hostname, u.port
    except ValueError as exc:
        raise ParameterError(f"--dask {text!r}: not an address [scheme://]host:port ({exc})") from None
    if u.scheme not in DASK_SCHEMES:
        raise ParameterError(f"--dask {text!r}: the scheme must be one of {', '.join(DASK_SCHEMES)}, got {u.scheme!r}")
    if not host or port is None or port == 0 or u.path not in ("", "/") or u.query or u.fragment:
        raise ParameterError(f"--dask {text!r}: not an address [scheme://]host:port (e.g. tcp://127.0.0.1:8786)")
    if u.scheme != "tcp":
        return full
    try:
        with socket.create_connection((host, port), timeout=probe) as sock:
            sock.settimeout(probe)
            head = b""
            while len(head) < 16:
                chunk = sock.recv(16 - len(head))
                if not chunk:
                    break
                head += chunk
    except TimeoutError:
        raise ParameterError(
            f"--dask {full}: something listens there but no Dask scheduler answered within "
            f"{probe:g} s (a Dask scheduler greets first)"
        ) from None
    except OSError as exc:
        raise ParameterError(f"--dask {full}: cannot connect ({exc.strerror or exc})") from None
    if len(head) < 16 or not 0 < struct.unpack("<Q", head[:8])[0] < 1 << 24:
        raise ParameterError(
            f"--dask {full}: what answers there is not a Dask scheduler (it does not speak Dask's protocol)"
        )
    return full


def run_dask(
    jobs: list[Job], address: str, *, timeout: float | None = None, skip_existing: bool = False, progress: bool = True
) -> list[JobResult]:
    """The same jobs on an existing Dask cluster (``dask.distributed``, the ``[dask]`` extra).
    The workers read and write the files, so the paths must be valid on every worker."""
    address = check_dask_address(address)
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError("--dask needs dask.distributed: pip install 'wrinkle_cq[dask]'") from None
    results: dict[int, JobResult] = {}
    try:
        client = Client(address, timeout=30)
    except (OSError, TimeoutError, ValueError, MemoryError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ParameterError(f"--dask {address}: cannot connect to a Dask scheduler there ({msg})") from None
    bar = Progress(len(jobs), progress)
    with client:
        threads = client.nthreads()
        if any(n != 1 for n in threads.values()):
            raise ParameterError(
                "each Dask worker must run one thread (OCCT's STEP reading and writing is not "
                "thread-safe): start the workers with --nthreads 1"
            )
        futs = {}
        for n, jb in enumerate(jobs):
            if skip_existing and is_up_to_date(jb):
                results[n] = JobResult(jb.name, "skipped", str(jb.output))
                bar.update(results[n])
            else:
                futs[client.submit(_run_job_one_thread, jb.to_dict(), pure=False, key=f"wq-{n}-{time.time_ns()}")] = n
        t0 = time.perf_counter()
        try:
            # the timeout bounds the whole submission here (timeout x jobs): Dask cannot kill a running task
            for fut in as_completed(futs, timeout=timeout * max(1, len(futs)) if timeout else None):
                n = futs[fut]
                try:
                    r = fut.result()
                except Exception as exc:  # noqa: BLE001 - a dead worker is a failed job
                    r = JobResult(
                        jobs[n].name, "crashed", str(jobs[n].output), f"the Dask worker failed: {type(exc).__name__}"
                    )
                results[n] = r
                bar.update(r)
        except TimeoutError:
            for fut, n in futs.items():
                if n not in results:
                    fut.cancel()
                    results[n] = JobResult(
                        jobs[n].name,
                        "timeout",
                        str(jobs[n].output),
                        f"not finished after {time.perf_counter() - t0:.0f} s",
                    )
    bar.close()
    return [results[n] for n in range(len(jobs))]
