"""The shell packed into flat numpy arrays for the compiled tracer (:mod:`wrinkle_cq.geodesics.compiled`).

:func:`shell_arrays` packs, once per shell (cached on it): the faces' B-spline surfaces (a
periodic direction unrolled exactly over the face's uv box, a plane as the exact degree-1
B-spline of its affine parametrisation), their boundary chords and sag bands, each face's edge
pcurves as 2D B-splines (a ``Geom2d_Line`` as the exact degree-1 B-spline over its range), the
side of each edge its face lies on, the twin edge-side across each seam, the edges adjacent at
each end, and the poles each face's geodesics hop over. A face that cannot be packed exactly
(analytic surfaces other than planes, conic or offset pcurves) is marked not "fast"
(``f_fast = 0``): the kernel hands a geodesic back to the numpy tracer there. OCP is used here
only to read the data; no OCP object reaches the kernel.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from ..errors import ShapeError
from .poles import shell_poles

ShellArrays = namedtuple(
    "ShellArrays",
    [
        "f_fast",
        "f_rect",
        "f_bounds",
        "f_band",
        "f_flip",
        "f_uk_off",
        "uk",
        "f_vk_off",
        "vk",
        "f_deg",
        "f_ncp",
        "f_pw_off",
        "pw",
        "f_rat",
        "f_seg_off",
        "seg_a",
        "seg_b",
        "seg_e",
        "seg_ta",
        "seg_tb",
        "e_kn_off",
        "e_kn",
        "e_deg",
        "e_pw_off",
        "e_pw",
        "e_rat",
        "e_range",
        "e_side",
        "e_face",
        "e_twin",
        "e_adj",
        "e_adjend",
        "f_pole_off",
        "pole_xyz",
        "pole_r",
        "maxdeg",
    ],
)


# =============================================================================== packing (OCP)


def _pcurve_bspline(c2, first: float, last: float):
    """(knots, degree, poles_w (n, 3) = (w x, w y, w), rational) of a pcurve, exactly in its own
    parameter, or None when it is not a line or a B-spline."""
    from OCP.Geom2d import Geom2d_BSplineCurve, Geom2d_Line, Geom2d_TrimmedCurve

    c = c2
    while isinstance(c, Geom2d_TrimmedCurve):
        c = c.BasisCurve()
    if isinstance(c, Geom2d_Line):
        p0, p1 = c.Value(first), c.Value(last)
        if not last > first:
            return None
        return (
            np.array([first, first, last, last]),
            1,
            np.array([[p0.X(), p0.Y(), 1.0], [p1.X(), p1.Y(), 1.0]]),
            False,
        )
    if isinstance(c, Geom2d_BSplineCurve):
        if c.IsPeriodic():
            c = Geom2d_BSplineCurve.DownCast(c.Copy()) if hasattr(Geom2d_BSplineCurve, "DownCast") else c.Copy()
            c.SetNotPeriodic()
        ks = c.KnotSequence()
        knots = np.array([ks.Value(i) for i in range(ks.Lower(), ks.Upper() + 1)])
        n = c.NbPoles()
        pw = np.empty((n, 3))
        for i in range(n):
            p, w = c.Pole(i + 1), c.Weight(i + 1)
            pw[i] = (p.X() * w, p.Y() * w, w)
        return knots, c.Degree(), pw, bool(c.IsRational())
    return None


def _face_surface(fs):
    """(uknots, vknots, p, q, poles_w (nu, nv, 4), rational) of a fast face, or None."""
    bs = fs.evaluator.bspline
    if bs is not None:
        # a periodic direction is unrolled (exactly) over the face's uv box widened by a period
        # on each side: the kernel never wraps, trim events keep the state inside the box
        u0, u1, v0, v1 = fs.uv_bounds
        bs = bs.unwrapped(
            None if bs.uperiod is None else (u0 - bs.uperiod, u1 + bs.uperiod),
            None if bs.vperiod is None else (v0 - bs.vperiod, v1 + bs.vperiod),
        )
        return bs.uknots, bs.vknots, bs.udegree, bs.vdegree, bs.poles_w, bs.rational
    if fs.kind == "Plane":  # the affine parametrisation as the exact bilinear B-spline
        u0, u1, v0, v1 = fs.uv_bounds
        if not (u1 > u0 and v1 > v0):
            return None
        P = fs.point(np.array([u0, u1, u0, u1]), np.array([v0, v0, v1, v1]))
        pw = np.ones((2, 2, 4))
        pw[0, 0, :3], pw[1, 0, :3], pw[0, 1, :3], pw[1, 1, :3] = P
        return np.array([u0, u0, u1, u1]), np.array([v0, v0, v1, v1]), 1, 1, pw, False
    return None


def _cat(xs, shape, dtype=float):
    """The parts xs concatenated, contiguous (an empty array of ``shape`` if there are none)."""
    return np.ascontiguousarray(np.concatenate(xs).astype(dtype)) if xs else np.zeros(shape, dtype=dtype)


def _empty_arrays(F: int, E: int, surfs) -> dict:
    """The per-face and per-edge-side fields of :class:`ShellArrays` for F faces (``surfs``:
    their packed surfaces, None where not fast) and E edge-sides, before filling."""
    return {
        "f_fast": np.array([s is not None for s in surfs], dtype=np.int64),
        "f_rect": np.zeros(F, dtype=np.int64),
        "f_bounds": np.zeros((F, 4)),
        "f_band": np.zeros(F),
        "f_flip": np.ones(F),
        "f_deg": np.ones((F, 2), dtype=np.int64),
        "f_ncp": np.full((F, 2), 2, dtype=np.int64),
        "f_rat": np.zeros(F, dtype=np.int64),
        "e_deg": np.ones(E, dtype=np.int64),
        "e_rat": np.zeros(E, dtype=np.int64),
        "e_range": np.zeros((E, 2)),
        "e_side": np.ones(E),
        "e_face": np.zeros(E, dtype=np.int64),
        "e_twin": np.full(E, -2, dtype=np.int64),
    }


def _pole_arrays(poles, F: int) -> dict:
    """The points each face's geodesics hop over (:mod:`wrinkle_cq.geodesics.poles`), packed."""
    f_pole_off, pole_xyz = [0], []
    for f in range(F):
        for k in poles.of_face.get(f, ()):
            pole_xyz.append(poles.items[k].point)
        f_pole_off.append(len(pole_xyz))
    return {
        "f_pole_off": np.array(f_pole_off, dtype=np.int64),
        "pole_xyz": np.ascontiguousarray(np.reshape(pole_xyz, (-1, 3)), dtype=float),
        "pole_r": float(poles.radius),
    }


