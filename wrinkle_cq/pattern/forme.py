"""The forme: a last's upper flattened as pattern makers do, in two halves, and the mean forme.

The pattern maker tapes the last, cuts the tape along the centre line (down the front from the
throat to the toe, and down the back curve from the top line to the feather line), peels off
the inside (medial) and the outside (lateral) halves, flattens each, and averages them into the
*mean forme*. Here:

1. **Centre line**: the upper is split (``BRepAlgoAPI_Splitter``) by the centre plane, given as
   ``centre=(point, normal)`` or found by a rule (:func:`centre_plane`, then balanced): the top
   line is the shorter of the upper's two boundary loops, the feather line the longer; up runs
   from the feather line's centroid to the top line's; the toe tip is the feather-line point
   farthest from the top line's centroid, the back point the top-line point farthest from the
   toe tip. The plane contains up, passes through the back point and runs along the feather
   line's principal axis; it is then turned about the vertical through the back point, within
   ``BALANCE_DEG``, until the larger of the two halves' mean length errors is least (a pattern
   maker balances the halves; the report gives the angle). The registration points are where
   the plane meets the feather line at the toe and the top line at the back. Or the centre
   line is given as curves (``curve=``: the front one and the back one, each from the top line
   to the feather line), imprinted into the upper as the operators' curve options are
   (:func:`~wrinkle_cq.wrinkle.imprint.imprint`); the plane fitted to them names the sides.
2. **Inside and outside**: with the toe pointing along +x and up along +z, a right foot's
   inside is +y (``foot="right"``: the half on the side of ``up x (toe - back)``), a left
   foot's the other half.
3. **Flattening**: each half by LSCM then ARAP (:func:`~wrinkle_cq.pattern.flatten.flatten`,
   the plain per-half pattern, whose figures the report keeps), then reweighted ARAP
   (:func:`~wrinkle_cq.pattern.arap.spread_distortion`) that lowers the mean length error and
   then the largest (the mean kept below the plain one's): the distortion spread over the toe and
   the heel instead of peaking at one place. It pays in area: the flat halves come out up to
   ~0.6 % smaller than the 3D ones on real lasts (plain ARAP: ~0.1 %); the forme's area
   tolerance is 1 % (a wrinkled upper's forme holds its wrinkles' material to that). The centre
   line is kept as the smooth edge the flattening lays it.
4. **Registration and mean**: each flat half is moved rigidly (the outside one mirrored) so
   that its toe point is at the origin and its back point on the +x axis (the halves are mirror
   images, both flattened seen from outside the last, so the mirrored outside lies on the inside); the
   two outlines are split at these points into the front-and-top arc and the back-and-feather
   arc, each resampled at ``MEAN_SAMPLES`` points by normalised arc length, and averaged point by
   point: the mean forme. Its distance from each half's outline is reported (max, mean, mm).

Units mm and mm²; the formes lie in the xy plane. The result is a :class:`Forme` (DXF with
layers ``INSIDE``, ``OUTSIDE``, ``MEAN``, ``CENTRE``; SVG/PNG with the stretch map per half).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError, ShapeError
from ..geometry.curves import CurveShape, chain_wires, wire_points
from ..geometry.display import Viewable
from ..geometry.shell import Shell, chain_points
from ..geometry.topology import edges_of, make_compound
from ..io.paths import check_tail, write_atomic
from ..io.shapes import CurveFile, read_curves
from ..validation import check_number
from ..wrinkle.imprint import curve_spec, imprint
from ..wrinkle.report import WrinkleResult
from ..wrinkle.splice import Split
from .arap import length_errors, spread_distortion
from .export import Pattern, polyline, save_figure, triangle_stretch
from .flatten import flatten, map_points, outlines

MEAN_SAMPLES = 400  # points per outline arc for the mean forme
BALANCE_DEG = 3.0  # the rule's plane may turn this much (deg) about the vertical to balance the halves
BALANCE_STEPS = 8  # golden-section steps of that search
BALANCE_ON = "mean"  # the halves are balanced on this length error ("max" or "mean")
BALANCE_ITERATIONS = 30  # ARAP steps of the search's flattenings (flatten's default)
FEET = ("right", "left")


@dataclass(repr=False, eq=False)
class Forme(Viewable):
    """The two flat halves and the mean forme.

    It shows wherever a CadQuery shape does (:mod:`wrinkle_cq.geometry.display`): a
    ``cadquery.Assembly`` "forme" of the outlines ``inside`` (blue), ``outside`` (red), ``mean``
    (black) and the ``centre`` lines (green), registered on each other in the xy plane.

    Attributes
    ----------
    inside, outside : :class:`~wrinkle_cq.pattern.export.Pattern` of each half, registered (toe
        point at the origin, back point on +x; the outside mirrored about that axis)
    mean : (k, 2) closed outline of the mean forme (mm)
    centre : {"inside": [polylines], "outside": [...]}: each half's centre-line edges, flat
    report : per half the distortion, areas and outline lengths against 3D; the mean's distance
        from each half; the centre plane and the points it was registered on
    """

    inside: Pattern
    outside: Pattern
    mean: np.ndarray
    centre: dict
    report: dict = field(default_factory=dict)

    def __post_init__(self):
        self.view_ready()

    def view_name(self) -> str:
        return "forme"

    def view_parts(self) -> list:
        """The halves' and the mean's outlines and the centre lines (xy plane, mm)."""

        def wires(loops, closed):
            return make_compound([polyline(lp, closed) for lp in loops if len(lp) > 1]) if len(loops) else None

        return [
            ("inside", wires(self.inside.outline, True), (0.12, 0.35, 0.85)),
            ("outside", wires(self.outside.outline, True), (0.85, 0.15, 0.12)),
            ("mean", wires([self.mean], True), (0.1, 0.1, 0.1)),
            ("centre", wires(self.centre["inside"] + self.centre["outside"], False), self.REFERENCE),
        ]

    def __repr__(self):
        r = self.report
        halves = "; ".join(
            f"{k} length error max {100 * r[k]['length_error']['max']:.1f} %" for k in ("inside", "outside") if k in r
        )
        mean = f"; mean forme {r['mean']['area']:.0f} mm²" if "mean" in r and "area" in r["mean"] else ""
        return f"Forme({halves}{mean})"

    def dxf(self, path: str | os.PathLike) -> Path:
        """DXF (mm, ``$INSUNITS`` = 4): closed ``LWPOLYLINE`` outlines on layers ``INSIDE``,
        ``OUTSIDE`` and ``MEAN``, the centre-line edges on ``CENTRE``; atomically."""
        import ezdxf

        doc = ezdxf.new("R2010", units=4)
        doc.header["$MEASUREMENT"] = 1
        for name, colour in (("INSIDE", 5), ("OUTSIDE", 1), ("MEAN", 7), ("CENTRE", 3)):
            doc.layers.add(name, color=colour)
        msp = doc.modelspace()
        for layer, pat in (("INSIDE", self.inside), ("OUTSIDE", self.outside)):
            for loop in pat.outline:
                msp.add_lwpolyline([tuple(map(float, p)) for p in loop], close=True, dxfattribs={"layer": layer})
            for line in self.centre[layer.lower()]:
                msp.add_lwpolyline([tuple(map(float, p)) for p in line], close=False, dxfattribs={"layer": "CENTRE"})
        msp.add_lwpolyline([tuple(map(float, p)) for p in self.mean], close=True, dxfattribs={"layer": "MEAN"})
        return write_atomic(path, lambda tmp: doc.saveas(tmp), check=check_tail(b"EOF"))

    def image(self, path: str | os.PathLike) -> Path:
        """SVG or PNG (by suffix): each half's area stretch ``σ1 σ2 - 1`` as a colour map, with
        the mean forme's outline over both; atomically."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import PolyCollection

        fig, axes = plt.subplots(1, 2, figsize=(12, 5))
        errs = {
            k: (lambda sv: sv[:, 0] * sv[:, 1] - 1.0)(p.stretch())
            for k, p in (("inside", self.inside), ("outside", self.outside))
        }
        lim = max(max(float(np.max(np.abs(e))) for e in errs.values()), 1e-6)
        for ax, (key, pat) in zip(axes, (("inside", self.inside), ("outside", self.outside))):
            pc = PolyCollection(pat.flat[pat.triangles], array=errs[key], cmap="coolwarm", edgecolors="none")
            pc.set_clim(-lim, lim)
            ax.add_collection(pc)
            m = np.vstack([self.mean, self.mean[:1]])
            ax.plot(m[:, 0], m[:, 1], "k--", lw=0.7, label="mean forme")
            for line in self.centre[key]:
                ax.plot(line[:, 0], line[:, 1], "-", color="#2a7", lw=1.2)
            r = self.report[key]
            ax.set_title(
                f"{key}: length error max {100 * r['length_error']['max']:.1f} %, mean "
                f"{100 * r['length_error']['mean']:.2f} %; area {100 * r['area']['flat_vs_exact']:+.2f} %",
                fontsize=9,
            )
            ax.set_aspect("equal")
            ax.autoscale()
            ax.set_xlabel("mm")
            ax.legend(loc="lower right", fontsize=8)
        fig.colorbar(pc, ax=axes, label="area stretch σ1σ2 - 1", shrink=0.8)
        return save_figure(fig, path, 110)


