"""The curve C of a wrinkle from what a designer has, as one OCCT wire (mm).

The ways to give C (exactly one per call; :func:`wrinkle_cq.wrinkle.imprint.curve_spec` makes one of
these objects from what a caller passes):

* edges of the shell (indices as ``inspect`` lists them, :class:`Edges`, or edge objects): used as
  they are (:class:`~wrinkle_cq.geometry.boundary.Boundary`); not handled here;
* a curve: a CadQuery/build123d/OCP edge or wire (:class:`CurveShape`), or a STEP/IGES/BREP file
  holding edges or wires (:class:`wrinkle_cq.io.shapes.CurveFile`; several edges are chained end
  to end);
* points a spline passes through (:class:`Through`; closed when the first and the last point
  coincide);
* a plane section (:class:`Section`: the shell cut by the plane through ``point`` with
  ``normal``; of several loops, the one nearest ``point``).

A curve and the points are projected onto the shell along its normals and imprinted
(:mod:`wrinkle_cq.wrinkle.imprint`); a section lies on the shell already. Every curve way is a
:class:`GivenCurve`: its wire on a shape, its report entry, the files it reads; each way also
reads its job-file value (``from_job``: checked, in the form a job stores) and makes itself
from that form again (``from_stored``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import GeometryError, ParameterError, ShapeError
from ..validation import check_near_model, unit_vector
from .topology import as_topods, edges_of

if TYPE_CHECKING:
    from numpy.typing import ArrayLike
    from OCP.TopoDS import TopoDS_Edge, TopoDS_Wire

POINT_TOL = 1e-6  # mm: consecutive points closer than this are one point
LOOP_TOL = 1e-3  # mm: a first and a last point this close make a loop (coordinates typed to 3 decimals)


def is_point(x) -> bool:
    """A job-file point: a list of three finite numbers."""
    return (
        isinstance(x, list)
        and len(x) == 3
        and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in x)
    )


class Edges(list):
    """C as edges of the shell: their indices as ``inspect`` lists them."""

    @staticmethod
    def from_job(v, base=None) -> list:
        """A job's ``edges``: a non-empty list of edge indices (else a ParameterError)."""
        if not (
            isinstance(v, list) and v and all(isinstance(e, int) and not isinstance(e, bool) and e >= 0 for e in v)
        ):
            raise ParameterError(f"must be a non-empty list of edge indices, got {v!r}")
        return v

    def files(self) -> list:
        return []


class GivenCurve:
    """A way of giving C as a curve to put onto the shell (not edges of it)."""

    def wire(self, shape: Any) -> TopoDS_Wire:
        """C as one OCCT wire, near ``shape``."""
        raise NotImplementedError

    def describe(self) -> dict:
        """How C was given, for the report (``kind`` and what defines it)."""
        return {"kind": "curve"}

    def edge_of(self, shell) -> bool:
        """Whether it is an edge of ``shell`` itself (C is then that edge, not imprinted)."""
        return False

    def files(self) -> list:
        """The files it reads, as ``(path, what)`` (inputs of the path plan: never written over)."""
        return []


@dataclass(frozen=True)
class Section(GivenCurve):
    """C as the shell cut by the plane through ``point`` (mm) with ``normal``."""

    point: tuple
    normal: tuple

    def __post_init__(self):
        p = _vector("section point", self.point)
        object.__setattr__(self, "point", tuple(map(float, p)))
        object.__setattr__(self, "normal", unit_vector("section normal", self.normal))

    def wire(self, shape: Any) -> TopoDS_Wire:
        """The loop nearest the point (which must lie near the model: :data:`~wrinkle_cq.validation.FAR`)."""
        check_near_model("section point", self.point, model_box(shape))
        return plane_section(shape, self)

    def describe(self) -> dict:
        return {"kind": "section", "point": list(self.point), "normal": list(self.normal)}

    @staticmethod
    def from_job(v, base=None) -> dict:
        if not (
            isinstance(v, dict)
            and set(v) == {"point", "normal"}
            and is_point(v["point"])
            and is_point(v["normal"])
            and any(v["normal"])
        ):
            raise ParameterError(f"must be {{ point = [x, y, z], normal = [nx, ny, nz] }} (normal not zero), got {v!r}")
        return {"section": {"point": [float(c) for c in v["point"]], "normal": [float(c) for c in v["normal"]]}}

    @classmethod
    def from_stored(cls, d: dict) -> Section:
        return cls(tuple(d["section"]["point"]), tuple(d["section"]["normal"]))


