"""The parametric wrinkle displacement (paper §3) as pure numpy functions of a region.

At a point P reached from C(s) by a geodesic of length t <= e,

    w(P) = decay(t / e) * a * sin(2 pi n s / L + phase) * N(P),   and 0 beyond e,

with ``decay(x) = 1 - x`` (the paper's linear decay) or the C2 ``smooth`` profile
``1 - (10 x^3 - 15 x^4 + 6 x^5)``, whose first and second derivatives vanish at x = 1, so the
wrinkled surface meets the untouched one tangentially (and with equal curvature).
Units: a, e, s, L in mm; N the oriented unit normal of the face.
"""

from __future__ import annotations

import numpy as np

from .errors import ParameterError

DECAYS = ("linear", "smooth")


def decay(x, kind: str = "linear") -> np.ndarray:
    """Decay profile on x = t/e: 1 at C, 0 at the extent and beyond."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    if kind == "linear":
        return 1.0 - x
    if kind == "smooth":
        return 1.0 - x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
    raise ParameterError(f"decay must be one of {', '.join(DECAYS)}, got {kind!r}")


def positive(name: str, v, allow_zero: bool = False) -> float:
    """``v`` as a finite float > 0 (>= 0 with ``allow_zero``), within ``name``'s range where
    :mod:`wrinkle_cq.validation` has one, or a ParameterError naming it and its range."""
    from .validation import RANGES, check_number

    if name in RANGES:
        return float(check_number(name, v))
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {v!r}") from None
    if not np.isfinite(f) or f < 0 or (f == 0 and not allow_zero):
        raise ParameterError(f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {v}")
    return f


def check_parameters(amplitude, extent, count, closed: bool) -> tuple[float, float, float]:
    """Validate a, e, n (finite, positive; an integer n on a closed loop so the wave closes)."""
    a, e, n = (positive(name, v) for name, v in (("amplitude", amplitude), ("extent", extent), ("count", count)))
    if closed and abs(n - round(n)) > 1e-9:
        raise ParameterError(f"count must be an integer on a closed boundary loop (the wave must close), got {count}")
    return a, e, n


def wave(s, L: float, count: float, phase: float = 0.0) -> np.ndarray:
    """``sin(2 pi n s / L + phase)``: n full waves along C."""
    return np.sin(2.0 * np.pi * count * np.asarray(s, dtype=float) / L + phase)


def displacement(region, amplitude: float, count: float, *, phase: float = 0.0, kind: str = "linear") -> np.ndarray:
    """Displacement vectors (N, M, 3) mm on a :class:`~wrinkle_cq.region.Region` grid (the decay
    at each point's own geodesic distance ``region.tt``)."""
    a, e, n = check_parameters(amplitude, region.extent, count, region.closed)
    return displace(region, a * wave(region.s, region.L, n, phase), kind)


def displace(region, profile: np.ndarray, kind: str = "linear") -> np.ndarray:
    """Displacement vectors (N, M, 3) mm ``profile(s) * decay(t/e) * N`` on a region grid, for
    any signed profile along C (mm, one value per geodesic ``region.s``)."""
    w = np.asarray(profile, dtype=float)[:, None] * decay(region.tt / region.extent, kind)
    return w[..., None] * region.normals