def _boundary_loops(shell: Shell, faces: Sequence[int]):
    """The free boundary loops of ``faces`` as dense 3D polylines (mm), with their lengths."""
    sub = shell.subshell(faces)
    loops = []
    for c in sub.chains():
        pts, w = chain_points(sub, c, per_edge=64)
        loops.append((pts, float(w.sum())))
    return loops


def _top_and_feather(shell: Shell, faces) -> tuple[np.ndarray, np.ndarray]:
    """The upper's top line (the shorter boundary loop) and feather line, as 3D polylines."""
    loops = _boundary_loops(shell, faces)
    if len(loops) != 2:
        raise ShapeError(
            f"the upper has {len(loops)} boundary loop(s), not 2 (a top line and a feather line): "
            "give the faces of a last's upper"
        )
    (top, _), (feather, _) = sorted(loops, key=lambda lp: lp[1])
    return top, feather


def _up(top, feather) -> np.ndarray:
    """The last's up direction: unit vector from the feather line's centroid to the top line's."""
    up = top.mean(axis=0) - feather.mean(axis=0)
    return up / np.linalg.norm(up)


def _crossings(loop: np.ndarray, point, normal) -> np.ndarray:
    """Where the closed polyline ``loop`` crosses the plane (linear between its points)."""
    d = (loop - point) @ normal
    d2 = np.roll(d, -1)
    i = np.flatnonzero((d <= 0) != (d2 <= 0))
    t = d[i] / (d[i] - d2[i])
    return loop[i] + t[:, None] * (np.roll(loop, -1, axis=0)[i] - loop[i])


