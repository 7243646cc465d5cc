"""The boundary curve C of a wrinkle, parameterised by arc length: an edge chain of the shell
(:class:`Boundary`) or a curve kept on the surface (:class:`ProjectedBoundary`); both are a
:class:`BoundaryCurve`, the interface every consumer of C uses.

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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.GCPnts import GCPnts_AbscissaPoint
from OCP.gp import gp_Pnt, gp_Vec

from ..errors import GeometryError, ParameterError, ShapeError
from .curve_eval import CurveEvaluator
from .curves import is_loop, wire_points
from .nearest import nearest_on_shell
from .shell import EdgeChain, Shell

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

SIDES = ("auto", "left", "right")
TOL = 1e-12  # relative tolerance of OCCT's arc-length integration where it is used
CORNER_DEG = 5.0  # C turns by more than this at a vertex of its chain: a corner (see Boundary.corners)


def _xyz(p) -> np.ndarray:
    return np.array([p.X(), p.Y(), p.Z()], dtype=float)


def equispaced(length: float, closed: bool, count: int) -> np.ndarray:
    """``count`` arc lengths (mm) equispaced on a curve of ``length``: both ends for an open
    curve, the end omitted for a closed loop (it is the start)."""
    if count < 1:
        raise ParameterError(f"count must be >= 1, got {count}")
    if closed:
        return np.arange(count) * (length / count)
    if count == 1:
        return np.array([0.5 * length])
    return np.linspace(0.0, length, count)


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


@runtime_checkable
class BoundaryCurve(Protocol):
    """What the fan, the region, the offset curve and the operators use of C (mm, arc length
    ``s`` from C's start): implemented by :class:`Boundary` and :class:`ProjectedBoundary`."""

    shell: Shell
    length: float  #: mm
    closed: bool  #: a loop

    def equispaced(self, count: int) -> np.ndarray:
        """``count`` equispaced arc lengths (mm) on C (:func:`equispaced`)."""

    def sample(self, s: ArrayLike) -> BoundarySample:
        """Points and unit tangents of C at arc lengths ``s``."""

    def start_frames(self, s: ArrayLike, side: str = ...) -> StartFrame:
        """Where geodesics orthogonal to C start at ``s``, towards ``side``."""


class ArcLength:
    """Arc length of one edge's 3D curve and its inverse, vectorised.

    ``length(t)`` = integral of ``|C'|`` from the first parameter: composite 8-point
    Gauss-Legendre on the curve's C^inf pieces (knot spans), each halved until a piece and
    its two halves agree to 1e-15 of the length (adaptive), tabulated once;
    ``parameter(l)`` inverts it by Newton, ``t <- t - (length(t) - l) / |C'(t)|``, with the
    integral from the piece's start in 8 Gauss points. Converges to rounding (1e-13 relative)
    on lines, conics and B-splines (curves :class:`~wrinkle_cq.geometry.curve_eval.CurveEvaluator`
    evaluates in closed form); ``exact`` is False for other kinds (use GCPnts then).
    """

    _X, _W = np.polynomial.legendre.leggauss(8)

    def __init__(self, adaptor):
        from OCP.GeomAbs import GeomAbs_CN
        from OCP.TColStd import TColStd_Array1OfReal

        self.ev = CurveEvaluator(adaptor)
        self.exact = self.ev.closed_form
        a, b = adaptor.FirstParameter(), adaptor.LastParameter()
        n = adaptor.NbIntervals(GeomAbs_CN)
        arr = TColStd_Array1OfReal(1, n + 1)
        adaptor.Intervals(arr, GeomAbs_CN)
        knots = np.unique(np.clip([arr.Value(i) for i in range(1, n + 2)] + [a, b], a, b))
        br = np.unique(np.concatenate([np.linspace(k0, k1, 3) for k0, k1 in zip(knots[:-1], knots[1:])]))
        for _ in range(40):
            mid = 0.5 * (br[:-1] + br[1:])
            whole = self._integral(br[:-1], br[1:])
            halves = self._integral(br[:-1], mid) + self._integral(mid, br[1:])
            split = np.abs(whole - halves) > 1e-15 * max(float(halves.sum()), 1.0)
            if not np.any(split):
                break
            br = np.sort(np.concatenate([br, mid[split]]))
        self.breaks = br
        self.first, self.last = a, b
        pieces = self._integral(self.breaks[:-1], self.breaks[1:])
        self.cum = np.concatenate([[0.0], np.cumsum(pieces)])
        self.total = float(self.cum[-1])

    def _speed(self, t):
        return np.linalg.norm(self.ev.derivatives(np.ravel(t), 1)[1], axis=1).reshape(np.shape(t))

    def _integral(self, t0, t1):
        """Integral of |C'| over [t0, t1] (arrays) by 8-point Gauss-Legendre."""
        half, mid = 0.5 * (t1 - t0), 0.5 * (t1 + t0)
        return half * (self._speed(mid[:, None] + half[:, None] * self._X) @ self._W)

    def parameter(self, ell) -> np.ndarray:
        """Curve parameters at arc lengths ``ell`` (mm from the first parameter, clipped)."""
        ell = np.clip(np.asarray(ell, dtype=float), 0.0, self.total)
        j = np.clip(np.searchsorted(self.cum, ell, side="right") - 1, 0, len(self.breaks) - 2)
        t0, t1 = self.breaks[j], self.breaks[j + 1]
        t = t0 + (ell - self.cum[j]) / np.maximum(self.cum[j + 1] - self.cum[j], 1e-300) * (t1 - t0)
        for _ in range(12):
            f = self.cum[j] + self._integral(t0, t) - ell
            t_new = np.clip(t - f / np.maximum(self._speed(t), 1e-300), self.first, self.last)
            done = np.all(np.abs(t_new - t) <= 1e-15 * np.maximum(1.0, np.abs(t)))
            t = t_new
            if done:
                break
        return t


class Boundary:
    """The curve C along an edge chain of a shell (edges: indices or edge objects, any order)."""

    def __init__(self, shell: Shell, edges: Sequence[Any] = (), *, chain: EdgeChain | None = None):
        self.shell = shell
        self.chain: EdgeChain = shell.chain(edges) if chain is None else chain
        self._curves = [BRepAdaptor_Curve(shell.edges[e]) for e in self.chain.edges]
        self._arcs = [ArcLength(c) for c in self._curves]
        self.lengths = np.array(
            [a.total if a.exact else GCPnts_AbscissaPoint.Length_s(c, TOL) for a, c in zip(self._arcs, self._curves)]
        )
        if np.any(self.lengths <= 0):
            raise ShapeError("the boundary chain has an edge of zero length")
        self.offsets = np.concatenate([[0.0], np.cumsum(self.lengths)])
        self.length = float(self.offsets[-1])

    @property
    def closed(self) -> bool:
        return self.chain.closed

    def _end_tangent(self, k: int, at_end: bool) -> np.ndarray:
        """Unit tangent of chain edge k (in the chain's direction) at its start or its end."""
        arc = self._arcs[k]
        fwd = self.chain.forward[k]
        t = arc.last if at_end == fwd else arc.first
        d = arc.ev.derivatives(np.array([t]), 1)[1, 0]
        d = d / np.linalg.norm(d)
        return d if fwd else -d

    def corners(self, min_angle: float = CORNER_DEG) -> list[tuple[np.ndarray, int, int, float]]:
        """Vertices where C turns by more than ``min_angle`` degrees between consecutive edges:
        ``(point mm, edge before, edge after, angle deg)`` (edge indices of the shell). A fan of
        geodesics orthogonal to C is not defined there: on the inner side they cross at once, on
        the outer side they leave a wedge uncovered."""
        n = len(self.chain.edges)
        pairs = [(k, k + 1) for k in range(n - 1)] + ([(n - 1, 0)] if self.closed and n > 1 else [])
        out = []
        for a, b in pairs:
            ta, tb = self._end_tangent(a, True), self._end_tangent(b, False)
            ang = float(np.degrees(np.arccos(np.clip(ta @ tb, -1.0, 1.0))))
            if ang > min_angle:
                e = self.chain.edges[b]
                v0, v1 = self.shell.vertices(e)
                vi = v0 if self.chain.forward[b] else v1
                out.append((self.shell.vertex_point(vi), self.chain.edges[a], e, ang))
        return out

    def check_smooth(self, names: Mapping[int, int] | None = None) -> None:
        """Raise :class:`GeometryError` at C's first corner (:meth:`corners`), naming its vertex,
        its two edges (``names`` maps them to the input's indices) and the angle."""
        corners = self.corners()
        if corners:
            p, a, b, ang = corners[0]
            names = names or {}
            more = f" (and {len(corners) - 1} more corner(s))" if len(corners) > 1 else ""
            raise GeometryError(
                f"C turns by {ang:.1f} deg at vertex ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) between edges "
                f"{names.get(a, a)} and {names.get(b, b)}{more}: geodesics orthogonal to C cross at once on the "
                f"inner side of a corner (and leave a wedge on the outer side); wrinkle the edges on either side "
                f"of it separately, or round the corner (at most {CORNER_DEG:g} deg)"
            )

    def equispaced(self, count: int) -> np.ndarray:
        """``count`` arc lengths, equispaced (:func:`equispaced`)."""
        return equispaced(self.length, self.closed, count)

    def _arc_lengths(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if self.closed:
            s = np.mod(s, self.length)
        elif np.any((s < -1e-9) | (s > self.length + 1e-9)):
            raise ParameterError(f"arc length outside [0, {self.length:.6g}] mm")
        k = np.clip(np.searchsorted(self.offsets, s, side="right") - 1, 0, len(self.lengths) - 1)
        return s, k

    def sample(self, s: ArrayLike) -> BoundarySample:
        """Points and unit tangents of C at arc lengths ``s``: each edge's arc length inverted
        by :class:`ArcLength` (vectorised; ``GCPnts_AbscissaPoint`` per point for curve kinds
        without a closed form, and in :meth:`sample_reference`)."""
        s, k = self._arc_lengths(s)
        pts, tans, ts = np.empty((s.size, 3)), np.empty((s.size, 3)), np.empty(s.size)
        for ki in np.unique(k):
            arc = self._arcs[ki]
            if not arc.exact:
                ref = self.sample_reference(s[k == ki])
                pts[k == ki], tans[k == ki], ts[k == ki] = ref.point, ref.tangent, ref.t
                continue
            m = np.flatnonzero(k == ki)
            local = np.clip(s[m] - self.offsets[ki], 0.0, self.lengths[ki])
            fwd = self.chain.forward[ki]
            t = arc.parameter(local if fwd else arc.total - local)
            D = arc.ev.derivatives(t, 1)
            tan = D[1] / np.linalg.norm(D[1], axis=1)[:, None]
            pts[m], tans[m], ts[m] = D[0], tan if fwd else -tan, t
        edge = np.array([self.chain.edges[i] for i in k])
        return BoundarySample(s, pts, tans, k, edge, ts)

    def sample_reference(self, s: ArrayLike) -> BoundarySample:
        """:meth:`sample` by ``GCPnts_AbscissaPoint`` at tolerance 1e-12, one OCP call per point
        (the reference; OCCT's default tolerance is off by up to 1e-4 mm on rational arcs)."""
        s, k = self._arc_lengths(s)
        pts, tans, ts = np.empty((s.size, 3)), np.empty((s.size, 3)), np.empty(s.size)
        p, d1 = gp_Pnt(), gp_Vec()
        for i, (si, ki) in enumerate(zip(s, k)):
            c = self._curves[ki]
            fwd = self.chain.forward[ki]
            local = min(max(si - self.offsets[ki], 0.0), self.lengths[ki])
            if fwd:
                t = (
                    GCPnts_AbscissaPoint(TOL, c, local, c.FirstParameter()).Parameter()
                    if local > 0
                    else c.FirstParameter()
                )
            else:
                t = (
                    GCPnts_AbscissaPoint(TOL, c, -local, c.LastParameter()).Parameter()
                    if local > 0
                    else c.LastParameter()
                )
            c.D1(t, p, d1)
            tan = _xyz(d1)
            tan /= np.linalg.norm(tan)
            pts[i], tans[i], ts[i] = _xyz(p), tan if fwd else -tan, t
        edge = np.array([self.chain.edges[i] for i in k])
        return BoundarySample(s, pts, tans, k, edge, ts)

    # -- start frames ----------------------------------------------------------------

    def _inward(self, ei: int, fi: int, t: np.ndarray):
        """uv on face fi at edge parameters t (n,), the unit 3D directions into fi
        (not yet orthogonalised to C) and the face normals there."""
        from OCP.gp import gp_Pnt2d, gp_Vec2d

        surf = self.shell.surface(fi)
        c2, _, _ = self.shell.pcurve(ei, fi)
        q, dq = gp_Pnt2d(), gp_Vec2d()
        uv, duv = np.empty((t.size, 2)), np.empty((t.size, 2))
        for i, ti in enumerate(t):
            c2.D1(float(ti), q, dq)
            uv[i] = q.X(), q.Y()
            duv[i] = dq.X(), dq.Y()
        nuv = np.column_stack([-duv[:, 1], duv[:, 0]])
        nuv /= np.maximum(np.linalg.norm(nuv, axis=1), 1e-300)[:, None]
        sgn = np.full(t.size, self.shell.interior_side(ei, fi))
        smp = surf.sample(uv[:, 0], uv[:, 1])
        into = sgn[:, None] * (nuv[:, :1] * smp.su + nuv[:, 1:] * smp.sv)
        return uv, into, smp.normal

    def start_frames(self, s: ArrayLike, side: str = "auto") -> StartFrame:
        """Start face, uv and direction of geodesics leaving C at ``s`` into ``side``."""
        if side not in SIDES:
            raise ParameterError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
        b = self.sample(s)
        n = b.s.size
        face = np.full(n, -1, dtype=int)
        uv = np.empty((n, 2))
        direction = np.empty((n, 3))
        normal = np.empty((n, 3))
        for ei in np.unique(b.edge):
            ei = int(ei)
            m = np.flatnonzero(b.edge == ei)
            T = b.tangent[m]
            faces = list(self.shell.edge_faces[ei])
            if side == "auto" and len(faces) != 1:
                raise ParameterError(
                    f"edge {ei} is an interior edge (faces {faces}): side 'auto' is only for free edges; "
                    "choose side='left' or 'right'"
                )
            want = {"auto": 0.0, "left": 1.0, "right": -1.0}[side]
            for fi in faces:
                uvf, into, Nf = self._inward(ei, fi, b.t[m])
                left = np.cross(Nf, T)
                on_left = np.einsum("ij,ij->i", into, left) > 0
                if side == "auto":
                    take = np.ones(m.size, dtype=bool)
                    d = np.where(on_left[:, None], left, -left)
                else:
                    take = on_left if want > 0 else ~on_left
                    d = want * left
                sel = m[take & (face[m] < 0)]
                k = take & (face[m] < 0)
                face[sel], uv[sel], normal[sel] = fi, uvf[k], Nf[k]
                direction[sel] = d[k] / np.linalg.norm(d[k], axis=1)[:, None]
            if np.any(face[m] < 0):
                raise ParameterError(
                    f"there is no surface on the {side} of edge {ei} (a free edge); use side='auto' or the other side"
                )
        return StartFrame(b.s, face, uv, b.point, normal, b.tangent, direction)


class ProjectedBoundary:
    """The curve C given as a 3D curve or wire (not an edge of the shell), projected onto the
    shell. Same interface as :class:`Boundary`.

    The curve is sampled every ``spacing`` mm (at least 64 points), each sample projected
    onto the nearest face (inside its trim; at most ``max_distance`` mm away,
    :func:`~wrinkle_cq.wrinkle.imprint.nearest_on_shell`), and a B-spline interpolates the
    projections; points of C at arc length ``s`` are taken on that spline and projected back
    onto the shell (Newton from the neighbouring sample), so they lie on the surface exactly.
    Tangents are the spline's, projected into the tangent plane. There is no automatic side
    (C is interior): ``left``, ``right`` (one-sided patches) or both, each traced on the face C
    lies on. Used for a curve that ends inside a face (:mod:`wrinkle_cq.wrinkle.imprint`).
    """

    def __init__(self, shell: Shell, curve: Any, spacing: float = 0.5, max_distance: float = 1.0):
        from OCP.BRepAdaptor import BRepAdaptor_CompCurve
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeWire
        from OCP.GeomAPI import GeomAPI_Interpolate
        from OCP.TColgp import TColgp_HArray1OfPnt
        from OCP.TopAbs import TopAbs_EDGE, TopAbs_WIRE
        from OCP.TopoDS import TopoDS

        self.shell = shell
        topo = getattr(curve, "wrapped", curve)
        if topo.ShapeType() == TopAbs_EDGE:
            topo = BRepBuilderAPI_MakeWire(TopoDS.Edge_s(topo)).Wire()
        elif topo.ShapeType() != TopAbs_WIRE:
            raise ShapeError("a boundary curve must be an edge or a wire")
        self.wire = TopoDS.Wire_s(topo)
        ad = BRepAdaptor_CompCurve(self.wire)
        total = GCPnts_AbscissaPoint.Length_s(ad)
        if total <= 0:
            raise ShapeError("the boundary curve has zero length")
        p0, p1 = _xyz(ad.Value(ad.FirstParameter())), _xyz(ad.Value(ad.LastParameter()))
        self.closed = is_loop(p0, p1)
        pts, _ = wire_points(self.wire, spacing, 65)  # one GCPnts_UniformAbscissa pass
        if self.closed:
            pts = pts[:-1]
        self._faces, self._uv, proj, dist = nearest_on_shell(shell, pts, within=max_distance)
        if np.any(~np.isfinite(dist)) or dist.max() > max_distance:
            worst = float(np.max(dist))
            raise ShapeError(f"the boundary curve is {worst:.4g} mm from the shell (at most {max_distance} mm allowed)")
        arr = TColgp_HArray1OfPnt(1, len(proj))
        for i, p in enumerate(proj):
            arr.SetValue(i + 1, gp_Pnt(*map(float, p)))
        it = GeomAPI_Interpolate(arr, self.closed, 1e-9)
        it.Perform()
        if not it.IsDone():
            raise ShapeError("could not fit the projected boundary curve")
        from OCP.GeomAdaptor import GeomAdaptor_Curve

        self._spline = GeomAdaptor_Curve(it.Curve())
        self._arc = ArcLength(self._spline)  # exact for the B-spline: sample() inverts it vectorised
        self.length = float(self._arc.total)
        self._proj = proj
        self._s_samples = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(proj, axis=0), axis=1))])
        self._s_samples *= self.length / max(
            self._s_samples[-1] + (np.linalg.norm(proj[0] - proj[-1]) if self.closed else 0.0), 1e-300
        )

    @property
    def faces(self) -> list[int]:
        """The faces C lies on."""
        return sorted({int(f) for f in self._faces})

    def equispaced(self, count: int) -> np.ndarray:
        """``count`` arc lengths, equispaced (:func:`equispaced`)."""
        return equispaced(self.length, self.closed, count)

    def sample(self, s: ArrayLike) -> BoundarySample:
        """Points (on the shell) and unit tangents of C at arc lengths ``s``; ``edge`` holds the
        face each point lies on."""
        return self._on_shell(s)[0]

    def _on_shell(self, s):
        """:meth:`sample` with the faces and uv of the points."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        s = np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        D = self._arc.ev.derivatives(self._arc.parameter(s), 1)
        pts, tans = D[0].copy(), D[1]

        near = np.clip(np.searchsorted(self._s_samples, s), 0, len(self._faces) - 1)
        # every face C lies on is tried (a point near a face seam may lie on the neighbour)
        faces, uv, pts, _ = nearest_on_shell(self.shell, pts, self.faces, (self._faces[near], self._uv[near]))
        return (
            BoundarySample(s, pts, tans / np.linalg.norm(tans, axis=1)[:, None], near, faces, np.zeros(s.size)),
            faces,
            uv,
        )

    def start_frames(self, s: ArrayLike, side: str = "left") -> StartFrame:
        if side not in ("left", "right"):
            raise ParameterError("a projected curve lies inside the surface: choose side='left' or 'right'")
        b, faces, uv = self._on_shell(s)
        normal = np.empty((len(faces), 3))
        for fi in np.unique(faces):
            m = faces == fi
            normal[m] = self.shell.surface(int(fi)).normal(uv[m, 0], uv[m, 1])
        T = b.tangent - np.einsum("ij,ij->i", b.tangent, normal)[:, None] * normal
        T /= np.linalg.norm(T, axis=1)[:, None]
        left = np.cross(normal, T)
        d = left if side == "left" else -left
        return StartFrame(b.s, faces, uv, b.point, normal, T, d / np.linalg.norm(d, axis=1)[:, None])


def make_boundary(shell: Shell, edges: Any):
    """:class:`Boundary` for edge indices / edges of the shell, :class:`ProjectedBoundary`
    for a curve or wire that is not part of it (CadQuery ``Edge``/``Wire``, OCP shapes); a
    boundary already made is returned as it is."""
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_WIRE
    from OCP.TopoDS import TopoDS_Shape

    if isinstance(edges, BoundaryCurve):
        return edges
    topo = getattr(edges, "wrapped", edges)
    if isinstance(topo, TopoDS_Shape):
        if topo.ShapeType() == TopAbs_EDGE and shell.find_edge(topo) is not None:
            return Boundary(shell, [topo])
        if topo.ShapeType() in (TopAbs_EDGE, TopAbs_WIRE):
            return ProjectedBoundary(shell, topo)
        raise ShapeError("a boundary must be edges of the shell, or an edge/wire to project onto it")
    return Boundary(shell, list(edges))
