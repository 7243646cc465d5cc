"""Geodesic offset curves: the curve at geodesic distance ``d`` from an edge chain.

The offset is the locus of the end points of the fan of geodesics that leave the
chain orthogonally (paper §3/§4: the "offset curve" that bounds the wrinkle region).
It is returned as B-spline edges through densely traced end points, one edge per
face it crosses: where the offset passes from one face to the next, the crossing
point is found by bisection along C (the end point of the geodesic from C(s*) lies
on the seam), so consecutive edges meet exactly on the seam.

Where the offset turns sharply (behind a heel, 10 mm below a top line that bends round it) the
cubic through equispaced end points leaves the surface between them (measured on a women's
last: 5e-3 mm, more than the splitter's fuzzy value, so the cut missed the face's closed seam
and did not separate the region). The end points are therefore refined where needed: an
interval of C whose traced midpoint is farther than ``accuracy`` (default
``OFFSET_ACCURACY`` = 1e-4 mm) from the cubic through the four neighbouring end points gets that
midpoint, until every interval passes (at most ``MAX_REFINEMENTS`` halvings).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeWire

from ..errors import GeometryError, ParameterError
from ..geodesics.fan import Fan, fold_distance
from ..geodesics.tracer import Tracer
from ..geometry.boundary import Boundary
from ..geometry.curve_eval import CurveEvaluator
from ..geometry.curves import interpolate
from ..geometry.shell import Shell
from ..validation import check_length
from .imprint import boundary_on

if TYPE_CHECKING:
    import cadquery as cq

OFFSET_ACCURACY = 1e-4  # mm: the offset's end points are refined until a cubic through them is this close
MAX_REFINEMENTS = 8  # halvings of an interval of C at most (1/256 of the first spacing)


def _cubic_midpoints(s: np.ndarray, pts: np.ndarray, length: float, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """For each interval of consecutive arc lengths ``s`` on C (with the wrap-around one on a
    loop of ``length`` mm): its mid arc length and the point the Lagrange cubic through the four
    neighbouring ``pts`` (in s) predicts there (an open chain's end intervals use the nearest
    four). Returns ``(s_mid, predicted)``; ``s_mid`` of the wrap interval may exceed ``length``."""
    n = len(s)
    if closed:
        ext = np.concatenate([s[-1:] - length, s, s[:2] + length])
        P = np.concatenate([pts[-1:], pts, pts[:2]])
        i0 = np.arange(n)  # interval (i, i+1) uses ext[i .. i+3]
    else:
        ext, P = s, pts
        i0 = np.clip(np.arange(n - 1) - 1, 0, max(n - 4, 0))
    if len(ext) < 4:
        return np.empty(0), np.empty((0, 3))
    lo = np.arange(n) if closed else np.arange(n - 1)
    a = ext[lo + 1] if closed else s[lo]
    b = ext[lo + 2] if closed else s[lo + 1]
    x = 0.5 * (a + b)
    idx = i0[:, None] + np.arange(4)[None, :]
    xs = ext[idx]
    w = np.ones((len(x), 4))
    for j in range(4):
        for k in range(4):
            if k != j:
                w[:, j] *= (x - xs[:, k]) / (xs[:, j] - xs[:, k])
    return x, np.einsum("ij,ijk->ik", w, P[idx])


def refine_ends(
    s: np.ndarray, geos: list, trace, length: float, closed: bool, accuracy: float = OFFSET_ACCURACY
) -> tuple[np.ndarray, list]:
    """The arc lengths ``s`` (sorted, mm on C) and their geodesics ``geos`` with midpoints added
    where the traced end point is farther than ``accuracy`` mm from the cubic through its four
    neighbours (:func:`_cubic_midpoints`); ``trace(s)`` traces geodesics from C at arc lengths s."""
    s, geos = np.asarray(s, dtype=float), list(geos)
    for _ in range(MAX_REFINEMENTS):
        pts = np.array([g.end for g in geos])
        x, pred = _cubic_midpoints(s, pts, length, closed)
        if not len(x):
            break
        xm = np.mod(x, length) if closed else x
        mids = trace(xm)
        err = np.linalg.norm(np.array([g.end for g in mids]) - pred, axis=1)
        bad = np.flatnonzero(err > accuracy)
        if not len(bad):
            break
        s_all = np.concatenate([s, xm[bad]])
        g_all = geos + [mids[k] for k in bad]
        order = np.argsort(s_all, kind="stable")
        s, geos = s_all[order], [g_all[k] for k in order]
    return s, geos


@dataclass
class OffsetCurve:
    """A geodesic offset: ``topods_wire`` (the OCCT wire of B-spline edges, one per face run;
    ``wire`` is it as a CadQuery Wire), ``edges`` its edges, ``points`` (n, 3) the traced end
    points in order along C, ``faces`` (n,) their faces, ``s`` (n,) their arc lengths on C,
    ``length`` mm of the wire, ``distance``, ``side``, ``max_deviation`` the largest distance
    (mm) of the wire from the shell at chord midpoints, ``fold_distance`` of the fan (None: no
    fold)."""

    topods_wire: Any
    edges: list
    points: np.ndarray
    faces: np.ndarray
    s: np.ndarray
    length: float
    distance: float
    side: str
    max_deviation: float
    fold_distance: float | None

    @property
    def wire(self):
        """The offset as a CadQuery ``Wire`` (imports CadQuery)."""
        import cadquery as cq

        return cq.Wire(self.topods_wire)

    def sample(self, n: int = 400) -> np.ndarray:
        """``n`` points (n, 3) along the wire, equispaced in each edge's parameter, edges in order."""
        from OCP.BRepAdaptor import BRepAdaptor_Curve

        per = max(2, int(np.ceil(n / len(self.edges))))
        out = []
        for e in self.edges:
            ad = BRepAdaptor_Curve(e)
            ts = np.linspace(ad.FirstParameter(), ad.LastParameter(), per)
            out.append(CurveEvaluator(ad).derivatives(ts, 0)[0])
        return np.concatenate(out)