def centre_plane(shape, faces: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The centre plane of a last's upper by the rule of the module docstring: ``(point,
    normal)`` (mm), the plane containing up through the back point along the feather line's
    principal axis, normal = unit ``up x axis`` with the axis pointing to the toe."""
    shell = Shell.of(shape)
    faces = list(range(shell.n_faces)) if faces is None else list(faces)
    return _rule_plane(*_top_and_feather(shell, faces))


def _rule_plane(top, feather) -> tuple[np.ndarray, np.ndarray]:
    """:func:`centre_plane` from the top and feather lines (3D polylines, mm)."""
    up = _up(top, feather)
    toe = feather[int(np.argmax(np.linalg.norm(feather - top.mean(axis=0), axis=1)))]
    back = top[int(np.argmax(np.linalg.norm(top - toe, axis=1)))]
    c = feather - feather.mean(axis=0)
    axis = np.linalg.svd(c - np.outer(c @ up, up), full_matrices=False)[2][0]
    axis = axis if (toe - back) @ axis > 0 else -axis
    n = np.cross(up, axis)
    return back, n / np.linalg.norm(n)


def _registration_points(top, feather, point, normal) -> dict:
    """Where the centre plane meets the feather line at the toe (the crossing farthest from the
    top line's centroid) and the top line at the back (the crossing farthest from the toe), and
    the up direction (feather line's centroid to the top line's)."""
    ct, cf = _crossings(top, point, normal), _crossings(feather, point, normal)
    if len(ct) < 2 or len(cf) < 2:
        raise ShapeError(
            "the centre plane does not cross both the top line and the feather line twice: give a "
            "plane through the toe and the back of the heel"
        )
    toe = cf[int(np.argmax(np.linalg.norm(cf - top.mean(axis=0), axis=1)))]
    back = ct[int(np.argmax(np.linalg.norm(ct - toe, axis=1)))]
    return {"toe": toe.tolist(), "back": back.tolist(), "up": _up(top, feather).tolist()}


def _turned(normal, up, angle):
    """``normal`` turned by ``angle`` (rad) about ``up`` (Rodrigues; ``normal`` is orthogonal to up)."""
    u = np.asarray(up) / np.linalg.norm(up)
    return np.cos(angle) * normal + np.sin(angle) * np.cross(u, normal)


def _balanced(shell, faces, point, normal, up, deflection):
    """The centre plane's normal turned about the vertical (``up``, made orthogonal to it)
    through ``point`` (within +-BALANCE_DEG) so that the larger of the two halves' mean length
    errors is least (golden section on BALANCE_ITERATIONS-step ARAP flattenings). Returns
    (normal, {angle_deg, errors})."""
    up = up - (up @ normal) * normal
    memo = {}

    def worst(deg):
        if deg not in memo:
            n = _turned(normal, up, np.radians(deg))
            try:
                halves = _split(shell, faces, point, n)
                memo[deg] = max(
                    flatten(make_compound(h), deflection=deflection, iterations=BALANCE_ITERATIONS).report[
                        "length_error"
                    ][BALANCE_ON]
                    for h in halves
                )
            except ShapeError:
                memo[deg] = np.inf
        return memo[deg]

    g = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = -BALANCE_DEG, BALANCE_DEG
    c, d = b - g * (b - a), a + g * (b - a)
    for _ in range(BALANCE_STEPS):
        if worst(c) <= worst(d):
            b, d = d, c
            c = b - g * (b - a)
        else:
            a, c = c, d
            d = a + g * (b - a)
    best = min([0.0, c, d], key=worst)
    return _turned(normal, up, np.radians(best)), {
        "angle_deg": float(best),
        "worst_mean_length_error": float(worst(best)),
        "unturned_worst_mean_length_error": float(worst(0.0)),
    }


def _split(shell: Shell, faces, point, normal):
    """The faces split by the plane (the project's splitter, :class:`~wrinkle_cq.wrinkle.splice.Split`,
    with a planar face past the upper as its tool): (faces on the +normal side, faces on the other)."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.BRepGProp import BRepGProp
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt
    from OCP.GProp import GProp_GProps

    upper = make_compound([shell.faces[i] for i in faces])
    box = Bnd_Box()
    BRepBndLib.Add_s(upper, box)
    size = 2.0 * np.sqrt(box.SquareExtent()) + 1.0  # the cutting plane's half width: past the upper
    tool = BRepBuilderAPI_MakeFace(
        gp_Pln(gp_Pnt(*map(float, point)), gp_Dir(*map(float, normal))), -size, size, -size, size
    ).Face()
    pieces = Split(upper, [tool], 0.0, "the centre plane could not split the upper").shell.faces
    plus, minus = [], []
    for f in pieces:
        g = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, g)
        c = g.CentreOfMass()
        (plus if (np.array([c.X(), c.Y(), c.Z()]) - point) @ normal > 0 else minus).append(f)
    if not plus or not minus:
        raise ShapeError("the centre plane does not cut the upper in two: give a plane through it")
    return plus, minus


