"""``python -m wrinkle_cq ARGS`` as a fork of a warm process, for the tests.

A fresh interpreter spends about 1.5 s of CPU importing OCCT, numpy, scipy and numba before a
command starts, and the suite runs the command line a few hundred times. :func:`run` asks a
server (one per test process, started on first use; this file run as a script) that has
imported the modules the command line imports, and nothing else (no CadQuery, no compiled
kernel loaded: the command loads them as in a fresh process), to fork. The child is a process
of its own: its own signal handlers and exit code, standard input on /dev/null, standard output
and error into two files, the working folder asked; it runs ``wrinkle_cq.apps.cli.run()`` with
``sys.argv`` as ``python -m wrinkle_cq`` sets it and ends as the interpreter would (:func:`_child`
says what it skips). It answers like :func:`subprocess.run` with ``capture_output=True``.

What needs a fresh interpreter stays with :mod:`subprocess` in the tests: the console script's
early signal handlers, signals sent to a running command, environment variables read at start-up
(``PYTHONIOENCODING``, ``NUMBA_CACHE_DIR``), resource limits, which modules a command imports.
"""

from __future__ import annotations

import atexit
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAIN = str(ROOT / "wrinkle_cq" / "__main__.py")  # sys.argv[0] under ``python -m wrinkle_cq``
# what the commands import (each loads its own part lazily): the same list as the batch's fork server
PRELOAD = [
    "wrinkle_cq.apps.cli",
    "wrinkle_cq.apps.batch",
    "wrinkle_cq.apps.preview",
    "wrinkle_cq.wrinkle.operators",
    "wrinkle_cq.geodesics.compiled",
    "wrinkle_cq.pattern.flatten",
    "wrinkle_cq.io.metadata",
    "wrinkle_cq.wrinkle.offset",
]
_ENV = dict(os.environ)  # the environment when the tests were collected (conftest's settings included)
_server: dict = {}
_lock = threading.Lock()


def run(*args, cwd=None, text: bool = False, timeout: float | None = None, check: bool = False):
    """``subprocess.run([sys.executable, "-m", "wrinkle_cq", *args], capture_output=True, ...)``
    in a fork of the warm server; ``args`` are str, bytes (a file name as the OS gives it) or paths."""
    argv = [os.fsencode(a if isinstance(a, (str, bytes)) else str(a)) for a in args]
    with _lock, tempfile.TemporaryDirectory() as tmp:
        out, err = Path(tmp) / "out", Path(tmp) / "err"
        proc = _server_process()
        req = {
            "argv": [a.hex() for a in argv],
            "cwd": os.fsencode(os.path.abspath(cwd or os.getcwd())).hex(),
            "out": str(out),
            "err": str(err),
        }
        proc.stdin.write((json.dumps(req) + "\n").encode())
        proc.stdin.flush()
        pid = int(_read_line(proc, 60))
        try:
            code = int(_read_line(proc, timeout))
        except subprocess.TimeoutExpired:
            os.kill(pid, signal.SIGKILL)
            _read_line(proc, 60)
            raise subprocess.TimeoutExpired(["wrinkle_cq", *args], timeout) from None
        stdout, stderr = out.read_bytes(), err.read_bytes()
    if text:
        stdout, stderr = stdout.decode(), stderr.decode()
    r = subprocess.CompletedProcess([sys.executable, "-m", "wrinkle_cq", *args], code, stdout, stderr)
    if check:
        r.check_returncode()
    return r


def _server_process() -> subprocess.Popen:
    proc = _server.get("proc")
    if proc is None or proc.poll() is not None:
        proc = subprocess.Popen(
            [sys.executable, __file__], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=_ENV, cwd=ROOT
        )
        _server.update(proc=proc, pending=b"")
        atexit.register(stop)
        _read_line(proc, 300)  # "ready"
    return proc


def _read_line(proc: subprocess.Popen, timeout: float | None) -> str:
    fd = proc.stdout.fileno()  # (read raw: a buffered reader could hold the next line where select cannot see it)
    while b"\n" not in _server["pending"]:
        if not select.select([fd], [], [], timeout)[0]:
            raise subprocess.TimeoutExpired("wrinkle_cq fork server", timeout)
        chunk = os.read(fd, 4096)
        if not chunk:
            raise RuntimeError(f"the fork server ended (exit {proc.wait()})")
        _server["pending"] += chunk
    line, _server["pending"] = _server["pending"].split(b"\n", 1)
    return line.decode()


def stop() -> None:
    """End the server (at the end of the test session): it exits when its input closes."""
    proc = _server.pop("proc", None)
    if proc is not None and proc.poll() is None:
        proc.stdin.close()
        proc.wait(30)


# ------------------------------------------------------------------ the server (this file as a script)


def _serve() -> None:
    import importlib

    requests, answers = os.dup(0), os.dup(1)  # (0 and 1 become the children's)
    null = os.open(os.devnull, os.O_RDWR)
    os.dup2(null, 0)
    os.dup2(null, 1)
    os.close(null)
    for name in PRELOAD:
        importlib.import_module(name)
    assert "cadquery" not in sys.modules  # (the command line loads none: neither does its fork)
    os.write(answers, b"ready\n")
    pending = b""
    while True:
        while b"\n" not in pending:
            chunk = os.read(requests, 65536)
            if not chunk:
                return
            pending += chunk
        line, pending = pending.split(b"\n", 1)
        req = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            os.close(requests)
            os.close(answers)
            _child(req)  # (never returns)
        os.write(answers, f"{pid}\n".encode())
        _, status = os.waitpid(pid, 0)
        os.write(answers, f"{os.waitstatus_to_exitcode(status)}\n".encode())


def _child(req: dict) -> None:
    """Run the command in this forked child and end it as the interpreter ends ``python -m
    wrinkle_cq``, less the teardown of its modules (0.6 s of CPU with OCCT and numba loaded, and
    nothing a command can see): non-daemon threads joined, ``atexit`` functions run, standard
    streams flushed (120 when that fails), then the exit code."""
    import atexit
    import threading
    import traceback

    os.chdir(bytes.fromhex(req["cwd"]))
    for fd, path, flags in (
        (0, os.devnull, os.O_RDONLY),
        (1, req["out"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC),
        (2, req["err"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC),
    ):
        f = os.open(path, flags, 0o600)
        os.dup2(f, fd)
        os.close(f)
    sys.argv = [MAIN, *(os.fsdecode(bytes.fromhex(a)) for a in req["argv"])]
    sys.path[0] = os.getcwd()  # (``-m`` puts the working folder first)
    from wrinkle_cq.apps.cli import run as cli_run

    try:
        code = cli_run()
    except SystemExit as exc:
        code = exc.code
    except BaseException:  # noqa: BLE001 - what the interpreter prints for an uncaught exception
        traceback.print_exc()
        code = 1
    if code is None:
        code = 0
    elif not isinstance(code, int):
        print(code, file=sys.stderr)
        code = 1
    threading._shutdown()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            code = 120
    os._exit(code & 0xFF)


if __name__ == "__main__":
    _serve()
