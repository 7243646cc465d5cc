"""Ctrl-C, SIGTERM and SIGHUP: the first one starts a clean stop, later ones cannot abort it.

:func:`install` replaces the SIGINT, SIGTERM and SIGHUP (the terminal closed) handlers (main thread only): the first signal
raises :class:`Stop` where the program is (so ``finally`` blocks run: temporary files are
removed, a batch reports what finished) -- or, while a module is being imported, 20 ms later,
once the import is over (raising into a native module's initialisation can crash the
interpreter); every later signal is ignored, so a user pressing
Ctrl-C three times, or two SIGTERMs at once, cannot cut the clean-up short. A :class:`Stop`
raised inside a callback from C (numba's compiler notifies its LLVM object cache through
ctypes: a signal during the first run's compilation lands there) is dropped by Python, which
would print "Exception ignored ..." and lose the stop: the stop stays under way and the signal
is delivered again 20 ms later, silently, to raise it once out of the callback
(:func:`_unraisable`). :func:`restore` puts the previous handlers back (when the stop is over).
"""  # noqa: E501

from __future__ import annotations

import signal
import sys
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
EXIT_CODE = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}  # 128 + its number, as shells report


class Stop(BaseException):
    """The user (SIGINT), the system (SIGTERM) or a closed terminal (SIGHUP) asked the program to stop: a BaseException,
    like KeyboardInterrupt, so that ``except Exception`` does not swallow it."""

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return EXIT_CODE.get(self.signum, 130)


_state = {"installed": 0, "stopping": None, "pending": None, "old": None, "on_signal": [], "hook": None}


def on_signal(callback) -> None:
    """Call ``callback()`` first thing whenever the handler runs (the native watchdog's
    acknowledgement: :mod:`wrinkle_cq.apps.watchdog`)."""
    _state["on_signal"].append(callback)


def _importing(frame) -> bool:
    """True while the main thread is inside an import (the frames of importlib's bootstrap)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib._bootstrap"):
            return True
        frame = frame.f_back
    return False


def _redeliver(signum: int) -> None:
    import os

    if _state["installed"] == 0:  # the handlers were taken away meanwhile: nothing to stop
        return
    try:
        os.kill(os.getpid(), signum)
    except OSError:
        pass


def _later(signum: int) -> None:
    """The signal delivered again in 20 ms (a timer thread)."""
    t = threading.Timer(0.02, _redeliver, (signum,))
    t.daemon = True
    t.start()


def _handler(signum, frame):
    for cb in _state["on_signal"]:
        cb()
    if _state["stopping"] is not None and _state["pending"] != signum:
        return  # a stop is under way: later signals are ignored
    if _importing(frame):
        # an exception raised into a native module's initialisation (VTK's, for one) can crash
        # the interpreter: the signal is delivered again 20 ms later, until the import is over
        _later(signum)
        return
    _state["stopping"], _state["pending"] = signum, None
    raise Stop(signum)


def _unraisable(unraisable) -> None:
    """``sys.unraisablehook`` while the handlers are installed: our :class:`Stop`, raised where
    Python cannot pass an exception on (a ctypes callback), is not printed; the stop stays under
    way (:func:`stopping`) and the signal is delivered anew 20 ms later, to raise it where it
    can go (``pending``). Anything else goes to the previous hook."""
    exc = unraisable.exc_value
    if isinstance(exc, Stop) and _state["installed"] and _state["stopping"] == exc.signum:
        _later(exc.signum)  # (first: a signal now, before pending is set, is one of the ignored ones)
        _state["pending"] = exc.signum
        return
    (_state["hook"] or sys.__unraisablehook__)(unraisable)


def install() -> bool:
    """Install the handlers (idempotent; nested calls count). Returns False off the main thread
    (signals can only be handled there), where nothing is changed."""
    if threading.current_thread() is not threading.main_thread():
        return False
    if _state["installed"] == 0:
        _state["old"] = {s: signal.signal(s, _handler) for s in SIGNALS}
        _state["stopping"] = _state["pending"] = None
        _state["hook"], sys.unraisablehook = sys.unraisablehook, _unraisable
    _state["installed"] += 1
    return True


def restore() -> None:
    """Undo one :func:`install`; the outermost one puts the previous handlers back."""
    if _state["installed"] == 0:
        return
    _state["installed"] -= 1
    if _state["installed"] == 0 and _state["old"] is not None:
        for s, old in _state["old"].items():
            signal.signal(s, old)
        _state["old"] = None
        _state["stopping"] = _state["pending"] = None
        if sys.unraisablehook is _unraisable:
            sys.unraisablehook = _state["hook"] or sys.__unraisablehook__
        _state["hook"] = None


def stopping() -> int | None:
    """The signal that started the stop under way, or None."""
    return _state["stopping"]