def _curve_wires(curve) -> list:
    """The centre line given as a curve: a curve file's (path or :class:`~wrinkle_cq.io.shapes.CurveFile`)
    or an OCP/CadQuery edge, wire or compound's separate curves, as wires."""
    spec = curve_spec(curve)
    if isinstance(spec, CurveFile):
        return read_curves(spec.path)
    if isinstance(spec, CurveShape):
        return chain_wires(edges_of(spec.shape), "the centre curve")
    raise ParameterError("the centre curve must be a curve file or an edge, wire or compound of edges")


def _curve_split(shell: Shell, faces, curve, tolerance: float):
    """The upper cut along the centre line given as curves (each imprinted as the operators'
    curve options are, :func:`~wrinkle_cq.wrinkle.imprint.imprint`, its ends on the top and the
    feather lines): the two face sets either side, and points every <= 0.5 mm along the imprinted
    curves (mm)."""
    cur = Shell.of(make_compound([shell.faces[i] for i in faces]))
    samples = []
    for w in _curve_wires(curve):
        imp = imprint(cur, w, tolerance)
        if not imp.imprinted:
            raise ShapeError(
                "the centre curve does not cut the upper: each of its curves must run from the top line "
                "to the feather line (ends on the upper's free boundary)"
            )
        cur = Shell(imp.shape)
        samples.append(wire_points(imp.curve, 0.5)[0])
    tol = 1e-2  # mm: an edge of the imprinted curve lies on it (its samples' chords: ~1e-3 mm)
    parent = list(range(cur.n_faces))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for ei, fl in enumerate(cur.edge_faces):
        if len(fl) == 2 and not _on_polylines(_edge_points(cur.edges[ei]), samples, tol).all():
            parent[root(fl[0])] = root(fl[1])
    groups: dict = {}
    for f in range(cur.n_faces):
        groups.setdefault(root(f), []).append(cur.faces[f])
    if len(groups) != 2:
        raise ShapeError(
            f"the centre curve cuts the upper in {len(groups)} piece(s), not 2: give the centre line down "
            "the front (throat to toe) and down the back (top line to feather line)"
        )
    return list(groups.values()), samples


