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
* A trimmed face is bounded by its edges' 3D curves (converted exactly) and pcurves that
  project them onto the surface (``GeomProjLib.Curve2d``, same parameter, to 1e-7 mm):
  rhino3dm does not expose the trims' own 2D curves.
* Each Rhino object is one shell or face; separate objects are sewn as any loose faces are
  (:func:`wrinkle_cq.sewing.sew`, in :func:`wrinkle_cq.io.read_model`).
* Lengths are converted to mm from the model's unit system.
* Out (:func:`write_3dm`): faces bounded by their surface's uv box are written exactly, one
  Brep each; rhino3dm cannot build a trimmed face on a curved surface, so shapes with one are
  refused before anything is written.
"""

from __future__ import annotations

from pathlib import Path

from .errors import InputFileError

# the model's unit -> mm
_MM_PER_UNIT = {"Millimeters": 1.0, "Centimeters": 10.0, "Decimeters": 100.0, "Meters": 1000.0,
                "Kilometers": 1e6, "Microns": 1e-3, "Nanometers": 1e-6, "Inches": 25.4, "Feet": 304.8,
                "Yards": 914.4, "Mils": 0.0254, "Microinches": 2.54e-5, "None": 1.0, "Unset": 1.0}


_PCURVE_PRECISION = 1e-7  # mm: the projection of a trim's 3D curve onto its surface


def occt_knots(rhino_knots, degree: int) -> tuple[list[float], list[int]]:
    """Rhino's knot vector (``n + degree - 1`` values) as OCCT's distinct knots and
    multiplicities (the flat vector ``n + degree + 1``: each end knot once more)."""
    flat = [float(rhino_knots[0])] + [float(rhino_knots[i]) for i in range(len(rhino_knots))] \
        + [float(rhino_knots[len(rhino_knots) - 1])]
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


def bspline_curve(nc):
    """A rhino3dm ``NurbsCurve`` (3D) as the same ``Geom_BSplineCurve`` (exact)."""
    from OCP.Geom import Geom_BSplineCurve
    from OCP.gp import gp_Pnt
    from OCP.TColgp import TColgp_Array1OfPnt

    p, n = nc.Degree, len(nc.Points)
    poles = TColgp_Array1OfPnt(1, n)
    weights = []
    for i in range(n):
        q = nc.Points[i]
        w = q.W if nc.IsRational else 1.0
        poles.SetValue(i + 1, gp_Pnt(q.X / w, q.Y / w, q.Z / w))
        weights.append(w)
    k, m = occt_knots(nc.Knots, p)
    if nc.IsRational:
        return Geom_BSplineCurve(poles, _real_array(weights), _real_array(k), _int_array(m), p, False)
    return Geom_BSplineCurve(poles, _real_array(k), _int_array(m), p, False)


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
            c2d = GeomProjLib.Curve2d_s(curve, curve.FirstParameter(), curve.LastParameter(), surf,
                                        _PCURVE_PRECISION)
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
        return [_face_of_surface(bspline_surface(face.UnderlyingSurface().ToNurbsSurface()),
                                 face.OrientationIsReversed, tol)]
    return [_trimmed_face(brep, fi, tol) for fi in range(len(brep.Faces))]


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


def read_3dm_metadata(path: Path):
    """Names and colours of a ``.3dm`` file's objects as face metadata
    (:class:`wrinkle_cq.metadata.Metadata`, the same that STEP files give): each face gets its
    object's name (or, without one, its layer's full path) and its object's display colour
    (the object's own, or its layer's). Faces in mm, as :func:`read_3dm_raw` reads them."""
    from OCP.TopoDS import TopoDS

    from .metadata import FaceMeta, Metadata

    model, objects = _objects(path)
    layers = {i: model.Layers[i] for i in range(len(model.Layers))}
    meta = Metadata()
    for faces, att in objects:
        layer = layers.get(att.LayerIndex)
        name = att.Name or (layer.FullPath if layer is not None else None) or None
        src = str(att.ColorSource).split(".")[-1]
        rgba = att.ObjectColor if src == "ColorFromObject" or layer is None else layer.Color
        colour = tuple(c / 255.0 for c in rgba[:3])
        for f in faces:
            meta.faces.append(FaceMeta(TopoDS.Face_s(_to_mm(f, model)), name, colour))
    return meta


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


def _face_bspline(face):
    """The B-spline of a face's surface over its uv box (exact: OCCT's conversion of the
    rectangular trim, which cuts a B-spline by knot insertion), not periodic."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepTools import BRepTools
    from OCP.Geom import Geom_RectangularTrimmedSurface
    from OCP.GeomConvert import GeomConvert

    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    bs = GeomConvert.SurfaceToBSplineSurface_s(Geom_RectangularTrimmedSurface(BRep_Tool.Surface_s(face), u0, u1, v0, v1))
    if bs.IsUPeriodic():
        bs.SetUNotPeriodic()
    if bs.IsVPeriodic():
        bs.SetVNotPeriodic()
    return bs