def _off_seam_start(shell, face: int, uv: np.ndarray) -> int:
    """Index of the point (of a closed offset on one face) farthest in parameter from the
    face's periodic seam(s): 0 on a face that is not periodic. A closed cut curve whose own
    start vertex sits on the seam leaves a zero-length edge there when it is split in, which
    sewing cannot close."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    ad = BRepAdaptor_Surface(shell.faces[face])
    score = np.full(len(uv), np.inf)
    # closed counts as periodic: a u-periodic NURBS from Rhino arrives closed but not periodic
    for k, closed, first, last in (
        (0, ad.IsUPeriodic() or ad.IsUClosed(), ad.FirstUParameter(), ad.LastUParameter()),
        (1, ad.IsVPeriodic() or ad.IsVClosed(), ad.FirstVParameter(), ad.LastVParameter()),
    ):
        if closed:
            period = last - first
            x = np.mod(uv[:, k] - first, period)
            score = np.minimum(score, np.minimum(x, period - x))
    return int(np.argmax(score)) if np.all(np.isfinite(score)) else 0


def _seam_crossings(s, faces, idx_pairs, length: float, closed: bool, trace) -> dict:
    """``{i: point}``: where the offset crosses from the face of end point i to that of its
    neighbour (pairs ``idx_pairs``), by bisection along C to 1e-7 mm, all crossings in
    lockstep (one fan ``trace`` per halving); the point is the mean of the two last ends (mm)."""
    pairs = [(i, j) for i, j in idx_pairs if faces[i] != faces[j]]
    cross = {}
    if pairs:
        sa = np.array([s[i] for i, _ in pairs])
        sb = np.array([s[j] if j > i else s[j] + length for i, j in pairs])
        fa = np.array([faces[i] for i, _ in pairs])
        wrap = (lambda x: np.mod(x, length)) if closed else (lambda x: x)
        while np.max(sb - sa) > 1e-7:
            sm = 0.5 * (sa + sb)
            same = np.array([g.faces[-1] for g in trace(wrap(sm))]) == fa
            sa, sb = np.where(same, sm, sa), np.where(same, sb, sm)
        ends_a = [g.end for g in trace(wrap(sa))]
        ends_b = [g.end for g in trace(wrap(sb))]
        for (i, _), pa, pb in zip(pairs, ends_a, ends_b):
            cross[i] = 0.5 * (pa + pb)
    return cross


def _face_runs(idx_pairs, cross: dict, n: int, closed: bool) -> list:
    """Runs ``(first, last)`` of the ``n`` end points on one face, split at the ``cross``ings;
    on a loop the last run wraps into the first (``last`` then exceeds n - 1)."""
    runs, start = [], 0
    for i, j in idx_pairs:
        if i in cross:
            runs.append((start, i))
            start = j
    if not runs:
        runs = [(0, n - 1)]
    elif closed:
        # the last run wraps into the first one (when the wrap pair n-1 -> 0 is itself a
        # crossing, the runs already end at n-1 and restart at 0)
        if (n - 1) not in cross:
            first = runs.pop(0)
            runs.append((start, first[1] + n))
    else:
        runs.append((start, n - 1))
    return runs


def _run_edge(shell, run, pts, faces, geos, cross: dict, n_runs: int, closed: bool):
    """The B-spline edge through one run's end points, from and to its seam crossings (a
    periodic one for a loop on one face, started away from the face's periodic seam)."""
    n = len(pts)
    a_, z_ = run
    ids = [k % n for k in range(a_, z_ + 1)]
    seq = [pts[k] for k in ids]
    prev = (ids[0] - 1) % n
    if prev in cross and (closed or ids[0] > 0):
        seq.insert(0, cross[prev])
    if ids[-1] in cross:
        seq.append(cross[ids[-1]])
    closed_run = closed and n_runs == 1 and not cross
    seq = np.array(seq)
    if closed_run:  # start the periodic curve away from the face's own periodic seam
        seq = np.roll(seq, -_off_seam_start(shell, int(faces[0]), np.array([g.uv[-1] for g in geos])), axis=0)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(seq, axis=0), axis=1) > 1e-9])
    curve = interpolate(seq[keep], closed_run)
    return BRepBuilderAPI_MakeEdge(curve).Edge()


