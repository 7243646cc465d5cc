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
   ``BALANCE_DEG`` (:mod:`~wrinkle_cq.pattern.centre_line`), until the larger of the two halves'
   mean length errors is least (a pattern maker balances the halves; the report gives the angle).
   The registration points are where the plane meets the feather line at the toe and the top
   line at the back. Or the centre line is given as curves (``curve=``: the front one and the
   back one, each from the top line to the feather line), imprinted into the upper as the
   operators' curve options are (:func:`~wrinkle_cq.wrinkle.imprint.imprint`); the plane fitted
   to them names the sides.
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
   arc, each resampled at ``MEAN_SAMPLES`` points (:mod:`~wrinkle_cq.pattern.registration`) by
   normalised arc length, and averaged point by point: the mean forme. Its distance from each
   half's outline is reported (max, mean, mm) (:mod:`~wrinkle_cq.pattern.forme_report`).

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
from ..geometry.display import Viewable
from ..geometry.shell import Shell
from ..geometry.topology import make_compound
from ..io.paths import check_tail, write_atomic
from ..wrinkle.imprint import curve_spec
from ..wrinkle.report import WrinkleResult
from .arap import length_errors, spread_distortion
from .centre_line import find_centre_line, rule_plane, top_and_feather
from .export import Pattern, polyline, save_figure, triangle_stretch
from .flatten import flatten, outlines
from .forme_report import half_report, mean_report
from .registration import register_halves

FEET = ("right", "left")
EXCLUSIVE = (("centre", "curve"),)  # given at most one of each group: forme() refuses both, so do job files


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


def centre_plane(shape, faces: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The centre plane of a last's upper by the rule of the module docstring: ``(point,
    normal)`` (mm), the plane containing up through the back point along the feather line's
    principal axis, normal = unit ``up x axis`` with the axis pointing to the toe."""
    shell = Shell.of(shape)
    faces = list(range(shell.n_faces)) if faces is None else list(faces)
    return rule_plane(*top_and_feather(shell, faces))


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
    if centre is not None and curve is not None:  # EXCLUSIVE
        raise ParameterError("give the centre line as a plane (centre) or as a curve (curve), not both")
    top, feather = top_and_feather(shell, faces)
    cl = find_centre_line(shell, faces, top, feather, centre, curve, curve_tolerance, balance, deflection)
    # a right foot's inside is +y with the toe along +x and up +z: the +normal side of up x (toe - back)
    sides = {"inside": cl.plus, "outside": cl.minus} if foot == "right" else {"inside": cl.minus, "outside": cl.plus}
    halves, plain = _flattened_halves(sides, deflection, spread)
    toe3, back3, up = (np.asarray(cl.points[k]) for k in ("toe", "back", "up"))
    report: dict = {
        "centre": {
            "point": cl.point.tolist(),
            "normal": cl.normal.tolist(),
            "rule": cl.rule,
            **cl.points,
            "balance": cl.balance,
            "curve": None if cl.lines is None else _curve_report(curve),
        },
        "foot": foot,
        "spread": bool(spread),
    }
    reg, arcs, mean = register_halves(halves, toe3, back3)
    centre_lines = {}
    for key, pat in reg.items():
        centre_lines[key], report[key] = half_report(pat, len(sides[key]), plain[key], mean, cl, toe3, back3, up)
    report["mean"] = mean_report(mean, arcs["inside"], reg["outside"])
    return Forme(reg["inside"], reg["outside"], mean, centre_lines, report)


def _flattened_halves(sides: dict, deflection, spread: bool) -> tuple[dict, dict]:
    """Each half's faces ``{"inside": [...], "outside": [...]}`` flattened (then by
    :func:`_spread` when ``spread``), and the plain patterns' length and area errors."""
    halves, plain = {}, {}
    for key, fs in sides.items():
        pat = flatten(make_compound(fs), deflection=deflection)
        plain[key] = {"length_error": dict(pat.report["length_error"]), "area_error": dict(pat.report["area_error"])}
        halves[key] = _spread(pat) if spread else pat
    return halves, plain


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


__all__ = ["Forme", "centre_plane", "forme"]
