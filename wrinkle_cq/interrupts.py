"""Ctrl-C and SIGTERM: the first one starts a clean stop, later ones cannot abort it.

:func:`install` replaces the SIGINT and SIGTERM handlers (main thread only): the first signal
raises :class:`Stop` where the program is (so ``finally`` blocks run: temporary files are
removed, a batch reports what finished); every later signal is ignored, so a user pressing
Ctrl-C three times, or two SIGTERMs at once, cannot cut the clean-up short. :func:`restore`
puts the previous handlers back (when the stop is over).
"""

from __future__ import annotations

import signal
import threading

EXIT_CODE = {signal.SIGINT: 130, signal.SIGTERM: 143}  # 128 + the signal's number, as shells report


class Stop(BaseException):
    """The user (SIGINT) or the system (SIGTERM) asked the program to stop: a BaseException,
    like KeyboardInterrupt, so that ``except Exception`` does not swallow it."""

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return EXIT_CODE.get(self.signum, 130)


_state = {"installed": 0, "stopping": None, "old": None}


def _handler(signum, frame):
    if _state["stopping"] is not None:
        return  # a stop is under way: later signals are ignored
    _state["stopping"] = signum
    raise Stop(signum)


def install() -> bool:
    """Install the handlers (idempotent; nested calls count). Returns False off the main thread
    (signals can only be handled there), where nothing is changed."""
    if threading.current_thread() is not threading.main_thread():
        return False
    if _state["installed"] == 0:
        _state["old"] = (signal.signal(signal.SIGINT, _handler), signal.signal(signal.SIGTERM, _handler))
        _state["stopping"] = None
    _state["installed"] += 1
    return True


def restore() -> None:
    """Undo one :func:`install`; the outermost one puts the previous handlers back."""
    if _state["installed"] == 0:
        return
    _state["installed"] -= 1
    if _state["installed"] == 0 and _state["old"] is not None:
        signal.signal(signal.SIGINT, _state["old"][0])
        signal.signal(signal.SIGTERM, _state["old"][1])
        _state["old"] = None
        _state["stopping"] = None


def stopping() -> int | None:
    """The signal that started the stop under way, or None."""
    return _state["stopping"]
