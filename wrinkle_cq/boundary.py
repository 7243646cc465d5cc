"""The boundary curve C of a wrinkle: an edge chain of the shell, parameterised by arc length.

Conventions (DESIGN.md)
-----------------------
* ``s`` is arc length in mm from the chain's first vertex, ``L`` the total length,
  ``T`` the unit tangent in the chain's direction.
* ``left`` is the direction ``N x T`` (left of the curve seen from the normal's side),
  ``right`` is ``T x N`` (the paper's first step ``C'_0 x N_0``), where ``N`` is the
  oriented normal of the face the geodesic starts on.
* ``auto`` takes, for a free edge, the side that goes into the surface. An interior
  edge (two faces) has no automatic side: say ``left`` or ``right``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.GCPnts import GCPnts_AbscissaPoint
from OCP.gp import gp_Pnt, gp_Vec

from .errors import ParameterError, ShapeError
from .shell import EdgeChain, Shell

SIDES = ("auto", "left", "right")


def _xyz(p) -> np.ndarray:
    return np.array([p.X(), p.Y(), p.Z()], dtype=float)


@dataclass
class BoundarySample:
    """Points of C at arc lengths ``s``: point (n,3) mm, tangent T (n,3), chain position
    ``k`` (n,) of the edge, its index ``edge`` (n,) in the shell and edge parameter ``t`` (n,)."""

    s: np.ndarray
    point: np.ndarray
    tangent: np.ndarray
    k: np.ndarray
    edge: np.ndarray
    t: np.ndarray


@dataclass
class StartFrame:
    """Where geodesics leave C: face (n,), uv (n,2), point (n,3), normal N (n,3), tangent T
    (n,3) and the unit start direction (n,3) orthogonal to T in the face's tangent plane."""

    s: np.ndarray
    face: np.ndarray
    uv: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    direction: np.ndarray