def _wire_of(edges: list):
    """The edges joined into one wire (:class:`~wrinkle_cq.errors.GeometryError` if they do not join)."""
    mk = BRepBuilderAPI_MakeWire()
    for e in edges:
        mk.Add(e)
    if not mk.IsDone():
        raise GeometryError("the offset edges do not join into one wire")
    return mk.Wire()


def _deviation_and_length(shell, edges: list, faces) -> tuple[float, float]:
    """The largest distance (mm) of the edges from the shell's ``faces`` at 25 parameter
    midpoints per edge (inside the trims), and their total length (mm)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GCPnts import GCPnts_AbscissaPoint

    dev, length = 0.0, 0.0
    for e in edges:
        ad = BRepAdaptor_Curve(e)
        t0, t1 = ad.FirstParameter(), ad.LastParameter()
        mids = CurveEvaluator(ad).derivatives(t0 + np.linspace(0.02, 0.98, 25) * (t1 - t0), 0)[0]
        best = np.full(len(mids), np.inf)
        for fv in np.unique(faces):
            pr = shell.surface(int(fv)).project(mids)
            best = np.minimum(best, np.where(pr.inside, pr.distance, np.inf))
        dev = max(dev, float(np.max(best)))
        length += GCPnts_AbscissaPoint.Length_s(ad)
    return dev, length


def geodesic_offset_curve(
    shape: Any,
    edges: Sequence[Any],
    distance: float,
    side: str = "auto",
    *,
    spacing: float = 1.0,
    tol: float = 1e-9,
    fan: Fan | None = None,
    curve_tolerance: float = 1.0,
    accuracy: float = OFFSET_ACCURACY,
) -> OffsetCurve:
    """The geodesic offset of an edge chain at ``distance`` mm into ``side``, as an
    :class:`OffsetCurve` (the wire and the traced points). ``spacing`` is the largest
    distance (mm) between traced end points before fitting. ``fan``: a fan already traced
    from the same chain to this distance on this side (its end points are reused, and refined
    where a cubic through them is farther than ``accuracy`` mm from the offset: :func:`refine_ends`).

    ``edges`` may also be a curve (:mod:`wrinkle_cq.geometry.curves`: an edge or wire, a curve file,
    points, a section), put on the shell by :func:`~wrinkle_cq.wrinkle.imprint.boundary_on` (at most
    ``curve_tolerance`` mm away); it is interior, so ``side`` must be ``left`` or ``right``."""
    shell = Shell.of(shape)
    d = check_length(distance, "distance")
    if d <= 0:
        raise ParameterError(f"distance must be > 0 mm, got {distance}")
    shell, b, curve = boundary_on(shell, edges, curve_tolerance, d)
    if curve is not None and side == "auto":
        raise ParameterError(
            "the curve lies inside the surface (it has surface on both sides): choose side='left' or 'right'"
        )
    if isinstance(b, Boundary):
        b.check_smooth()
    count = int(np.clip(np.ceil(b.length / spacing), 16, 4096)) + (0 if b.closed else 1)
    tracer = Tracer(shell, tol)

    def trace(svals):
        fr = b.start_frames(np.asarray(svals, dtype=float), side)
        return tracer.trace(fr.face, fr.uv, fr.direction, np.full(len(fr.face), d))

    if fan is not None and all(abs(g.length - d) <= 1e-9 for g in fan):
        s, geos = np.asarray(fan.s, dtype=float), list(fan)
    else:
        s = b.equispaced(count)
        geos = trace(s)
    if all(g.stop == "length" for g in geos):
        s, geos = refine_ends(s, geos, trace, b.length, b.closed, accuracy)
    if any(g.stop != "length" for g in geos):
        bad = [i for i, g in enumerate(geos) if g.stop != "length"]
        raise GeometryError(
            f"the offset leaves the shell: the geodesic from s = {s[bad[0]]:.4g} mm stops at "
            f"{geos[bad[0]].length:.4g} mm ({geos[bad[0]].stop}) before {d:.4g} mm"
        )
    fold, _ = fold_distance(geos, closed=b.closed)
    if fold is not None and fold < d:
        raise GeometryError(
            f"the offset at {d:.4g} mm folds: neighbouring geodesics cross at {fold:.4g} mm; "
            f"use a distance below {fold:.4g} mm"
        )
    pts = np.array([g.end for g in geos])
    faces = np.array([g.faces[-1] for g in geos])
    n = len(s)
    idx_pairs = [(i, i + 1) for i in range(n - 1)] + ([(n - 1, 0)] if b.closed else [])
    cross = _seam_crossings(s, faces, idx_pairs, b.length, b.closed, trace)
    runs = _face_runs(idx_pairs, cross, n, b.closed)
    edges_out = [_run_edge(shell, run, pts, faces, geos, cross, len(runs), b.closed) for run in runs]
    wire = _wire_of(edges_out)
    dev, length = _deviation_and_length(shell, edges_out, faces)
    return OffsetCurve(wire, edges_out, pts, faces, s, float(length), d, side, dev, fold)


def geodesic_offset(shape: Any, edges: Sequence[Any], distance: float, side: str = "auto", **kw: Any) -> cq.Wire:
    """The geodesic offset curve of an edge chain as a CadQuery ``Wire`` lying on the shell
    (B-spline edges, split per face where it crosses seams); see :func:`geodesic_offset_curve`."""
    return geodesic_offset_curve(shape, edges, distance, side, **kw).wire
