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

    def build(self):
        shell, surfs, sides = self.shell, self.surfs, self.sides
        F = shell.n_faces
        f_fast = np.array([s is not None for s in surfs], dtype=np.int64)
        f_rect = np.zeros(F, dtype=np.int64)
        f_bounds = np.zeros((F, 4))
        f_band = np.zeros(F)
        f_flip = np.ones(F)
        f_deg = np.ones((F, 2), dtype=np.int64)
        f_ncp = np.full((F, 2), 2, dtype=np.int64)
        f_rat = np.zeros(F, dtype=np.int64)
        uk, vk, pw, seg = [], [], [], []
        f_uk_off, f_vk_off, f_pw_off, f_seg_off = [0], [0], [0], [0]
        e_first = np.zeros(F + 1, dtype=np.int64)  # edge-side ids of face f: e_first[f]..e_first[f+1]
        for f in range(F):
            e_first[f + 1] = e_first[f] + len(sides[f])
        E = int(e_first[-1])
        e_kn, e_pw = [], []
        e_kn_off, e_pw_off = [0], [0]
        e_deg = np.ones(E, dtype=np.int64)
        e_rat = np.zeros(E, dtype=np.int64)
        e_range = np.zeros((E, 2))
        e_side = np.ones(E)
        e_face = np.zeros(E, dtype=np.int64)
        e_twin = np.full(E, -2, dtype=np.int64)
        maxdeg = 1
        for f in range(F):
            s = surfs[f]
            if s is not None:
                fs = shell.surface(f)
                uknots, vknots, p, q, poles, rat = s
                uk.append(uknots)
                vk.append(vknots)
                pw.append(np.ascontiguousarray(poles).ravel())
                f_deg[f] = (p, q)
                f_ncp[f] = poles.shape[:2]
                f_rat[f] = int(rat)
                f_rect[f] = int(fs.is_rectangle)
                f_bounds[f] = fs.uv_bounds
                fs.boundary_polygons()
                f_band[f] = fs.boundary_band[64]
                f_flip[f] = -1.0 if fs.reversed else 1.0
                maxdeg = max(maxdeg, p, q)
                a, b, e_seg, ta, tb, _ = fs.boundary_segments()
                seg.append((a, b, e_first[f] + e_seg, ta, tb))
            f_uk_off.append(f_uk_off[-1] + (len(uk[-1]) if s is not None else 0))
            f_vk_off.append(f_vk_off[-1] + (len(vk[-1]) if s is not None else 0))
            f_pw_off.append(f_pw_off[-1] + (len(pw[-1]) if s is not None else 0))
            f_seg_off.append(f_seg_off[-1] + (len(seg[-1][0]) if s is not None else 0))
            for j, (edge, ei, orient, pc, first, last, _) in enumerate(sides[f]):  # noqa: B007
                e = e_first[f] + j
                knots, deg, poles, rat = pc
                e_kn.append(knots)
                e_pw.append(poles)
                e_kn_off.append(e_kn_off[-1] + len(knots))
                e_pw_off.append(e_pw_off[-1] + len(poles))
                e_deg[e], e_rat[e], e_range[e] = deg, int(rat), (first, last)
                e_face[e] = f
                maxdeg = max(maxdeg, deg)
                try:
                    e_side[e] = shell.interior_side(ei, f, orient)
                except ShapeError:  # no side to tell (a point-like edge): the trim test decides
                    e_side[e] = 1.0
                e_twin[e] = self._twin(f, j, ei, orient, e_first)
        e_adj, e_adjend = self._adjacent(e_first, [sd[6] for lst in sides for sd in lst])

        def cat(xs, shape, dtype=float):
            return np.ascontiguousarray(np.concatenate(xs).astype(dtype)) if xs else np.zeros(shape, dtype=dtype)

        segs = list(zip(*seg)) if seg else [[], [], [], [], []]
        poles = shell_poles(shell)  # the points each face's geodesics hop over (wrinkle_cq.geodesics.poles)
        f_pole_off, pole_xyz = [0], []
        for f in range(F):
            for k in poles.of_face.get(f, ()):
                pole_xyz.append(poles.items[k].point)
            f_pole_off.append(len(pole_xyz))
        return ShellArrays(
            f_fast,
            f_rect,
            f_bounds,
            f_band,
            f_flip,
            np.array(f_uk_off, dtype=np.int64),
            cat(uk, 0),
            np.array(f_vk_off, dtype=np.int64),
            cat(vk, 0),
            f_deg,
            f_ncp,
            np.array(f_pw_off, dtype=np.int64),
            cat(pw, 0),
            f_rat,
            np.array(f_seg_off, dtype=np.int64),
            cat(segs[0], (0, 2)),
            cat(segs[1], (0, 2)),
            cat(segs[2], 0, np.int64),
            cat(segs[3], 0),
            cat(segs[4], 0),
            np.array(e_kn_off, dtype=np.int64),
            cat(e_kn, 0),
            e_deg,
            np.array(e_pw_off, dtype=np.int64),
            cat(e_pw, (0, 3)),
            e_rat,
            e_range,
            e_side,
            e_face,
            e_twin,
            e_adj,
            e_adjend,
            np.array(f_pole_off, dtype=np.int64),
            np.ascontiguousarray(np.reshape(pole_xyz, (-1, 3)), dtype=float),
            float(poles.radius),
            int(maxdeg),
        )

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
