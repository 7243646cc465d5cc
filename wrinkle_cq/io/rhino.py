"""Rhino ``.3dm`` files in and out (``rhino3dm``, McNeel's openNURBS bindings, MIT; wheels on the package
registry): footwear lasts and uppers straight from the designer's own files.

What is exact and what is within tolerance
------------------------------------------
* NURBS surfaces (and every other Rhino surface, through ``ToNurbsSurface``) become
  ``Geom_BSplineSurface`` exactly: the same degrees, control points, weights and knots. Rhino
  stores ``n + degree - 1`` knots per direction, OCCT's flat vector ``n + degree + 1``: the end
  knots are repeated once more (:func:`occt_knots`). Rhino's periodic surfaces come with their
  wrapped control points and unclamped knots, which OCCT evaluates as they are (a non-periodic
  B-spline over the same domain): exact too. Rhino's control points are homogeneous
  ``(w x, w y, w z, w)``; OCCT's are Euclidean with separate weights.
* A Brep face whose trims are its surface's own boundary (``Brep.IsSurface``: an untrimmed
  surface, the case of a last's upper) becomes the surface's face with its natural bounds:
  exact.
* A trimmed face is bounded by its trims' own 2D curves, exact, read from the Brep's openNURBS
  record (:func:`wrinkle_cq.io.opennurbs.parse_brep`; rhino3dm does not expose them), with 3D edge
  curves built on the surface from them (to 1e-7 mm); a seam's two trims make one seam edge, a
  singular trim (a pole) a degenerated edge. Where the record uses its curves in parts
  (proxy sub-domains: not in files this project writes), the face is bounded by its edges'
  3D curves, exact, with pcurves projected onto the surface (``GeomProjLib.Curve2d``, same
  parameter, to 1e-7 mm), which needs the edges on the surface to that precision.
* A Brep keeps its own topology, not sewn: one OCCT vertex per Rhino vertex, one OCCT edge per
  Rhino edge, a mated edge carrying both faces' pcurves (:func:`_faces_from_trims`; the second
  trim's curve mapped onto the edge's parameter: exact for the files this project writes, where
  both trims run over it; re-approximated by ``BRepLib.SameParameter`` otherwise, the edge's
  tolerance grown to the deviation, about 1e-7 mm). Separate objects are sewn as any loose faces
  are (:func:`wrinkle_cq.geometry.sewing.sew`, in :func:`wrinkle_cq.io.shapes.read_model`); so
  are the faces of a Brep that uses its curves in parts (proxy sub-domains), whose shared edges
  are read once per face.
* Lengths are converted to mm from the model's unit system.
* Out (:func:`write_3dm`): every face, trimmed or not, exactly: its B-spline surface as it is
  (any other surface converted by ``BRepBuilderAPI_NurbsConvert``, exact geometry with the
  pcurves that OCCT recomputes for it), its pcurves and edge curves converted exactly
  (:func:`nurbs_curve`), the ends of consecutive pcurves moved together to openNURBS' 1e-10
  (OCCT's meet within the vertex tolerance), each edge's OCCT tolerance (at least its
  vertices') written as its Rhino tolerance; a degenerated edge on a collapsed side of the
  surface (a pole) is a singular trim, one inside the surface (a sliver of a file, within its
  vertex's tolerance) is left out of its loop. The faces of a connected shell are one Brep
  with shared (mated) edges.

Size: one module per format; reading and writing share the exact conversions between
openNURBS and OCCT (knots, homogeneous control points, trims and pcurves) and are checked
against each other, so they stay together (about 1100 lines).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputFileError, OutputFileError, ShapeError
from ..geometry.topology import as_topods, faces_of
from . import step
from .metadata import FaceMeta, Metadata, face_owners
from .paths import readable_alias, write_atomic

KIND, TITLE = "3dm", "Rhino .3dm"
SUFFIXES = (".3dm",)
CURVES = False  # write_3dm writes faces only

# the model's unit -> mm
_MM_PER_UNIT = {
    "Millimeters": 1.0,
    "Centimeters": 10.0,
    "Decimeters": 100.0,
    "Meters": 1000.0,
    "Kilometers": 1e6,
    "Microns": 1e-3,
    "Nanometers": 1e-6,
    "Inches": 25.4,
    "Feet": 304.8,
    "Yards": 914.4,
    "Mils": 0.0254,
    "Microinches": 2.54e-5,
    "None": 1.0,
    "Unset": 1.0,
}


_PCURVE_PRECISION = 1e-7  # mm: the projection of a trim's 3D curve onto its surface


def occt_knots(rhino_knots, degree: int) -> tuple[list[float], list[int]]:
    """Rhino's knot vector (``n + degree - 1`` values) as OCCT's distinct knots and
    multiplicities (the flat vector ``n + degree + 1``: each end knot once more)."""
    flat = (
        [float(rhino_knots[0])]
        + [float(rhino_knots[i]) for i in range(len(rhino_knots))]
        + [float(rhino_knots[len(rhino_knots) - 1])]
    )
    vals: list[float] = []
    mults: list[int] = []
    for x in flat:
        if vals and abs(x - vals[-1]) <= 1e-14 * max(1.0, abs(x)):
            mults[-1] += 1
        else:
            vals.append(x)
            mults.append(1)
    return vals, mults


def _real_array(values):
    from OCP.TColStd import TColStd_Array1OfReal

    a = TColStd_Array1OfReal(1, len(values))
    for i, x in enumerate(values):
        a.SetValue(i + 1, float(x))
    return a


def _int_array(values):
    from OCP.TColStd import TColStd_Array1OfInteger

    a = TColStd_Array1OfInteger(1, len(values))
    for i, x in enumerate(values):
        a.SetValue(i + 1, int(x))
    return a


def bspline_surface(ns):
    """A rhino3dm ``NurbsSurface`` as the same ``Geom_BSplineSurface`` (exact)."""
    from OCP.Geom import Geom_BSplineSurface
    from OCP.gp import gp_Pnt
    from OCP.TColgp import TColgp_Array2OfPnt
    from OCP.TColStd import TColStd_Array2OfReal

    pu, pv = ns.Degree(0), ns.Degree(1)
    nu, nv = ns.Points.CountU, ns.Points.CountV
    poles = TColgp_Array2OfPnt(1, nu, 1, nv)
    weights = TColStd_Array2OfReal(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            q = ns.Points[i, j]
            w = q.W if ns.IsRational else 1.0
            if not w > 0:
                raise InputFileError(f"a NURBS surface has a control point of weight {w} (weights must be > 0)")
            poles.SetValue(i + 1, j + 1, gp_Pnt(q.X / w, q.Y / w, q.Z / w))
            weights.SetValue(i + 1, j + 1, w)
    uk, um = occt_knots(ns.KnotsU, pu)
    vk, vm = occt_knots(ns.KnotsV, pv)
    args = (_real_array(uk), _real_array(vk), _int_array(um), _int_array(vm), pu, pv, False, False)
    if ns.IsRational:
        return Geom_BSplineSurface(poles, weights, *args)
    return Geom_BSplineSurface(poles, *args)


def _nurbs_curve_data(nc, dim: int):
    """Poles (Cartesian, ``dim`` coordinates), weights, OCCT knots and multiplicities and the
    degree of a rhino3dm ``NurbsCurve`` (homogeneous control points divided out)."""
    if not hasattr(nc, "Points"):
        nc = nc.ToNurbsCurve()
    p, n = nc.Degree, len(nc.Points)
    pts, weights = [], []
    for i in range(n):
        q = nc.Points[i]
        w = q.W if nc.IsRational else 1.0
        pts.append((q.X / w, q.Y / w, q.Z / w)[:dim])
        weights.append(w)
    k, m = occt_knots(nc.Knots, p)
    return pts, (weights if nc.IsRational else None), k, m, p


def _bspline_of(nc, dim: int):
    """A rhino3dm ``NurbsCurve`` as the same OCCT B-spline curve (exact): ``Geom_BSplineCurve``
    (dim 3) or ``Geom2d_BSplineCurve`` (dim 2, its z dropped)."""
    if dim == 3:
        from OCP.Geom import Geom_BSplineCurve as Curve
        from OCP.gp import gp_Pnt as Pnt
        from OCP.TColgp import TColgp_Array1OfPnt as Array
    else:
        from OCP.Geom2d import Geom2d_BSplineCurve as Curve
        from OCP.gp import gp_Pnt2d as Pnt
        from OCP.TColgp import TColgp_Array1OfPnt2d as Array

    pts, weights, k, m, p = _nurbs_curve_data(nc, dim)
    poles = Array(1, len(pts))
    for i, q in enumerate(pts):
        poles.SetValue(i + 1, Pnt(*q))
    if weights is not None:
        return Curve(poles, _real_array(weights), _real_array(k), _int_array(m), p, False)
    return Curve(poles, _real_array(k), _int_array(m), p, False)


def bspline_curve(nc):
    """A rhino3dm ``NurbsCurve`` (3D) as the same ``Geom_BSplineCurve`` (exact)."""
    return _bspline_of(nc, 3)


def _face_of_surface(surf, reversed_: bool, tol: float):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.TopoDS import TopoDS

    face = BRepBuilderAPI_MakeFace(surf, tol).Face()
    return TopoDS.Face_s(face.Reversed()) if reversed_ else face


def _trimmed_face(brep, fi: int, tol: float):
    """A trimmed Brep face: the surface bounded by wires of its loops' edges (3D curves exact,
    pcurves projected to 1e-7 mm); ``tol``: the file's absolute tolerance, for ShapeFix."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeWire
    from OCP.GeomProjLib import GeomProjLib
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    face = brep.Faces[fi]
    surf = bspline_surface(face.UnderlyingSurface().ToNurbsSurface())
    wires = []
    for li in range(len(face.Loops)):
        loop = face.Loops[li]
        mk = BRepBuilderAPI_MakeWire()
        for ti in range(len(loop.Trims)):
            trim = loop.Trims[ti]
            if trim.EdgeIndex < 0:  # a singular trim (a pole): no edge
                continue
            curve = bspline_curve(brep.Edges[trim.EdgeIndex].ToNurbsCurve())
            edge = BRepBuilderAPI_MakeEdge(curve).Edge()
            # its pcurve: the 3D curve projected onto the surface, same parameter, to 1e-7 mm
            c2d = GeomProjLib.Curve2d_s(curve, curve.FirstParameter(), curve.LastParameter(), surf, _PCURVE_PRECISION)
            if c2d is None:
                raise InputFileError(f"Brep face {fi}: an edge of its loop {li} does not lie on its surface")
            BRep_Builder().UpdateEdge(edge, c2d, surf, TopLoc_Location(), _PCURVE_PRECISION)
            mk.Add(TopoDS.Edge_s(edge.Reversed()) if trim.IsReversed else edge)
        if not mk.IsDone():
            raise InputFileError(f"Brep face {fi}: its loop {li} does not close into a wire")
        wires.append((str(loop.LoopType), mk.Wire()))
    outer = ([w for kind, w in wires if kind.endswith("Outer")] or [wires[0][1]])[0]
    inner = [w for _, w in wires if w is not outer]
    out = _bounded_face(surf, outer, inner, tol)
    if _infinity_inside(out):  # the outer loop ran clockwise for OCCT: turn it
        out = _bounded_face(surf, TopoDS.Wire_s(outer.Reversed()), inner, tol)
    return TopoDS.Face_s(out.Reversed()) if face.OrientationIsReversed else out