def _edge_points(edge, k: int = 3) -> np.ndarray:
    """``k`` points (mm) inside an edge, evenly spaced in its parameter."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve

    ad = BRepAdaptor_Curve(edge)
    t = np.linspace(ad.FirstParameter(), ad.LastParameter(), k + 2)[1:-1]
    return np.array([(lambda q: (q.X(), q.Y(), q.Z()))(ad.Value(float(x))) for x in t])


def _on_polylines(P: np.ndarray, lines, tol: float) -> np.ndarray:
    """Whether each 3D point lies within ``tol`` mm of one of the open polylines."""
    d = np.full(len(P), np.inf)
    for L in lines:
        a, b = L[:-1], L[1:]
        ab = b - a
        t = np.clip(
            np.einsum("pij,ij->pi", P[:, None, :] - a[None], ab) / np.maximum(np.sum(ab * ab, 1), 1e-300), 0.0, 1.0
        )
        d = np.minimum(d, np.min(np.linalg.norm(P[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2), axis=1))
    return d <= tol


def _side(fs, point, normal) -> float:
    """Area-weighted mean signed distance (mm) of the faces ``fs`` from the plane."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(make_compound(fs), g)
    c = g.CentreOfMass()
    return float((np.array([c.X(), c.Y(), c.Z()]) - point) @ normal)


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