class Boundary:
    """The curve C along an edge chain of a shell (edges: indices or edge objects, any order)."""

    def __init__(self, shell: Shell, edges: Sequence[Any]):
        self.shell = shell
        self.chain: EdgeChain = shell.chain(edges)
        self._curves = [BRepAdaptor_Curve(shell.edges[e]) for e in self.chain.edges]
        self.lengths = np.array([GCPnts_AbscissaPoint.Length_s(c) for c in self._curves])
        if np.any(self.lengths <= 0):
            raise ShapeError("the boundary chain has an edge of zero length")
        self.offsets = np.concatenate([[0.0], np.cumsum(self.lengths)])
        self.length = float(self.offsets[-1])

    @property
    def closed(self) -> bool:
        return self.chain.closed

    def equispaced(self, count: int) -> np.ndarray:
        """``count`` arc lengths, equispaced; both ends for an open chain, the end omitted
        for a closed loop (it is the start)."""
        if count < 1:
            raise ParameterError(f"count must be >= 1, got {count}")
        if self.closed:
            return np.arange(count) * (self.length / count)
        if count == 1:
            return np.array([0.5 * self.length])
        return np.linspace(0.0, self.length, count)

    def sample(self, s) -> BoundarySample:
        """Points and unit tangents of C at arc lengths ``s`` (exact, via ``GCPnts_AbscissaPoint``)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if self.closed:
            s = np.mod(s, self.length)
        elif np.any((s < -1e-9) | (s > self.length + 1e-9)):
            raise ParameterError(f"arc length outside [0, {self.length:.6g}] mm")
        k = np.clip(np.searchsorted(self.offsets, s, side="right") - 1, 0, len(self.lengths) - 1)
        pts, tans, ts = np.empty((s.size, 3)), np.empty((s.size, 3)), np.empty(s.size)
        p, d1 = gp_Pnt(), gp_Vec()
        for i, (si, ki) in enumerate(zip(s, k)):
            c = self._curves[ki]
            fwd = self.chain.forward[ki]
            local = min(max(si - self.offsets[ki], 0.0), self.lengths[ki])
            if fwd:
                t = GCPnts_AbscissaPoint(c, local, c.FirstParameter()).Parameter() if local > 0 else c.FirstParameter()
            else:
                t = GCPnts_AbscissaPoint(c, -local, c.LastParameter()).Parameter() if local > 0 else c.LastParameter()
            c.D1(t, p, d1)
            tan = _xyz(d1)
            tan /= np.linalg.norm(tan)
            pts[i], tans[i], ts[i] = _xyz(p), tan if fwd else -tan, t
        edge = np.array([self.chain.edges[i] for i in k])
        return BoundarySample(s, pts, tans, k, edge, ts)

    # -- start frames ----------------------------------------------------------------

    def _inward(self, ei: int, fi: int, t: float):
        """uv on face fi at edge parameter t, and the unit 3D direction into fi orthogonal to C."""
        surf = self.shell.surface(fi)
        c2, _, _ = self.shell.pcurve(ei, fi)
        p2 = c2.Value(t)
        uv = np.array([p2.X(), p2.Y()])
        from OCP.gp import gp_Pnt2d, gp_Vec2d

        q, dq = gp_Pnt2d(), gp_Vec2d()
        c2.D1(t, q, dq)
        duv = np.array([dq.X(), dq.Y()])
        nuv = np.array([-duv[1], duv[0]]) / max(np.linalg.norm(duv), 1e-300)
        u0, u1, v0, v1 = surf.uv_bounds
        eps = 1e-6 * max(u1 - u0, v1 - v0)
        ins = surf.inside(np.array([uv[0] + eps * nuv[0], uv[0] - eps * nuv[0]]),
                          np.array([uv[1] + eps * nuv[1], uv[1] - eps * nuv[1]]))
        if ins[0] == ins[1]:
            raise ShapeError(f"cannot tell which side of edge {ei} face {fi} lies on")
        sgn = 1.0 if ins[0] else -1.0
        D = surf.derivatives(uv[:1], uv[1:], 1)
        into = sgn * (nuv[0] * D[1, 0, 0] + nuv[1] * D[0, 1, 0])
        return uv, into

    def start_frames(self, s, side: str = "auto") -> StartFrame:
        """Start face, uv and direction of geodesics leaving C at ``s`` into ``side``."""
        if side not in SIDES:
            raise ParameterError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
        b = self.sample(s)
        n = b.s.size
        face = np.empty(n, dtype=int)
        uv = np.empty((n, 2))
        direction = np.empty((n, 3))
        normal = np.empty((n, 3))
        for i in range(n):
            ei, T = int(b.edge[i]), b.tangent[i]
            faces = [f for f in self.shell.edge_faces[ei]]
            cands = []
            for fi in faces:
                uvf, into = self._inward(ei, fi, float(b.t[i]))
                Nf = self.shell.surface(fi).normal(uvf[:1], uvf[1:])[0]
                left = np.cross(Nf, T)
                cands.append((fi, uvf, Nf, left, float(np.dot(into, left))))
            if side == "auto":
                if len(cands) != 1:
                    raise ParameterError(
                        f"edge {ei} is an interior edge (faces {faces}): side 'auto' is only for free edges; "
                        "choose side='left' or 'right'")
                fi, uvf, Nf, left, sgn = cands[0]
                d = left if sgn > 0 else -left
            else:
                want = 1.0 if side == "left" else -1.0
                pick = [c for c in cands if c[4] * want > 0]
                if not pick:
                    raise ParameterError(f"there is no surface on the {side} of edge {ei} (a free edge); "
                                         f"use side='auto' or the other side")
                fi, uvf, Nf, left, _ = pick[0]
                d = want * left
            face[i], uv[i], normal[i] = fi, uvf, Nf
            direction[i] = d / np.linalg.norm(d)
        return StartFrame(b.s, face, uv, b.point, normal, b.tangent, direction)
