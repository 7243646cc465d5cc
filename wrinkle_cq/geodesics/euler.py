"""The paper's geodesic algorithm (§3, Figs. 5-7), kept as the baseline.

Step ``h`` along the current direction in the tangent plane, project the point back
onto the face with Newton (``ShapeAnalysis_Surface.NextValueOfUV`` from the previous
uv), halve the step while the projection distance exceeds ``proj_tol``; the next
direction is the previous chord projected into the new tangent plane,
``-N x (N x (C_i - C_{i-1}))``. Leaving the face: bisection of the step to the
boundary, then :func:`wrinkle_cq.geodesics.seams.cross_edge` (paper Fig. 7).

This method is **first order**: the end-point error falls linearly with the step.
It runs per point with OCP calls in a Python loop — it is the reference for speed
comparisons, not for accuracy (use ``method="rk"``).
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec
from OCP.ShapeAnalysis import ShapeAnalysis_Surface
from OCP.TopAbs import TopAbs_IN, TopAbs_ON, TopAbs_REVERSED

from ..geometry.shell import Shell
from .defaults import EULER_STEP
from .fan import STOP_FREE, STOP_LENGTH, Geodesic
from .seams import cross_edge, first_crossing, pcurve_foot


class _FaceOps:
    """Per-point OCP operations on one face (what the paper's implementation calls)."""

    def __init__(self, shell: Shell, fi: int):
        face = shell.faces[fi]
        self.fs = shell.surface(fi)
        self.sas = ShapeAnalysis_Surface(BRep_Tool.Surface_s(face))
        self.ad = BRepAdaptor_Surface(face)
        self.cls = BRepTopAdaptor_FClass2d(face, 1e-9)
        self.flip = face.Orientation() == TopAbs_REVERSED
        self._p, self._du, self._dv = gp_Pnt(), gp_Vec(), gp_Vec()

    def project(self, uv, Q, tol):
        r = self.sas.NextValueOfUV(gp_Pnt2d(float(uv[0]), float(uv[1])), gp_Pnt(*map(float, Q)), tol, -1.0)
        return np.array([r.X(), r.Y()])

    def point_normal(self, uv):
        self.ad.D1(float(uv[0]), float(uv[1]), self._p, self._du, self._dv)
        n = np.cross([self._du.X(), self._du.Y(), self._du.Z()], [self._dv.X(), self._dv.Y(), self._dv.Z()])
        n /= np.linalg.norm(n)
        return np.array([self._p.X(), self._p.Y(), self._p.Z()]), -n if self.flip else n

    def inside(self, uv):
        u, v = self.fs.wrap_uv(np.array([uv[0]]), np.array([uv[1]]))
        return self.cls.Perform(gp_Pnt2d(float(u[0]), float(v[0]))) in (TopAbs_IN, TopAbs_ON)


def _on_face(o: _FaceOps, uvx) -> bool:
    """Inside the trim and off its boundary: a projection clamped onto the surface's own edge
    counts as having left the face."""
    if not o.inside(uvx):
        return False
    u0, u1, v0, v1 = o.fs.uv_bounds
    return o.fs.boundary_distance(uvx[0], uvx[1])[0] > 1e-12 * max(u1 - u0, v1 - v0)


def _boundary_edge(o: _FaceOps, uv):
    """The edge of the face a boundary point uv is on, and its pcurve parameter there: the
    boundary chord nearest the point, then the foot on its pcurve."""
    a_seg, b_seg, e_seg, ta, tb, edges = o.fs.boundary_segments()
    uw = np.array(o.fs.wrap_uv(np.array([uv[0]]), np.array([uv[1]]))).ravel()
    seg, _, mu = first_crossing(uw, uw + 1e-9 * (uw - uw), a_seg, b_seg)
    edge = edges[e_seg[seg]]
    c2 = BRep_Tool.CurveOnSurface_s(edge, o.fs.face, 0.0, 0.0)
    first, last = BRep_Tool.Range_s(edge, o.fs.face)
    t, _, _ = pcurve_foot(c2, uw, ta[seg] + mu * (tb[seg] - ta[seg]), first, last)
    return edge, t


def _projected_step(o: _FaceOps, uv, P, d, h, proj_tol, min_step):
    """The step from P along d, halved until its projection onto the face lies within
    ``proj_tol`` (mm) of the straight point (or the step is down to ``min_step``):
    ``(uv, point, normal, step)`` of the projection."""
    while True:
        Q = P + h * d
        uvq = o.project(uv, Q, 1e-12)
        Pq, Nq = o.point_normal(uvq)
        if np.linalg.norm(Pq - Q) <= proj_tol or h <= min_step:
            return uvq, Pq, Nq, h
        h *= 0.5


def _to_boundary(o: _FaceOps, uv, P, N, d, h):
    """Bisection of a step of length h that left the face: ``(uv, point, normal)`` of the last
    projection still on it (the start itself if none is)."""
    lo, hi = 0.0, h
    best = (uv.copy(), P.copy(), N.copy())
    for _ in range(48):
        mid = 0.5 * (lo + hi)
        Qm = P + mid * d
        uvm = o.project(uv, Qm, 1e-12)
        Pm, Nm = o.point_normal(uvm)
        if _on_face(o, uvm):
            lo = mid
            best = (uvm, Pm, Nm)
        else:
            hi = mid
    return best


def _chord_direction(chord, N):
    """The chord projected into the tangent plane of normal N, unit length."""
    d = chord - np.dot(chord, N) * N
    d /= np.linalg.norm(d)
    return d


def _geodesic(rec, stop) -> Geodesic:
    """The :class:`Geodesic` of the records ``(face, uv, point, direction, normal, s)``."""
    return Geodesic(
        np.array([r[2] for r in rec]),
        np.array([r[5] for r in rec]),
        np.array([r[1] for r in rec]),
        np.array([r[0] for r in rec]),
        np.array([r[3] for r in rec]),
        np.array([r[4] for r in rec]),
        stop,
    )


def trace_euler(
    shell: Shell,
    fi: int,
    uv,
    d,
    length: float,
    step: float = EULER_STEP,
    proj_tol: float | None = None,
    min_step: float = 1e-7,
):
    """One geodesic by the paper's first-order algorithm; returns a :class:`~wrinkle_cq.geodesics.fan.Geodesic`.

    ``step`` is the largest step (mm); ``proj_tol`` the projection distance above which
    the step is halved (default ``step / 100``).
    """

    proj_tol = step / 100.0 if proj_tol is None else proj_tol
    ops = {}

    def get(f):
        if f not in ops:
            ops[f] = _FaceOps(shell, f)
        return ops[f]

    f = int(fi)
    uv = np.asarray(uv, dtype=float).copy()
    P, N = get(f).point_normal(uv)
    d = _chord_direction(np.asarray(d, dtype=float), N)
    rec = [(f, uv.copy(), P.copy(), d.copy(), N.copy(), 0.0)]
    s, stop = 0.0, STOP_LENGTH
    while s < length - 1e-12:
        o = get(f)
        uvq, Pq, Nq, h = _projected_step(o, uv, P, d, min(step, length - s), proj_tol, min_step)
        if not _on_face(o, uvq):
            uvb, Pb, Nb = _to_boundary(o, uv, P, N, d, h)
            s += float(np.linalg.norm(Pb - P))
            chord = Pb - P
            if np.linalg.norm(chord) > 0:
                d = _chord_direction(chord, Nb)
            P, uv, N = Pb, uvb, Nb
            rec.append((f, uv.copy(), P.copy(), d.copy(), N.copy(), s))
            edge, t = _boundary_edge(o, uv)
            crossed = cross_edge(shell, f, uv, d, edge, t)
            if crossed is None:
                stop = STOP_FREE
                break
            f, uv, d = crossed[0], crossed[1].copy(), crossed[2]
            P, N = get(f).point_normal(uv)
            rec.append((f, uv.copy(), P.copy(), d.copy(), N.copy(), s))
            continue
        chord = Pq - P
        s += float(np.linalg.norm(chord))
        d = _chord_direction(chord, Nq)
        P, uv, N = Pq, uvq, Nq
        rec.append((f, uv.copy(), P.copy(), d.copy(), N.copy(), s))
    return _geodesic(rec, stop)