def _distance(points: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """Distance (mm) of each point to the closed polyline ``loop``."""
    a = loop
    b = np.roll(loop, -1, axis=0)
    ab = b - a
    t = np.clip(
        np.einsum("pij,ij->pi", points[:, None, :] - a[None], ab) / np.maximum(np.sum(ab * ab, 1), 1e-300), 0.0, 1.0
    )
    proj = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - proj, axis=2), axis=1)


def _where(P, T, lerr, back, toe, up) -> dict:
    """Where the largest length error lies: its 3D point, its fraction of the length from the
    back to the toe, of the height from the feather line to the top line, and a word."""
    worst = int(np.argmax(lerr))
    p = P[T[worst]].mean(axis=0)
    axis = toe - back
    f_len = float(np.clip((p - back) @ axis / (axis @ axis), 0.0, 1.0))
    z = P @ up
    f_h = float((p @ up - z.min()) / max(np.ptp(z), 1e-12))
    word = "toe" if f_len > 0.75 else "heel" if f_len < 0.25 else "waist"
    if f_h > 0.8:
        word += ", near the top line"
    elif f_h < 0.2:
        word += ", near the feather line"
    return {
        "point": p.tolist(),
        "length_fraction": f_len,
        "height_fraction": f_h,
        "region": word,
        "length_error": float(lerr[worst]),
    }