def _faces_from_trims(tables, surfaces) -> list:
    """The faces of a Brep's parsed tables (:func:`wrinkle_cq.io.opennurbs.parse_brep`), face
    ``i`` on ``surfaces[i]``: bounded by its trims' own 2D curves (exact), each edge's 3D curve
    built on the surface of its first face from that face's 2D curve (``BRepLib.BuildCurve3d``,
    to 1e-7 mm). The Brep's own topology is kept, not sewn: one OCCT vertex per Rhino vertex
    (at its point), one OCCT edge per Rhino edge, a mated edge carrying both faces' pcurves (the
    second face's 2D curve mapped affinely onto the edge's parameter range, turned when its trim
    runs the other way, then made same-parameter, :func:`_same_parameter`); a seam's two trims
    one seam edge (the second pcurve the first moved onto the other side), a singular trim a
    degenerated edge."""
    from OCP.BRepLib import BRepLib
    from OCP.TopoDS import TopoDS

    topo = _BrepTopology(tables)
    faces = [topo.face(fi, surfaces[fi]) for fi in range(len(tables.faces))]
    for edge, face in topo.two_pcurves:
        _same_parameter(edge, face)
    for face in faces:
        BRepLib.UpdateTolerances_s(face)
    return [TopoDS.Face_s(face.Reversed()) if f.reversed else face for face, f in zip(faces, tables.faces)]


