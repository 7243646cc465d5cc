"""The centre line of a last's upper, and the upper cut along it into two halves.

The rule (:func:`~wrinkle_cq.pattern.forme.centre_plane`, the forme's module docstring): the top
line and the feather line (the upper's two boundary loops, :func:`top_and_feather`), the plane
through the back point along the feather line's principal axis (:func:`rule_plane`), turned
about the vertical to balance the halves (:func:`balanced_normal`); the registration points
where it meets the two lines (:func:`registration_points`). The upper split by a plane
(:func:`split_by_plane`) or along centre curves imprinted into it (:func:`split_by_curve`).
Units: mm.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..errors import ParameterError, ShapeError
from ..geometry.curves import CurveShape, chain_wires, wire_points
from ..geometry.shell import Shell, chain_points
from ..geometry.topology import edges_of, make_compound
from ..io.shapes import CurveFile, read_curves
from ..validation import check_number
from ..wrinkle.imprint import curve_spec, imprint
from ..wrinkle.splice import Split
from .flatten import flatten

BALANCE_DEG = 3.0  # the rule's plane may turn this much (deg) about the vertical to balance the halves
BALANCE_STEPS = 8  # golden-section steps of that search
BALANCE_ON = "mean"  # the halves are balanced on this length error ("max" or "mean")
BALANCE_ITERATIONS = 30  # ARAP steps of the search's flattenings (flatten's default)


def _boundary_loops(shell: Shell, faces: Sequence[int]):
    """The free boundary loops of ``faces`` as dense 3D polylines (mm), with their lengths."""
    sub = shell.subshell(faces)
    loops = []
    for c in sub.chains():
        pts, w = chain_points(sub, c, per_edge=64)
        loops.append((pts, float(w.sum())))
    return loops


def top_and_feather(shell: Shell, faces) -> tuple[np.ndarray, np.ndarray]:
    """The upper's top line (the shorter boundary loop) and feather line, as 3D polylines."""
    loops = _boundary_loops(shell, faces)
    if len(loops) != 2:
        raise ShapeError(
            f"the upper has {len(loops)} boundary loop(s), not 2 (a top line and a feather line): "
            "give the faces of a last's upper"
        )
    (top, _), (feather, _) = sorted(loops, key=lambda lp: lp[1])
    return top, feather


def up_direction(top, feather) -> np.ndarray:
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


def rule_plane(top, feather) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~wrinkle_cq.pattern.forme.centre_plane` from the top and feather lines (3D polylines, mm)."""
    up = up_direction(top, feather)
    toe = feather[int(np.argmax(np.linalg.norm(feather - top.mean(axis=0), axis=1)))]
    back = top[int(np.argmax(np.linalg.norm(top - toe, axis=1)))]
    c = feather - feather.mean(axis=0)
    axis = np.linalg.svd(c - np.outer(c @ up, up), full_matrices=False)[2][0]
    axis = axis if (toe - back) @ axis > 0 else -axis
    n = np.cross(up, axis)
    return back, n / np.linalg.norm(n)


def registration_points(top, feather, point, normal) -> dict:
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
    return {"toe": toe.tolist(), "back": back.tolist(), "up": up_direction(top, feather).tolist()}


def _turned(normal, up, angle):
    """``normal`` turned by ``angle`` (rad) about ``up`` (Rodrigues; ``normal`` is orthogonal to up)."""
    u = np.asarray(up) / np.linalg.norm(up)
    return np.cos(angle) * normal + np.sin(angle) * np.cross(u, normal)


def balanced_normal(shell, faces, point, normal, up, deflection):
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
                halves = split_by_plane(shell, faces, point, n)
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


def split_by_plane(shell: Shell, faces, point, normal):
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


def split_by_curve(shell: Shell, faces, curve, tolerance: float):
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
        if len(fl) == 2 and not on_polylines(_edge_points(cur.edges[ei]), samples, tol).all():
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


def on_polylines(P: np.ndarray, lines, tol: float) -> np.ndarray:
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


def side_of(fs, point, normal) -> float:
    """Area-weighted mean signed distance (mm) of the faces ``fs`` from the plane."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(make_compound(fs), g)
    c = g.CentreOfMass()
    return float((np.array([c.X(), c.Y(), c.Z()]) - point) @ normal)


class CentreLine(NamedTuple):
    """The centre line found: the plane (``point``, unit ``normal``; mm), whether it is the rule's,
    the balancing search's figures (None when not searched), the registration points ``{toe, back,
    up}``, the face sets either side (``plus`` on the +normal side), and the imprinted centre
    curves' points (polylines, mm; None for a plane)."""

    point: np.ndarray
    normal: np.ndarray
    rule: bool
    balance: dict | None
    points: dict
    plus: list
    minus: list
    lines: list | None


def _given_plane(centre) -> tuple[np.ndarray, np.ndarray]:
    """``centre`` = (point, normal) checked: finite, the normal not zero (made unit)."""
    try:
        point, normal = (np.asarray(v, dtype=float).reshape(3) for v in centre)
    except (TypeError, ValueError):
        raise ParameterError(f"centre must be (point, normal), each x, y, z, got {centre!r}") from None
    if not (np.all(np.isfinite(point)) and np.all(np.isfinite(normal))) or np.linalg.norm(normal) == 0:
        raise ParameterError("the centre plane's point and normal must be finite, the normal not zero")
    return point, normal / np.linalg.norm(normal)


def find_centre_line(
    shell: Shell,
    faces: Sequence[int],
    top: np.ndarray,
    feather: np.ndarray,
    centre: Any,
    curve: Any,
    curve_tolerance: float,
    balance: bool,
    deflection: float | None,
) -> CentreLine:
    """The centre line as :func:`~wrinkle_cq.pattern.forme.forme` takes it: the centre curves
    ``curve`` (the plane fitted to them, its normal turned to the inside of a right foot, the
    registration points moved onto them), the plane ``centre``, or (both None) the rule's plane,
    balanced when ``balance``; and the upper cut along it."""
    rule = centre is None and curve is None
    lines = None
    if curve is not None:
        halves2, lines = split_by_curve(shell, faces, curve, check_number("curve_tolerance", curve_tolerance))
        allp = np.vstack(lines)
        point = allp.mean(axis=0)
        normal = np.linalg.svd(allp - point, full_matrices=False)[2][-1]
    elif rule:
        point, normal = rule_plane(top, feather)
    else:
        point, normal = _given_plane(centre)
    balanced = None
    if rule and balance:  # turn the plane about the vertical through the back point until the halves balance
        normal, balanced = balanced_normal(shell, faces, point, normal, up_direction(top, feather), deflection)
    pts = registration_points(top, feather, point, normal)
    if lines is None:
        plus, minus = split_by_plane(shell, faces, point, normal)
    else:  # the fitted plane's normal to the inside of a right foot; the points onto the imprinted curve
        toe, back = np.asarray(pts["toe"]), np.asarray(pts["back"])
        normal = normal if normal @ np.cross(up_direction(top, feather), toe - back) > 0 else -normal
        for k in ("toe", "back"):
            pts[k] = allp[int(np.argmin(np.linalg.norm(allp - np.asarray(pts[k]), axis=1)))].tolist()
        plus, minus = halves2 if side_of(halves2[0], point, normal) > 0 else halves2[::-1]
    return CentreLine(point, normal, rule, balanced, pts, plus, minus, lines)
