"""The trim of one face in its (u, v) parameters: boundary polygons and the inside test.

The face's wires become closed uv polygons from the edges' pcurves (:meth:`Trim.polygons`); a
point is inside by the vectorised even-odd test against them, and a point within the polygons'
sag of the boundary is decided by OCCT's exact ``BRepTopAdaptor_FClass2d`` (:meth:`Trim.inside`).
A face whose boundary is its uv box (:attr:`Trim.is_rectangle`) is tested by the box alone.
Periodic parameters are brought into the face's own period first (:meth:`Trim.wrap_uv`).
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepTools import BRepTools_WireExplorer
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.gp import gp_Pnt2d
from OCP.TopAbs import TopAbs_IN, TopAbs_ON, TopAbs_REVERSED, TopAbs_WIRE
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS


class Trim:
    """The trim of ``face`` (a ``TopoDS_Face``) over its uv box ``uv_bounds`` (u0, u1, v0, v1),
    with the surface's periods (None where not periodic)."""

    def __init__(self, face, uv_bounds, u_period, v_period):
        self.face = face
        self.uv_bounds = uv_bounds
        self.u_period, self.v_period = u_period, v_period
        self._classifier = None
        self._polygons: dict = {}
        #: ``band[samples_per_edge]``: twice the largest chord-to-pcurve distance of the polygons
        self.band: dict[int, float] = {}

    def wrap_uv(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Bring u, v of periodic surfaces into the face's own period (starting at its uv bounds)."""
        u = np.asarray(u, dtype=float)
        v = np.asarray(v, dtype=float)
        u0, _, v0, _ = self.uv_bounds
        if self.u_period:
            u = u0 + np.mod(u - u0 + 1e-12, self.u_period) - 1e-12
        if self.v_period:
            v = v0 + np.mod(v - v0 + 1e-12, self.v_period) - 1e-12
        return u, v

    def polygons(self, samples_per_edge: int = 64) -> list[np.ndarray]:
        """The face's wires as closed uv polygons (each (m, 2)), from the edges' pcurves.

        Also records ``band[samples_per_edge]``, twice the largest
        distance between a polygon chord and its pcurve (measured at chord
        midpoints): points farther than that from every polygon are classified by
        the polygon alone.
        """
        if samples_per_edge not in self._polygons:
            polys, sag = [], 0.0
            for wire in self._wire_samples(samples_per_edge):
                pts = []
                for edge, c2, ts, q in wire:
                    mids = np.array([(c.X(), c.Y()) for c in map(c2.Value, map(float, 0.5 * (ts[1:] + ts[:-1])))])
                    sag = max(sag, float(np.max(np.linalg.norm(mids - 0.5 * (q[1:] + q[:-1]), axis=1))))
                    pts.extend(q[::-1][:-1] if edge.Orientation() == TopAbs_REVERSED else q[:-1])
                if len(pts) >= 3:
                    polys.append(np.array(pts))
            self._polygons[samples_per_edge] = polys
            u0, u1, v0, v1 = self.uv_bounds
            self.band[samples_per_edge] = 2.0 * sag + 1e-9 * max(u1 - u0, v1 - v0, 1e-12)
        return self._polygons[samples_per_edge]

    def _wire_samples(self, samples_per_edge: int):
        """Per wire, per edge (wire order): the oriented edge, its pcurve, ``samples_per_edge``
        edge parameters from first to last and the pcurve points there (m, 2)."""
        wires = []
        exp = TopExp_Explorer(self.face, TopAbs_WIRE)
        while exp.More():
            wexp = BRepTools_WireExplorer(TopoDS.Wire_s(exp.Current()), self.face)
            wire = []
            while wexp.More():
                edge = wexp.Current()
                c2 = BRep_Tool.CurveOnSurface_s(edge, self.face, 0.0, 0.0)
                if c2 is not None:
                    f, l = BRep_Tool.Range_s(edge, self.face)
                    ts = np.linspace(f, l, samples_per_edge)
                    wire.append((edge, c2, ts, np.array([(c.X(), c.Y()) for c in map(c2.Value, map(float, ts))])))
                wexp.Next()
            wires.append(wire)
            exp.Next()
        return wires

    def segments(self, samples_per_edge: int = 64):
        """The face boundary as uv chords tagged with their edge.

        Returns ``(a, b, edges, ta, tb)``: chord ends ``a``, ``b`` (m, 2) in uv,
        the index into ``edges`` (the face's oriented ``TopoDS_Edge`` list, wire
        order) of each chord and the edge parameters ``ta``, ``tb`` of its ends.
        Degenerated edges are included (they have pcurves).
        """
        key = ("seg", samples_per_edge)
        if key not in self._polygons:
            A, B, E, TA, TB, edges = [], [], [], [], [], []
            for wire in self._wire_samples(samples_per_edge):
                for edge, _, ts, q in wire:
                    A.append(q[:-1])
                    B.append(q[1:])
                    TA.append(ts[:-1])
                    TB.append(ts[1:])
                    E.append(np.full(len(ts) - 1, len(edges)))
                    edges.append(edge)
            self._polygons[key] = (
                np.concatenate(A),
                np.concatenate(B),
                np.concatenate(E),
                np.concatenate(TA),
                np.concatenate(TB),
                edges,
            )
        return self._polygons[key]

    def inside(self, u, v, tol: float = 1e-9, wrap: bool = True) -> np.ndarray:
        """True where (u, v) lies inside the face's trim (boundary included).

        ``wrap=False`` skips bringing periodic parameters into the face's period.
        Vectorised even-odd test against the boundary polygons; points close to
        the boundary (where the polygon may differ from the exact pcurves) are
        decided by OCCT's exact ``BRepTopAdaptor_FClass2d``.
        """
        if wrap:
            u, v = self.wrap_uv(np.atleast_1d(u), np.atleast_1d(v))
        u, v = np.atleast_1d(np.asarray(u, dtype=float)).ravel(), np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        pts = np.column_stack([u, v])
        polys = self.polygons()
        u0, u1, v0, v1 = self.uv_bounds
        inbox = (u >= u0 - tol) & (u <= u1 + tol) & (v >= v0 - tol) & (v <= v1 + tol)
        if self.is_rectangle:
            return inbox
        res = np.zeros(u.size, dtype=bool)
        near = np.zeros(u.size, dtype=bool)
        band = self.band[64] + tol
        for poly, (path, tree, half) in zip(polys, self._poly_index()):
            res ^= path.contains_points(pts)
            # candidates within reach of a vertex, then the exact chord distance for those
            cand = np.flatnonzero(np.isfinite(tree.query(pts, distance_upper_bound=band + half)[0]))
            if cand.size:
                near[cand] |= _distance_to_polygon(pts[cand], poly) <= band
        res &= inbox
        check = near & inbox
        if np.any(check):
            cls = self._fclass()
            for i in np.flatnonzero(check):
                st = cls.Perform(gp_Pnt2d(float(u[i]), float(v[i])))
                res[i] = st in (TopAbs_IN, TopAbs_ON)
        return res

    def distance(self, u, v) -> np.ndarray:
        """Distance in uv from (u, v) to the nearest boundary polygon chord (after wrapping)."""
        u, v = self.wrap_uv(np.atleast_1d(u), np.atleast_1d(v))
        pts = np.column_stack([np.ravel(u), np.ravel(v)])
        return np.min([_distance_to_polygon(pts, poly) for poly in self.polygons()], axis=0)

    @property
    def is_rectangle(self) -> bool:
        """True when the face's boundary is just the border of its uv box (no curved or
        partial trim): then the trim test is the box test."""
        if "rect" not in self._polygons:
            u0, u1, v0, v1 = self.uv_bounds
            tu, tv = 1e-9 * max(u1 - u0, 1.0), 1e-9 * max(v1 - v0, 1.0)
            polys = self.polygons(samples_per_edge=9)
            ok = len(polys) == 1
            for poly in polys:
                u, v = poly[:, 0], poly[:, 1]
                ok &= bool(
                    np.all(
                        (np.abs(u - u0) <= tu)
                        | (np.abs(u - u1) <= tu)
                        | (np.abs(v - v0) <= tv)
                        | (np.abs(v - v1) <= tv)
                    )
                )
            self._polygons["rect"] = ok
        return self._polygons["rect"]

    def _poly_index(self):
        """Per boundary polygon: matplotlib Path, KD-tree of its vertices, half its longest chord."""
        if "index" not in self._polygons:
            from matplotlib.path import Path as MplPath  # (loaded when first needed: ~0.3 s)
            from scipy.spatial import cKDTree

            out = []
            for poly in self.polygons():
                seg = np.roll(poly, -1, axis=0) - poly
                out.append((MplPath(poly), cKDTree(poly), 0.5 * float(np.max(np.linalg.norm(seg, axis=1)))))
            self._polygons["index"] = out
        return self._polygons["index"]

    def _fclass(self):
        if self._classifier is None:
            self._classifier = BRepTopAdaptor_FClass2d(self.face, 1e-9)
        return self._classifier


def _distance_to_polygon(pts: np.ndarray, poly: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Distance from each 2D point (n, 2) to the closed polygon (m, 2)."""
    a = poly
    ab = np.roll(poly, -1, axis=0) - poly
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    out = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        p = pts[s : s + chunk, None, :]  # (c, 1, 2)
        t = np.clip(np.einsum("cmk,mk->cm", p - a[None], ab) / ab2, 0.0, 1.0)
        d = p - (a[None] + t[..., None] * ab[None])
        out[s : s + chunk] = np.sqrt(np.einsum("cmk,cmk->cm", d, d).min(axis=1))
    return out
