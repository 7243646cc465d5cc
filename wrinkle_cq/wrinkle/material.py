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

Which signs can take up the material
------------------------------------
Write a paving's displacement ``w = sigma a f`` (``sigma = +-1`` its sign, ``f >= 0`` the
half-wave times the decay, ``a > 0``). Its area grows by

    dA(a) = sigma a I1 + a^2 I2,   I1 = integral of -2 H f dA,
                                   I2 = integral of (K f^2 + |grad f|^2 / 2) dA

(to second order; the solver uses the exact area). ``I2 > 0`` on every band met so far (the
gradient term dominates K for wrinkles shorter than the radii of curvature). Then:

* **Convex along N** (H < 0: a mold or a last seen from outside, N outward; ``I1 > 0``):
  the outward sign (+N) gains area at once, ``a ~ target / I1`` for a small target (shallow
  half-waves: 0.25-0.5 mm on the mold against the paper's 0.7-1.9 mm). The inward sign first
  *loses* area, down to ``-I1^2 / (4 I2)`` at ``a = I1 / (2 I2)``, and reaches the target only
  at ``a = (I1 + sqrt(I1^2 + 4 I2 target)) / (2 I2)``: deep dents (2.8-7.7 mm on the mold),
  out of reach where that exceeds the limit. That depth does not shrink with the target: it is
  at least ``I1 / I2`` (where the loss is made up) however little material the paving needs,
  so an inward paving is either deep or, with ``alternate``, flipped.
* **Concave along N** (H > 0; ``I1 < 0``): the same with the signs swapped: inward is cheap,
  outward must first make up its loss.
* **H = 0** (a saddle with balanced curvatures, or where the bands' H changes sign): either
  sign, ``a ~ sqrt(target / I2)``.

The limit is ``min(0.999 x the smallest radius of curvature in the region, e)`` (beyond the
radius the displaced surface intersects itself). The default ``sign="alternate"`` keeps the
paper's alternating signs wherever each paving reaches its target on its own side; a paving
that cannot bulges the other way (``sign_flipped``; on a convex band that is outward) and one
warning line names them. A paving neither side serves (where even the cheap side would have to
go deeper than the limit) takes the scanned amplitude that comes closest (``unreachable``, named in the same
warning). ``sign="outward"``/``"inward"`` are kept as asked: on a convex band outward always
reaches its target, inward may not (``unreachable``). ``amplitude_model="paper"`` applies the
paper's rule unchanged: its outward half-waves on a convex band take up more than the target
and its inward ones less (on the mold 38.7 mm² in all against 41.1).

What is measured
----------------
The report's ``area_increase_measured`` per paving is OCCT's area of the output faces of that
paving less that of the same spline through the unmoved grid: the wrinkle's own increase, by
OCCT's adaptive integration (``GPROP_EPS``; its fixed Gauss rule was 0.7 % off on the lofted
last's 5 mm dent). The whole shell's ``area.after - area.before`` (the fixed rule, as for every
operator) can differ from their sum by that rule's error on the large faces: on a real men's
last 91.19 against 95.39 mm² (and -4.21 mm² at zero amplitude), where the adaptive rule gives
95.45 for the shell (0.06 at zero amplitude: the rebuild's own area error).

The paving
----------
The paving (the DP optimum of ``F = sum beta K*_p (LG_p + LO_p)`` under ``K*_p >= threshold``)
is chosen before any amplitude and is the same in both models. Its cost still ranks pavings by
material: a strip of extent e between geodesics is close to a trapezoid, ``A_p ~ e (LG_p +
LO_p) / 2``, so ``F ~ (2 / e) sum beta K*_p A_p``, the total target (on the mold ``F e / 2``
is 40.3 mm² against 41.1), and with exact amplitudes the target is what the output takes up.
What the cost does not see is how deep each paving must go to take it up (the sign and the
first-order term above), nor whether it can.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from scipy.interpolate import BSpline
from scipy.optimize import brentq, minimize_scalar

from ..geometry.shell import surface_area
from .rebuild import break_spline, spline_surface, split_at_breaks

MODELS = ("material", "paper")
GAUSS_ORDER = 5  # nodes per knot span and direction (converged to ~1e-9 relative on the fixtures)
GPROP_EPS = 1e-9  # relative error of OCCT's adaptive area integration for the measured increase
SCAN = 32  # amplitudes scanned before the root is bracketed (the growth has one minimum: the first
# sign change is the least root)


@dataclass
class PieceArea:
    """The area (mm²) of one piece of a displaced spline as a function of the amplitude a (mm):
    ``sum w |A + a B + a^2 C|`` over the quadrature nodes (A, B, C the (n, 3) coefficients of
    ``S_u x S_v`` in a, mm²; w (n,) the weights), held as the coefficients ``q`` (5, n) of
    ``|A + a B + a^2 C|^2 = q0 + q1 a + q2 a^2 + q3 a^3 + q4 a^4`` (mm⁴)."""

    q: np.ndarray
    w: np.ndarray

    @classmethod
    def of(cls, A: np.ndarray, B: np.ndarray, C: np.ndarray, w: np.ndarray) -> PieceArea:
        dot = lambda x, y: np.einsum("ij,ij->i", x, y)  # noqa: E731
        return cls(np.array([dot(A, A), 2 * dot(A, B), dot(B, B) + 2 * dot(A, C), 2 * dot(B, C), dot(C, C)]), w)

    def __call__(self, a) -> np.ndarray:
        a = np.atleast_1d(np.asarray(a, dtype=float))[:, None]
        sq = self.q[4] * a + self.q[3]
        for k in (2, 1, 0):
            sq = sq * a + self.q[k]
        return np.sqrt(np.maximum(sq, 0.0)) @ self.w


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


def piece_areas(
    points: np.ndarray,
    unit: np.ndarray,
    s: np.ndarray,
    t: np.ndarray,
    bounds: np.ndarray,
    closed: bool,
    L: float,
    order: int = GAUSS_ORDER,
) -> list[PieceArea]:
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
        out.append(PieceArea.of(A, B, np.cross(f(su1), f(sv1)), (wu[:, None] * wv[None, :]).ravel()))
    return out


def flipped(piece: PieceArea) -> PieceArea:
    """The same piece displaced the other way (amplitude -a): ``B`` changes sign, and with it
    the odd coefficients of the squared norm."""
    return PieceArea(piece.q * np.array([1.0, -1.0, 1.0, -1.0, 1.0])[:, None], piece.w)


def solve_amplitude(pieces: list[PieceArea], target: float, a_max: float, refine: bool = True) -> tuple[float, bool]:
    """The least amplitude a in (0, ``a_max``] (mm) whose pieces (the paving on each side of C)
    grow by ``target`` mm² in all, and True; when none in that range does, the one that comes
    closest (the largest growth, 0 where every amplitude loses area; the best scanned one unless
    ``refine``) and False."""
    if target <= 0:
        return 0.0, True
    base = sum(float(pc(0.0)[0]) for pc in pieces)

    def gain(a):
        return sum(pc(a) for pc in pieces) - base - target

    a = a_max * (np.arange(0, SCAN + 1) / SCAN) ** 2  # denser near 0, where outward roots lie
    g = gain(a)
    hit = np.flatnonzero(g >= 0.0)
    if not hit.size:  # the largest growth: refined between the scanned neighbours of the best
        k = int(np.argmax(g))
        if not refine:
            return float(a[k]), False
        lo, hi = float(a[max(k - 1, 0)]), float(a[min(k + 1, SCAN)])
        best = minimize_scalar(lambda x: -float(gain(x)[0]), bounds=(lo, hi), method="bounded", options={"xatol": 1e-9})
        return (float(best.x), False) if -best.fun > g[k] else (float(a[k]), False)
    k = int(hit[0])
    return float(
        brentq(lambda x: float(gain(x)[0]), float(a[k - 1]), float(a[k]), xtol=1e-10, rtol=1e-12, maxiter=200)
    ), True


def zero_pieces(points: np.ndarray, s: np.ndarray, t: np.ndarray, bounds: np.ndarray, closed: bool, L: float) -> list:
    """The faces of the operator's spline through the undisplaced grid ``points``, one per paving:
    the "before" of the increase measured on the output's pieces (same construction, a = 0)."""
    surf = spline_surface(*break_spline(*closed_grid(points, s, closed, L), t, bounds))
    return [BRepBuilderAPI_MakeFace(pc, 1e-7).Face() for pc in split_at_breaks(surf, bounds)]


def measured_increase(patches: list, before: list) -> np.ndarray:
    """Per paving, the area (mm², OCCT ``BRepGProp``, adaptive to :data:`GPROP_EPS`) of the output's piece faces ``patches``
    less that of the same pieces through the undisplaced grid ``before`` (both lists side by
    side, pavings in order within each side)."""  # noqa: E501
    n = len(before[0])
    after = np.array([surface_area(f, GPROP_EPS) for f in patches]).reshape(-1, n)
    base = np.array([[surface_area(f, GPROP_EPS) for f in side] for side in before])
    return (after - base).sum(axis=0)
