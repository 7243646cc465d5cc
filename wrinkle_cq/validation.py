"""The range of every numeric parameter, in one table: the command line, the job files and the
Python API check against it and say the range in their one-line error.

The bounds are wide (a user of any sensible model stays inside them) but finite: a value
outside them (``--beta 1e300``, an extent of a kilometre) is refused before any work, instead of
overflowing somewhere inside the operators.
"""

from __future__ import annotations

import math

from .errors import ParameterError

# name: (low, high, low is allowed, integer, unit)
RANGES: dict[str, tuple] = {
    "amplitude": (0.0, 1e4, False, False, "mm"),
    "extent": (0.0, 1e5, False, False, "mm"),
    "distance": (0.0, 1e5, False, False, "mm"),
    "length": (0.0, 1e6, True, False, "mm"),
    "count": (0.0, 1e5, False, False, ""),
    "tolerance": (0.0, 100.0, False, False, "mm"),
    "beta": (0.0, 100.0, False, False, ""),
    "threshold": (0.0, 1e6, True, False, ""),
    "strips": (1.0, 1e5, True, True, ""),
    "deflection": (0.0, 1e4, False, False, "mm"),
    "sew_tolerance": (0.0, 1e6, True, False, "mm"),
    "timeout": (0.0, 1e7, False, False, "s"),
    "workers": (1.0, 1024.0, True, True, ""),
    "phase": (-1e6, 1e6, True, False, "rad"),
    "spacing": (0.0, 1e4, False, False, "mm"),
    "angle": (0.0, 3.2, False, False, "rad"),
    "samples_per_wave": (2.0, 1e4, True, True, ""),
    "samples_t": (2.0, 1e5, True, True, ""),
    "sub": (2.0, 1e4, True, True, ""),
    "iterations": (0.0, 1e6, True, True, ""),
    "curve_tolerance": (0.0, 1e4, False, False, "mm"),
    "taper": (0.0, 1e5, True, False, "mm"),
    "amplitude_variation": (0.0, 0.9, True, False, ""),
    "spacing_variation": (0.0, 0.5, True, False, ""),
    "seed": (0.0, 2.0**53, True, True, ""),  # (integers exact in a float)
}


def describe_range(name: str) -> str:
    lo, hi, lo_ok, integer, unit = RANGES[name]
    kind = "an integer" if integer else "a number"
    u = f" {unit}" if unit else ""
    return f"{kind} {'>=' if lo_ok else '>'} {lo:g} and <= {hi:g}{u}"


def check_number(name: str, value):
    """``value`` as a float (an int for integer parameters) if it is in ``name``'s range, else a
    one-line :class:`ParameterError` that states the range."""
    lo, hi, lo_ok, integer, _ = RANGES[name]
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be {describe_range(name)}, got {value!r}") from None
    if (
        isinstance(value, bool)
        or not math.isfinite(v)
        or v > hi
        or v < lo
        or (v == lo and not lo_ok)
        or (integer and v != int(v))
    ):
        raise ParameterError(f"{name} must be {describe_range(name)}, got {value}")
    return int(v) if integer else v


