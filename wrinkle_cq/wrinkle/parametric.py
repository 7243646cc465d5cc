"""The parametric wrinkle displacement (paper §3) as pure numpy functions of a region.

At a point P reached from C(s) by a geodesic of length t <= e,

    w(P) = decay(t / e) * a * sin(2 pi n s / L + phase) * N(P),   and 0 beyond e,

with ``decay(x) = 1 - x`` (the paper's linear decay) or the C2 ``smooth`` profile
``1 - (10 x^3 - 15 x^4 + 6 x^5)``, whose first and second derivatives vanish at x = 1, so the
wrinkled surface meets the untouched one tangentially (and with equal curvature).
Units: a, e, s, L in mm; N the oriented unit normal of the face.

Along C the amplitude may vary (:class:`WaveProfile`): a **taper** of length ``lambda`` mm at
an open end multiplies the wave by ``S(d / lambda)``, d the arc length from that end and
``S(x) = 10 x^3 - 15 x^4 + 6 x^5`` (1 beyond x = 1), so the displacement and its first and
second derivatives along C vanish at the end (the wrinkles fade out). A **random variation**
(as Maya's wrinkle deformer calls it) gives wrinkle k its own amplitude ``a (1 + va u_k)`` and
length ``L/n (1 + vs w_k)`` (u_k, w_k uniform in [-1, 1] from ``seed``, lengths rescaled to
add up to L); the phase is the monotone C1 interpolant (PCHIP) of 2 pi k at the wrinkles' ends
and the amplitude the PCHIP of a_k at their middles (periodic on a loop), so the profile stays
smooth and each wrinkle is one full wave.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..validation import positive

DECAYS = ("linear", "smooth")


def decay(x, kind: str = "linear") -> np.ndarray:
    """Decay profile on x = t/e: 1 at C, 0 at the extent and beyond."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    if kind == "linear":
        return 1.0 - x
    if kind == "smooth":
        return 1.0 - x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
    raise ParameterError(f"decay must be one of {', '.join(DECAYS)}, got {kind!r}")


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
    """Displacement vectors (N, M, 3) mm on a :class:`~wrinkle_cq.wrinkle.region.Region` grid (the decay
    at each point's own geodesic distance ``region.tt``)."""
    a, e, n = check_parameters(amplitude, region.extent, count, region.closed)
    return displace(region, a * wave(region.s, region.L, n, phase), kind)


def displace(region, profile: np.ndarray, kind: str = "linear") -> np.ndarray:
    """Displacement vectors (N, M, 3) mm ``profile(s) * decay(t/e) * N`` on a region grid, for
    any signed profile along C (mm, one value per geodesic ``region.s``)."""
    w = np.asarray(profile, dtype=float)[:, None] * decay(region.tt / region.extent, kind)
    return w[..., None] * region.normals


def smoothstep(x) -> np.ndarray:
    """``10 x^3 - 15 x^4 + 6 x^5`` on [0, 1] (0 below, 1 above): value, slope and curvature
    0 at x = 0, 1/0/0 at x = 1."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x * x)


def taper(s, L: float, lengths=(0.0, 0.0)) -> np.ndarray:
    """The taper window along an open C of length ``L`` mm: ``S(s / l0) S((L - s) / l1)``
    (:func:`smoothstep`; 1 where a taper length is 0)."""
    s = np.asarray(s, dtype=float)
    w = np.ones_like(s)
    for d, lam in ((s, lengths[0]), (L - s, lengths[1])):
        if lam > 0:
            w = w * smoothstep(d / lam)
    return w


@dataclass
class WaveProfile:
    """The signed amplitude along C (mm) of the parametric operator (module docstring):
    ``A(s) sin(phi(s) + phase) taper(s)``; without variation ``A = a``, ``phi = 2 pi n s / L``.

    ``wrinkles``: per wrinkle, its arc-length span [s0, s1] (mm) and amplitude (mm)."""

    L: float
    count: float
    amplitude: float
    closed: bool
    phase: float = 0.0
    tapers: tuple = (0.0, 0.0)
    amplitude_variation: float = 0.0
    spacing_variation: float = 0.0
    seed: int = 0

    def __post_init__(self):
        from scipy.interpolate import PchipInterpolator

        n, L = self.count, self.L
        if self.closed and any(t > 0 for t in self.tapers):
            raise ParameterError("taper is for the ends of an open C; a closed loop has none")
        if sum(self.tapers) > L + 1e-9:
            raise ParameterError(
                f"the tapers ({self.tapers[0]:g} + {self.tapers[1]:g} mm) are longer than C ({L:.4g} mm)"
            )
        self.varied = self.amplitude_variation > 0 or self.spacing_variation > 0
        if not self.varied:
            return
        k = int(np.ceil(n - 1e-9))
        if k < 2:
            raise ParameterError(f"a random variation needs at least 2 wrinkles along C, got count {n:g}")
        rng = np.random.default_rng(self.seed)
        u, w = rng.uniform(-1.0, 1.0, k), rng.uniform(-1.0, 1.0, k)
        amps = self.amplitude * (1.0 + self.amplitude_variation * u)
        full = L / n  # a fractional count: the last wrinkle is cut short by C's end
        lens = full * (1.0 + self.spacing_variation * w)
        lens *= (L * k / n) / lens.sum()
        ends = np.concatenate([[0.0], np.cumsum(lens)])
        self.bounds, self.amps = ends, amps
        if self.closed:  # periodic data: PCHIP over a wrapped copy is periodic and C1 at the seam
            ext = np.concatenate([ends[-3:-1] - L, ends, ends[1:3] + L])
            ph = 2.0 * np.pi * np.concatenate([np.arange(-2, 0), np.arange(k + 1), np.arange(k + 1, k + 3)])
            mid = 0.5 * (ext[:-1] + ext[1:])
            am = np.concatenate([amps[-2:], amps, amps[:2]])
        else:
            ext, ph = ends, 2.0 * np.pi * np.arange(k + 1)
            mid = np.concatenate([[0.0], 0.5 * (ends[:-1] + ends[1:]), [ends[-1]]])
            am = np.concatenate([amps[:1], amps, amps[-1:]])
        self._phi = PchipInterpolator(ext, ph, extrapolate=True)
        self._amp = PchipInterpolator(mid, am, extrapolate=True)

    @property
    def max_amplitude(self) -> float:
        return float(np.max(self.amps)) if self.varied else self.amplitude

    def __call__(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        x = np.mod(s, self.L) if self.closed else s
        if self.varied:
            v = self._amp(x) * np.sin(self._phi(x) + self.phase)
        else:
            v = self.amplitude * wave(x, self.L, self.count, self.phase)
        return v if self.closed else v * taper(x, self.L, self.tapers)

    def report(self, offset: float = 0.0) -> dict:
        """The profile's parameters; with variation, each wrinkle's span (arc lengths on C, mm,
        shifted by ``offset``: where the wave starts on C) and amplitude (mm)."""
        out = {
            "taper": list(self.tapers),
            "amplitude_variation": self.amplitude_variation,
            "spacing_variation": self.spacing_variation,
            "seed": self.seed,
        }
        if self.varied:

            def on_c(x):  # (on a loop a span may run across s = 0: then s1 < s0)
                return (
                    float(x) if not offset else float(np.mod(x + offset, self.L)) if self.closed else float(x + offset)
                )

            out["wrinkles"] = [
                {"s0": on_c(a), "s1": on_c(b), "amplitude": float(c)}
                for a, b, c in zip(self.bounds[:-1], self.bounds[1:], self.amps)
            ]
        return out
