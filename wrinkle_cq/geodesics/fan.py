"""Traced geodesics and fans of them: :class:`Geodesic` (the accepted steps, how it stopped),
:class:`Fan` (geodesics from C with the fold found among them), :func:`fold_distance` and
:func:`sample_fan` (points, tangents and normals at common arc lengths, cubic Hermite between
steps). Pure numpy: the tracers (:mod:`wrinkle_cq.geodesics.tracer`, :mod:`wrinkle_cq.geodesics.euler`)
make these, the operators read them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

STOP_LENGTH = "length"
STOP_FREE = "free-boundary"
STOP_SINGULAR = "singular"


@dataclass
class Geodesic:
    """A traced geodesic.

    Attributes
    ----------
    points : (k, 3) mm, the accepted steps (first = start, last = end)
    arclength : (k,) mm from the start
    uv : (k, 2) parameters on ``faces[i]``
    faces : (k,) face index of each point (a seam point is recorded on both faces)
    tangents : (k, 3) unit tangent
    normals : (k, 3) unit surface normal (oriented by the face, see :mod:`wrinkle_cq.geometry.surface`)
    stop : ``"length"`` | ``"free-boundary"`` | ``"singular"`` (a degenerate point stopped it)
    """

    points: np.ndarray
    arclength: np.ndarray
    uv: np.ndarray
    faces: np.ndarray
    tangents: np.ndarray
    normals: np.ndarray
    stop: str

    @property
    def length(self) -> float:
        return float(self.arclength[-1])

    @property
    def end(self) -> np.ndarray:
        return self.points[-1]

    def normals_at(self, s: ArrayLike) -> np.ndarray:
        """Unit normals at arc lengths ``s`` (linear between steps, renormalised)."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length)
        n = np.column_stack([np.interp(s, self.arclength, self.normals[:, c]) for c in range(3)])
        return n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]

    def at(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Points and unit tangents at arc lengths ``s`` (cubic Hermite between steps; clipped
        to the traced length)."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length)
        a = self.arclength
        if len(a) == 1:
            return np.repeat(self.points, s.size, axis=0), np.repeat(self.tangents, s.size, axis=0)
        i = np.clip(np.searchsorted(a, s, side="right") - 1, 0, len(a) - 2)
        return _hermite(a, self.points, self.tangents, i, s)


def _hermite(a, P, T, i, s):
    """Cubic Hermite interpolation of points P with unit tangents T at arc lengths a, on the
    pieces i..i+1, at arc lengths s: points and unit tangents."""
    a0 = a[i]
    h = a[i + 1] - a0
    h = np.where(h > 0, h, 1.0)
    x = (s - a0) / h
    x2 = x * x
    x3 = x2 * x
    p0, dp = P[i], P[i + 1] - P[i]
    m0, m1 = T[i] * h[..., None], T[i + 1] * h[..., None]
    # h00 p0 + h01 p1 = p0 + h01 (p1 - p0); h00' p0 + h01' p1 = h01' (p1 - p0)
    pts = p0 + (3 * x2 - 2 * x3)[..., None] * dp + (x3 - 2 * x2 + x)[..., None] * m0 + (x3 - x2)[..., None] * m1
    d = (6 * x - 6 * x2)[..., None] * dp + (3 * x2 - 4 * x + 1)[..., None] * m0 + (3 * x2 - 2 * x)[..., None] * m1
    d /= np.maximum(np.sqrt(np.einsum("...i,...i->...", d, d)), 1e-300)[..., None]
    return pts, d


def sample_fan(geos: Sequence[Geodesic], t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points, unit tangents (as :meth:`Geodesic.at`) and unit normals (as
    :meth:`Geodesic.normals_at`) of every geodesic at the same arc lengths t (clipped to
    each one's length), in one vectorised pass: three arrays (G, len(t), 3)."""
    t = np.asarray(t, dtype=float)
    G = len(geos)
    lens = np.array([len(g.arclength) for g in geos])
    off = np.concatenate([[0], np.cumsum(lens)])
    a = np.concatenate([g.arclength for g in geos])
    P = np.concatenate([g.points for g in geos])
    T = np.concatenate([g.tangents for g in geos])
    N = np.concatenate([g.normals for g in geos])
    s = np.clip(t[None, :], 0.0, np.array([g.length for g in geos])[:, None])  # (G, n)
    # one sorted key for all geodesics: arc length plus the geodesic's number times a stride
    stride = 2.0 * (max(float(a.max(initial=0.0)), float(t.max(initial=0.0))) + 1.0)
    owner = np.repeat(np.arange(G), lens)
    i = np.searchsorted(a + owner * stride, s + np.arange(G)[:, None] * stride, side="right") - 1
    i = np.clip(i, off[:-1, None], np.maximum(off[1:, None] - 2, off[:-1, None]))
    single = (lens == 1)[:, None]
    j = np.where(single, i, i + 1)
    pts, tan = _hermite(np.append(a, 0.0), np.vstack([P, P[-1:]]), np.vstack([T, T[-1:]]), i, s)
    if np.any(single):
        pts = np.where(single[..., None], P[i], pts)
        tan = np.where(single[..., None], T[i], tan)
    h = a[j] - a[i]
    w = np.where(h > 0, (s - a[i]) / np.where(h > 0, h, 1.0), 0.0)[..., None]
    nrm = N[i] + w * (N[j] - N[i])
    nrm /= np.maximum(np.sqrt(np.einsum("...i,...i->...", nrm, nrm)), 1e-300)[..., None]
    return pts, tan, nrm


class Fan(list):
    """Geodesics of a fan (a list of :class:`Geodesic`) with the fold found among them.

    ``fold_distance`` is the arc length (mm) at which two neighbouring geodesics first
    cross (the offset curve folds at a focal point), or ``None``; ``fold_pair`` the
    indices of that pair; ``s`` the arc lengths on C of the starts; ``side`` the side
    traced; ``boundary`` the :class:`~wrinkle_cq.geometry.boundary.Boundary`.
    """

    fold_distance: float | None = None
    fold_pair: tuple[int, int] | None = None
    side: str = "auto"
    boundary: Any = None

    def __init__(self, geodesics=(), **kw):
        self.s = np.empty(0)
        list.__init__(self, geodesics)
        for key, val in kw.items():
            setattr(self, key, val)


def fold_distance(geos: Sequence[Geodesic], closed: bool = False, samples: int = 400):
    """First arc length where neighbouring geodesics cross (their order across the fan flips).

    For neighbours i, i+1 the sign of ``((P_{i+1}(t) - P_i(t)) x T_i(t)) . N_i(t)`` is
    followed along t (N the surface normal on geodesic i); a change of sign is a fold,
    located by linear interpolation between samples.
    Returns ``(distance, (i, i+1))`` or ``(None, None)``.
    """
    n = len(geos)
    if n < 2:
        return None, None
    tmax = min(g.length for g in geos)
    if tmax <= 0:
        return None, None
    t = np.linspace(0.0, tmax, samples)
    P, T, N = sample_fan(geos, t)
    i = np.arange(n - 1 if not (closed and n > 2) else n)
    j = (i + 1) % n
    sgn = np.einsum("psc,psc->ps", np.cross(P[j] - P[i], T[i]), N[i])  # (pairs, samples)
    ref = np.sign(sgn[:, 1]) if samples > 1 else np.zeros(len(i))
    flipped = (np.sign(sgn[:, 1:]) == -ref[:, None]) & (ref[:, None] != 0)
    has = np.flatnonzero(flipped.any(axis=1))
    best, best_pair = None, None
    if has.size:
        q = np.argmax(flipped[has], axis=1) + 1  # first flip of each pair that folds
        a, bb = sgn[has, q - 1], sgn[has, q]
        tf = t[q - 1] + (t[q] - t[q - 1]) * a / (a - bb)
        k = int(np.argmin(tf))
        best, best_pair = float(tf[k]), (int(i[has[k]]), int(j[has[k]]))
    return best, best_pair
