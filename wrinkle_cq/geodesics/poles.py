"""Poles: carrying a geodesic through a point where a face's parametrisation collapses.

A **pole** is the vertex of a degenerated edge: a sphere's pole, the collapsed toe or heel
end of a lofted last, the apex of a cone. The surface is smooth there, but its (u, v) are
not: ``Su`` vanishes, the Christoffel symbols diverge like 1/distance, and the geodesic
equation in (u, v) cannot be integrated into or through the point (a meridian stops on the
degenerated edge; a geodesic passing at 1e-9 mm takes ever smaller steps, and the parameter
along the collapsed edge picks up rounding errors that turn into errors of direction).

Both tracers (numpy and compiled) therefore

1. keep every step out of the pole's ball: a step from distance d of a pole is at most
   ``d - radius / 2`` long, so no stage of the (u, v) integration comes nearer than
   ``radius / 2``;
2. stop a geodesic that ends a step within ``radius`` of a pole (or lands on its degenerated
   edge) and **hop** across the ball (:func:`hop`): the geodesic equation in 3D,
   ``X'' = II(X', X') N(X)`` (Gauss's formula: a geodesic's acceleration is normal to the
   surface), integrated by DOP853 (SciPy, rtol 1e-10) with the normal and the second
   fundamental form taken at the foot of X on the faces around the pole (they are smooth
   there: only the chart is singular), until it leaves the ball of radius ``2 radius``;
3. go on in (u, v) from there on whichever face around the pole holds the exit point.

``radius`` is ``1e-4`` of the shell's size (0.017 mm on a 50 mm sphere). A meridian of a
sphere, analytic or NURBS, goes over the pole onto the opposite meridian and reaches the
antipode to 1e-9 mm.

A pole where the surface is **not** smooth (the apex of a cone; a loft from a point, such as a
lofted toe, is one: its normals around the point differ) has no tangent plane and no unique
continuation. There the geodesic leaves the ball along the *straightest* direction (Polthier &
Schmies, "Straightest geodesics on polyhedral surfaces", 1998): the directions out of the apex,
swept once around, span its total angle Theta (2 pi at a smooth point); the geodesic goes on
along the direction Theta / 2 from the one it came in by, so that the angle on either side is
the same. For Theta = 2 pi that is straight on, the smooth rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.TopAbs import TopAbs_FACE, TopAbs_VERTEX
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

from ..geometry.sewing import model_size
from ..geometry.topology import list_items

RADIUS_REL = 1e-4  # the pole ball's radius as a fraction of the shell's size (bounding-box diagonal)


@dataclass
class Pole:
    """A pole: its ``point`` (mm), the ``faces`` around it (every face with that vertex), and
    per face the degenerated ``edges`` (indices) that collapse to it. ``directions`` (m, 3):
    the unit directions out of the pole, in order around it, ``angle`` (m,) the angle swept up
    to each (from 0; ``total`` the whole turn, Theta), ``conical``: the surface is not smooth
    there (its normals around the pole differ by more than 1e-3 rad)."""

    point: np.ndarray
    faces: list
    edges: dict
    directions: np.ndarray = None
    angle: np.ndarray = None
    total: float = 2 * np.pi
    conical: bool = False


@dataclass
class Poles:
    """The poles of a shell: ``items`` (list of :class:`Pole`), ``radius`` (mm) of the ball a
    geodesic hops over, ``of_face[f]`` the indices of the poles on face f."""

    items: list
    radius: float
    of_face: dict

    def near(self, face: int, point) -> int:
        """Index of a pole of ``face`` within ``radius`` of ``point`` (3,), or -1."""
        for k in self.of_face.get(int(face), ()):
            if np.linalg.norm(np.asarray(point, dtype=float) - self.items[k].point) < self.radius:
                return k
        return -1


def shell_poles(shell) -> Poles:
    """The poles of a :class:`~wrinkle_cq.geometry.shell.Shell` (found once, cached on it)."""
    cache = shell.__dict__
    if "_poles" in cache:
        return cache["_poles"]
    anc = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shell.shape, TopAbs_VERTEX, TopAbs_FACE, anc)
    by_vertex: dict[int, Pole] = {}
    for ei in range(shell.n_edges):
        if not shell.is_degenerated(ei):
            continue
        v = TopExp.FirstVertex_s(shell.edges[ei])
        key = anc.FindIndex(v)
        if key == 0:
            continue
        if key not in by_vertex:
            p = BRep_Tool.Pnt_s(v)
            faces = sorted({shell.face_index(TopoDS.Face_s(f)) for f in list_items(anc.FindFromIndex(key))})
            by_vertex[key] = Pole(np.array([p.X(), p.Y(), p.Z()]), faces, {})
        for fi in shell.edge_faces[ei]:
            by_vertex[key].edges.setdefault(fi, []).append(ei)
    items = list(by_vertex.values())
    size = max(model_size(shell.shape), 1.0)
    for pole in items:
        _fan_of_directions(shell, pole, 1e-6 * size)
    of_face: dict[int, list[int]] = {}
    for k, pole in enumerate(items):
        for fi in pole.faces:
            of_face.setdefault(fi, []).append(k)
    poles = Poles(items, RADIUS_REL * size, of_face)
    cache["_poles"] = poles
    return poles


def _fan_of_directions(shell, pole: Pole, delta: float) -> None:
    """Fill ``pole.directions``, ``angle``, ``total`` and ``conical``: the directions out of the
    pole along each degenerated edge (the derivative across it, into the face), sorted around the
    pole; the normals ``delta`` mm out along them tell a smooth pole from an apex."""
    from OCP.gp import gp_Pnt2d, gp_Vec2d

    dirs, normals = [], []
    q, dq = gp_Pnt2d(), gp_Vec2d()
    for fi, edges in pole.edges.items():
        fs = shell.surface(fi)
        for ei in edges:
            c2, first, last = shell.pcurve(ei, fi)
            side = shell.interior_side(ei, fi)
            for t in np.linspace(first, last, 257):
                c2.D1(float(t), q, dq)
                n = np.array([-side * dq.Y(), side * dq.X()])
                n /= max(np.linalg.norm(n), 1e-300)
                D = fs.derivatives(np.array([q.X()]), np.array([q.Y()]), 1)
                d = n[0] * D[1, 0, 0] + n[1] * D[0, 1, 0]
                speed = np.linalg.norm(d)
                if speed <= 0:
                    continue
                dirs.append(d / speed)
                uv = np.array([q.X(), q.Y()]) + n * delta / speed
                normals.append(fs.normal(uv[:1], uv[1:])[0])
    if len(dirs) < 3:
        return
    dirs, normals = np.array(dirs), np.array(normals)
    axis = normals.mean(axis=0)
    axis /= max(np.linalg.norm(axis), 1e-300)
    e1 = dirs[0] - (dirs[0] @ axis) * axis
    e1 /= max(np.linalg.norm(e1), 1e-300)
    e2 = np.cross(axis, e1)
    order = np.argsort(np.arctan2(dirs @ e2, dirs @ e1))
    dirs = dirs[order]
    keep = np.concatenate([[True], np.linalg.norm(np.diff(dirs, axis=0), axis=1) > 1e-12])
    dirs = dirs[keep]
    steps = np.arccos(np.clip(np.sum(dirs * np.roll(dirs, -1, axis=0), axis=1), -1.0, 1.0))
    pole.directions = dirs
    pole.angle = np.concatenate([[0.0], np.cumsum(steps[:-1])])
    pole.total = float(steps.sum())
    pole.conical = bool(np.max(np.arccos(np.clip(normals @ axis, -1.0, 1.0))) > 1e-3)


def _straightest(pole: Pole, incoming) -> np.ndarray:
    """The unit direction out of the pole at half its total angle from ``incoming`` (the unit
    direction from the pole back along the arriving geodesic), interpolated on the fan."""
    k = int(np.argmax(pole.directions @ incoming))
    theta = (pole.angle[k] + 0.5 * pole.total) % pole.total
    j = int(np.searchsorted(pole.angle, theta, side="right") - 1)
    a, b = pole.directions[j], pole.directions[(j + 1) % len(pole.directions)]
    span = (pole.angle[j + 1] if j + 1 < len(pole.angle) else pole.total) - pole.angle[j]
    w = 0.0 if span <= 0 else (theta - pole.angle[j]) / span
    d = (1 - w) * a + w * b
    return d / np.linalg.norm(d)


def _edge_samples(shell, fi: int, pole: Pole):
    """Along face fi's degenerated edges at the pole (129 points each, cached on the pole): uv,
    the unit inward normal in uv, the unit 3D direction out of the pole and its speed."""
    from OCP.gp import gp_Pnt2d, gp_Vec2d

    cache = pole.__dict__.setdefault("_samples", {})
    if fi in cache:
        return cache[fi]
    q, dq = gp_Pnt2d(), gp_Vec2d()
    fs = shell.surface(fi)
    parts = []
    for ei in pole.edges.get(fi, ()):
        c2, first, last = shell.pcurve(ei, fi)
        side = shell.interior_side(ei, fi)
        ts = np.linspace(first, last, 129)
        uv, nin = np.empty((len(ts), 2)), np.empty((len(ts), 2))
        for i, t in enumerate(ts):
            c2.D1(float(t), q, dq)
            uv[i] = q.X(), q.Y()
            nin[i] = -side * dq.Y(), side * dq.X()
        nin /= np.maximum(np.linalg.norm(nin, axis=1), 1e-300)[:, None]
        D = fs.derivatives(uv[:, 0], uv[:, 1], 1)
        out = nin[:, :1] * D[1, 0] + nin[:, 1:] * D[0, 1]
        speed = np.linalg.norm(out, axis=1)
        parts.append((uv, nin, out / np.maximum(speed, 1e-300)[:, None], speed))
    cache[fi] = parts
    return parts


def _guess(shell, fi: int, pole: Pole, target) -> np.ndarray | None:
    """A uv guess on face fi for a point ``target`` near the pole: along the degenerated
    edge's pcurve, the parameter whose direction out of the pole (the derivative across the
    edge, into the face) points most towards ``target``, stepped in by the distance."""
    parts = _edge_samples(shell, fi, pole)
    if not parts:
        return None
    w = np.asarray(target, dtype=float) - pole.point
    dist = float(np.linalg.norm(w))
    w = w / max(dist, 1e-300)
    best = None
    for uv, nin, out, speed in parts:
        score = out @ w
        i = int(np.argmax(score))
        if best is None or score[i] > best[0]:
            best = (float(score[i]), uv[i] + nin[i] * dist / max(speed[i], 1e-300))
    return None if best is None else best[1]


def step_limit(poles: Poles, face: int, point) -> float:
    """The longest step (mm) from ``point`` on ``face`` that stays ``radius / 2`` outside every
    pole ball of the face (inf without poles; only binds outside the ball)."""
    lim = np.inf
    for k in poles.of_face.get(int(face), ()):
        d = float(np.linalg.norm(np.asarray(point, dtype=float) - poles.items[k].point))
        if d > poles.radius:
            lim = min(lim, d - 0.5 * poles.radius)
    return lim


class _Foot:
    """The foot of 3D points near a pole on the faces around it: Newton from the last foot on
    each face and from :func:`_guess` (the side of the pole the point is on: a point past the
    pole is half a turn away in the collapsed parameter), the nearest that lies inside."""

    def __init__(self, shell, pole: Pole):
        self.shell, self.pole = shell, pole
        self.last: dict = {}

    def __call__(self, X):
        X = np.asarray(X, dtype=float)
        if self.last:  # fast path: Newton from the last foot on the face it was on
            fi, g = self.last["face"], self.last[self.last["face"]]
            fs = self.shell.surface(fi)
            pr = fs.project(X[None, :], g[None, :])
            if pr.converged[0] and pr.inside[0] and not _singular(fs, pr.uv)[0]:
                self.last[fi] = pr.uv[0]
                return fi, pr.uv[0]
        best = None
        for fi in self.pole.faces:
            fs = self.shell.surface(fi)
            seeds = [g for g in (self.last.get(fi), _guess(self.shell, fi, self.pole, X)) if g is not None]
            if not seeds:
                continue
            pr = fs.project(np.repeat(X[None, :], len(seeds), axis=0), np.array(seeds) if seeds else None)
            # a foot on the collapsed edge itself (Newton stuck at the pole) only as the last resort
            regular = ~_singular(fs, pr.uv)
            for k in range(len(pr.uv)):
                if pr.converged[k] and pr.inside[k]:
                    key = (not regular[k], float(pr.distance[k]))
                    if best is None or key < best[0]:
                        best = (key, fi, pr.uv[k])
        if best is None:
            return None
        self.last[best[1]] = best[2]
        self.last["face"] = best[1]
        return best[1:]


def hop(shell, point, tangent, pole_index: int, max_length: float = np.inf):
    """Carry a geodesic at ``point`` (3,) with unit ``tangent`` (3,), within the ball of pole
    ``pole_index``, across the pole (see the module docstring); at most ``max_length`` mm (a
    geodesic that ends inside the ball ends there).

    Returns ``(face, uv, direction, length)``: where it goes on (face index, uv, unit 3D
    tangent) and the arc length of the hop (mm); ``None`` when the faces around the pole do not
    hold the path (the pole is on a free boundary)."""
    from scipy.integrate import solve_ivp

    poles = shell_poles(shell)
    pole = poles.items[pole_index]
    foot = _Foot(shell, pole)
    r_out = 2.0 * poles.radius
    X0 = np.asarray(point, dtype=float)
    T0 = np.asarray(tangent, dtype=float)
    T0 = T0 / np.linalg.norm(T0)
    if pole.conical and pole.directions is not None:
        return _hop_straightest(shell, pole, foot, X0, T0, r_out, max_length)
    failed = []
    last_kappa = []
    calls = [0]

    def rhs(_, y):
        X, V = y[:3], y[3:]
        calls[0] += 1
        if calls[0] > 2000:  # (not a smooth point after all: stop, the straightest rule follows)
            raise _Stiff
        res = _normal_curvature(shell, foot, X, V)
        if res is None:
            failed.append(True)
            return np.concatenate([V, np.zeros(3)])
        kappa, N, singular = res
        if singular:  # exactly on the pole the chart has no metric; kappa is continuous there:
            if last_kappa:  # its value a stage before, or just beside the pole along V
                kappa = last_kappa[-1]
            else:
                beside = _normal_curvature(shell, foot, X + 1e-3 * poles.radius * V / max(np.linalg.norm(V), 1e-300), V)
                kappa = 0.0 if beside is None else beside[0]
        else:
            last_kappa.append(kappa)
        return np.concatenate([V, kappa * N])

    def leave(_, y):
        return np.linalg.norm(y[:3] - pole.point) - r_out

    leave.terminal, leave.direction = True, 1.0
    span = min(float(max_length), 8.0 * r_out)
    if span <= 0:
        return None
    try:
        sol = solve_ivp(
            rhs,
            (0.0, span),
            np.concatenate([X0, T0]),
            method="DOP853",
            rtol=1e-10,
            atol=1e-14 * max(1.0, poles.radius),
            events=leave,
            dense_output=False,
        )
    except _Stiff:
        sol = None
    if sol is None or failed or sol.status < 0:
        if pole.directions is None:
            return None
        return _hop_straightest(shell, pole, foot, X0, T0, r_out, max_length)
    length = float(sol.t[-1])
    X, V = sol.y[:3, -1], sol.y[3:, -1]
    at = foot(X)
    if at is None:
        return None
    fi, uv = at
    N = shell.surface(fi).normal(uv[:1], uv[1:])[0]
    d = V - (V @ N) * N
    return fi, uv, d / np.linalg.norm(d), length


def _normal_curvature(shell, foot, X, V):
    """(kappa, N, singular): II(V, V) (V unit) and the normal at the foot of X on the shell
    (``foot``: a pole's :class:`_Foot`); None where X has no foot."""
    at = foot(X)
    if at is None:
        return None
    fi, uv = at
    fs = shell.surface(fi)
    D = fs.derivatives(uv[:1], uv[1:], 2)
    su, sv = D[1, 0], D[0, 1]
    n = np.cross(su[0], sv[0])
    area = float(np.linalg.norm(n))
    scale = float(su[0] @ su[0] + sv[0] @ sv[0])
    if area * area <= 1e-24 * scale * scale:
        return 0.0, fs.normal(uv[:1], uv[1:])[0], True
    n = (-n if fs.reversed else n) / area
    a, b = _metric(su, sv, V)
    L, M, N = float(D[2, 0, 0] @ n), float(D[1, 1, 0] @ n), float(D[0, 2, 0] @ n)
    return L * a * a + 2 * M * a * b + N * b * b, n, False


class _Stiff(Exception):
    """The 3D geodesic equation would not settle in the ball (the point is not smooth)."""


def _hop_straightest(shell, pole: Pole, foot, X, T, r_out: float, max_length: float):
    """The hop over an apex by the straightest rule (module docstring): in along the arriving
    geodesic to the apex, out along the direction half the apex's total angle away."""
    rel = X - pole.point
    dist = float(np.linalg.norm(rel))
    incoming = rel / dist if dist > 1e-9 * r_out else -T
    out = _straightest(pole, incoming)
    room = float(max_length) - dist
    Y0 = pole.point + max(min(r_out, room), 1e-3 * r_out) * out
    at = foot(Y0)
    if at is None:
        return None
    fi, uv = at
    fs = shell.surface(fi)
    Y = fs.point(uv[:1], uv[1:])[0]
    N = fs.normal(uv[:1], uv[1:])[0]
    d = out - (out @ N) * N
    return fi, uv, d / np.linalg.norm(d), dist + float(np.linalg.norm(Y - pole.point))


def _singular(fs, uv) -> np.ndarray:
    """Where |Su x Sv| vanishes (the rule of FaceSurface.sample), for uv (n, 2)."""
    D = fs.derivatives(uv[:, 0], uv[:, 1], 1)
    su, sv = D[1, 0], D[0, 1]
    area2 = np.sum(np.cross(su, sv) ** 2, axis=1)
    scale = np.sum(su * su, axis=1) + np.sum(sv * sv, axis=1)
    return area2 <= 1e-24 * scale * scale


def _metric(su, sv, V):
    """(a, b) with a Su + b Sv the tangential part of V (one point)."""
    E, F, G = float(su[0] @ su[0]), float(su[0] @ sv[0]), float(sv[0] @ sv[0])
    r1, r2 = float(su[0] @ V), float(sv[0] @ V)
    det = E * G - F * F
    if det <= 0:
        return 0.0, 0.0
    return (G * r1 - F * r2) / det, (E * r2 - F * r1) / det