class _BrepTopology:
    """The OCCT vertices and edges of one Brep's tables, shared by its faces as they are built
    (:func:`_faces_from_trims`)."""

    def __init__(self, tables):
        from collections import defaultdict

        from OCP.BRep import BRep_Builder

        self.t, self.b = tables, BRep_Builder()
        self.vertices: dict = {}
        self.faces_of_edge = defaultdict(set)  # Rhino edge -> the faces whose loops use it
        for tr in tables.trims:
            if tr.edge >= 0:
                self.faces_of_edge[tr.edge].add(tables.loops[tr.loop].face)
        self.mated: dict = {}  # Rhino edge -> (OCCT edge, its first trim), until its second face takes it
        self.two_pcurves: list = []  # (mated edge, its second face)

    def vertex(self, i):
        from OCP.gp import gp_Pnt
        from OCP.TopoDS import TopoDS_Vertex

        if i not in self.vertices:
            self.vertices[i] = TopoDS_Vertex()
            p = gp_Pnt(*[float(x) for x in self.t.vertices[i].point[:3]])
            self.b.MakeVertex(self.vertices[i], p, _PCURVE_PRECISION)
        return self.vertices[i]

    def face(self, fi: int, surf):
        """Face ``fi`` on ``surf``, forward, its 3D edge curves built (those a former face built kept)."""
        from OCP.BRepLib import BRepLib
        from OCP.TopLoc import TopLoc_Location
        from OCP.TopoDS import TopoDS_Face

        face = TopoDS_Face()
        self.b.MakeFace(face, surf, TopLoc_Location(), _PCURVE_PRECISION)
        wires = [self.wire(li, face) for li in self.t.faces[fi].loops]
        for w in wires:
            self.b.Add(face, w)
        BRepLib.BuildCurves3d_s(face, 1e-7)
        return face

    def wire(self, li: int, face):
        """Loop ``li`` of ``face`` as a wire of shared edges."""
        from OCP.BRep import BRep_Tool
        from OCP.gp import gp_Vec2d
        from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED
        from OCP.TopoDS import TopoDS_Wire

        b, t = self.b, self.t
        wire = TopoDS_Wire()
        b.MakeWire(wire)
        seams: dict = {}  # Rhino edge -> (OCCT edge, its first trim's pcurve)
        uses = [t.trims[k].edge for k in t.loops[li].trims]
        for ti in t.loops[li].trims:
            tr = t.trims[ti]
            c2 = _curve2d(t.curves2d[tr.curve])
            if tr.edge in seams:  # a seam's second trim: the same edge, reversed, its other pcurve
                edge, first = seams.pop(tr.edge)
                a, z = first.Value(first.FirstParameter()), c2.Value(c2.LastParameter())
                other = first.Translated(gp_Vec2d(z.X() - a.X(), z.Y() - a.Y()))
                b.UpdateEdge(edge, first, other, face, _PCURVE_PRECISION)
                b.Add(wire, edge.Oriented(TopAbs_REVERSED))
            elif tr.edge in self.mated:  # a mated edge's second face: the same edge, this face's pcurve
                edge, first = self.mated.pop(tr.edge)
                turned = tr.reversed != first.reversed
                f0, f1 = BRep_Tool.Range_s(edge)  # (its 3D curve's, from its first face)
                b.UpdateEdge(edge, _onto(c2, f0, f1, turned), face, _PCURVE_PRECISION)
                b.Range(edge, face, f0, f1)
                self.two_pcurves.append((edge, face))
                b.Add(wire, edge.Oriented(TopAbs_REVERSED if turned else TopAbs_FORWARD))
            else:
                edge = self._new_edge(tr, c2, face)
                if tr.edge >= 0 and uses.count(tr.edge) == 2:
                    seams[tr.edge] = (edge, c2)
                elif tr.edge >= 0 and len(self.faces_of_edge[tr.edge]) == 2:
                    self.mated[tr.edge] = (edge, tr)
                b.Add(wire, edge)
        return wire

    def _new_edge(self, tr, c2, face):
        """The edge of trim ``tr`` (its pcurve ``c2`` on ``face``) between its vertices; a singular
        trim's is degenerated."""
        from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED
        from OCP.TopoDS import TopoDS_Edge

        b = self.b
        edge = TopoDS_Edge()
        b.MakeEdge(edge)
        b.UpdateEdge(edge, c2, face, _PCURVE_PRECISION)
        b.Range(edge, face, c2.FirstParameter(), c2.LastParameter())
        e = self.t.edges[tr.edge] if tr.edge >= 0 else None
        v0 = tr.vertex if e is None else (e.v1 if tr.reversed else e.v0)
        v1 = tr.vertex if e is None else (e.v0 if tr.reversed else e.v1)
        b.Add(edge, self.vertex(v0).Oriented(TopAbs_FORWARD))
        b.Add(edge, self.vertex(v1).Oriented(TopAbs_REVERSED))
        if e is None:
            b.Degenerated(edge, True)
        return edge


def _same_parameter(edge, face, samples: int = 33) -> None:
    """Make the mated ``edge``'s pcurve on its second ``face`` agree with its 3D curve at equal
    parameters: kept when it already does to 1e-7 mm at ``samples`` points (the files this
    project writes: both trims run over the edge's own parameter), else re-approximated by
    ``BRepLib.SameParameter`` (``ShapeFix_Edge`` where that fails), the edge's tolerance raised
    to the deviation found."""
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Curve2d
    from OCP.BRepLib import BRepLib
    from OCP.ShapeFix import ShapeFix_Edge
    from OCP.Standard import Standard_Failure

    c3, c2, srf = BRepAdaptor_Curve(edge), BRepAdaptor_Curve2d(edge, face), BRep_Tool.Surface_s(face)
    f0, f1 = c3.FirstParameter(), c3.LastParameter()
    worst = 0.0
    for t in np.linspace(f0, f1, samples):
        uv = c2.Value(t)
        worst = max(worst, c3.Value(t).Distance(srf.Value(uv.X(), uv.Y())))
    b = BRep_Builder()
    if worst <= _PCURVE_PRECISION:
        b.SameParameter(edge, True)
        b.UpdateEdge(edge, max(BRep_Tool.Tolerance_s(edge), worst))
        return
    b.SameParameter(edge, False)
    try:
        BRepLib.SameParameter_s(edge, _PCURVE_PRECISION)
    except Standard_Failure:
        ShapeFix_Edge().FixSameParameter(edge)


