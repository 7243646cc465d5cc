"""A stop within a second also while the main thread is inside one long native call.

Python runs a signal handler only when the main thread is back in the interpreter: inside one
OCCT call (a splitter on thousands of edges can take minutes) or one compiled kernel, a
SIGTERM waits. :func:`start` adds a native thread (a numba ``cfunc`` started with
``pthread_create``: it needs no GIL) that Python's own C signal handler wakes through
:func:`signal.set_wakeup_fd`. When the Python handler has not acknowledged the signal
(:func:`acknowledge`, called by :mod:`wrinkle_cq.apps.interrupts`) within :data:`GRACE` s, the
thread removes the temporary files being written (:func:`wrinkle_cq.io.paths.write_atomic`
tells it their names), writes one line on stderr and ends the process with 128 + the signal's
number, as a shell reports it.

Linux/POSIX only (``pthread_create``); elsewhere :func:`start` does nothing.
"""

from __future__ import annotations

import ctypes
import os
import signal
import threading

import numpy as np

GRACE = 1.0  # s: the Python handler's time to answer before the native thread ends the process
SLOTS, SLOT_BYTES = 8, 4096  # temporary files named to the native thread at most, and their path's room
MESSAGE = b"wrinkle-cq: interrupted\n"

# state shared with the native thread (int64): the pipe's read end, ack (the Python handler ran),
# grace (us), the message's address and length, the slots' address, their count and size, the
# address of the 64 bytes the thread reads the pipe into (right after these 9)
_FD, _ACK, _GRACE, _MSG, _MSG_LEN, _SLOTS, _N_SLOTS, _SLOT_BYTES, _BUF = range(9)
_state: dict = {"started": False, "shared": None, "keep": None}


def start() -> bool:
    """Start the native thread once per process (main thread only; it stays for the process's
    life). Returns whether it runs."""
    if _state["started"]:
        return True
    if threading.current_thread() is not threading.main_thread() or os.name != "posix":
        return False
    try:
        libc = ctypes.CDLL(None)
        create = libc.pthread_create
    except (OSError, AttributeError):
        return False
    create.argtypes = [ctypes.POINTER(ctypes.c_ulong), ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    create.restype = ctypes.c_int
    try:
        from ._watch_thread import watch  # (compiled once, then from numba's cache)
    except Exception:  # noqa: BLE001 - no numba, or it cannot compile here: the Python handler alone
        return False
    r, w = os.pipe()
    os.set_blocking(w, False)
    try:
        signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    except ValueError:
        os.close(r)
        os.close(w)
        return False
    msg = ctypes.create_string_buffer(MESSAGE)
    slots = np.zeros((SLOTS, SLOT_BYTES), np.uint8)
    shared = np.zeros(9 + 8, np.int64)  # (the state, then 64 bytes for what the pipe brings)
    shared[:9] = [
        r,
        0,
        int(GRACE * 1e6),
        ctypes.addressof(msg),
        len(MESSAGE),
        slots.ctypes.data,
        SLOTS,
        SLOT_BYTES,
        shared.ctypes.data + 9 * 8,
    ]
    tid = ctypes.c_ulong()
    if create(ctypes.byref(tid), None, ctypes.c_void_p(watch.address), ctypes.c_void_p(shared.ctypes.data)) != 0:
        signal.set_wakeup_fd(-1)
        return False
    _state.update(started=True, shared=shared, keep=(msg, slots, watch, w), slots=slots)
    from ..io import paths
    from . import interrupts

    paths.on_live_change(set_live)
    interrupts.on_signal(acknowledge)
    return True


def acknowledge() -> None:
    """The Python handler ran: the native thread leaves the stop to it."""
    if _state["shared"] is not None:
        _state["shared"][_ACK] = 1


def set_live(names) -> None:
    """Name the temporary files being written (at most :data:`SLOTS`, paths as the OS takes
    them) to the native thread, which removes them if it ends the process."""
    slots = _state.get("slots")
    if slots is None:
        return
    slots[:] = 0
    for k, name in enumerate(list(names)[:SLOTS]):
        b = os.fsencode(os.path.abspath(name))[: SLOT_BYTES - 1]
        slots[k, : len(b)] = np.frombuffer(b, np.uint8)
