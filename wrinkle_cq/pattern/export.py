"""A flat pattern and its files: :class:`Pattern` (outline, boundary edges, reference lines, the
flattened mesh and its distortion report) written as DXF for the cutter and as SVG/PNG stretch
maps; :func:`triangle_stretch`, the per-triangle singular values the report is made of.

Units: mm, the pattern in the xy plane. Every file is written atomically (:mod:`wrinkle_cq.io.paths`).
ezdxf and matplotlib are loaded when a file is written.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakePolygon
from OCP.gp import gp_Pnt

from ..geometry.display import Viewable
from ..geometry.topology import make_compound
from ..io.paths import check_png, check_tail, write_atomic
from .svd2 import singular_values


@dataclass(repr=False, eq=False)
class Pattern(Viewable):
    """A flat pattern.

    It shows wherever a CadQuery shape does (:mod:`wrinkle_cq.geometry.display`): with CadQuery
    loaded it is (made again by :meth:`~wrinkle_cq.geometry.display.Viewable.view_ready` after
    changing its fields, as :func:`~wrinkle_cq.pattern.flatten.flatten` does) a
    ``cadquery.Assembly`` "pattern" of the parts ``piece`` (the flat piece in the xy plane, a
    planar face bounded by the outline), ``outline`` (its loops as edges, as the DXF has them)
    and ``reference`` (the reference lines, green). ``repr`` gives its areas and errors; two
    patterns are equal only when they are the same object (as assemblies are).

    Attributes
    ----------
    outline : closed loops (k, 2) mm in the xy plane, the outer one first (counter-clockwise)
    edges : flat polylines (k, 2) of the B-rep edges on the pattern's boundary, by edge index
    reference : flat polylines of reference lines (wrinkle region boundary, strip geodesics)
    points3d (n, 3), flat (n, 2), triangles (m, 3) : the flattened mesh
    report : the distortion report (see :func:`flatten`)
    """

    outline: list
    edges: dict
    reference: list
    points3d: np.ndarray
    flat: np.ndarray
    triangles: np.ndarray
    report: dict = field(default_factory=dict)

    PIECE = (0.86, 0.74, 0.55)  # the flat piece: leather tan
    OUTLINE = (0.15, 0.15, 0.15)

    def __post_init__(self):
        self.view_ready()

    def view_name(self) -> str:
        return "pattern"

    def view_parts(self) -> list:
        """The flat piece (a planar face; None when there is no outline), its outline loops
        and the reference lines, in the xy plane (mm)."""
        loops = [polyline(loop, closed=True) for loop in self.outline]
        lines = [polyline(line, closed=False) for line in self.reference if len(line) > 1]
        return [
            ("piece", planar_face(self.outline), self.PIECE),
            ("outline", make_compound(loops) if loops else None, self.OUTLINE),
            ("reference", make_compound(lines) if lines else None, self.REFERENCE),
        ]

    def __repr__(self):
        r = self.report
        parts = [f"{len(self.outline)} loop{'s' if len(self.outline) != 1 else ''}"]
        if "area" in r:
            parts.append(f"flat {r['area']['flat']:.1f} mm² vs 3D {r['area']['exact']:.1f} mm²")
        if "length_error" in r:
            parts.append(
                f"length error max {100 * r['length_error']['max']:.2f} %, mean {100 * r['length_error']['mean']:.2f} %"
            )
        if "extra_material" in r:
            parts.append(
                f"extra material {r['extra_material']['mm2']:.1f} mm² ({r['extra_material']['percent']:.2f} %)"
            )
        return f"Pattern({'; '.join(parts)})"

    def stretch(self) -> np.ndarray:
        """(m, 2) singular values σ1 >= σ2 of each triangle's flattening map."""
        return triangle_stretch(self.points3d, self.flat, self.triangles)

    def dxf(self, path: str | os.PathLike) -> Path:
        """Write the pattern as DXF (mm, ``$INSUNITS`` = 4): closed ``LWPOLYLINE`` outlines on
        layer ``OUTLINE``, reference lines on layer ``REFERENCE``; atomically."""
        import ezdxf

        doc = ezdxf.new("R2010", units=4)
        doc.header["$MEASUREMENT"] = 1
        doc.layers.add("OUTLINE", color=7)
        doc.layers.add("REFERENCE", color=1)
        msp = doc.modelspace()
        for loop in self.outline:
            msp.add_lwpolyline([tuple(map(float, p)) for p in loop], close=True, dxfattribs={"layer": "OUTLINE"})
        for line in self.reference:
            msp.add_lwpolyline([tuple(map(float, p)) for p in line], close=False, dxfattribs={"layer": "REFERENCE"})
        return write_atomic(path, lambda tmp: doc.saveas(tmp), check=check_tail(b"EOF"))

    def image(self, path: str | os.PathLike, title: str = "") -> Path:
        """SVG or PNG (by the suffix) of the pattern with the per-triangle area stretch
        ``σ1 σ2 - 1`` as a colour map (matplotlib, off-screen); atomically."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import PolyCollection

        sv = self.stretch()
        err = sv[:, 0] * sv[:, 1] - 1.0
        lim = max(float(np.max(np.abs(err))), 1e-6)
        fig, ax = plt.subplots(figsize=(8, 6))
        pc = PolyCollection(self.flat[self.triangles], array=err, cmap="coolwarm", edgecolors="none")
        pc.set_clim(-lim, lim)
        ax.add_collection(pc)
        for loop in self.outline:
            c = np.vstack([loop, loop[:1]])
            ax.plot(c[:, 0], c[:, 1], "k-", lw=0.8)
        for line in self.reference:
            ax.plot(line[:, 0], line[:, 1], "-", color="#2a7", lw=0.6)
        ax.set_aspect("equal")
        ax.autoscale()
        ax.set_xlabel("mm")
        fig.colorbar(pc, ax=ax, label="area stretch σ1σ2 - 1")
        r = self.report
        ax.set_title(
            title
            or f"flat {r['area']['flat']:.0f} mm² vs 3D {r['area']['exact']:.0f} mm²; "
            f"max length error {r['length_error']['max'] * 100:.2f} %",
            fontsize=9,
        )
        fig.tight_layout()
        return save_figure(fig, path, 120)


def save_figure(fig, path, dpi: int) -> Path:
    """Write a matplotlib figure as SVG or PNG (by the suffix of ``path``), atomically, checked,
    and close it."""
    import matplotlib.pyplot as plt

    fmt = "svg" if str(path).lower().endswith(".svg") else "png"
    try:
        return write_atomic(
            path,
            lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt),
            check=check_png if fmt == "png" else check_tail(b"</svg>"),
        )
    finally:
        plt.close(fig)


def polyline(points, closed: bool):
    """An OCCT wire through 2D points (mm, in the xy plane), closed back to the first point."""
    poly = BRepBuilderAPI_MakePolygon()
    for x, y in np.asarray(points, dtype=float)[:, :2]:
        poly.Add(gp_Pnt(float(x), float(y), 0.0))
    if closed:
        poly.Close()
    return poly.Wire()


def planar_face(loops):
    """The planar face bounded by closed 2D loops (the outer one first; the others holes), or
    None for no loops."""
    if not loops:
        return None

    def signed_area(p):
        p = np.asarray(p, dtype=float)
        return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))

    outer = loops[0] if signed_area(loops[0]) > 0 else loops[0][::-1]  # counter-clockwise
    mf = BRepBuilderAPI_MakeFace(polyline(outer, closed=True), True)
    for hole in loops[1:]:
        mf.Add(polyline(hole if signed_area(hole) < 0 else hole[::-1], closed=True))  # clockwise
    return mf.Face()


def triangle_stretch(P: np.ndarray, U: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Singular values (m, 2), σ1 >= σ2, of the affine maps from the 3D triangles ``P[F]`` (each
    in its own plane) to the flat triangles ``U[F]``."""
    p0, p1, p2 = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    l1 = np.linalg.norm(e1, axis=1)
    x = e1 / l1[:, None]
    n = np.cross(e1, e2)
    y = np.cross(n / np.linalg.norm(n, axis=1)[:, None], x)
    X = np.stack([np.stack([l1, np.zeros_like(l1)], 1), np.stack([np.sum(e2 * x, 1), np.sum(e2 * y, 1)], 1)], 2)
    Y = np.stack([U[F[:, 1]] - U[F[:, 0]], U[F[:, 2]] - U[F[:, 0]]], 2)
    J = Y @ np.linalg.inv(X)
    return singular_values(J)
