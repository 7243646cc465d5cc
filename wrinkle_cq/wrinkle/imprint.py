"""A curve C put onto the shell: projected along the normals, measured, and imprinted.

:func:`imprint` takes any wire (:mod:`wrinkle_cq.geometry.curves`) and returns the shell with C's edges
in it, so that C is an edge chain like any other (``side="both"``, the whole-shell splice):

1. **Distance.** C is sampled every 0.5 mm (at least 200 points) and each sample's nearest
   point on the shell found (inside the trims, :meth:`FaceSurface.project`); the largest
   distance is reported and a curve farther than ``max_distance`` mm is refused, naming it.
2. **Projection** along the normals (``BRepOffsetAPI_NormalProjection``, 3D tolerance 1e-6
   mm): edges lying on the faces, with pcurves. A curve already on the shell (a plane section,
   distance below 1e-4 mm) is used as it is. NormalProjection can drop a piece of a long curve
   (seen: one face's part of a loop around the bundled upper); when the projected length is
   not that of the curve of nearest points (to 0.5 %), or the projection fails, C is instead the C2 spline through the
   nearest points every 0.2 mm (within ~1e-4 mm of the surface on these models; the splitter's
   fuzzy value covers it).
3. **Imprint** (``BRepAlgoAPI_Splitter``, the projected edges as tools): faces are split
   along C, so C becomes edges shared by two faces. That needs C to cut its faces: a closed
   loop, or an open curve whose two ends lie on the free boundary. An open curve that ends
   inside a face cannot split it (OCCT keeps such an edge INTERNAL to the face); it stays a
   curve on the surface (:class:`~wrinkle_cq.geometry.boundary.ProjectedBoundary`, points exact on
   the surface) and the splice cuts the region out along its own closed outline.
4. **Ends on the free boundary.** The geodesic orthogonal to C at an end on the free boundary
   runs along the boundary; unless C meets it at exactly 90 deg and the boundary is itself a
   geodesic there (a cylinder's rim), it leaves the surface at once on one side, and the
   region cannot be cut out there. Given the ``extent`` e, the two geodesics from each such
   end are traced; if one stops short of e, the end is pulled back along C by the least
   ``d`` (from ``1.2 e |cot theta| + 0.02 e``, theta the angle between C and the boundary,
   doubled until both reach e) and then counts as an end inside the surface (the wrinkles
   fade out there). The report lists the angles and the lengths cut.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import GeometryError, ParameterError
from ..geodesics.tracer import Tracer
from ..geometry.boundary import Boundary, BoundaryCurve, ProjectedBoundary, make_boundary
from ..geometry.curves import CurveShape, GivenCurve, as_wire, chain_wire, is_loop, spline_through, wire_points
from ..geometry.nearest import nearest_on_shell
from ..geometry.shell import Shell
from ..geometry.topology import edges_of, make_compound
from ..io.shapes import CurveFile
from ..validation import check_number
from .splice import Split

if TYPE_CHECKING:
    from OCP.TopoDS import TopoDS_Wire

ON_SURFACE = 1e-6  # mm: tolerance of the normal projection
ON_SHELL = 1e-4  # mm: a curve this close is on the shell already (a section; not projected again)
END_ON_BOUNDARY = 1e-4  # mm: an end of C this close to a free edge lies on the free boundary


@dataclass
class Imprint:
    """C on the shell. ``shape``: the shell with C's edges in it (the input's shape when C is
    not imprinted), ``edges``: C's edges in ``shape`` (empty when not imprinted), ``curve``:
    C on the surface as a wire (projected), ``distance``: the largest distance (mm) of the
    given curve from the shell before projecting, ``imprinted``, ``closed``, ``ends_free``:
    for an open C, whether each end lies on the free boundary."""

    shape: object
    edges: list
    curve: object
    distance: float
    imprinted: bool
    closed: bool
    ends_free: tuple = (False, False)
    faces_split: int = 0
    notes: list = field(default_factory=list)
    end_angles: tuple = (None, None)  # deg, where an end meets the free boundary
    pulled_back: tuple = (0.0, 0.0)  # mm cut off each end (oblique ends)
    start: object = None  # (3,) mm: where the given curve starts, on the shell

    def report(self) -> dict:
        return {
            "distance": self.distance,
            "imprinted": self.imprinted,
            "closed": self.closed,
            "ends_on_free_boundary": list(self.ends_free),
            "edges": len(self.edges),
            "faces_split": self.faces_split,
            "end_angles": list(self.end_angles),
            "pulled_back": list(self.pulled_back),
            "notes": list(self.notes),
        }

    def start_offset(self, b: BoundaryCurve) -> float:
        """Arc length (mm) on the boundary ``b`` of the point where the given curve starts: the
        imprinted chain of a loop starts wherever the splitter put its vertex (a face's seam),
        the wave must start where the user's curve does. Nearest of samples every <= 0.5 mm,
        then Newton on ``(C(s) - P) . T(s) = 0``."""
        if self.start is None:
            return 0.0
        p = np.asarray(self.start, dtype=float)
        sv = b.equispaced(max(64, int(np.ceil(b.length / 0.5))))
        s0 = float(sv[int(np.argmin(np.linalg.norm(b.sample(sv).point - p, axis=1)))])
        for _ in range(4):
            smp = b.sample(np.array([s0]))
            s0 = float(s0 - (smp.point[0] - p) @ smp.tangent[0])
        return float(np.mod(s0, b.length)) if b.closed else float(np.clip(s0, 0.0, b.length))


def _project(shape, wire, max_distance: float):
    """C projected along the shell's normals: its edges on the faces (with pcurves)."""
    from OCP.BRepOffsetAPI import BRepOffsetAPI_NormalProjection
    from OCP.GeomAbs import GeomAbs_C2

    npj = BRepOffsetAPI_NormalProjection(shape)
    npj.Add(wire)
    npj.SetParams(ON_SURFACE, ON_SURFACE, GeomAbs_C2, 14, 64)
    npj.SetMaxDistance(2.0 * max_distance + 1e-3)
    npj.Build()
    edges = edges_of(npj.Shape()) if npj.IsDone() else []
    if not edges:
        raise GeometryError("the curve could not be projected onto the shell along its normals")
    return edges


def imprint(shell: Shell, wire: TopoDS_Wire, max_distance: float = 1.0, extent: float | None = None) -> Imprint:
    """C (``wire``, mm) projected onto ``shell`` and imprinted into it (module docstring);
    ``extent`` (mm): pull oblique ends on the free boundary back (step 4; None: leave them).

    Raises
    ------
    GeometryError
        C farther than ``max_distance`` mm from the shell (the message names the distance and
        where), or off the shell's faces altogether; a projection or split that fails.
    """
    pts, length = wire_points(wire)
    closed = is_loop(pts[0], pts[-1])
    gap = float(np.linalg.norm(pts[0] - pts[-1]))
    if not closed and gap < min(1.0, 0.01 * length):
        raise GeometryError(
            f"C's two ends are {gap:.3g} mm apart: close the loop (the same first and last point) "
            "or leave a real gap between its ends"
        )
    foot0, d = _distance(shell, pts, max_distance)
    edges, fuzzy, curve = _on_shell(shell, wire, d, max_distance, closed, gap)
    ends_free, angles, cut, corner = (False, False), [None, None], [0.0, 0.0], [False, False]
    if not closed:
        ends_free, angles, corner = _free_ends(shell, curve, pts)
    notes = []
    if extent is not None and not closed and any(ends_free):
        curve, ends_free, cut = _pull_back_ends(shell, curve, ends_free, angles, corner, extent, notes)
    angles = tuple(angles)
    if not (closed or all(ends_free)):
        notes.append("an end of C lies inside a face: C is kept as a curve on the surface (not imprinted)")
        return Imprint(
            shell.shape, [], curve, d, False, closed, ends_free, notes=notes, end_angles=angles, pulled_back=tuple(cut)
        )
    return _split_in(shell, edges, fuzzy, curve, d, closed, ends_free, angles, foot0[0], notes)


def _distance(shell: Shell, pts: np.ndarray, max_distance: float) -> tuple[np.ndarray, float]:
    """The nearest shell points (n, 3) of C's samples ``pts`` and their largest distance (mm);
    :class:`~wrinkle_cq.errors.GeometryError` when a sample has no face beneath it or lies
    farther than ``max_distance`` mm (naming where)."""
    _, _, foot0, dist = nearest_on_shell(shell, pts, within=max_distance)
    far = ~np.isfinite(dist)
    if far.any():  # beyond every face's box: their true distance, for the message
        dist[far] = nearest_on_shell(shell, pts[far])[3]
    if not np.all(np.isfinite(dist)):
        i = int(np.flatnonzero(~np.isfinite(dist))[0])
        raise GeometryError(
            f"the curve leaves the shell: at ({pts[i][0]:.3f}, {pts[i][1]:.3f}, {pts[i][2]:.3f}) "
            "no face lies beneath it (its projection falls outside every face's trim)"
        )
    worst = int(np.argmax(dist))
    d = float(dist[worst])
    if d > max_distance:
        p = pts[worst]
        raise GeometryError(
            f"the curve is {d:.4g} mm from the shell at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}), more than "
            f"the {max_distance:g} mm allowed (curve_tolerance, --curve-tolerance)"
        )
    return foot0, d


def _on_shell(shell: Shell, wire, d: float, max_distance: float, closed: bool, gap: float):
    """C on the shell (step 2), ``d`` mm from it at most and its ends ``gap`` mm apart: its
    edges (the tools of the split), the splitter's fuzzy value (mm) and C on the surface as a
    wire."""
    on = d <= ON_SHELL
    try:
        edges = edges_of(wire) if on else _project(shell.shape, wire, max_distance)
    except GeometryError:  # (seen: a curve whose ends lie on the free boundary): the spline of the feet below
        edges = []
    fuzzy = max(10.0 * ON_SURFACE, 2.0 * d) if on else 10.0 * ON_SURFACE
    if closed:  # a loop whose ends miss by up to LOOP_TOL (section edges within their tolerance): joined
        fuzzy = max(fuzzy, 2.0 * gap)
    if not on:
        feet = _feet(shell, wire, max_distance)
        if not edges or not _same_length(edges, float(np.linalg.norm(np.diff(feet, axis=0), axis=1).sum())):
            edges, fuzzy = _spline_of_feet(shell, feet, max_distance)
    curve = wire if on else chain_wire(edges, "the projected curve", tol=1e-5)
    return edges, fuzzy, curve


def _free_ends(shell: Shell, curve, pts: np.ndarray) -> tuple[tuple, list, list]:
    """For the ends of an open C (the given curve's first and last of ``pts``): whether each
    lies on the free boundary (tuple), its angle there (deg, None off it) and whether it is a
    corner of the free boundary (:func:`_boundary_angle`)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt

    angles, corner = [None, None], [False, False]
    free = [shell.edges[ei] for ei in shell.free_edges]
    ends_free = []
    for k, p in enumerate((pts[0], pts[-1])):
        if not free:
            ends_free.append(False)
            continue
        q, tan = _end_point(curve, p)
        ds = BRepExtrema_DistShapeShape(BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, q))).Vertex(), make_compound(free))
        on = bool(ds.IsDone() and ds.Value() <= END_ON_BOUNDARY)
        ends_free.append(on)
        if on:
            angles[k], corner[k] = _boundary_angle(ds, tan, shell)
    return tuple(ends_free), angles, corner


def _pull_back_ends(shell: Shell, curve, ends_free: tuple, angles: list, corner: list, extent: float, notes: list):
    """Step 4: the ends on the free boundary pulled back where a geodesic orthogonal to C
    would leave the surface before ``extent`` mm (:func:`_pull_back`), a note appended for
    each. Returns ``(curve, ends_free, cut)``: C shortened (as it is when nothing is cut), which
    ends still lie on the free boundary, and the mm cut off each end."""
    cut = [0.0, 0.0]
    ends = list(ends_free)
    for k in (0, 1):
        if ends_free[k]:
            cut[k] = _pull_back(shell, curve, k, extent, angles[k], at_corner=corner[k])
        if cut[k] > 0:
            ends[k] = False
            where = "a corner of the free boundary" if corner[k] else "the free boundary"
            notes.append(
                f"C meets {where} at {angles[k]:.1f} deg at its {('start', 'end')[k]}: it "
                f"ends {cut[k]:.2f} mm short of it there (a geodesic orthogonal to C would leave the "
                "surface before the extent), the wrinkles fading out"
            )
    if any(cut):
        curve = _cut_ends(curve, cut)
        ends_free = tuple(ends)
    return curve, ends_free, cut


def _split_in(
    shell: Shell, edges, fuzzy: float, curve, d: float, closed: bool, ends_free: tuple, angles: tuple, start, notes
) -> Imprint:
    """Step 3: the shell split along C's ``edges`` (splitter's ``fuzzy`` value, mm) as an
    :class:`Imprint`; C on a face's own periodic seam is kept as a curve on the surface.
    :class:`~wrinkle_cq.errors.GeometryError` when the split loses part of C, does not split
    the faces or leaves C along the free boundary."""
    split = Split(shell.shape, edges, fuzzy, "the curve could not be imprinted into the shell")
    out = split.shell
    chain = [out.edges[k] for e in edges for k in split.images(e)]
    lonely = [out.edge_index(x) for x in chain if len(out.edge_faces[out.edge_index(x)]) != 2]
    if not _same_length(chain, sum(_length(e) for e in edges)):
        raise GeometryError(
            "imprinting the curve lost part of it (its edges in the shell are "
            f"{sum(_length(e) for e in chain):.3f} mm long, the curve {sum(_length(e) for e in edges):.3f})"
        )
    if lonely and all(out.is_seam(k) for k in lonely):  # C on a face's own periodic seam: nothing to split
        notes.append("C runs along a face's periodic seam: it is kept as a curve on the surface (not imprinted)")
        return Imprint(shell.shape, [], curve, d, False, closed, ends_free, notes=notes, end_angles=angles, start=start)
    if lonely:
        run = sum(out.edge_info(k).length for k in lonely)
        raise GeometryError(
            f"{run:.3g} mm of C runs along the shell's free boundary (edges with one face, e.g. a face "
            "met edge-on): a curve is imprinted between two faces; wrinkle that free chain by its "
            "edges (--edges), or move C off it"
        )
    if not chain:
        raise GeometryError("imprinting the curve did not split the faces along it")
    return Imprint(
        out.shape,
        chain,
        curve,
        d,
        True,
        closed,
        ends_free,
        faces_split=out.n_faces - shell.n_faces,
        end_angles=angles,
        start=start,
    )


def boundary_on(shell, edges, curve_tolerance: float = 1.0, extent: float | None = None):
    """C on ``shell`` from any of the ways to give it (:mod:`wrinkle_cq.geometry.curves`): edges of the
    shell as a :class:`~wrinkle_cq.geometry.boundary.Boundary` of the shell itself; a curve (edge or
    wire not of the shell, curve file, points, section) resolved, projected and imprinted
    (:func:`imprint`, at most ``curve_tolerance`` mm away).

    Returns ``(shell, boundary, curve)``: the shell C is on (a new one when C was imprinted),
    the boundary, and the report entry for a curve (None for edges)."""
    spec = curve_spec(edges)
    if spec is None or spec.edge_of(shell):
        return shell, make_boundary(shell, edges), None
    tol = check_number("curve_tolerance", curve_tolerance)
    imp = imprint(shell, spec.wire(shell.shape), tol, extent)
    curve = {**spec.describe(), **imp.report()}
    if imp.imprinted:
        out = Shell(imp.shape)
        b = Boundary(out, imp.edges)
        curve["start_offset"] = imp.start_offset(b) if b.closed else 0.0
        return out, b, curve
    return shell, ProjectedBoundary(shell, imp.curve, max_distance=max(tol, 1e-3)), curve


def _length(edge) -> float:
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GCPnts import GCPnts_AbscissaPoint

    return float(GCPnts_AbscissaPoint.Length_s(BRepAdaptor_Curve(edge)))


def _same_length(edges, length: float, rel: float = 5e-3) -> bool:
    return abs(sum(_length(e) for e in edges) - length) <= rel * length


def _feet(shell, wire, within: float) -> np.ndarray:
    """The nearest shell points (n, 3) mm of C sampled every 0.2 mm (the last one the first's
    on a loop)."""
    pts, _ = wire_points(wire, 0.2)
    foot = nearest_on_shell(shell, pts, within=within)[2]
    if is_loop(pts[0], pts[-1]):
        foot[-1] = foot[0]
    return foot


def _spline_of_feet(shell, feet, within: float):
    """C projected as the C2 spline through its nearest shell points ``feet`` (:func:`_feet`);
    returns its edge (list) and a splitter fuzzy value covering its largest distance from the
    shell."""
    edge = spline_through(feet)
    mids, _ = wire_points(as_wire(edge), 0.1)
    dev = float(np.max(nearest_on_shell(shell, mids, within=within)[3]))
    return [edge], max(10.0 * ON_SURFACE, 2.0 * dev)


def _end_point(curve, p):
    """The end of the (projected) ``curve`` nearest ``p`` (an end of the given curve) and the
    unit tangent there."""
    from OCP.BRepAdaptor import BRepAdaptor_CompCurve
    from OCP.gp import gp_Pnt, gp_Vec

    ad = BRepAdaptor_CompCurve(curve)
    out = []
    for t in (ad.FirstParameter(), ad.LastParameter()):
        q, v = gp_Pnt(), gp_Vec()
        ad.D1(t, q, v)
        out.append((np.array([q.X(), q.Y(), q.Z()]), np.array([v.X(), v.Y(), v.Z()]) / max(v.Magnitude(), 1e-300)))
    return min(out, key=lambda qt: float(np.linalg.norm(qt[0] - p)))


def _boundary_angle(ds, tangent, shell) -> tuple[float, bool]:
    """The angle (deg, 0..90) between C's end tangent and the free boundary at the end
    (``BRepExtrema_DistShapeShape`` solution on a free edge), and whether the end is a vertex of
    the free boundary (a corner: then the smallest angle with the free edges meeting there)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.BRepExtrema import BRepExtrema_IsOnEdge, BRepExtrema_IsVertex
    from OCP.gp import gp_Pnt, gp_Vec
    from OCP.TopoDS import TopoDS

    def angle_with(edge, t) -> float:
        ad = BRepAdaptor_Curve(edge)
        q, v = gp_Pnt(), gp_Vec()
        ad.D1(float(t), q, v)
        e = np.array([v.X(), v.Y(), v.Z()]) / max(v.Magnitude(), 1e-300)
        return float(np.degrees(np.arccos(min(1.0, abs(float(e @ tangent))))))

    for i in range(1, ds.NbSolution() + 1):
        if ds.SupportTypeShape2(i) == BRepExtrema_IsOnEdge:
            t = ds.ParOnEdgeS2(i)
            return angle_with(TopoDS.Edge_s(ds.SupportOnShape2(i)), t[0] if isinstance(t, tuple) else t), False
    for i in range(1, ds.NbSolution() + 1):
        if ds.SupportTypeShape2(i) == BRepExtrema_IsVertex:
            p = ds.PointOnShape2(i)
            found = []
            for ei in shell.free_edges:
                e = shell.edges[ei]
                ad = BRepAdaptor_Curve(e)
                for t in (ad.FirstParameter(), ad.LastParameter()):
                    if ad.Value(t).Distance(p) <= END_ON_BOUNDARY:
                        found.append(angle_with(e, t))
            return (min(found) if found else 90.0), True
    return 90.0, False