def _onto(c2, f0: float, f1: float, turned: bool):
    """A copy of the 2D B-spline ``c2`` over ``[f0, f1]`` (its knots mapped affinely), run the
    other way when ``turned``: the same trace, on an edge's parameter."""
    from OCP.BSplCLib import BSplCLib
    from OCP.Geom2d import Geom2d_BSplineCurve

    c = (
        Geom2d_BSplineCurve(c2.Poles(), c2.Weights(), c2.Knots(), c2.Multiplicities(), c2.Degree(), False)
        if c2.IsRational()
        else Geom2d_BSplineCurve(c2.Poles(), c2.Knots(), c2.Multiplicities(), c2.Degree(), False)
    )
    if turned:
        c.Reverse()
    knots = c.Knots()
    BSplCLib.Reparametrize_s(f0, f1, knots)
    c.SetKnots(knots)
    return c


def _curve2d(nc):
    """A 2D rhino3dm ``NurbsCurve`` as the same ``Geom2d_BSplineCurve`` (exact)."""
    return _bspline_of(nc, 2)


def _tables(brep):
    """The Brep's parsed tables when its trims and edges use their curves whole and in their
    own direction (the layout :func:`wrinkle_cq.io.opennurbs.parse_brep` describes, which this
    module writes), else None."""
    from . import opennurbs

    try:
        t = opennurbs.parse_brep(brep)
    except (ValueError, KeyError, IndexError):
        return None
    ex = t.extra
    for raw, c in zip(ex["trim_raw"], [t.curves2d[tr.curve] for tr in t.trims]):
        if raw["proxy_reversed"] or list(raw["proxy_domain"]) != [c.Domain.T0, c.Domain.T1]:
            return None
    for raw, e in zip(ex["edge_raw"], t.edges):
        c = t.curves3d[e.curve]
        if raw["proxy_reversed"] or list(raw["proxy_domain"]) != [c.Domain.T0, c.Domain.T1]:
            return None
    return t


def _bounded_face(surf, outer, inner, tol: float):
    """The face of ``surf`` inside ``outer`` and outside ``inner``, pcurves computed and the
    wires fixed by ``ShapeFix_Face`` within ``tol``."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.ShapeFix import ShapeFix_Face
    from OCP.TopoDS import TopoDS

    mf = BRepBuilderAPI_MakeFace(surf, outer, True)
    for w in inner:
        mf.Add(w)
    fix = ShapeFix_Face(mf.Face())
    fix.SetPrecision(tol)
    fix.Perform()
    return TopoDS.Face_s(fix.Face())


def _infinity_inside(face) -> bool:
    """True when the face's classifier puts the point at infinity inside (its outer wire is
    oriented the wrong way)."""
    from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
    from OCP.TopAbs import TopAbs_IN

    return BRepTopAdaptor_FClass2d(face, 1e-9).PerformInfinitePoint() == TopAbs_IN


def _brep_faces(brep, tol: float) -> list:
    if brep.IsSurface and len(brep.Faces) == 1:
        face = brep.Faces[0]
        return [
            _face_of_surface(
                bspline_surface(face.UnderlyingSurface().ToNurbsSurface()), face.OrientationIsReversed, tol
            )
        ]
    tables = _tables(brep)
    if tables is None:
        return [_trimmed_face(brep, fi, tol) for fi in range(len(brep.Faces))]
    return _faces_from_trims(
        tables, [bspline_surface(brep.Faces[fi].UnderlyingSurface().ToNurbsSurface()) for fi in range(len(brep.Faces))]
    )


def _objects(path: Path):
    """The file's model and, per object holding B-rep geometry, ``(faces, attributes)`` (faces in
    file units, in the file's order)."""
    try:
        import rhino3dm
    except ImportError:  # pragma: no cover - a dependency
        raise InputFileError(f"{path}: reading .3dm needs rhino3dm (pip install rhino3dm)") from None
    model = rhino3dm.File3dm.Read(str(path))
    if model is None:
        raise InputFileError(f"{path}: not a readable Rhino .3dm file")
    tol = float(model.Settings.ModelAbsoluteTolerance or 0.0) or 1e-3
    out, skipped = [], 0
    for obj in model.Objects:
        geo = obj.Geometry
        if isinstance(geo, rhino3dm.Extrusion):
            geo = geo.ToBrep(True)
        if isinstance(geo, rhino3dm.Brep):
            out.append((_brep_faces(geo, tol), obj.Attributes))
        elif isinstance(geo, rhino3dm.Surface):
            out.append(([_face_of_surface(bspline_surface(geo.ToNurbsSurface()), False, tol)], obj.Attributes))
        else:
            skipped += 1
    if not out:
        raise InputFileError(f"{path}: the file holds no surfaces or Breps ({skipped} other object(s))")
    return model, out


def _to_mm(shape, model):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.gp import gp_Trsf

    unit = str(model.Settings.ModelUnitSystem).split(".")[-1]
    if unit not in _MM_PER_UNIT:
        raise InputFileError(f"unsupported Rhino model unit {unit!r}")
    if _MM_PER_UNIT[unit] == 1.0:
        return shape
    t = gp_Trsf()
    t.SetScaleFactor(_MM_PER_UNIT[unit])
    return BRepBuilderAPI_Transform(shape, t, True).Shape()


def sniffs(head: bytes) -> bool:
    """The file's first bytes are an openNURBS (Rhino .3dm) file's."""
    return head.startswith(b"3D Geometry File Format ")


def read_raw(path: Path):
    """The faces of a ``.3dm`` file as they are (:func:`read_3dm_raw`), the file opened through an
    ASCII alias where its name is not one (openNURBS' reader)."""
    with readable_alias(path) as name:
        return read_3dm_raw(Path(name))


