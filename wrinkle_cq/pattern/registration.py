"""The two flat halves of a forme registered on each other, and their mean (the forme's module
docstring, step 4): each moved rigidly (the outside one mirrored) so that its toe point is at
the origin and its back point on +x, the outlines split at these points into two arcs resampled
by normalised arc length, and averaged point by point. Units: mm, the xy plane.
"""

from __future__ import annotations

import numpy as np

from .export import Pattern
from .flatten import map_points

MEAN_SAMPLES = 400  # points per outline arc for the mean forme


def _register(pat: Pattern, toe3, back3, mirror: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rigid map (mirrored about the toe-back axis when ``mirror``) putting the flat toe point
    at the origin and the back point on +x: returns (rotation 2x2, translation, flat toe/back).
    (No side is chosen by the shape: a centrally symmetric half, as a cylinder's, has none.)"""
    tb = map_points(np.array([toe3, back3]), pat.points3d, pat.flat, pat.triangles)
    d = tb[1] - tb[0]
    c, s = d / np.linalg.norm(d)
    R = np.array([[c, s], [-s, c]])
    if mirror:
        R = np.diag([1.0, -1.0]) @ R
    return R, tb[0], tb


def _apply(pat: Pattern, R, t) -> Pattern:
    def f(X):
        return (np.asarray(X) - t) @ R.T

    det = np.linalg.det(R)
    outline = [f(lp) if det > 0 else f(lp)[::-1] for lp in pat.outline]
    return Pattern(
        outline,
        {k: f(v) for k, v in pat.edges.items()},
        [f(r) for r in pat.reference],
        pat.points3d,
        f(pat.flat),
        pat.triangles if det > 0 else pat.triangles[:, [0, 2, 1]],
        pat.report,
    )


def _arcs(loop: np.ndarray, a: np.ndarray, b: np.ndarray, k: int) -> np.ndarray:
    """The closed ``loop`` (counter-clockwise) split at its points nearest ``a`` and ``b``, each of
    the two arcs (a -> b, b -> a) resampled at ``k`` points by normalised arc length: (2k, 2)."""
    i = int(np.argmin(np.linalg.norm(loop - a, axis=1)))
    lp = np.roll(loop, -i, axis=0)
    j = int(np.argmin(np.linalg.norm(lp - b, axis=1)))
    out = []
    for arc in (lp[: j + 1], np.vstack([lp[j:], lp[:1]])):
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(arc, axis=0), axis=1))])
        x = np.linspace(0.0, s[-1], k, endpoint=False)
        out.append(np.column_stack([np.interp(x, s, arc[:, 0]), np.interp(x, s, arc[:, 1])]))
    return np.vstack(out)


def distance(points: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """Distance (mm) of each point to the closed polyline ``loop``."""
    a = loop
    b = np.roll(loop, -1, axis=0)
    ab = b - a
    t = np.clip(
        np.einsum("pij,ij->pi", points[:, None, :] - a[None], ab) / np.maximum(np.sum(ab * ab, 1), 1e-300), 0.0, 1.0
    )
    proj = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - proj, axis=2), axis=1)


def register_halves(halves: dict, toe3: np.ndarray, back3: np.ndarray) -> tuple[dict, dict, np.ndarray]:
    """The halves ``{"inside": Pattern, "outside": Pattern}`` registered on the 3D toe and back
    points (mm), each outline's two arcs resampled (``MEAN_SAMPLES`` points each, (2k, 2)), and
    the mean forme (their point-by-point mean): (registered halves, arcs, mean)."""
    reg, arcs = {}, {}
    for key, pat in halves.items():
        R, t, tb = _register(pat, toe3, back3, mirror=(key == "outside"))
        reg[key] = _apply(pat, R, t)
        arcs[key] = _arcs(
            reg[key].outline[0], np.zeros(2), np.array([np.linalg.norm(tb[1] - tb[0]), 0.0]), MEAN_SAMPLES
        )
    mean = 0.5 * (arcs["inside"] + arcs["outside"])
    return reg, arcs, mean
