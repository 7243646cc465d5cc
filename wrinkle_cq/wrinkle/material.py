"""Material-exact amplitudes of the energy operator: each paving's wrinkle takes up ``beta K* A``.

The paper (§4.1) sizes a paving's half-wave by the arc length of C alone. The area of a
surface displaced by ``w N`` changes instead, per unit area, by exactly

    dA'/dA = (1 - 2 H w + K w^2) sqrt(1 + |(I - w W)^-1 grad w|^2)
           = 1 - 2 H w + K w^2 + |grad w|^2 / 2 + O(w^3)

(W the shape operator, ``H = tr W / 2`` with ``W = -dN``: H < 0 where the surface bends away
from N, e.g. a sphere with its outward normal): the first-order term ``-2 H w`` and the decay
along the geodesics (``dw/dt = -a sin / e`` in ``grad w``) are not in the boundary-length rule.
Here each paving's amplitude is the root of

    area_p(a) - area_p(0) = beta K*_p A_p

where ``area_p`` is the area of that paving's piece of the rebuilt patch (both sides of C
when it is wrinkled on both): the bicubic spline through the displaced grid that the operator
fits and splices (:func:`~wrinkle_cq.wrinkle.rebuild.break_spline`), integrated by Gauss-Legendre
quadrature of ``|S_u x S_v|`` on every knot span. The spline is linear in the grid and the
grid is ``P + a D`` (D the displacement at unit amplitude), so ``S_u x S_v = A + a B + a^2 C``
per quadrature node: the area is a cheap, exact function of a, scanned then solved by
``brentq``. A paving's piece depends only on its own amplitude (the half-waves vanish at the
paving ends, where the spline has its C0 breaks), so the pavings are solved one by one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from scipy.interpolate import BSpline
from scipy.optimize import brentq

from ..geometry.shell import surface_area
from .rebuild import break_spline, spline_surface, split_at_breaks

MODELS = ("material", "paper")
GAUSS_ORDER = 5  # nodes per knot span and direction (converged to ~1e-9 relative on the fixtures)
SCAN = 128  # amplitudes scanned before the root is bracketed


@dataclass
class PieceArea:
    """The area (mm²) of one piece of a displaced spline as a function of the amplitude a (mm):
    ``sum w |A + a B + a^2 C|`` over the quadrature nodes (A, B, C (n, 3) mm², w (n,))."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    w: np.ndarray

    def __call__(self, a) -> np.ndarray:
        a = np.atleast_1d(np.asarray(a, dtype=float))[:, None, None]
        return np.sum(self.w * np.linalg.norm(self.A + a * self.B + a * a * self.C, axis=2), axis=1)


def _nodes(knots: np.ndarray, lo: float, hi: float, order: int):
    """Gauss-Legendre nodes and weights on every knot span within [lo, hi]."""
    k = np.unique(knots)
    k = k[(k >= lo - 1e-12) & (k <= hi + 1e-12)]
    x, w = np.polynomial.legendre.leggauss(order)
    a, b = k[:-1, None], k[1:, None]
    return (0.5 * (b - a) * x + 0.5 * (a + b)).ravel(), (0.5 * (b - a) * w).ravel()


def _basis(t: np.ndarray, x: np.ndarray):
    """Cubic B-spline basis values and first derivatives (len(x), n) on the knots ``t``."""
    n = len(t) - 4
    sp = BSpline(t, np.eye(n), 3, extrapolate=False)
    return np.nan_to_num(sp(x)), np.nan_to_num(sp.derivative()(x))


def _tangents(c, bu, dbu, bv, dbv):
    """S_u and S_v (nu_nodes, nv_nodes, 3) of the tensor spline of coefficients ``c`` at the nodes."""
    cu = np.einsum("ik,kl...->il...", bu, c)
    dcu = np.einsum("ik,kl...->il...", dbu, c)
    return np.einsum("jl,il...->ij...", bv, dcu), np.einsum("jl,il...->ij...", dbv, cu)