def _pull_back(shell, curve, k: int, extent: float, angle, at_corner: bool = False) -> float:
    """How far (mm) end ``k`` (0: start, 1: end) of ``curve`` must move back along it for both
    geodesics orthogonal to it there to reach ``extent`` on the surface (0: as it is). An end
    on a corner of the free boundary is always pulled back: a geodesic from the corner runs
    along the boundary (and the numpy tracer's trim events do not settle there)."""
    pb = ProjectedBoundary(shell, curve, max_distance=1e-3)
    tracer = Tracer(shell)

    def reaches(d: float) -> bool:
        sv = np.array([d if k == 0 else pb.length - d])
        for side in ("left", "right"):
            fr = pb.start_frames(sv, side)
            g = tracer.trace(fr.face, fr.uv, fr.direction, np.full(1, extent))[0]
            if g.length < extent - 1e-9:
                return False
        return True

    if not at_corner and reaches(0.0):
        return 0.0
    th = np.radians(angle if angle is not None else 90.0)
    d = 1.2 * extent * abs(np.cos(th) / max(np.sin(th), 1e-3)) + 0.02 * extent
    while d < pb.length / 3:
        if reaches(d):
            return float(d)
        d *= 2.0
    raise GeometryError(
        f"the geodesics orthogonal to C near its {('start', 'end')[k]} on the free boundary leave "
        f"the surface before the extent {extent:g} mm however far the end is pulled back (up to "
        f"{pb.length / 3:.3g} mm); use a smaller extent"
    )