def forme(
    shape: Any,
    faces: Sequence[int] | None = None,
    *,
    centre: Any = None,
    curve: Any = None,
    curve_tolerance: float = 1.0,
    foot: str = "right",
    deflection: float | None = None,
    spread: bool = True,
    balance: bool = True,
) -> Forme:
    """A last's upper (or a wrinkled upper) as the pattern maker's forme: two flat halves cut
    along the centre line, inside and outside, and their mean (module docstring).

    Parameters
    ----------
    shape : shape, or a :class:`~wrinkle_cq.wrinkle.report.WrinkleResult` (its wrinkled shape: the
        forme then carries the wrinkles' extra material)
    faces : the upper's face indices (default: all faces, which must be one body)
    centre : ``(point, normal)`` of the centre plane (mm); None (and no ``curve``): :func:`centre_plane`'s rule
    curve : the centre line as curves instead (a STEP/IGES/BREP file's path, or an edge, wire or
        compound): the front one and the back one, each from the top line to the feather line,
        imprinted into the upper as the operators' curve options are (at most ``curve_tolerance``
        mm from it, then projected). The plane fitted to them (its normal turned to the inside of
        a right foot, ``up x (toe - back)``) names the sides and finds the registration points,
        which are then moved to the nearest points of the imprinted curves.
    curve_tolerance : mm, as the operators' ``curve_tolerance``
    foot : ``"right"`` or ``"left"``: which half is the inside
    deflection : tessellation chord deflection (mm), as in :func:`~wrinkle_cq.pattern.flatten.flatten`
    spread : reweight the flattening to lower the largest length error (False: the plain
        per-half LSCM + ARAP patterns)
    balance : turn the rule's plane to balance the halves (no effect with ``centre`` or ``curve`` given)

    Returns
    -------
    Forme
    """
    if isinstance(shape, WrinkleResult):
        shape = shape.topods_shape
    if foot not in FEET:
        raise ParameterError(f"foot must be one of {', '.join(FEET)}, got {foot!r}")
    shell = Shell.of(shape)
    faces = list(range(shell.n_faces)) if faces is None else [int(f) for f in faces]
    if len(shell.subshell(faces).components) > 1:
        raise ShapeError("the faces hold more than one body: give the upper's faces (faces=[...] / --body NAME)")
    if centre is not None and curve is not None:
        raise ParameterError("give the centre line as a plane (centre) or as a curve (curve), not both")
    top, feather = _top_and_feather(shell, faces)
    rule = centre is None and curve is None
    lines = None
    if curve is not None:
        halves2, lines = _curve_split(shell, faces, curve, check_number("curve_tolerance", curve_tolerance))
        allp = np.vstack(lines)
        point = allp.mean(axis=0)
        normal = np.linalg.svd(allp - point, full_matrices=False)[2][-1]
    elif rule:
        point, normal = _rule_plane(top, feather)
    else:
        try:
            point, normal = (np.asarray(v, dtype=float).reshape(3) for v in centre)
        except (TypeError, ValueError):
            raise ParameterError(f"centre must be (point, normal), each x, y, z, got {centre!r}") from None
        if not (np.all(np.isfinite(point)) and np.all(np.isfinite(normal))) or np.linalg.norm(normal) == 0:
            raise ParameterError("the centre plane's point and normal must be finite, the normal not zero")
        normal = normal / np.linalg.norm(normal)
    balanced = None
    if rule and balance:  # turn the plane about the vertical through the back point until the halves balance
        normal, balanced = _balanced(shell, faces, point, normal, _up(top, feather), deflection)
    pts = _registration_points(top, feather, point, normal)
    if lines is None:
        plus, minus = _split(shell, faces, point, normal)
    else:  # the fitted plane's normal to the inside of a right foot; the points onto the imprinted curve
        toe, back = np.asarray(pts["toe"]), np.asarray(pts["back"])
        normal = normal if normal @ np.cross(_up(top, feather), toe - back) > 0 else -normal
        for k in ("toe", "back"):
            pts[k] = allp[int(np.argmin(np.linalg.norm(allp - np.asarray(pts[k]), axis=1)))].tolist()
        plus, minus = halves2 if _side(halves2[0], point, normal) > 0 else halves2[::-1]
    # a right foot's inside is +y with the toe along +x and up +z: the +normal side of up x (toe - back)
    inside_f, outside_f = (plus, minus) if foot == "right" else (minus, plus)
    halves, plain = {}, {}
    for key, fs in (("inside", inside_f), ("outside", outside_f)):
        pat = flatten(make_compound(fs), deflection=deflection)
        plain[key] = {"length_error": dict(pat.report["length_error"]), "area_error": dict(pat.report["area_error"])}
        halves[key] = _spread(pat) if spread else pat
    toe3, back3, up = (np.asarray(pts[k]) for k in ("toe", "back", "up"))
    report: dict = {
        "centre": {
            "point": point.tolist(),
            "normal": normal.tolist(),
            "rule": rule,
            **pts,
            "balance": balanced,
            "curve": None if lines is None else _curve_report(curve),
        },
        "foot": foot,
        "spread": bool(spread),
    }
    reg, arcs = {}, {}
    for key, pat in halves.items():
        R, t, tb = _register(pat, toe3, back3, mirror=(key == "outside"))
        reg[key] = _apply(pat, R, t)
        arcs[key] = _arcs(
            reg[key].outline[0], np.zeros(2), np.array([np.linalg.norm(tb[1] - tb[0]), 0.0]), MEAN_SAMPLES
        )
    mean = 0.5 * (arcs["inside"] + arcs["outside"])
    centre_lines = {}
    for key, pat in reg.items():
        flat_lines, lengths = _outline_parts(pat, point, normal, up, lines)
        centre_lines[key] = flat_lines
        P, T = pat.points3d, pat.triangles
        lerr = np.max(np.abs(pat.stretch() - 1.0), axis=1)
        dist = _distance(mean, pat.outline[0])
        r = pat.report
        report[key] = {
            "faces": len(inside_f if key == "inside" else outside_f),
            "area": r["area"],
            "length_error": r["length_error"],
            "area_error": r["area_error"],
            "plain": plain[key],
            "spread": r.get("spread"),
            "outline": {
                k: {"3d": v[0], "flat": v[1], "error": (v[1] / v[0] - 1.0) if v[0] else None}
                for k, v in lengths.items()
            },
            "largest_distortion": _where(P, T, lerr, back3, toe3, up),
            "mean_distance": {"max": float(dist.max()), "mean": float(dist.mean())},
        }
    spread = _distance(arcs["inside"], reg["outside"].outline[0])
    report["mean"] = {
        "area": float(0.5 * abs(np.sum(mean[:, 0] * np.roll(mean[:, 1], -1) - np.roll(mean[:, 0], -1) * mean[:, 1]))),
        "halves_spread": {"max": float(spread.max()), "mean": float(spread.mean())},
    }
    return Forme(reg["inside"], reg["outside"], mean, centre_lines, report)