class _Packer:
    """Builds :class:`ShellArrays` for a shell (see :func:`shell_arrays`)."""

    def __init__(self, shell):
        from OCP.BRep import BRep_Tool

        self.shell = shell
        F = shell.n_faces
        surfs = [_face_surface(shell.surface(f)) for f in range(F)]
        sides = []  # per face: list of (edge object, ei, orientation, pcurve data, first, last)
        for f in range(F):
            lst = []
            if surfs[f] is not None:
                fs = shell.surface(f)
                edges = fs.boundary_segments()[5]
                for edge in edges:
                    c2 = BRep_Tool.CurveOnSurface_s(edge, fs.face, 0.0, 0.0)
                    first, last = BRep_Tool.Range_s(edge, fs.face)
                    pc = _pcurve_bspline(c2, first, last) if c2 is not None else None
                    if pc is None:
                        lst = None
                        break
                    ends = np.array([[c2.Value(t).X(), c2.Value(t).Y()] for t in (first, last)])
                    lst.append((edge, shell.edge_index(edge), edge.Orientation(), pc, first, last, ends))
            if lst is None:
                surfs[f] = None
                lst = []
            sides.append(lst)
        self.surfs, self.sides = surfs, sides

    def build(self) -> ShellArrays:
        """The packed arrays (one pass over the faces, their edge-sides in wire order)."""
        F = self.shell.n_faces
        e_first = np.zeros(F + 1, dtype=np.int64)  # edge-side ids of face f: e_first[f]..e_first[f+1]
        for f in range(F):
            e_first[f + 1] = e_first[f] + len(self.sides[f])
        a = _empty_arrays(F, int(e_first[-1]), self.surfs)
        parts = {k: [] for k in ("uk", "vk", "pw", "seg", "e_kn", "e_pw")}  # concatenated at the end
        offs = {k: [0] for k in ("f_uk_off", "f_vk_off", "f_pw_off", "f_seg_off", "e_kn_off", "e_pw_off")}
        maxdeg = 1
        for f in range(F):
            maxdeg = max(maxdeg, self._pack_face(f, e_first, a, parts, offs))
            maxdeg = max(maxdeg, self._pack_sides(f, e_first, a, parts, offs))
        a["e_adj"], a["e_adjend"] = self._adjacent(e_first, [sd[6] for lst in self.sides for sd in lst])
        segs = list(zip(*parts["seg"])) if parts["seg"] else [[], [], [], [], []]
        a.update(_pole_arrays(shell_poles(self.shell), F))
        a.update({k: np.array(v, dtype=np.int64) for k, v in offs.items()})
        a.update(
            uk=_cat(parts["uk"], 0),
            vk=_cat(parts["vk"], 0),
            pw=_cat(parts["pw"], 0),
            seg_a=_cat(segs[0], (0, 2)),
            seg_b=_cat(segs[1], (0, 2)),
            seg_e=_cat(segs[2], 0, np.int64),
            seg_ta=_cat(segs[3], 0),
            seg_tb=_cat(segs[4], 0),
            e_kn=_cat(parts["e_kn"], 0),
            e_pw=_cat(parts["e_pw"], (0, 3)),
            maxdeg=int(maxdeg),
        )
        return ShellArrays(**a)

    def _pack_face(self, f, e_first, a, parts, offs) -> int:
        """Face f's surface and boundary chords into ``a`` / ``parts`` / ``offs``; its largest
        degree (1 for a face that is not fast)."""
        s = self.surfs[f]
        if s is None:
            for key in ("f_uk_off", "f_vk_off", "f_pw_off", "f_seg_off"):
                offs[key].append(offs[key][-1])
            return 1
        fs = self.shell.surface(f)
        uknots, vknots, p, q, poles, rat = s
        parts["uk"].append(uknots)
        parts["vk"].append(vknots)
        parts["pw"].append(np.ascontiguousarray(poles).ravel())
        a["f_deg"][f] = (p, q)
        a["f_ncp"][f] = poles.shape[:2]
        a["f_rat"][f] = int(rat)
        a["f_rect"][f] = int(fs.is_rectangle)
        a["f_bounds"][f] = fs.uv_bounds
        fs.boundary_polygons()
        a["f_band"][f] = fs.boundary_band[64]
        a["f_flip"][f] = -1.0 if fs.reversed else 1.0
        sa, sb, e_seg, ta, tb, _ = fs.boundary_segments()
        parts["seg"].append((sa, sb, e_first[f] + e_seg, ta, tb))
        sizes = (len(parts["uk"][-1]), len(parts["vk"][-1]), len(parts["pw"][-1]), len(parts["seg"][-1][0]))
        for key, n in zip(("f_uk_off", "f_vk_off", "f_pw_off", "f_seg_off"), sizes):
            offs[key].append(offs[key][-1] + n)
        return max(p, q)

    def _pack_sides(self, f, e_first, a, parts, offs) -> int:
        """Face f's edge-sides (pcurves, ranges, interior sides, twins) into ``a`` / ``parts`` /
        ``offs``; their largest degree (1 if none)."""
        maxdeg = 1
        for j, (_, ei, orient, pc, first, last, _) in enumerate(self.sides[f]):
            e = e_first[f] + j
            knots, deg, poles, rat = pc
            parts["e_kn"].append(knots)
            parts["e_pw"].append(poles)
            offs["e_kn_off"].append(offs["e_kn_off"][-1] + len(knots))
            offs["e_pw_off"].append(offs["e_pw_off"][-1] + len(poles))
            a["e_deg"][e], a["e_rat"][e], a["e_range"][e] = deg, int(rat), (first, last)
            a["e_face"][e] = f
            maxdeg = max(maxdeg, deg)
            try:
                a["e_side"][e] = self.shell.interior_side(ei, f, orient)
            except ShapeError:  # no side to tell (a point-like edge): the trim test decides
                a["e_side"][e] = 1.0
            a["e_twin"][e] = self._twin(f, j, ei, orient, e_first)
        return maxdeg

    def _twin(self, f, j, ei, orient, e_first) -> int:
        """Edge-side on the other side of edge-side j of face f: -1 free edge, -2 hand off, -3 a
        degenerated edge (a pole: the geodesic stops there as singular)."""
        shell = self.shell
        if shell.is_degenerated(ei):
            return -3
        nbrs = shell.neighbours(f, ei)
        if not nbrs:
            return -1
        if len(nbrs) > 1 or self.surfs[nbrs[0]] is None:
            return -2
        g = nbrs[0]
        cands = [k for k, sd in enumerate(self.sides[g]) if sd[1] == ei and (g != f or sd[2] != orient)]
        return int(e_first[g] + cands[0]) if len(cands) == 1 else -2

    @staticmethod
    def _adjacent(e_first, ends):
        """For each edge-side end (first, last): the edge-side of the same face whose end is
        nearest in uv, and which end (the vertex's other edge)."""
        E = len(ends)
        ends = np.array(ends).reshape(E, 2, 2)
        adj = np.full((E, 2), -1, dtype=np.int64)
        adjend = np.zeros((E, 2), dtype=np.int64)
        for f in range(len(e_first) - 1):
            ids = np.arange(e_first[f], e_first[f + 1])
            for e in ids:
                for k in (0, 1):
                    best = None
                    for e2 in ids:
                        for k2 in (0, 1):
                            if e2 == e and k2 == k:  # (its own other end: a one-edge closed wire)
                                continue
                            d = float(np.linalg.norm(ends[e, k] - ends[e2, k2]))
                            if best is None or d < best[0]:
                                best = (d, e2, k2)
                    if best is not None:
                        adj[e, k], adjend[e, k] = best[1], best[2]
        return adj, adjend


def shell_arrays(shell) -> ShellArrays:
    """The packed arrays of a :class:`~wrinkle_cq.geometry.shell.Shell` (built once, cached on it)."""
    cache = shell.__dict__.setdefault("_compiled_arrays", {})
    if "arrays" not in cache:
        packer = _Packer(shell)
        arrays = packer.build()
        cache["edges"] = [sd[0] for lst in packer.sides for sd in lst]
        cache["arrays"] = arrays
    return cache["arrays"]


def edge_side_object(shell, e: int):
    """The oriented ``TopoDS_Edge`` of edge-side ``e`` (as in its face's wire)."""
    shell_arrays(shell)
    return shell.__dict__["_compiled_arrays"]["edges"][e]