def _cut_ends(curve, cut):
    """``curve`` (on the surface) less ``cut[0]`` mm at its start and ``cut[1]`` at its end: the
    spline through its points every 0.1 mm in between (the boundary built on it projects its
    samples back onto the surface)."""
    pts, length = wire_points(curve, 0.1)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    keep = (s >= cut[0]) & (s <= s[-1] - cut[1])
    if keep.sum() < 4:
        raise GeometryError(
            f"C ({length:.3g} mm) meets the free boundary so obliquely that nothing is left of it "
            f"once its ends are pulled back by {cut[0]:.3g} and {cut[1]:.3g} mm; draw C closer to "
            "right angles with the boundary"
        )
    return as_wire(spline_through(pts[keep]))


# --------------------------------------------------------------------------- what C is


def curve_spec(obj: Any) -> GivenCurve | None:
    """What ``obj`` says C is: None for edges of the shell (indices, edge lists), else a
    :class:`~wrinkle_cq.geometry.curves.GivenCurve` (a section, points, a curve file, an OCP
    edge/wire: a CadQuery or build123d shape unwrapped)."""
    from OCP.TopAbs import TopAbs_COMPOUND, TopAbs_EDGE, TopAbs_WIRE
    from OCP.TopoDS import TopoDS_Shape

    if isinstance(obj, GivenCurve):
        return obj
    if isinstance(obj, (str, os.PathLike)):
        return CurveFile(os.fspath(obj))
    if isinstance(obj, (list, tuple, range, np.ndarray)) or isinstance(obj, BoundaryCurve):
        return None  # edge indices or edges of the shape, or a boundary already made
    topo = getattr(obj, "wrapped", obj)
    if isinstance(topo, TopoDS_Shape) and topo.ShapeType() in (TopAbs_EDGE, TopAbs_WIRE, TopAbs_COMPOUND):
        return CurveShape(topo)
    raise ParameterError(
        f"C must be edge indices or edges of the shape, a curve (an edge, a wire or a curve file), "
        f"wq.Through(points) or wq.Section(point, normal); got {type(obj).__name__}"
    )


__all__ = ["Imprint", "boundary_on", "curve_spec", "imprint"]