def positive(name: str, v, allow_zero: bool = False) -> float:
    """``v`` as a finite float > 0 (>= 0 with ``allow_zero``), within ``name``'s range where
    :data:`RANGES` has one, or a ParameterError naming it and its range."""
    if name in RANGES:
        return float(check_number(name, v))
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(f) or f < 0 or (f == 0 and not allow_zero):
        raise ParameterError(f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {v}")
    return f


def check_count(name: str, v, least: int) -> int:
    """``v`` as an integer >= ``least`` within ``name``'s range, or a ParameterError."""
    n = int(check_number(name, v))
    if n < least:
        raise ParameterError(f"{name} must be an integer >= {least}, got {v}")
    return n


def check_length(length, name: str = "length") -> float:
    """A length (mm) within ``name``'s range, as a float."""
    return float(check_number(name, length))


FAR = 1e3  # model sizes: a point given by the user lies at most this far from the model's box


def unit_vector(name: str, v) -> tuple:
    """``v`` (three finite numbers, of any length) as a unit vector, or a one-line
    :class:`ParameterError` when it is not three finite numbers or is zero. Scaled by its
    largest component first, so that 1e300 or 1e-300 neither overflow nor underflow."""
    try:
        a = [float(x) for x in v]
    except (TypeError, ValueError):
        raise ParameterError(f"the {name} must be three finite numbers X,Y,Z, got {v!r}") from None
    if len(a) != 3 or not all(math.isfinite(x) for x in a):
        raise ParameterError(f"the {name} must be three finite numbers X,Y,Z, got {v!r}")
    m = max(abs(x) for x in a)
    if m == 0:
        raise ParameterError(f"the {name} must be a non-zero vector (got the zero vector)")
    a = [x / m for x in a]
    n = math.sqrt(sum(x * x for x in a))
    return tuple(x / n for x in a)


def box_distance(p, box) -> float:
    """Distance (mm) from a point to an axis-aligned box ``(xmin, ymin, zmin, xmax, ymax, zmax)``
    along the axis where it is largest (a lower bound of the true distance that cannot
    overflow)."""
    return max(0.0, *(box[i] - float(p[i]) for i in range(3)), *(float(p[i]) - box[i + 3] for i in range(3)))


def check_near_model(name: str, p, box) -> tuple:
    """``p`` (mm) if it lies within :data:`FAR` model sizes of the model's ``box``, else a
    one-line :class:`ParameterError` saying how far it is and how large the model is."""
    size = max(math.dist(box[:3], box[3:]), 1e-9)
    d = box_distance(p, box)
    if not d <= FAR * size:
        where = ", ".join(f"{float(x):.4g}" for x in p)
        raise ParameterError(
            f"the {name} ({where}) lies {d:.3g} mm from the model, whose size is {size:.4g} mm "
            f"(at most {FAR:g} times that allowed)"
        )
    return tuple(float(x) for x in p)


def memory_room() -> tuple[float | None, str]:
    """The bytes this process may still allocate, and what bounds them: the machine's physical
    memory, or the soft limits of ``ulimit -v`` (address space, less what is mapped already) and
    ``ulimit -d`` (data). ``(None, "")`` when nothing is known."""
    import os

    room, what = None, ""
    try:
        room = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
        what = f"this machine's {room / 2**30:.1f} GiB"
    except (ValueError, OSError, AttributeError):
        pass
    try:
        import resource

        used = 0.0
        try:
            with open("/proc/self/statm") as fh:
                used = float(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, ValueError, IndexError):
            pass
        for lim, name in ((resource.RLIMIT_AS, "ulimit -v"), (getattr(resource, "RLIMIT_DATA", None), "ulimit -d")):
            if lim is None:
                continue
            soft = resource.getrlimit(lim)[0]
            if soft == resource.RLIM_INFINITY or soft <= 0:
                continue
            left = max(0.0, float(soft) - used) if name == "ulimit -v" else float(soft)
            if room is None or left < room:
                room = left
                what = (
                    f"the {left / 2**30:.2f} GiB left under {name} ({soft / 2**30:.2f} GiB, "
                    f"{used / 2**30:.2f} GiB mapped already)"
                    if name == "ulimit -v"
                    else f"the {left / 2**30:.2f} GiB of {name}"
                )
    except ImportError:
        pass
    return room, what


def out_of_memory(exc: BaseException) -> str:
    """One line for a MemoryError: the size asked (numpy's message has it) and the limit met."""
    asked = str(exc).splitlines()[0].strip() if str(exc) else "an allocation failed"
    _, what = memory_room()
    return f"out of memory ({asked}); the limit: {what or 'unknown'}; use fewer samples or a smaller region"