def read_3dm_metadata(path: Path):
    """Names and colours of a ``.3dm`` file's objects as face metadata
    (:class:`wrinkle_cq.io.metadata.Metadata`, the same that STEP files give): each face gets its
    object's name (or, without one, its layer's full path) and its object's display colour
    (the object's own, or its layer's). Faces in mm, as :func:`read_3dm_raw` reads them."""
    return _metadata(path)[0]


def _metadata(path: Path):
    """:func:`read_3dm_metadata`'s ``Metadata`` (each face's :attr:`FaceMeta.source` the index
    of its object in ``objects``, :attr:`FaceMeta.layer` its layer's full path), the rhino3dm
    model, and the attributes of each object read as faces (``objects``, in the file's order)."""
    from OCP.TopoDS import TopoDS

    model, objects = _objects(path)
    layers = {i: model.Layers[i] for i in range(len(model.Layers))}
    meta, attributes = Metadata(), []
    for k, (faces, att) in enumerate(objects):
        attributes.append(att)
        layer = layers.get(att.LayerIndex)
        name = att.Name or (layer.FullPath if layer is not None else None) or None
        src = str(att.ColorSource).split(".")[-1]
        rgba = att.ObjectColor if src == "ColorFromObject" or layer is None else layer.Color
        colour = tuple(c / 255.0 for c in rgba[:3])
        for f in faces:
            meta.faces.append(
                FaceMeta(
                    TopoDS.Face_s(_to_mm(f, model)), name, colour, layer.FullPath if layer is not None else None, k
                )
            )
    return meta, model, attributes


_ATTRIBUTES = (
    "Name",
    "LayerIndex",
    "ColorSource",
    "ObjectColor",
    "PlotColor",
    "PlotColorSource",
    "PlotWeight",
    "PlotWeightSource",
    "LinetypeIndex",
    "LinetypeSource",
    "MaterialIndex",
    "MaterialSource",
    "Mode",
    "Visible",
    "WireDensity",
    "Url",
    "CastsShadows",
    "ReceivesShadows",
    "DisplayOrder",
)


def _copy_attributes(att, keep_id: bool):
    """A new ``ObjectAttributes`` with ``att``'s name, layer, colour and its source (by layer
    stays by layer), plot, linetype and material settings, user text and groups; its object id
    too when ``keep_id`` (the first Brep written for that object)."""
    import rhino3dm

    out = rhino3dm.ObjectAttributes()
    for name in _ATTRIBUTES:
        try:
            setattr(out, name, getattr(att, name))
        except (AttributeError, TypeError):  # a field this rhino3dm does not expose or set
            pass
    for key, value in att.GetUserStrings():
        out.SetUserString(key, value)
    for g in att.GetGroupList() or ():
        out.AddToGroup(g)
    if keep_id:
        out.Id = att.Id
    return out


def read_3dm_raw(path: Path):
    """The surfaces and Breps of a ``.3dm`` file as one compound of faces (mm; not yet sewn).

    Raises
    ------
    InputFileError
        Unreadable file, or one with no surfaces or Breps (meshes, curves and points are not
        read: a wrinkle needs B-rep faces).
    """
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    model, objects = _objects(path)
    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    for faces, _ in objects:
        for f in faces:
            b.Add(comp, f)
    return _to_mm(comp, model)


# --------------------------------------------------------------------------- writing


def nurbs_surface(bs):
    """A ``Geom_BSplineSurface`` (non-periodic) as the same rhino3dm ``NurbsSurface`` (exact:
    OCCT's flat knot vector less its first and last knot, homogeneous control points)."""
    import rhino3dm

    rational = bs.IsURational() or bs.IsVRational()
    nu, nv = bs.NbUPoles(), bs.NbVPoles()
    ns = rhino3dm.NurbsSurface.Create(3, rational, bs.UDegree() + 1, bs.VDegree() + 1, nu, nv)
    for i in range(nu):
        for j in range(nv):
            p = bs.Pole(i + 1, j + 1)
            w = bs.Weight(i + 1, j + 1) if rational else 1.0
            ns.Points[i, j] = rhino3dm.Point4d(w * p.X(), w * p.Y(), w * p.Z(), w)
    for knots, seq in ((ns.KnotsU, bs.UKnotSequence()), (ns.KnotsV, bs.VKnotSequence())):
        flat = [seq.Value(k) for k in range(seq.Lower(), seq.Upper() + 1)]
        for k, x in enumerate(flat[1:-1]):
            knots[k] = x
    return ns


def nurbs_curve(bc):
    """An OCCT B-spline curve (``Geom_BSplineCurve``, or ``Geom2d_BSplineCurve`` for a 2D one)
    as the same rhino3dm ``NurbsCurve`` of dimension 3 (or 2), exact: OCCT's flat knot vector
    less its first and last knot, homogeneous control points. A periodic curve is written in
    its non-periodic form over the same domain."""
    import rhino3dm
    from OCP.Geom2d import Geom2d_BSplineCurve

    two = isinstance(bc, Geom2d_BSplineCurve)
    if bc.IsPeriodic():
        bc = bc.Copy()
        bc.SetNotPeriodic()
    rational = bc.IsRational()  # (weights are read only then: see nurbs_surface)
    n = bc.NbPoles()
    nc = rhino3dm.NurbsCurve(2 if two else 3, rational, bc.Degree() + 1, n)
    for i in range(n):
        p = bc.Pole(i + 1)
        w = bc.Weight(i + 1) if rational else 1.0
        nc.Points[i] = rhino3dm.Point4d(w * p.X(), w * p.Y(), 0.0 if two else w * p.Z(), w)
    seq = bc.KnotSequence()
    for k in range(seq.Lower() + 1, seq.Upper()):
        nc.Knots[k - seq.Lower() - 1] = seq.Value(k)
    return nc


def _segment(curve, first: float, last: float):
    """``curve`` (2D or 3D) over ``[first, last]`` as a non-periodic B-spline: OCCT's exact
    conversion (knot insertion for a B-spline; rational arcs for a conic)."""
    from OCP.Geom import Geom_TrimmedCurve
    from OCP.Geom2d import Geom2d_Curve, Geom2d_TrimmedCurve
    from OCP.Geom2dConvert import Geom2dConvert
    from OCP.GeomConvert import GeomConvert

    if isinstance(curve, Geom2d_Curve):
        bs = Geom2dConvert.CurveToBSplineCurve_s(Geom2d_TrimmedCurve(curve, first, last))
    else:
        bs = GeomConvert.CurveToBSplineCurve_s(Geom_TrimmedCurve(curve, first, last))
    if bs.IsPeriodic():
        bs.SetNotPeriodic()
    return bs


