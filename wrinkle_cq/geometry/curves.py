"""The curve C of a wrinkle from what a designer has, as one OCCT wire (mm).

Four ways to give C (exactly one per call; :func:`curve_spec` tells them apart):

* edges of the shell (indices as ``inspect`` lists them, or edge objects): used as they are
  (:class:`~wrinkle_cq.geometry.boundary.Boundary`); not handled here;
* a curve: a CadQuery/build123d/OCP edge or wire, or a STEP/IGES/BREP file holding edges or
  wires (:func:`read_curve`; several edges are chained end to end);
* points a spline passes through (:class:`Through`; closed when the first and the last point
  coincide);
* a plane section (:class:`Section`: the shell cut by the plane through ``point`` with
  ``normal``; of several loops, the one nearest ``point``).

A curve and the points are projected onto the shell along its normals and imprinted
(:mod:`wrinkle_cq.wrinkle.imprint`); a section lies on the shell already.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import GeometryError, ParameterError, ShapeError
from ..validation import unit_vector
from .topology import as_topods, edges_of

if TYPE_CHECKING:
    from OCP.TopoDS import TopoDS_Edge, TopoDS_Wire

POINT_TOL = 1e-6  # mm: consecutive points closer than this are one point
LOOP_TOL = 1e-3  # mm: a first and a last point this close make a loop (coordinates typed to 3 decimals)


@dataclass(frozen=True)
class Section:
    """C as the shell cut by the plane through ``point`` (mm) with ``normal``."""

    point: tuple
    normal: tuple

    def __post_init__(self):
        p = _vector("section point", self.point)
        object.__setattr__(self, "point", tuple(map(float, p)))
        object.__setattr__(self, "normal", unit_vector("section normal", self.normal))


@dataclass(frozen=True)
class Through:
    """C as the spline through ``points`` ((n, 3) mm, n >= 2; a loop when the first and the
    last coincide within 1e-3 mm)."""

    points: tuple

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ParameterError("through points must be a list of finite X,Y,Z triples")
        object.__setattr__(self, "points", tuple(map(tuple, pts.tolist())))


@dataclass(frozen=True)
class CurveFile:
    """C as the edges or wires of a STEP, IGES or BREP file (:func:`read_curve`)."""

    path: str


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


def spline_through(points) -> "TopoDS_Edge":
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
        raise ParameterError(f"a curve through points needs at least {3 if closed else 2} distinct points "
                             f"({'a loop' if closed else 'open'}), got {len(pts)}")
    err = ParameterError("no spline passes through these points (are some of them repeated?)")
    return BRepBuilderAPI_MakeEdge(interpolate(pts, closed, POINT_TOL, err)).Edge()


def edge_through(points) -> "TopoDS_Edge":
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
    from OCP.TopTools import TopTools_HSequenceOfShape
    from OCP.TopoDS import TopoDS

    if not edges:
        raise ShapeError(f"{what} holds no edges")
    seq = TopTools_HSequenceOfShape()
    for e in edges:
        seq.Append(e)
    wires = TopTools_HSequenceOfShape()
    ShapeAnalysis_FreeBounds.ConnectEdgesToWires_s(seq, tol, False, wires)
    return [TopoDS.Wire_s(wires.Value(i)) for i in range(1, wires.Length() + 1)]


def chain_wire(edges, what: str, tol: float = 1e-4) -> "TopoDS_Wire":
    """One wire from ``edges`` chained end to end (:func:`chain_wires`); refused when they make
    several separate curves."""
    wires = chain_wires(edges, what, tol)
    if len(wires) != 1:
        raise ShapeError(f"{what} makes {len(wires)} separate curves (ends more than {tol:g} mm apart); "
                         "give one curve")
    return wires[0]


def as_wire(curve) -> "TopoDS_Wire":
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


def plane_section(shape, section: Section) -> "TopoDS_Wire":
    """The loop or arc where the plane cuts ``shape`` nearest the section's point
    (``BRepAlgoAPI_Section`` with pcurves on the faces; its edges lie on the surface)."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Section
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt
    from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
    from OCP.TopTools import TopTools_HSequenceOfShape
    from OCP.TopoDS import TopoDS

    sec = BRepAlgoAPI_Section(as_topods(shape), gp_Pln(gp_Pnt(*section.point), gp_Dir(*section.normal)), False)
    sec.ComputePCurveOn1(True)
    sec.Approximation(True)
    sec.Build()
    edges = edges_of(sec.Shape()) if sec.IsDone() else []
    p, n = section.point, section.normal
    if not edges:
        raise ShapeError(f"the plane through ({p[0]:g}, {p[1]:g}, {p[2]:g}) with normal ({n[0]:.3g}, {n[1]:.3g}, "
                         f"{n[2]:.3g}) does not cut the shell")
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


__all__ = ["CurveFile", "Section", "Through", "as_wire", "chain_wire", "edge_through", "interpolate", "is_loop", "parse_points", "parse_section",
           "plane_section", "spline_through", "wire_points"]