def write_3dm(shape, path, input_path=None) -> "Path":
    """Write ``shape``'s faces to a Rhino ``.3dm`` (mm), one Brep per face, atomically.

    Faces bounded by their surface's uv box (a wrinkle patch, an untrimmed last) are written
    exactly: the surface as a B-spline cut to that box (conversion and knot insertion), then
    Rhino's NURBS form (:func:`nurbs_surface`). rhino3dm has no way to build a trimmed face on
    a curved surface, so a shape with one is refused (:class:`~wrinkle_cq.errors.ShapeError`)
    before anything is written. Names and colours of the input's faces (a STEP or .3dm
    ``input_path``) go to the faces that lie on them (:mod:`wrinkle_cq.metadata`).
    """
    import rhino3dm
    from OCP.TopAbs import TopAbs_REVERSED

    from .errors import OutputFileError, ShapeError
    from .io import as_topods, faces_of, write_atomic
    from .metadata import _parent_face, read_metadata
    from .surface import FaceSurface

    faces = faces_of(as_topods(shape))
    trimmed = [i for i, f in enumerate(faces) if not FaceSurface(f).is_rectangle]
    if trimmed:
        raise ShapeError(f"{len(trimmed)} of the {len(faces)} faces (first: face {trimmed[0]}) are trimmed: rhino3dm "
                         f"writes only untrimmed faces to .3dm; write STEP, or the wrinkled patch alone (--patch-only)")
    meta = read_metadata(input_path) if input_path is not None else None
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = rhino3dm.UnitSystem.Millimeters
    for f in faces:
        brep = rhino3dm.Brep.CreateFromSurface(nurbs_surface(_face_bspline(f)))
        if brep is None:
            raise ShapeError("a face's surface could not be made into a Rhino Brep")
        if f.Orientation() == TopAbs_REVERSED:
            brep.Flip()
        att = rhino3dm.ObjectAttributes()
        src = _parent_face(f, meta, 1e-6) if meta is not None and meta.faces else None
        if src is not None and src.name:
            att.Name = src.name
        if src is not None and src.color:
            att.ColorSource = rhino3dm.ObjectColorSource.ColorFromObject
            att.ObjectColor = tuple(int(round(255 * c)) for c in src.color) + (255,)
        model.Objects.AddBrep(brep, att)

    def _write(tmp: str) -> None:
        if not model.Write(tmp, 7):
            raise OutputFileError(f"{path}: the .3dm could not be written")

    return write_atomic(path, _write)


def mm_per_unit(unit: str) -> float:
    """Millimetres per Rhino model unit (``"Millimeters"``, ``"Inches"``, ...)."""
    return _MM_PER_UNIT[unit]


__all__ = ["bspline_curve", "bspline_surface", "mm_per_unit", "nurbs_surface", "occt_knots", "read_3dm_metadata",
           "read_3dm_raw", "write_3dm"]