def _nurbs_face(face):
    """``(nf, bs, original, shift)``: the face with a B-spline surface and pcurves, FORWARD
    (the face itself when its surface is a ``Geom_BSplineSurface``, else
    ``BRepBuilderAPI_NurbsConvert``'s, which reparameterises the surface and recomputes the
    pcurves); ``bs`` its surface, non-periodic and covering the face's uv box (a periodic
    direction is cut at a knot inserted at the box's start when the face crosses the surface's
    seam: exact); ``original(edge)`` the input edge an edge of ``nf`` came from; ``shift`` the
    (du, dv) to add to pcurves (whole periods) so that they lie in ``bs``'s domain."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert
    from OCP.BRepTools import BRepTools
    from OCP.Geom import Geom_BSplineSurface
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FORWARD
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedMapOfShape

    if isinstance(BRep_Tool.Surface_s(face), Geom_BSplineSurface):
        nf = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))

        def original(e):
            return e
    else:
        mk = BRepBuilderAPI_NurbsConvert(face, True)
        nf = TopoDS.Face_s(mk.Shape().Oriented(TopAbs_FORWARD))
        edges = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(face, TopAbs_EDGE, edges)
        back = {}
        converted = TopTools_IndexedMapOfShape()
        for i in range(1, edges.Extent() + 1):
            back[converted.Add(mk.ModifiedShape(edges.FindKey(i)))] = TopoDS.Edge_s(edges.FindKey(i))

        def original(e):
            return back[converted.FindIndex(e)]

    bs = BRep_Tool.Surface_s(nf).Copy()
    box = BRepTools.UVBounds_s(nf)
    shift = [0.0, 0.0]
    for d in (0, 1):
        if not (bs.IsUPeriodic() if d == 0 else bs.IsVPeriodic()):
            continue
        lo, hi = bs.Bounds()[2 * d : 2 * d + 2]
        period, eps = hi - lo, 1e-9 * (hi - lo)
        a, b = box[2 * d : 2 * d + 2]
        k = np.floor((a - lo + eps) / period)
        shift[d] = -k * period
        a, b = a + shift[d], b + shift[d]
        if b > hi + eps:  # the face crosses the seam: the period starting at a
            ins, org = (bs.InsertUKnot, bs.SetUOrigin) if d == 0 else (bs.InsertVKnot, bs.SetVOrigin)
            ins(a, 1, 0.0, True)
            knots = (
                [bs.UKnot(i) for i in range(1, bs.NbUKnots() + 1)]
                if d == 0
                else [bs.VKnot(i) for i in range(1, bs.NbVKnots() + 1)]
            )
            org(int(np.argmin(np.abs(np.array(knots) - a))) + 1)
        (bs.SetUNotPeriodic if d == 0 else bs.SetVNotPeriodic)()
    return nf, bs, original, tuple(shift)


def _close_loop(curves) -> float:
    """Make each 2D curve of a loop end exactly where the next starts (openNURBS asks for
    1e-10 relative; OCCT's pcurves meet within their vertices' tolerance): both end control
    points go to the junction's midpoint, kept on the u (or v) of a curve that is an
    isoparametric line there. Returns the largest gap closed (uv units)."""
    import rhino3dm

    ends, iso = [], []
    for c in curves:
        cvs = c.Points
        p = np.array([[q.X / q.W, q.Y / q.W] for q in (cvs[i] for i in range(len(cvs)))])
        ends.append([p[0], p[-1]])
        iso.append([np.ptp(p[:, d]) <= 1e-12 * max(1.0, float(np.abs(p[:, d]).max())) for d in (0, 1)])

    def move(c, i, target):
        w = c.Points[i].W
        c.Points[i] = rhino3dm.Point4d(w * target[0], w * target[1], 0.0, w)

    worst = 0.0
    for k in range(len(curves)):
        n = (k + 1) % len(curves)
        end, start = ends[k][1], ends[n][0]
        gap = float(np.abs(end - start).max())
        if gap == 0.0:
            continue
        worst = max(worst, gap)
        target = 0.5 * (end + start)
        for j, pt in ((k, end), (n, start)):
            for d in (0, 1):
                if iso[j][d]:
                    target[d] = pt[d]
        move(curves[k], len(curves[k].Points) - 1, target)
        move(curves[n], 0, target)
        ends[k][1], ends[n][0] = target, target
    return worst


def _sides():
    from .opennurbs import Iso

    return (Iso.W_iso, Iso.S_iso, Iso.E_iso, Iso.N_iso)


class _BrepParts:
    """The parts of one Rhino Brep (:mod:`wrinkle_cq.io.opennurbs`) gathered from OCCT faces: the
    faces' shared vertices and edges become shared (mated) Rhino vertices and edges."""

    def __init__(self):
        from OCP.TopTools import TopTools_IndexedMapOfShape

        from . import opennurbs as on

        self.on = on
        self.surfaces, self.curves3d, self.curves2d = [], [], []
        self.vertices, self.edges, self.trims, self.loops, self.faces = [], [], [], [], []
        self._vmap, self._emap = TopTools_IndexedMapOfShape(), TopTools_IndexedMapOfShape()

    def vertex(self, v, tol: float = 0.0) -> int:
        from OCP.BRep import BRep_Tool

        i = self._vmap.Add(v) - 1
        if i == len(self.vertices):
            p = BRep_Tool.Pnt_s(v)
            self.vertices.append(self.on.Vertex((p.X(), p.Y(), p.Z()), BRep_Tool.Tolerance_s(v)))
        self.vertices[i].tolerance = max(self.vertices[i].tolerance, tol)
        return i

    def edge(self, e, tol: float) -> int:
        """The Rhino edge of input edge ``e`` (its 3D curve over its range, in its FORWARD
        direction); ``tol``: the tolerance of the edge on the face using it."""
        from OCP.BRep import BRep_Tool
        from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
        from OCP.BRepLib import BRepLib
        from OCP.TopAbs import TopAbs_FORWARD
        from OCP.TopExp import TopExp
        from OCP.TopoDS import TopoDS

        i = self._emap.Add(e) - 1
        if i == len(self.edges):
            e = TopoDS.Edge_s(e.Oriented(TopAbs_FORWARD))
            src = e
            if BRep_Tool.Curve_s(e, 0.0, 0.0) is None:  # pcurves only: build the 3D curve on a copy
                src = TopoDS.Edge_s(BRepBuilderAPI_Copy(e).Shape())
                BRepLib.BuildCurve3d_s(src, 1e-7)
            self.curves3d.append(nurbs_curve(_segment(BRep_Tool.Curve_s(src, 0.0, 0.0), *BRep_Tool.Range_s(src))))
            v0, v1 = TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e)
            # openNURBS holds a trim's ends to the edge's within the edge's tolerance; OCCT to
            # the vertices' (which may be larger: files with gaps)
            etol = max(BRep_Tool.Tolerance_s(src), tol, BRep_Tool.Tolerance_s(v0), BRep_Tool.Tolerance_s(v1))
            self.edges.append(self.on.Edge(len(self.curves3d) - 1, self.vertex(v0, etol), self.vertex(v1, etol), etol))
        self.edges[i].tolerance = max(self.edges[i].tolerance, tol)
        return i

    def add_face(self, face) -> None:
        """Add an OCCT face: its surface, its loops (outer first) and their trims."""
        import rhino3dm
        from OCP.BRep import BRep_Tool
        from OCP.BRepTools import BRepTools, BRepTools_WireExplorer
        from OCP.TopAbs import TopAbs_REVERSED, TopAbs_WIRE
        from OCP.TopExp import TopExp, TopExp_Explorer
        from OCP.TopoDS import TopoDS

        on = self.on
        nf, bs, original, (du, dv) = _nurbs_face(face)
        self.surfaces.append(nurbs_surface(bs))
        fi = len(self.faces)
        outer = BRepTools.OuterWire_s(nf)
        wires = [outer]
        ex = TopExp_Explorer(nf, TopAbs_WIRE)
        while ex.More():
            if not ex.Current().IsSame(outer):
                wires.append(TopoDS.Wire_s(ex.Current()))
            ex.Next()
        loops = []
        for k, wire in enumerate(wires):
            trims = []  # (curve2d, edge, reversed, vertex)
            we = BRepTools_WireExplorer(wire, nf)
            while we.More():
                ce = we.Current()
                rev = ce.Orientation() == TopAbs_REVERSED
                c2 = nurbs_curve(_segment(BRep_Tool.CurveOnSurface_s(ce, nf, 0.0, 0.0), *BRep_Tool.Range_s(ce, nf)))
                if du or dv:
                    c2.Translate(rhino3dm.Vector3d(du, dv, 0.0))
                if rev:
                    c2.Reverse()
                if BRep_Tool.Degenerated_s(ce):
                    if on._iso(c2, self.surfaces[-1]) in _sides():
                        trims.append((c2, -1, False, self.vertex(TopExp.FirstVertex_s(original(ce)))))
                    # else a degenerated edge inside the surface (a file's collapsed sliver, within
                    # its vertex's tolerance): openNURBS has singular trims only on a collapsed
                    # side; left out, its neighbours joined (_close_loop)
                else:
                    trims.append((c2, self.edge(original(ce), BRep_Tool.Tolerance_s(ce)), rev, None))
                we.Next()
            kind = on.LoopType.outer if k == 0 else on.LoopType.inner
            area = on.signed_area_uv([t[0] for t in trims])
            if (area < 0) == (kind == on.LoopType.outer):  # runs the wrong way for Rhino: turn it
                for t in trims:
                    t[0].Reverse()
                trims = [(c, e, not r if e >= 0 else r, v) for c, e, r, v in reversed(trims)]
            _close_loop([t[0] for t in trims])
            loops.append((kind, trims))
        li0 = len(self.loops)
        for li, (kind, trims) in enumerate(loops):
            ids = []
            for c2, ei, rev, vi in trims:
                self.curves2d.append(c2)
                self.trims.append(on.Trim(len(self.curves2d) - 1, ei, rev, li0 + li, vertex=vi))
                ids.append(len(self.trims) - 1)
            self.loops.append(on.Loop(fi, kind, ids))
        self.faces.append(
            on.Face(len(self.surfaces) - 1, list(range(li0, li0 + len(loops))), face.Orientation() == TopAbs_REVERSED)
        )

    def parts(self) -> tuple:
        return (
            self.surfaces,
            self.curves3d,
            self.curves2d,
            self.vertices,
            self.edges,
            self.trims,
            self.loops,
            self.faces,
        )