@dataclass(frozen=True)
class Through(GivenCurve):
    """C as the spline through ``points`` ((n, 3) mm, n >= 2; a loop when the first and the
    last coincide within 1e-3 mm)."""

    points: tuple

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ParameterError("through points must be a list of finite X,Y,Z triples")
        object.__setattr__(self, "points", tuple(map(tuple, pts.tolist())))

    def wire(self, shape: Any) -> TopoDS_Wire:
        """The spline (its points must lie near the model: :data:`~wrinkle_cq.validation.FAR`)."""
        box = model_box(shape)
        for p in self.points:
            check_near_model("through point", p, box)
        return as_wire(spline_through(self.points))

    def describe(self) -> dict:
        return {"kind": "through", "points": [list(p) for p in self.points]}

    @staticmethod
    def from_job(v, base=None) -> dict:
        if not (isinstance(v, list) and len(v) >= 2 and all(is_point(x) for x in v)):
            raise ParameterError(f"must be a list of at least 2 points [x, y, z] (mm), got {v!r}")
        return {"through": [[float(c) for c in x] for x in v]}

    @classmethod
    def from_stored(cls, d: dict) -> Through:
        return cls(tuple(map(tuple, d["through"])))


@dataclass(frozen=True)
class CurveShape(GivenCurve):
    """C as an OCP edge, wire or compound of edges (a CadQuery/build123d one unwrapped)."""

    shape: Any

    def wire(self, shape: Any) -> TopoDS_Wire:
        return as_wire(self.shape)

    def edge_of(self, shell) -> bool:
        from OCP.TopAbs import TopAbs_EDGE

        return self.shape.ShapeType() == TopAbs_EDGE and shell.find_edge(self.shape) is not None


def model_box(shape) -> tuple:
    """The axis-aligned box (xmin, ymin, zmin, xmax, ymax, zmax) mm of a shape."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.Add_s(as_topods(shape), box)
    return box.Get()


def is_loop(first, last) -> bool:
    """Whether a curve from ``first`` to ``last`` (points, mm) is a loop: they coincide within
    :data:`LOOP_TOL`. The one closedness test for curves given by the user."""
    return bool(np.linalg.norm(np.asarray(first, dtype=float) - np.asarray(last, dtype=float)) <= LOOP_TOL)


def _vector(name: str, v) -> np.ndarray:
    a = np.asarray(v, dtype=float).ravel()
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise ParameterError(f"the {name} must be three finite numbers X,Y,Z, got {v!r}")
    return a


def parse_points(text: str) -> Through:
    """``"X,Y,Z;X,Y,Z;..."`` as :class:`Through` (the command line's ``--through``)."""
    try:
        pts = [[float(c) for c in p.split(",")] for p in text.split(";") if p.strip()]
    except ValueError:
        raise ParameterError(f"--through wants points X,Y,Z;X,Y,Z;... (mm), got {text!r}") from None
    if not pts or any(len(p) != 3 for p in pts):
        raise ParameterError(f"--through wants points X,Y,Z;X,Y,Z;... (mm), got {text!r}")
    return Through(tuple(map(tuple, pts)))


def parse_section(text: str) -> Section:
    """``"PX,PY,PZ;NX,NY,NZ"`` as :class:`Section` (the command line's ``--section``)."""
    parts = [p for p in text.split(";") if p.strip()]
    try:
        vals = [[float(c) for c in p.split(",")] for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 2 or any(len(v) != 3 for v in vals):
        raise ParameterError(f"--section wants a point and a normal PX,PY,PZ;NX,NY,NZ (mm), got {text!r}")
    return Section(tuple(vals[0]), tuple(vals[1]))


def interpolate(points, closed: bool = False, tol: float = 1e-9, error=None):
    """The C2 cubic ``Geom_BSplineCurve`` through ``points`` ((n, 3) mm, chord-length
    parameters; periodic when ``closed``), by ``GeomAPI_Interpolate`` at tolerance ``tol`` mm.
    ``error``: the WrinkleError to raise when it cannot (default a GeometryError)."""
    from OCP.GeomAPI import GeomAPI_Interpolate
    from OCP.gp import gp_Pnt
    from OCP.TColgp import TColgp_HArray1OfPnt

    arr = TColgp_HArray1OfPnt(1, len(points))
    for i, p in enumerate(points):
        arr.SetValue(i + 1, gp_Pnt(*map(float, p)))
    it = GeomAPI_Interpolate(arr, bool(closed), tol)
    it.Perform()
    if not it.IsDone():
        raise error or GeometryError(f"no smooth curve passes through these {len(points)} points")
    return it.Curve()


def spline_through(points: ArrayLike) -> TopoDS_Edge:
    """The C2 cubic interpolating ``points`` (:func:`interpolate`; periodic when the first and
    the last point coincide within 1e-3 mm). Repeated points are dropped."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge

    pts = np.asarray(points, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > POINT_TOL])
    pts = pts[keep]
    closed = len(pts) > 2 and is_loop(pts[0], pts[-1])
    if closed:
        pts = pts[:-1]
    if len(pts) < (3 if closed else 2):
        raise ParameterError(
            f"a curve through points needs at least {3 if closed else 2} distinct points "
            f"({'a loop' if closed else 'open'}), got {len(pts)}"
        )
    err = ParameterError("no spline passes through these points (are some of them repeated?)")
    return BRepBuilderAPI_MakeEdge(interpolate(pts, closed, POINT_TOL, err)).Edge()


def edge_through(points) -> TopoDS_Edge:
    """An open edge interpolating 3D points (mm; consecutive duplicates dropped): a traced
    geodesic as a curve (:func:`interpolate`, never periodic)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge

    pts = np.asarray(points, dtype=float)
    pts = pts[np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])]
    return BRepBuilderAPI_MakeEdge(interpolate(pts)).Edge()


