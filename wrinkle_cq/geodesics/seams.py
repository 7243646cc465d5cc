"""Where a geodesic meets a face's trim and carries on into the neighbour (paper Fig. 7),
shared by both tracers (:mod:`wrinkle_cq.geodesics.tracer`, :mod:`wrinkle_cq.geodesics.euler`).

* :func:`first_crossing`: the first boundary chord a uv step p0 -> p1 crosses;
* :func:`pcurve_foot`: the point of an edge's pcurve nearest a uv point (Newton);
* :func:`cross_edge`: the neighbour face, the point's uv there and the outgoing direction
  ``d2 = (d1.t) t + sqrt(1 - (d1.t)^2) b2`` (the component along the edge tangent t kept, the
  rest turned into the neighbour's tangent plane, heading into it);
* :func:`metric_solve`: a 3D tangent vector as uv components, ``(E F; F G) x = (d.Su, d.Sv)``.
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.gp import gp_Pnt2d, gp_Vec2d
from OCP.TopAbs import TopAbs_REVERSED

from ..geometry import differential as dg
from ..geometry.shell import Shell


def metric_solve(su, sv, d):
    """uv vector (n, 2) whose image ``Su a + Sv b`` is the tangential part of 3D ``d``."""
    E, F, G = dg.first_fundamental_form(su, sv)
    r1, r2 = dg.dot(su, d), dg.dot(sv, d)
    det = E * G - F * F
    return np.column_stack([(G * r1 - F * r2) / det, (E * r2 - F * r1) / det])


def pcurve_foot(c2, uv, t0, first, last, iters: int = 30):
    """Parameter t of the pcurve point nearest uv (Newton from t0), its point and derivative."""
    t = float(np.clip(t0, first, last))
    p, d1, d2 = gp_Pnt2d(), gp_Vec2d(), gp_Vec2d()
    for _ in range(iters):
        c2.D2(t, p, d1, d2)
        r = np.array([p.X() - uv[0], p.Y() - uv[1]])
        t1 = np.array([d1.X(), d1.Y()])
        g = r @ t1
        hess = t1 @ t1 + r @ np.array([d2.X(), d2.Y()])
        if hess <= 0:
            hess = t1 @ t1
        t_new = float(np.clip(t - g / max(hess, 1e-300), first, last))
        if abs(t_new - t) <= 1e-15 * max(1.0, abs(t)):
            t = t_new
            break
        t = t_new
    c2.D1(t, p, d1)
    return t, np.array([p.X(), p.Y()]), np.array([d1.X(), d1.Y()])


def cross_edge(shell: Shell, fi: int, uv, d1, edge, t):
    """Carry a geodesic across a boundary edge of face ``fi`` (paper Fig. 7).

    Parameters
    ----------
    uv : (2,) the crossing point on face fi (on the edge); d1 : (3,) unit incoming direction;
    edge : the face's oriented ``TopoDS_Edge``; t : edge parameter of the crossing point.

    Returns
    -------
    ``(gi, uv_g, d2)``: the neighbour face, the point's uv on it (the neighbour's pcurve at
    t, refined by Newton projection of the 3D point) and the outgoing unit direction
    ``d2 = (d1.t) t + sqrt(1 - (d1.t)^2) b2``; ``None`` at a free edge.
    """
    ei = shell.edge_index(edge)
    nbrs = shell.neighbours(fi, ei)
    if not nbrs:
        return None
    fs_f = shell.surface(fi)
    uv = np.asarray(uv, dtype=float)
    Df = fs_f.derivatives(uv[:1], uv[1:], 1)
    P = Df[0, 0, 0]
    c2f = BRep_Tool.CurveOnSurface_s(edge, fs_f.face, 0.0, 0.0)
    q, dq = gp_Pnt2d(), gp_Vec2d()
    c2f.D1(t, q, dq)
    T = dq.X() * Df[1, 0, 0] + dq.Y() * Df[0, 1, 0]
    T /= np.linalg.norm(T)
    d1 = np.asarray(d1, dtype=float)
    b1 = d1 - np.dot(d1, T) * T  # the part of d1 leaving face fi across the edge
    b1 /= max(np.linalg.norm(b1), 1e-300)
    best = None
    for gi in nbrs:  # several at a non-manifold edge: the smoothest continuation wins
        uvg, b2 = _into_neighbour(shell, fi, gi, ei, edge, t, P, T)
        score = float(np.dot(b1, b2))
        if best is None or score > best[0]:
            best = (score, gi, uvg, b2)
    _, gi, uvg, b2 = best
    tc = float(np.clip(np.dot(d1, T), -1.0, 1.0))
    d2 = tc * T + np.sqrt(max(0.0, 1.0 - tc * tc)) * b2
    return gi, uvg, d2 / np.linalg.norm(d2)


def _into_neighbour(shell: Shell, fi: int, gi: int, ei: int, edge, t: float, P, T):
    """uv of the seam point P on face gi and the unit vector of gi's tangent plane,
    orthogonal to the edge tangent T, that points into gi."""
    fs_g = shell.surface(gi)
    orient = None
    if gi == fi:  # seam of a periodic face: the other pcurve of the same edge
        from OCP.TopAbs import TopAbs_FORWARD

        orient = TopAbs_REVERSED if edge.Orientation() == TopAbs_FORWARD else TopAbs_FORWARD
    c2g, _, _ = shell.pcurve(ei, gi, orient)
    q, dq = gp_Pnt2d(), gp_Vec2d()
    c2g.D1(t, q, dq)
    uvg = fs_g.project(P[None, :], np.array([[q.X(), q.Y()]]), classify=False).uv[0]
    D = fs_g.derivatives(uvg[:1], uvg[1:], 1)
    sug, svg = D[1, 0, 0], D[0, 1, 0]
    n2 = np.cross(sug, svg)
    n2 /= np.linalg.norm(n2)
    b2 = np.cross(n2, T)
    b2 /= np.linalg.norm(b2)
    # b2 must head into the neighbour: compare with the pcurve's inward normal in uv
    inward = shell.interior_side(ei, gi, orient) * np.array([-dq.Y(), dq.X()])
    duv = metric_solve(sug[None], svg[None], b2[None])[0]
    if np.dot(duv, inward) < 0:
        b2 = -b2
    return uvg, b2


def chord_intersections(p0, p1, a, b):
    """Intersections of the uv segment p0 -> p1 with chords (a_i, b_i): ``lam`` along p0p1,
    ``mu`` along each chord, and whether they meet (both in [0, 1], 1e-9 slack)."""
    d = p1 - p0
    e = b - a
    den = d[0] * e[:, 1] - d[1] * e[:, 0]
    w = a - p0
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / den
        mu = (w[:, 0] * d[1] - w[:, 1] * d[0]) / den
    ok = np.isfinite(lam) & (lam >= -1e-9) & (lam <= 1 + 1e-9) & (mu >= -1e-9) & (mu <= 1 + 1e-9)
    return lam, mu, ok


def first_crossing(p0, p1, a, b):
    """First chord segment (a_i, b_i) crossed by p0 -> p1: (index, lambda on p0p1, mu on the chord)."""
    lam, mu, ok = chord_intersections(p0, p1, a, b)
    # a step that starts on the boundary (just crossed a seam) crosses the edge it starts on at
    # lambda ~ 0: prefer a crossing further along
    later = ok & (lam > 1e-7)
    if np.any(later):
        ok = later
    if not np.any(ok):
        # the chord may miss the polygon near a vertex: take the nearest chord to p1
        dist = _point_segment_distance(p1, a, b)
        j = int(np.argmin(dist))
        ab = b[j] - a[j]
        muj = float(np.clip(np.dot(p1 - a[j], ab) / max(np.dot(ab, ab), 1e-300), 0, 1))
        return j, 1.0, muj
    j = np.flatnonzero(ok)[np.argmin(lam[ok])]
    return int(j), float(lam[j]), float(np.clip(mu[j], 0, 1))


def _point_segment_distance(p, a, b):
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)