def _brep(faces):
    """One Rhino Brep of OCCT ``faces`` (shared edges mated) and its problems: a list of lines
    from :func:`~wrinkle_cq.io.opennurbs.check_parts` and rhino3dm's ``IsValidWithLog`` (empty:
    valid)."""
    from . import opennurbs as on

    parts = _BrepParts()
    for f in faces:
        parts.add_face(f)
    problems = on.check_parts(*parts.parts(), tolerance=1e-9)
    if problems:
        return None, problems
    brep = on.build_brep(*parts.parts())
    ok, log = brep.IsValidWithLog
    return brep, ([] if ok else [line.strip() for line in str(log).splitlines() if line.strip()] or ["not valid"])


def _connected(faces, keys) -> list[list[int]]:
    """Indices of ``faces`` in groups: faces with equal ``keys`` joined through shared edges,
    in the order of their first face."""
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopTools import TopTools_IndexedMapOfShape

    parent = list(range(len(faces)))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    edges, first = TopTools_IndexedMapOfShape(), {}
    for i, f in enumerate(faces):
        ex = TopExp_Explorer(f, TopAbs_EDGE)
        while ex.More():
            j = first.setdefault(edges.Add(ex.Current()), i)
            if keys[j] == keys[i] and root(j) != root(i):
                parent[root(i)] = root(j)
            ex.Next()
    groups: dict[int, list[int]] = {}
    for i in range(len(faces)):
        groups.setdefault(root(i), []).append(i)
    return sorted(groups.values())