def chain_wires(edges, what: str, tol: float = 1e-4) -> list:
    """The wires ``edges`` make chained end to end (``ShapeAnalysis_FreeBounds``, ends within
    ``tol`` mm joined): one per separate curve."""
    from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_HSequenceOfShape

    if not edges:
        raise ShapeError(f"{what} holds no edges")
    seq = TopTools_HSequenceOfShape()
    for e in edges:
        seq.Append(e)
    wires = TopTools_HSequenceOfShape()
    ShapeAnalysis_FreeBounds.ConnectEdgesToWires_s(seq, tol, False, wires)
    return [TopoDS.Wire_s(wires.Value(i)) for i in range(1, wires.Length() + 1)]


def chain_wire(edges, what: str, tol: float = 1e-4) -> TopoDS_Wire:
    """One wire from ``edges`` chained end to end (:func:`chain_wires`); refused when they make
    several separate curves."""
    wires = chain_wires(edges, what, tol)
    if len(wires) != 1:
        raise ShapeError(f"{what} makes {len(wires)} separate curves (ends more than {tol:g} mm apart); give one curve")
    return wires[0]


def as_wire(curve) -> TopoDS_Wire:
    """An OCP edge, wire or compound of edges as one wire (edges chained)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeWire
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_WIRE
    from OCP.TopoDS import TopoDS

    topo = getattr(curve, "wrapped", curve)
    if topo.ShapeType() == TopAbs_WIRE:
        return TopoDS.Wire_s(topo)
    if topo.ShapeType() == TopAbs_EDGE:
        return BRepBuilderAPI_MakeWire(TopoDS.Edge_s(topo)).Wire()
    return chain_wire(edges_of(topo), "the curve")


def plane_section(shape, section: Section) -> TopoDS_Wire:
    """The loop or arc where the plane cuts ``shape`` nearest the section's point
    (``BRepAlgoAPI_Section`` with pcurves on the faces; its edges lie on the surface)."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Section
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt
    from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_HSequenceOfShape

    sec = BRepAlgoAPI_Section(as_topods(shape), gp_Pln(gp_Pnt(*section.point), gp_Dir(*section.normal)), False)
    sec.ComputePCurveOn1(True)
    sec.Approximation(True)
    sec.Build()
    edges = edges_of(sec.Shape()) if sec.IsDone() else []
    p, n = section.point, section.normal
    if not edges:
        raise ShapeError(
            f"the plane through ({p[0]:g}, {p[1]:g}, {p[2]:g}) with normal ({n[0]:.3g}, {n[1]:.3g}, "
            f"{n[2]:.3g}) does not cut the shell"
        )
    seq = TopTools_HSequenceOfShape()
    for e in edges:
        seq.Append(e)
    wires = TopTools_HSequenceOfShape()
    ShapeAnalysis_FreeBounds.ConnectEdgesToWires_s(seq, LOOP_TOL, False, wires)
    vtx = BRepBuilderAPI_MakeVertex(gp_Pnt(*section.point)).Vertex()
    best, wire = np.inf, None
    for i in range(1, wires.Length() + 1):
        dist = BRepExtrema_DistShapeShape(vtx, wires.Value(i))
        d = dist.Value() if dist.IsDone() else np.inf
        if d < best:
            best, wire = d, TopoDS.Wire_s(wires.Value(i))
    return wire


def wire_points(wire, spacing: float = 0.5, least: int = 200):
    """Points (n, 3) mm along a wire, about ``spacing`` mm apart by arc length (at least
    ``least``), both ends included; and its length (mm)."""
    from OCP.BRepAdaptor import BRepAdaptor_CompCurve
    from OCP.GCPnts import GCPnts_AbscissaPoint, GCPnts_UniformAbscissa

    ad = BRepAdaptor_CompCurve(wire)
    length = GCPnts_AbscissaPoint.Length_s(ad)
    if not length > 0:
        raise ShapeError("the curve has zero length")
    n = max(least, int(np.ceil(length / spacing)) + 1)
    ua = GCPnts_UniformAbscissa(ad, n, 1e-9)
    if not ua.IsDone():
        raise ShapeError("the curve could not be sampled")
    pts = np.array([(lambda p: (p.X(), p.Y(), p.Z()))(ad.Value(ua.Parameter(i))) for i in range(1, ua.NbPoints() + 1)])
    return pts, float(length)


__all__ = [
    "CurveShape",
    "Edges",
    "GivenCurve",
    "Section",
    "Through",
    "as_wire",
    "chain_wire",
    "edge_through",
    "interpolate",
    "is_loop",
    "is_point",
    "parse_points",
    "parse_section",
    "model_box",
    "plane_section",
    "spline_through",
    "wire_points",
]
