"""Geodesics on B-rep shells: traced in lockstep over numpy arrays, across trimmed seams.

Two methods (paper §3):

* ``"rk"`` (default): the geodesic equation in the face's own (u, v),
  ``x_k'' + Gamma^k_ij x_i' x_j' = 0`` with arc length as the parameter, integrated by
  the embedded Runge-Kutta pair of Dormand & Prince (DOP853, order 8 with 5th/3rd
  order error estimators; coefficients from SciPy) with per-geodesic adaptive steps
  and error control in mm. Many geodesics advance together: every stage evaluates
  the Christoffel symbols of all geodesics on a face in one vectorised call. Steps
  stop and restart exactly on knot lines where the surface is less than C2 (the
  double knots of converted analytic surfaces: second derivatives jump there) and
  on trim boundaries, where the geodesic moves on to the neighbouring face.
* ``"euler"``: the paper's algorithm, kept as the baseline: step along the tangent,
  project back with Newton (``ShapeAnalysis_Surface.NextValueOfUV``), new direction
  ``N x (N x (C_i - C_{i-1}))``, halve the step while the projection distance exceeds
  the tolerance. It is **first order** and per point (OCP calls in a Python loop).

Crossing a seam (paper Fig. 7): the exit point on the boundary edge is located by
regula falsi on the step length (signed uv distance to the edge's pcurve), the
point moves to the face on the other side of that edge, and the direction keeps
its component along the edge tangent ``t`` (so the angle with the edge is kept)
while the rest turns into the neighbour's tangent plane, heading into it:
``d2 = (d1.t) t + sqrt(1 - (d1.t)^2) b2`` with ``b2`` the unit vector of the
neighbour's tangent plane orthogonal to ``t`` that points into the neighbour.
On a C1 seam this is the exact continuation; on a G0 seam it unfolds the seam.

:class:`Tracer` chooses the path: the compiled kernel (:mod:`wrinkle_cq.geodesics.compiled`) on
the faces it packs, the lockstep numpy tracer (:class:`~wrinkle_cq.geodesics.lockstep.Lockstep`,
the same algorithm) on the others and while the kernel compiles; :func:`geodesic` and
:func:`geodesic_fan` are the public entry points on shapes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import GeometryError, ParameterError
from ..geometry.boundary import make_boundary
from ..geometry.nearest import face_boxes
from ..geometry.shell import Shell
from ..validation import box_distance, check_length, unit_vector
from .compiled_state import DONE, FREE, POLE, SINGULAR, TOO_MANY, Block
from .defaults import EULER_STEP, LENGTH_SLACK, MAX_STEP, TOL
from .euler import trace_euler
from .fan import STOP_FREE, STOP_LENGTH, STOP_SINGULAR, Fan, Geodesic, fold_distance
from .lockstep import Lockstep
from .pack import edge_side_object, shell_arrays
from .poles import hop, shell_poles
from .seams import cross_edge

if TYPE_CHECKING:
    from numpy.typing import ArrayLike


class Tracer(Lockstep):
    """DOP853 geodesics on one shell (``tol`` mm per step, steps of at most ``max_step`` mm;
    defaults :data:`~wrinkle_cq.geodesics.defaults.TOL`, :data:`~wrinkle_cq.geodesics.defaults.MAX_STEP`):
    the compiled kernel where it can (``compiled``, default), else the lockstep numpy tracer
    it inherits (:meth:`~wrinkle_cq.geodesics.lockstep.Lockstep.trace_numpy`)."""

    def __init__(self, shell: Shell, tol: float = TOL, max_step: float = MAX_STEP, compiled: bool = True):
        super().__init__(shell, tol, max_step)
        self.compiled = compiled

    def trace(self, faces, uv, d3, lengths) -> list[Geodesic]:
        """Geodesics from faces/uv (G,) (G, 2) with unit 3D directions d3 (G, 3), lengths (G,) mm.

        With ``compiled`` (default), geodesics on B-spline and plane faces run in the compiled
        kernel of :mod:`wrinkle_cq.geodesics.compiled` (the same steps, on all cores); one that
        reaches a pole hops over it (:func:`wrinkle_cq.geodesics.poles.hop`, as in :meth:`trace_numpy`)
        and goes on in the kernel; the others, and those it hands back at a face it cannot
        pack, continue in :meth:`trace_numpy`.
        """
        faces = np.asarray(faces, dtype=int)
        uv, d3 = np.asarray(uv, dtype=float).reshape(-1, 2), np.asarray(d3, dtype=float).reshape(-1, 3)
        L = np.asarray(lengths, dtype=float)
        G = len(faces)
        if not self.compiled or G == 0:
            return self.trace_numpy(faces, uv, d3, L)
        from . import compiled as gc

        if not gc.WAIT_FOR_KERNELS and not gc.kernels_cached():
            # the first run after installing: the kernel compiles in the background (about a
            # minute, once) while this run traces with the numpy tracer, the same algorithm
            gc.compile_in_background()
            return self.trace_numpy(faces, uv, d3, L)

        fast_face = shell_arrays(self.shell).f_fast
        out: list = [None] * G
        heads: list = [[] for _ in range(G)]  # recorded blocks before the current segment
        s0 = np.zeros(G)  # arc length where the current segment starts
        cur_f, cur_uv, cur_d = faces.copy(), uv.copy(), d3.copy()
        rest: dict = {}  # i -> numpy continuation from (face, uv, d3) at s0
        names = {DONE: STOP_LENGTH, FREE: STOP_FREE, SINGULAR: STOP_SINGULAR}
        todo = np.flatnonzero(fast_face[faces] != 0)
        rest.update({int(i): None for i in np.setdiff1d(np.arange(G), todo)})
        while todo.size:
            pieces, status, (face, y, s, es, te) = gc.trace(
                self.shell, cur_f[todo], cur_uv[todo], cur_d[todo], L[todo] - s0[todo], self.tol, self.max_step
            )
            if np.any(status == TOO_MANY):
                raise GeometryError("geodesic tracing did not finish (too many steps)")
            again = []
            for j, i in enumerate(todo):
                blocks = Block(*(np.concatenate(col) for col in zip(*pieces[j])))
                blocks = blocks._replace(s=blocks.s + s0[i])
                self._fill_normals(blocks)
                heads[i].append(blocks)
                st = int(status[j])
                if st in names:
                    out[i] = self._geodesic(heads[i], names[st])
                    continue
                s_here = s0[i] + float(s[j])
                if st == POLE:
                    res = self._compiled_hop(int(face[j]), blocks, L[i] - s_here)
                    if res is None:
                        out[i] = self._geodesic(heads[i], STOP_SINGULAR)
                        continue
                    gi, uvg, dg_, length = res
                    s0[i], cur_f[i], cur_uv[i], cur_d[i] = s_here + length, gi, uvg, dg_
                    if s0[i] >= L[i] - LENGTH_SLACK:  # it ended inside the pole's ball
                        heads[i].append(self._point_block(gi, uvg, dg_, s0[i]))
                        out[i] = self._geodesic(heads[i], STOP_LENGTH)
                    elif fast_face[gi]:
                        again.append(i)
                    else:
                        rest[int(i)] = (s0[i], gi, uvg, dg_)
                    continue
                crossed = cross_edge(
                    self.shell,
                    int(face[j]),
                    blocks.uv[-1],
                    blocks.T[-1],
                    edge_side_object(self.shell, int(es[j])),
                    float(te[j]),
                )
                if crossed is None:
                    out[i] = self._geodesic(heads[i], STOP_FREE)
                else:
                    rest[int(i)] = (s_here, crossed[0], crossed[1], crossed[2])
            todo = np.array(again, dtype=int)
        if rest:
            self._continue_numpy(rest, heads, out, faces, uv, d3, L)
        return out

    def _continue_numpy(self, rest: dict, heads: list, out: list, faces, uv, d3, L) -> None:
        """The geodesics the kernel did not take or handed back, traced on by :meth:`trace_numpy`
        into ``out``: ``rest`` maps i to None (from its start) or to (s0 mm, face, uv, d3) where the
        kernel left it, after its recorded blocks ``heads[i]``."""
        idx = sorted(rest)
        fs_, uvs, ds, ls = [], [], [], []
        for i in idx:
            r = rest[i]
            if r is None:
                fs_.append(faces[i])
                uvs.append(uv[i])
                ds.append(d3[i])
                ls.append(L[i])
            else:
                fs_.append(r[1])
                uvs.append(r[2])
                ds.append(r[3])
                ls.append(max(L[i] - r[0], 0.0))
        cont = self.trace_numpy(np.array(fs_), np.array(uvs), np.array(ds), np.array(ls))
        for i, g in zip(idx, cont):
            r = rest[i]
            if r is None:
                out[i] = g
            else:
                head = self._geodesic(heads[i], g.stop)
                g.arclength = g.arclength + r[0]
                out[i] = Geodesic(
                    *(
                        np.concatenate([getattr(head, k), getattr(g, k)])
                        for k in ("points", "arclength", "uv", "faces", "tangents", "normals")
                    ),
                    g.stop,
                )

    def _compiled_hop(self, face: int, blocks, max_length: float):
        """The hop of a geodesic the compiled kernel stopped at a pole (its last record)."""
        poles = shell_poles(self.shell)
        P, T = blocks.P[-1], blocks.T[-1]
        pk = poles.near(face, P)
        if pk < 0:
            return None
        return hop(self.shell, P, T, pk, max_length=max_length)

    def _point_block(self, f: int, uv, d, s: float):
        """One recorded point (a :class:`~wrinkle_cq.geodesics.compiled_state.Block`) at uv on face f
        with tangent d, at arc length s mm."""
        smp = self._surf(int(f)).sample(uv[:1], uv[1:])
        return Block(
            np.array([f]),
            np.asarray(uv, dtype=float)[None],
            smp.point,
            np.asarray(d, dtype=float)[None],
            smp.normal,
            np.array([s]),
        )

    def _fill_normals(self, blocks) -> None:
        """The normals of degenerate points, left NaN by the compiled tracer, from
        :meth:`FaceSurface.sample` (its limit normal), in place."""
        faces, uv, N = blocks.faces, blocks.uv, blocks.N
        bad = np.flatnonzero(~np.isfinite(N[:, 0]))
        if bad.size:
            N[bad] = self.normals(faces[bad], uv[bad])

    @staticmethod
    def _geodesic(heads, stop: str) -> Geodesic:
        """A :class:`Geodesic` from the compiled tracer's records (a list of
        :class:`~wrinkle_cq.geodesics.compiled_state.Block`), joined in order."""
        faces, uv, P, T, N, s = (np.concatenate(col) for col in zip(*heads))
        return Geodesic(P, s, uv, faces.astype(int), T, N, stop)


# =============================================================================== public API


def project_to_shell(shell: Shell, point, max_distance: float = 1.0):
    """Nearest point of the shell (inside a face's trim) to a 3D point: (face, uv, point, distance)."""
    P = np.asarray(point, dtype=float).reshape(1, 3)
    if not np.all(np.isfinite(P)):
        raise ParameterError(f"start point must be finite, got {point}")
    box = face_boxes(shell)
    far = box_distance(P[0], np.concatenate([box[:, :3].min(axis=0), box[:, 3:].max(axis=0)]))
    if far > max_distance:  # (no face is nearer; a point 1e300 mm away is not projected at all)
        where = ", ".join(f"{x:.4g}" for x in P[0])
        raise GeometryError(
            f"start point ({where}) is not on the shell (it lies more than {far:.4g} mm from "
            f"the model's box; at most {max_distance} mm allowed)"
        )
    best = None
    for fi in range(shell.n_faces):
        pr = shell.surface(fi).project(P)
        if pr.inside[0] and (best is None or pr.distance[0] < best[3]):
            best = (fi, pr.uv[0], pr.point[0], float(pr.distance[0]))
    if best is None or best[3] > max_distance:
        d = "no face" if best is None else f"{best[3]:.4g} mm"
        where = ", ".join(f"{x:.4g}" for x in P[0])
        raise GeometryError(
            f"start point ({where}) is not on the shell (nearest: {d}; at most {max_distance} mm allowed)"
        )
    return best


def geodesic(
    shape: Any,
    start: ArrayLike,
    direction: ArrayLike,
    length: float,
    method: str = "rk",
    *,
    tol: float = TOL,
    max_step: float = MAX_STEP,
    step: float = EULER_STEP,
) -> Geodesic:
    """Trace one geodesic on a shell.

    Parameters
    ----------
    shape : CadQuery/build123d/OCP shape (or a :class:`Shell`)
    start : (3,) mm, projected onto the nearest face (at most 1 mm away)
    direction : (3,), projected into the tangent plane at the start
    length : mm, >= 0
    method : ``"rk"`` (adaptive DOP853, error ``tol`` mm per step) or ``"euler"``
        (the paper's first-order baseline with step ``step`` mm)

    Returns
    -------
    Geodesic, with ``stop`` = ``"length"`` or ``"free-boundary"`` (where it left the shell).
    """
    shell = Shell.of(shape)
    L = check_length(length)
    if L == 0:
        raise ParameterError("length must be > 0 mm: a geodesic of zero length is a point, not a curve")
    fi, uv, P, _ = project_to_shell(shell, start)
    d = np.array(unit_vector("direction", np.asarray(direction, dtype=float).ravel()))
    N = shell.surface(fi).normal(uv[:1], uv[1:])[0]
    dt = d - np.dot(d, N) * N
    if np.linalg.norm(dt) <= 1e-9 * np.linalg.norm(d):
        raise ParameterError("direction is parallel to the surface normal at the start: no tangent direction")
    dt /= np.linalg.norm(dt)
    if method == "rk":
        return Tracer(shell, tol, max_step).trace(np.array([fi]), uv[None, :], dt[None, :], np.array([L]))[0]
    if method == "euler":
        return trace_euler(shell, fi, uv, dt, L, step=step)
    raise ParameterError(f"method must be 'rk' or 'euler', got {method!r}")


def geodesic_fan(
    shape: Any,
    edges: Sequence[Any],
    length: float,
    count: int = 64,
    side: str = "auto",
    *,
    method: str = "rk",
    tol: float = TOL,
    max_step: float = MAX_STEP,
    step: float = EULER_STEP,
) -> Fan:
    """``count`` geodesics of length ``length`` from equispaced points of an edge chain,
    each starting orthogonal to the chain into ``side`` (see :mod:`wrinkle_cq.geometry.boundary`),
    traced in lockstep (``rk``) or one by one (``euler`` baseline).

    The result also reports the first fold (neighbouring geodesics crossing).
    """
    shell = Shell.of(shape)
    L = check_length(length)
    try:
        count = int(count)
    except (TypeError, ValueError):
        raise ParameterError(f"count must be an integer, got {count!r}") from None
    if count < 1:
        raise ParameterError(f"count must be >= 1, got {count}")
    b = make_boundary(shell, edges)
    frames = b.start_frames(b.equispaced(count), side)
    if method == "rk":
        geos = Tracer(shell, tol, max_step).trace(frames.face, frames.uv, frames.direction, np.full(count, L))
    elif method == "euler":
        geos = [
            trace_euler(shell, int(fi), uv, d, L, step=step)
            for fi, uv, d in zip(frames.face, frames.uv, frames.direction)
        ]
    else:
        raise ParameterError(f"method must be 'rk' or 'euler', got {method!r}")
    fold, pair = fold_distance(geos, closed=b.closed)
    return Fan(geos, fold_distance=fold, fold_pair=pair, s=frames.s, side=side, boundary=b)