def _input_objects(model, out, scale: float) -> None:
    """Copy ``model``'s layers (same order and ids) and its objects that are not read as faces
    (curves, points, meshes, annotations...: all but Breps, extrusions, surfaces and block
    instances) with their attributes into ``out``, scaled by ``scale`` (to mm)."""
    import rhino3dm

    for i in range(len(model.Layers)):
        out.Layers.Add(model.Layers[i])
    for obj in model.Objects:
        geo = obj.Geometry
        if geo is None or isinstance(geo, (rhino3dm.Brep, rhino3dm.Extrusion, rhino3dm.Surface)):
            continue
        if isinstance(geo, rhino3dm.InstanceReference):  # its block definition is not copied
            continue
        if scale != 1.0:
            geo = geo.Duplicate()
            geo.Transform(rhino3dm.Transform.Scale(rhino3dm.Point3d(0.0, 0.0, 0.0), scale))
        out.Objects.Add(geo, obj.Attributes)


def _input_metadata(input_path, model) -> tuple[Metadata | None, list]:
    """The input's face metadata and, from a ``.3dm`` input, its objects' attributes (its layers
    and other objects copied into ``model`` by :func:`_input_objects`); STEP's names and colours
    (none from IGES, BREP); ``(None, [])`` without an input."""
    if input_path is None:
        return None, []
    if not _is_3dm(Path(input_path)):
        return step.read_metadata(input_path), []  # (the names and colours of a STEP input; none in IGES, BREP)
    meta, src, attributes = _metadata(Path(input_path))
    unit = str(src.Settings.ModelUnitSystem).split(".")[-1]
    _input_objects(src, model, _MM_PER_UNIT.get(unit, 1.0))
    return meta, attributes


def _valid_breps(faces, keys) -> list:
    """``(brep, face indices)`` for each group of connected ``faces`` of equal ``keys``
    (:func:`_connected`); a group that is not a valid Brep written face by face, each of which
    must be; ShapeError naming the first face that is not."""

    def brep(indices):
        try:
            return _brep([faces[i] for i in indices])
        except Exception as exc:  # OCCT's conversions, rhino3dm's decoding
            return None, [f"{type(exc).__name__}: {exc}"]

    written = []
    for group in _connected(faces, keys):
        b, problems = brep(group)
        parts = [(b, group)]
        if problems:  # which face? written alone, each face must be valid
            parts = []
            for i in group:
                b, problems = brep([i])
                if problems:
                    raise ShapeError(f"face {i} cannot be written to .3dm: {problems[0]}")
                parts.append((b, [i]))
        written.extend(parts)
    return written


def _brep_attributes(key, attributes: list, ids_used: set):
    """The ``rhino3dm.ObjectAttributes`` of a Brep whose faces have metadata ``key`` (source,
    name, colour, _): a ``.3dm`` object's own (its id on its first Brep: ``ids_used`` records
    the sources given theirs), else the name and colour (0-1 RGB) of a STEP input's face."""
    import rhino3dm

    source, name, colour, _ = key
    if source is not None:  # a .3dm object: its own attributes, its id for its first Brep
        att = _copy_attributes(attributes[source], source not in ids_used)
        ids_used.add(source)
        return att
    att = rhino3dm.ObjectAttributes()
    if name:
        att.Name = name
    if colour:
        att.ColorSource = rhino3dm.ObjectColorSource.ColorFromObject
        att.ObjectColor = tuple(int(round(255 * c)) for c in colour) + (255,)
    return att


def write_3dm(shape: Any, path: str | os.PathLike, input_path: str | os.PathLike | None = None) -> Path:
    """Write ``shape``'s faces to a Rhino ``.3dm`` (mm, a version 7 file), atomically.

    Every face is written, trimmed or not, as a Rhino Brep face (:mod:`wrinkle_cq.io.opennurbs`):
    its surface a NURBS surface (a B-spline face's own, exactly; any other converted by
    ``BRepBuilderAPI_NurbsConvert``, exactly, with the pcurves it recomputes; periodic ones in
    their non-periodic form), its wires the loops (outer counter-clockwise in uv), each edge
    a trim whose 2D curve is the edge's pcurve (exact conversion) and whose 3D edge curve is
    the edge's (exact conversion), seams as seam trims, degenerated edges (poles) as singular
    trims. The faces of each connected shell that share edges are one Brep (polysurface) with
    the shared edges mated, split where the input's names, colours or layers differ.

    ``input_path`` (STEP or .3dm): names and colours of the input's faces go to the faces that
    lie on them, and the wrinkled patch, which lies on none, belongs to the face it was cut from
    (:func:`~wrinkle_cq.io.metadata.face_owners`), so it is joined into that object's Brep. From a
    ``.3dm`` input, each Brep written for an input object carries that object's attributes (name,
    layer, colour and colour source, user text, groups; its id on the first Brep), the layers are
    copied, and so is every object the reader does not turn into faces (curves, points, point
    clouds, meshes, annotations, hatches...; block instances are not), with its attributes,
    scaled to mm.

    Raises
    ------
    ShapeError
        A face that does not make a valid Rhino Brep (rhino3dm's ``IsValidWithLog``, or its
        edges and trims not meeting its vertices), named by its index; nothing is written.
    """
    import rhino3dm

    faces = faces_of(as_topods(shape))
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = rhino3dm.UnitSystem.Millimeters
    meta, attributes = _input_metadata(input_path, model)
    owners = face_owners(faces, meta)
    keys = [(None, None, None, None) if fm is None else fm.key for fm in owners]
    ids_used: set = set()
    for b, group in _valid_breps(faces, keys):
        model.Objects.AddBrep(b, _brep_attributes(keys[group[0]], attributes, ids_used))

    def _write(tmp: str) -> None:
        if not model.Write(tmp, 7):
            raise OutputFileError(f"{path}: the .3dm could not be written")

    return write_atomic(path, _write)


def _is_3dm(path: Path) -> bool:
    with open(path, "rb") as fh:
        return sniffs(fh.read(64))


def mm_per_unit(unit: str) -> float:
    """Millimetres per Rhino model unit (``"Millimeters"``, ``"Inches"``, ...)."""
    return _MM_PER_UNIT[unit]


__all__ = [
    "bspline_curve",
    "bspline_surface",
    "mm_per_unit",
    "nurbs_curve",
    "nurbs_surface",
    "occt_knots",
    "read_3dm_metadata",
    "read_3dm_raw",
    "write_3dm",
]


read_metadata = read_3dm_metadata
write = write_3dm