def _spread(pat: Pattern) -> Pattern:
    """``pat`` re-flattened by :func:`~wrinkle_cq.pattern.arap.spread_distortion` (its mean length
    error at most ``pat``'s), with its outline and distortion figures recomputed."""
    P3, T = pat.points3d, pat.triangles
    U, info = spread_distortion(P3, T, pat.flat)
    sv = triangle_stretch(P3, U, T)
    _, mx, mean = length_errors(P3, U, T)
    a3 = 0.5 * np.linalg.norm(np.cross(P3[T[:, 1]] - P3[T[:, 0]], P3[T[:, 2]] - P3[T[:, 0]]), axis=1)
    e1, e2 = U[T[:, 1]] - U[T[:, 0]], U[T[:, 2]] - U[T[:, 0]]
    flat = float(np.sum(0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])))
    aerr = sv[:, 0] * sv[:, 1] - 1.0
    r = dict(pat.report)
    r["area"] = {
        **r["area"],
        "flat": flat,
        "flat_vs_exact": flat / r["area"]["exact"] - 1.0,
        "flat_vs_mesh": flat / float(a3.sum()) - 1.0,
    }
    r["length_error"] = {"max": mx, "mean": mean}
    r["area_error"] = {"max": float(np.max(np.abs(aerr))), "mean": float(np.sum(aerr * a3) / a3.sum())}
    r["spread"] = {"steps": info["steps"]}
    return Pattern(outlines(U, T), {}, [], P3, U, T, r)


def _curve_report(curve) -> dict:
    """How the centre curve was given, for the report."""
    return curve_spec(curve).describe()


def _outline_parts(pat: Pattern, point, normal, up, lines=None):
    """The flat centre-line polylines of a half, and the lengths (3D mesh, flat; mm) of its
    outline's parts: ``centre`` (on the plane, or on the polylines ``lines`` of a centre curve),
    ``top`` and ``feather`` (the rest, above and below the middle height along ``up``)."""
    import igl

    loop = np.asarray(igl.boundary_loop(np.ascontiguousarray(pat.triangles, dtype=np.int64)), dtype=np.int64)
    P, U = pat.points3d[loop], pat.flat[loop]
    size = max(float(np.ptp(pat.points3d, axis=0).max()), 1.0)
    tol = max(1e-4 * size, 2.0 * pat.report.get("deflection", 0.0))
    on = np.abs((P - point) @ normal) <= tol if lines is None else _on_polylines(P, lines, tol)
    h = P @ up
    mid = 0.5 * (h.min() + h.max())
    nxt = np.roll(np.arange(len(loop)), -1)
    seg_on = on & on[nxt]
    kinds = np.where(seg_on, "centre", np.where(0.5 * (h + h[nxt]) > mid, "top", "feather"))
    d3 = np.linalg.norm(P[nxt] - P, axis=1)
    d2 = np.linalg.norm(U[nxt] - U, axis=1)
    lengths = {k: [float(d3[kinds == k].sum()), float(d2[kinds == k].sum())] for k in ("centre", "top", "feather")}
    lines, cur = [], []
    for i in range(len(loop)):
        if seg_on[i]:
            cur = cur or [U[i]]
            cur.append(U[nxt[i]])
        elif cur:
            lines.append(np.array(cur))
            cur = []
    if cur:
        if lines and seg_on[0]:  # the run through the loop's start
            lines[0] = np.vstack([np.array(cur), lines[0][1:]])
        else:
            lines.append(np.array(cur))
    return lines, lengths


__all__ = ["Forme", "centre_plane", "forme"]