def closed_grid(grid: np.ndarray, s: np.ndarray, closed: bool, L: float):
    """The grid rows and their parameters ``u`` = arc length on C (mm) as the operator fits them:
    on a loop the first row repeated at ``u = L`` (the spline closes there, C0)."""
    u = np.asarray(s, dtype=float)
    if closed:
        return np.concatenate([grid, grid[:1]], axis=0), np.append(u, L)
    return grid, u


def piece_areas(points: np.ndarray, unit: np.ndarray, s: np.ndarray, t: np.ndarray, bounds: np.ndarray,
                closed: bool, L: float, order: int = GAUSS_ORDER) -> list[PieceArea]:
    """Per paving (C from ``bounds[p]`` to ``bounds[p+1]``, mm) the :class:`PieceArea` of one side's
    displaced grid ``points + a * unit`` ((N, M, 3) mm; ``unit`` the displacement at amplitude 1
    on every paving, signs included), fitted exactly as the energy operator fits it."""
    points, u = closed_grid(points, s, closed, L)
    unit, _ = closed_grid(unit, s, closed, L)
    tu, tv, cP = break_spline(points, u, t, bounds)
    _, _, cD = break_spline(unit, u, t, bounds)
    xv, wv = _nodes(tv, tv[0], tv[-1], order)
    bv, dbv = _basis(tv, xv)
    out = []
    for p in range(len(bounds) - 1):
        xu, wu = _nodes(tu, bounds[p], bounds[p + 1], order)
        bu, dbu = _basis(tu, xu)
        su0, sv0 = _tangents(cP, bu, dbu, bv, dbv)
        su1, sv1 = _tangents(cD, bu, dbu, bv, dbv)
        f = lambda x: x.reshape(-1, 3)  # noqa: E731
        A, B = np.cross(f(su0), f(sv0)), np.cross(f(su0), f(sv1)) + np.cross(f(su1), f(sv0))
        out.append(PieceArea(A, B, np.cross(f(su1), f(sv1)), (wu[:, None] * wv[None, :]).ravel()))
    return out


def flipped(piece: PieceArea) -> PieceArea:
    """The same piece displaced the other way (amplitude -a): ``B`` changes sign."""
    return PieceArea(piece.A, -piece.B, piece.C, piece.w)


def solve_amplitude(pieces: list[PieceArea], target: float, a_max: float) -> tuple[float, bool]:
    """The least amplitude a in (0, ``a_max``] (mm) whose pieces (the paving on each side of C)
    grow by ``target`` mm² in all, and True; when none in that range does, the scanned one that
    comes closest (the largest growth, 0 where every amplitude loses area) and False."""
    if target <= 0:
        return 0.0, True
    base = sum(float(pc(0.0)[0]) for pc in pieces)

    def gain(a):
        return sum(pc(a) for pc in pieces) - base - target
    a = a_max * (np.arange(0, SCAN + 1) / SCAN) ** 2  # denser near 0, where outward roots lie
    g = gain(a)
    hit = np.flatnonzero(g >= 0.0)
    if not hit.size:
        return float(a[int(np.argmax(g))]), False
    k = int(hit[0])
    return float(brentq(lambda x: float(gain(x)[0]), float(a[k - 1]), float(a[k]), xtol=1e-12, rtol=1e-12,
                        maxiter=200)), True


def zero_pieces(points: np.ndarray, s: np.ndarray, t: np.ndarray, bounds: np.ndarray, closed: bool,
                L: float) -> list:
    """The faces of the operator's spline through the undisplaced grid ``points``, one per paving:
    the "before" of the increase measured on the output's pieces (same construction, a = 0)."""
    surf = spline_surface(*break_spline(*closed_grid(points, s, closed, L), t, bounds))
    return [BRepBuilderAPI_MakeFace(pc, 1e-7).Face() for pc in split_at_breaks(surf, bounds)]


def measured_increase(patches: list, before: list) -> np.ndarray:
    """Per paving, the area (mm², OCCT ``BRepGProp``) of the output's piece faces ``patches``
    less that of the same pieces through the undisplaced grid ``before`` (both lists side by
    side, pavings in order within each side)."""
    n = len(before[0])
    after = np.array([surface_area(f) for f in patches]).reshape(-1, n)
    base = np.array([[surface_area(f) for f in side] for side in before])
    return (after - base).sum(axis=0)
