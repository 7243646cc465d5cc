#!/usr/bin/env python
"""Build the STEP test fixtures of wrinkle_cq.

    python examples/make_fixtures.py [--out fixtures/step] [--check]
                                     [--previews fixtures/previews]
                                     [--readme fixtures/README.md] [--only NAME ...]

Without --check the fixtures are built, written and read back; with --check the
existing files are only re-read and checked (validity, face/edge counts, closed-
form truths, last proportions) and a summary table is printed.  Exit status 0
means every check passed.

Pure OCP (plus numpy/scipy; VTK only for --previews), no randomness: two runs write byte-identical files
(the STEP header's name, time stamp, author and product name are fixed).

Every file is written in millimetres (AP214), checked with
``BRepCheck_Analyzer`` and read back (``STEPControl_Reader`` ->
``TransferRoots`` -> ``OneShape``) to compare face and edge counts.

The builders can be imported by tests without running anything::

    spec = importlib.util.spec_from_file_location("make_fixtures", path)
    mf = importlib.util.module_from_spec(spec); spec.loader.exec_module(mf)
    surf = mf.build_patchwork_surface()     # the unsplit Geom_BSplineSurface
    shape = mf.build_patchwork()            # the sewn shell of trimmed faces

Builders (each returns a ``TopoDS_Shape``): ``build_sphere_cap``,
``build_cylinder``, ``build_torus``, ``build_ellipsoid_mold``,
``build_patchwork``, ``build_shoe_last``, ``build_shoe_upper``; surfaces:
``build_patchwork_surface``, ``build_last_body_surface``,
``build_upper_surface``.  ``FIXTURES`` maps file stems to builders,
``fixture_shape(name)`` builds one and round-trips it through STEP (so its face
and edge order is the file's), ``measure_last(shape)`` measures a last.

Face and edge indices quoted anywhere for these files are the order of
``TopExp.MapShapes_s`` on the shape read back from STEP, from 0
(``wrinkle_cq.faces_of`` / ``edges_of``).
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys
from pathlib import Path

import numpy as np
from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Section, BRepAlgoAPI_Splitter
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import (
    BRepBuilderAPI_GTransform,
    BRepBuilderAPI_MakeEdge,
    BRepBuilderAPI_MakeFace,
    BRepBuilderAPI_MakeSolid,
    BRepBuilderAPI_MakeWire,
    BRepBuilderAPI_NurbsConvert,
    BRepBuilderAPI_Sewing,
)
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.BRepLib import BRepLib
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepOffsetAPI import BRepOffsetAPI_ThruSections
from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder
from OCP.GCPnts import GCPnts_AbscissaPoint
from OCP.Geom import (
    Geom_BSplineCurve,
    Geom_BSplineSurface,
    Geom_CylindricalSurface,
    Geom_SphericalSurface,
    Geom_ToroidalSurface,
)
from OCP.Geom2d import Geom2d_BSplineCurve
from OCP.GeomAbs import (
    GeomAbs_BSplineSurface,
    GeomAbs_Cylinder,
    GeomAbs_Plane,
    GeomAbs_Sphere,
    GeomAbs_Torus,
)
from OCP.gp import (
    gp_Ax2,
    gp_Ax3,
    gp_Dir,
    gp_GTrsf,
    gp_Mat,
    gp_Pln,
    gp_Pnt,
    gp_Pnt2d,
    gp_Vec,
)
from OCP.GProp import GProp_GProps
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Message import Message, Message_Gravity
from OCP.ShapeFix import ShapeFix_Shell, ShapeFix_Solid
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer
from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array1OfPnt2d, TColgp_Array2OfPnt
from OCP.TCollection import TCollection_HAsciiString
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_REVERSED, TopAbs_SHELL, TopAbs_SOLID, TopAbs_VERTEX
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Compound, TopoDS_Shape, TopoDS_Shell
from OCP.TopTools import (
    TopTools_IndexedDataMapOfShapeListOfShape,
    TopTools_IndexedMapOfShape,
    TopTools_ListOfShape,
)

from wrinkle_cq.io.step import name_products  # (the product names, as every STEP this project writes)

TOL = 1e-7  # tolerance used when building faces from exact geometry

# --------------------------------------------------------------------------- quiet


def _quiet() -> None:
    """Silence the STEP translator's statistics on stdout (errors still shown)."""
    printers = Message.DefaultMessenger_s().Printers()
    for i in range(1, printers.Size() + 1):
        printers.Value(i).SetTraceLevel(Message_Gravity.Message_Fail)


_quiet()

# --------------------------------------------------------------------------- small OCP helpers


def _pnt(p) -> gp_Pnt:
    return gp_Pnt(float(p[0]), float(p[1]), float(p[2]))


def _real_array(values) -> TColStd_Array1OfReal:
    arr = TColStd_Array1OfReal(1, len(values))
    for i, v in enumerate(values):
        arr.SetValue(i + 1, float(v))
    return arr


def _int_array(values) -> TColStd_Array1OfInteger:
    arr = TColStd_Array1OfInteger(1, len(values))
    for i, v in enumerate(values):
        arr.SetValue(i + 1, int(v))
    return arr


def _pole_grid(poles: np.ndarray) -> TColgp_Array2OfPnt:
    nu, nv, _ = poles.shape
    arr = TColgp_Array2OfPnt(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            arr.SetValue(i + 1, j + 1, _pnt(poles[i, j]))
    return arr


def _surface_poles(surf: Geom_BSplineSurface) -> np.ndarray:
    out = np.empty((surf.NbUPoles(), surf.NbVPoles(), 3))
    for i in range(surf.NbUPoles()):
        for j in range(surf.NbVPoles()):
            p = surf.Pole(i + 1, j + 1)
            out[i, j] = (p.X(), p.Y(), p.Z())
    return out


def _map(shape, kind) -> TopTools_IndexedMapOfShape:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, m)
    return m


def faces_of(shape) -> list:
    m = _map(shape, TopAbs_FACE)
    return [TopoDS.Face_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


def edges_of(shape) -> list:
    m = _map(shape, TopAbs_EDGE)
    return [TopoDS.Edge_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


def is_valid(shape) -> bool:
    return bool(BRepCheck_Analyzer(shape).IsValid())


def make_shell(faces) -> TopoDS_Shell:
    shell = TopoDS_Shell()
    b = BRep_Builder()
    b.MakeShell(shell)
    for f in faces:
        b.Add(shell, f)
    return shell


def sew(faces, tol: float) -> TopoDS_Shape:
    """Sew ``faces`` into one shell (shared edges), returned as a TopoDS_Shell."""
    s = BRepBuilderAPI_Sewing(tol)
    for f in faces:
        s.Add(f)
    s.Perform()
    out = s.SewedShape()
    shells = []
    exp = TopExp_Explorer(out, TopAbs_SHELL)
    while exp.More():
        shells.append(TopoDS.Shell_s(exp.Current()))
        exp.Next()
    if len(shells) != 1:
        raise RuntimeError(f"sewing gave {len(shells)} shells, expected 1")
    return shells[0]


def face_from_surface(surf, u0=None, u1=None, v0=None, v1=None, tol=TOL):
    if u0 is None:
        mk = BRepBuilderAPI_MakeFace(surf, tol)
    else:
        mk = BRepBuilderAPI_MakeFace(surf, u0, u1, v0, v1, tol)
    if not mk.IsDone():
        raise RuntimeError("BRepBuilderAPI_MakeFace failed")
    return mk.Face()


# --------------------------------------------------------------------------- STEP i/o


def write_step(shape, path, name: str) -> None:
    """AP214, mm, fixed header (name, time stamp, author) so reruns are identical."""
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    Interface_Static.SetCVal_s("write.step.product.name", name)
    Interface_Static.SetIVal_s("write.surfacecurve.mode", 1)  # keep pcurves
    Interface_Static.SetIVal_s("write.precision.mode", 1)  # file uncertainty = greatest tolerance
    w = STEPControl_Writer()
    if w.Transfer(shape, STEPControl_AsIs) != IFSelect_RetDone:
        raise RuntimeError(f"{name}: STEP transfer failed")
    name_products(w, name)  # (the translator would append a per-process transfer counter)
    model = w.WS().Model()
    h = APIHeaderSection_MakeHeader(model)
    h.SetName(TCollection_HAsciiString(name))
    h.SetTimeStamp(TCollection_HAsciiString("2024-01-01T00:00:00"))
    h.SetAuthorValue(1, TCollection_HAsciiString("wrinkle_cq"))
    h.SetOrganizationValue(1, TCollection_HAsciiString("wrinkle_cq"))
    h.SetPreprocessorVersion(TCollection_HAsciiString("OCCT (OCP)"))
    h.SetOriginatingSystem(TCollection_HAsciiString("wrinkle_cq examples/make_fixtures.py"))
    h.SetAuthorisation(TCollection_HAsciiString(""))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    tmp = str(path) + ".tmp"
    if w.Write(tmp) != IFSelect_RetDone:
        raise RuntimeError(f"{name}: STEP write failed")
    os.replace(tmp, path)


def read_step(path) -> TopoDS_Shape:
    """Read like wrinkle_cq.read_step: TransferRoots, then OneShape (mm)."""
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
    r = STEPControl_Reader()
    if r.ReadFile(str(path)) != IFSelect_RetDone:
        raise RuntimeError(f"{path}: unreadable STEP")
    r.SetSystemLengthUnit(1.0)
    r.TransferRoots()
    return r.OneShape()


# --------------------------------------------------------------------------- topology reports


def _surface_type_name(face) -> str:
    ad = BRepAdaptor_Surface(face)
    t = ad.GetType()
    names = {
        GeomAbs_Plane: "Plane",
        GeomAbs_Cylinder: "Cylinder",
        GeomAbs_Sphere: "Sphere",
        GeomAbs_Torus: "Torus",
        GeomAbs_BSplineSurface: "BSplineSurface",
    }
    for k, v in names.items():
        if t == k:
            if v == "BSplineSurface":
                bs = ad.BSpline()
                rat = bs.IsURational() or bs.IsVRational()
                return f"BSpline {bs.UDegree()}x{bs.VDegree()} {'rational' if rat else 'non-rational'}"
            return v
    return str(t).split(".")[-1].replace("GeomAbs_", "")


def edge_report(shape) -> list[dict]:
    """One dict per edge in MapShapes order: index, kind, faces, length, closed."""
    faces = faces_of(shape)
    fmap = _map(shape, TopAbs_FACE)
    anc = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, anc)
    out = []
    for i, e in enumerate(edges_of(shape)):
        lst = anc.FindFromKey(e)
        fidx = []
        for f in _iter_list(lst):
            fidx.append(fmap.FindIndex(f) - 1)
        uniq = sorted(set(fidx))
        if BRep_Tool.Degenerated_s(e):
            kind = "degenerate"
            length = 0.0
        else:
            seam = any(BRep_Tool.IsClosed_s(e, faces[k]) for k in uniq)
            if seam:
                kind = "seam"
            elif len(uniq) == 1:
                kind = "free"
            elif len(uniq) == 2:
                kind = "shared"
            else:
                kind = f"non-manifold({len(uniq)})"
            length = GCPnts_AbscissaPoint.Length_s(BRepAdaptor_Curve(e))
        v1 = TopExp.FirstVertex_s(e)
        v2 = TopExp.LastVertex_s(e)
        closed = v1.IsSame(v2)
        out.append(dict(index=i, kind=kind, faces=uniq, n_anc=len(fidx), length=length, closed=closed))
    return out


def _iter_list(lst):
    yield from lst  # TopTools_ListOfShape is iterable in OCP


def free_edge_indices(shape) -> list[int]:
    return [r["index"] for r in edge_report(shape) if r["kind"] == "free"]


def edge_chains(shape, indices) -> list[list[int]]:
    """Group edge indices into connected chains (by shared vertices), ordered along the chain."""
    edges = edges_of(shape)
    vmap = _map(shape, TopAbs_VERTEX)
    ends = {}
    for i in indices:
        e = edges[i]
        a = vmap.FindIndex(TopExp.FirstVertex_s(e))
        b = vmap.FindIndex(TopExp.LastVertex_s(e))
        ends[i] = (a, b)
    remaining = list(indices)
    chains = []
    while remaining:
        chain = [remaining.pop(0)]
        a, b = ends[chain[0]]
        tail = b
        grown = True
        while grown:
            grown = False
            for j in list(remaining):
                ja, jb = ends[j]
                if tail in (ja, jb):
                    chain.append(j)
                    remaining.remove(j)
                    tail = jb if ja == tail else ja
                    grown = True
                    break
        chains.append(chain)
    return chains


def summary(shape) -> dict:
    rep = edge_report(shape)
    kinds = {}
    for r in rep:
        kinds[r["kind"]] = kinds.get(r["kind"], 0) + 1
    faces = faces_of(shape)
    return dict(
        type=shape.ShapeType().name.replace("TopAbs_", "")
        if hasattr(shape.ShapeType(), "name")
        else str(shape.ShapeType()),
        faces=len(faces),
        edges=len(rep),
        face_types=[_surface_type_name(f) for f in faces],
        edge_kinds=kinds,
        valid=is_valid(shape),
    )


# =========================================================================== 1-3: analytic

SPHERE_R = 50.0
SPHERE_LAT_MAX = math.radians(60.0)
CYL_R, CYL_H = 30.0, 80.0
TORUS_R, TORUS_r = 60.0, 20.0


def build_sphere_cap() -> TopoDS_Shape:
    """Spherical zone R=50 about the origin, latitude 0..60 deg, full longitude, in a shell."""
    surf = Geom_SphericalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), SPHERE_R)
    face = face_from_surface(surf, 0.0, 2 * math.pi, 0.0, SPHERE_LAT_MAX)
    return make_shell([face])


def build_cylinder() -> TopoDS_Shape:
    """Open tube R=30 about the z axis, z in [0, 80], one face with a seam, in a shell."""
    surf = Geom_CylindricalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), CYL_R)
    face = face_from_surface(surf, 0.0, 2 * math.pi, 0.0, CYL_H)
    return make_shell([face])


def build_torus() -> TopoDS_Shape:
    """Full torus R=60, r=20 about the z axis: one closed face with two seams, in a shell."""
    surf = Geom_ToroidalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), TORUS_R, TORUS_r)
    face = face_from_surface(surf, 0.0, 2 * math.pi, 0.0, 2 * math.pi)
    return make_shell([face])


# =========================================================================== 4: ellipsoid mold

ELLIPSOID_ABC = (60.0, 40.0, 30.0)


def build_ellipsoid_mold() -> TopoDS_Shape:
    """Upper half (z >= 0) of x^2/60^2 + y^2/40^2 + z^2/30^2 = 1 as 4 exact rational
    B-spline quadrant faces sewn into one open shell (free boundary: the rim z = 0).

    Unit sphere quadrants (longitude k*90..(k+1)*90 deg, latitude 0..90 deg) are sewn,
    converted to NURBS and scaled non-uniformly (gp_GTrsf) -- exact, since an affine
    map of the poles of a rational B-spline (weights unchanged) is exact.
    """
    sph = Geom_SphericalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), 1.0)
    faces = [face_from_surface(sph, k * math.pi / 2, (k + 1) * math.pi / 2, 0.0, math.pi / 2) for k in range(4)]
    shell = sew(faces, 1e-6)
    nurbs = BRepBuilderAPI_NurbsConvert(shell, True).Shape()
    a, b, c = ELLIPSOID_ABC
    gt = gp_GTrsf()
    gt.SetVectorialPart(gp_Mat(a, 0, 0, 0, b, 0, 0, 0, c))
    out = BRepBuilderAPI_GTransform(nurbs, gt, True).Shape()
    exp = TopExp_Explorer(out, TopAbs_SHELL)
    return TopoDS.Shell_s(exp.Current())


def ellipsoid_residual(shape, n: int = 25) -> float:
    """Max |x^2/a^2 + y^2/b^2 + z^2/c^2 - 1| over an n x n grid on every face."""
    a, b, c = ELLIPSOID_ABC
    worst = 0.0
    for f in faces_of(shape):
        ad = BRepAdaptor_Surface(f)
        u0, u1, v0, v1 = ad.FirstUParameter(), ad.LastUParameter(), ad.FirstVParameter(), ad.LastVParameter()
        for u in np.linspace(u0, u1, n):
            for v in np.linspace(v0, v1, n):
                p = ad.Value(u, v)
                r = (p.X() / a) ** 2 + (p.Y() / b) ** 2 + (p.Z() / c) ** 2 - 1.0
                worst = max(worst, abs(r))
    return worst


# =========================================================================== 5: patchwork

PATCH_NU, PATCH_NV = 9, 8  # poles
PATCH_X, PATCH_Y = (-100.0, 100.0), (-75.0, 75.0)


def _uniform_clamped_knots(npoles: int, degree: int, a: float, b: float):
    """Distinct knots and multiplicities of a clamped uniform knot vector on [a, b]."""
    nspans = npoles - degree
    knots = [a + (b - a) * i / nspans for i in range(nspans + 1)]
    mults = [degree + 1] + [1] * (nspans - 1) + [degree + 1]
    return knots, mults


def _greville(knots, mults, degree):
    flat = [k for k, m in zip(knots, mults) for _ in range(m)]
    n = len(flat) - degree - 1
    return np.array([sum(flat[i + 1 : i + degree + 1]) / degree for i in range(n)])


def _patch_height(x, y):
    """Gentle saddle plus an off-centre bump; |z| < 25 on the patch."""
    return (
        10.0 * (x / 100.0) ** 2
        - 9.0 * (y / 75.0) ** 2
        + 12.0 * np.exp(-((x - 25.0) ** 2 + (y + 10.0) ** 2) / (2 * 35.0**2))
        + 3.0 * (x / 100.0) * (y / 75.0)
        - 4.0
    )


@functools.cache
def _patchwork_surface_cached() -> Geom_BSplineSurface:
    uk, um = _uniform_clamped_knots(PATCH_NU, 3, *PATCH_X)
    vk, vm = _uniform_clamped_knots(PATCH_NV, 3, *PATCH_Y)
    gx = _greville(uk, um, 3)  # poles at the Greville abscissae: x(u) = u, y(v) = v exactly
    gy = _greville(vk, vm, 3)
    poles = np.empty((PATCH_NU, PATCH_NV, 3))
    for i, x in enumerate(gx):
        for j, y in enumerate(gy):
            poles[i, j] = (x, y, _patch_height(x, y))
    return Geom_BSplineSurface(
        _pole_grid(poles), _real_array(uk), _real_array(vk), _int_array(um), _int_array(vm), 3, 3, False, False
    )


def build_patchwork_surface() -> Geom_BSplineSurface:
    """The unsplit bicubic non-rational C2 B-spline surface of patchwork.step.

    u is x in mm on [-100, 100], v is y in mm on [-75, 75] (poles at the Greville
    abscissae, so the parametrisation is x(u, v) = u, y(u, v) = v exactly);
    9 x 8 poles, 5 x 4 knot spans (interior knots simple -> C2).
    """
    return _patchwork_surface_cached().Copy()  # a fresh copy: callers may modify it


PATCH_PLANE_ANGLE = math.radians(35.0)  # normal direction of the vertical cutting plane
PATCH_PLANE_OFFSET = 10.0  # plane: x cos a + y sin a = offset
PATCH_CYL_CENTRE, PATCH_CYL_R = (-30.0, 15.0), 45.0


def build_patchwork() -> TopoDS_Shape:
    """The patchwork surface split into 4 trimmed faces (vertical plane at 35 deg to the
    u/v iso-lines + vertical cylinder R=45), all on the same Geom_BSplineSurface,
    in one shell whose interior edges are each shared by exactly 2 faces."""
    surf = _patchwork_surface_cached()
    face = face_from_surface(surf)
    ca, sa = math.cos(PATCH_PLANE_ANGLE), math.sin(PATCH_PLANE_ANGLE)
    pln = gp_Pln(gp_Pnt(PATCH_PLANE_OFFSET * ca, PATCH_PLANE_OFFSET * sa, 0.0), gp_Dir(ca, sa, 0.0))
    plane_face = BRepBuilderAPI_MakeFace(pln, -400.0, 400.0, -400.0, 400.0).Face()
    cx, cy = PATCH_CYL_CENTRE
    cyl = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(cx, cy, -100.0), gp_Dir(0, 0, 1)), PATCH_CYL_R, 200.0).Shape()
    cyl_faces = [f for f in faces_of(cyl) if BRepAdaptor_Surface(f).GetType() == GeomAbs_Cylinder]
    sp = BRepAlgoAPI_Splitter()
    args = TopTools_ListOfShape()
    args.Append(face)
    tools = TopTools_ListOfShape()
    tools.Append(plane_face)
    for f in cyl_faces:
        tools.Append(f)
    sp.SetArguments(args)
    sp.SetTools(tools)
    sp.SetNonDestructive(True)
    sp.Build()
    if not sp.IsDone():
        raise RuntimeError("BRepAlgoAPI_Splitter failed")
    pieces = faces_of(sp.Shape())

    # deterministic face order: by centroid (x, then y)
    def key(f):
        g = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, g)
        c = g.CentreOfMass()
        return (round(c.X(), 6), round(c.Y(), 6))

    pieces.sort(key=key)
    return make_shell(pieces)


# =========================================================================== B-spline interpolation


def _collocation(knots, mults, degree, periodic, params) -> np.ndarray:
    """Matrix M[k, i] = value at params[k] of B-spline basis function i (OCC's pole order)."""
    npoles = sum(mults) - (mults[0] if periodic else degree + 1)
    kn, mu = _real_array(knots), _int_array(mults)
    M = np.empty((len(params), npoles))
    poles = TColgp_Array1OfPnt(1, npoles)
    for i in range(npoles):
        for k in range(npoles):
            poles.SetValue(k + 1, gp_Pnt(1.0 if k == i else 0.0, 0.0, 0.0))
        c = Geom_BSplineCurve(poles, kn, mu, degree, periodic)
        for k, t in enumerate(params):
            M[k, i] = c.Value(float(t)).X()
    return M


def _interpolate_grid(data: np.ndarray):
    """Bicubic B-spline surface through the grid ``data`` (nu, nv, 3).

    u: periodic uniform knots on [0, 1) with data at u_i = i/nu;
    v: clamped uniform knots on [0, 1] with data at the Greville abscissae.
    Returns (Geom_BSplineSurface, v parameters of the data rows).
    """
    nu, nv, _ = data.shape
    uk = [i / nu for i in range(nu + 1)]
    um = [1] * (nu + 1)
    up = np.arange(nu) / nu
    vk, vm = _uniform_clamped_knots(nv, 3, 0.0, 1.0)
    vp = _greville(vk, vm, 3)
    Au = _collocation(uk, um, 3, True, up)
    Av = _collocation(vk, vm, 3, False, vp)
    P = np.einsum("ia,abk->ibk", np.linalg.inv(Au), data)
    P = np.einsum("jb,ibk->ijk", np.linalg.inv(Av), P)
    # clamped ends: the first and last pole rows interpolate the first/last data rows
    surf = Geom_BSplineSurface(
        _pole_grid(P), _real_array(uk), _real_array(vk), _int_array(um), _int_array(vm), 3, 3, True, False
    )
    return surf, vp


def _periodic_curve_2d(xy: np.ndarray, knots, mults) -> Geom2d_BSplineCurve:
    arr = TColgp_Array1OfPnt2d(1, len(xy))
    for i, (a, b) in enumerate(xy):
        arr.SetValue(i + 1, gp_Pnt2d(float(a), float(b)))
    return Geom2d_BSplineCurve(arr, _real_array(knots), _int_array(mults), 3, True)


def _periodic_curve_3d(pts: np.ndarray, knots, mults) -> Geom_BSplineCurve:
    arr = TColgp_Array1OfPnt(1, len(pts))
    for i, p in enumerate(pts):
        arr.SetValue(i + 1, _pnt(p))
    return Geom_BSplineCurve(arr, _real_array(knots), _int_array(mults), 3, True)


def _segment(surf: Geom_BSplineSurface, u0: float, u1: float) -> Geom_BSplineSurface:
    """Non-periodic copy of ``surf`` restricted to u in [u0, u1] (same parametrisation)."""
    s = surf.Copy()
    s.Segment(u0, u1, 0.0, 1.0)
    return s


def _eval_grid(surf, us, vs, derivs: bool = False):
    """Points (and unit normals Su x Sv) of ``surf`` on the grid us x vs."""
    P = np.empty((len(us), len(vs), 3))
    N = np.empty_like(P) if derivs else None
    p = gp_Pnt()
    du, dv = gp_Vec(), gp_Vec()
    for i, u in enumerate(us):
        for j, v in enumerate(vs):
            if derivs:
                surf.D1(float(u), float(v), p, du, dv)
                n = du.Crossed(dv)
                n.Normalize()
                N[i, j] = (n.X(), n.Y(), n.Z())
            else:
                p = surf.Value(float(u), float(v))
            P[i, j] = (p.X(), p.Y(), p.Z())
    return (P, N) if derivs else P


# =========================================================================== 6: shoe last (design)
#
# The last is designed as a closed volume V = {sole(x, y) <= z <= zcut(x), |y - yc(x)| <= w(x, z)}:
#   * sole(x, y) = h(x) + c (y/80)^2: the bottom, heel seat raised ~25 mm, toe spring ~13.6 mm;
#   * zcut(x): the plane of the cone top;
#   * w(x, z) = A(x) Eh(x - xb(z)) Et(L - x) omega(t), t = (z - h(x)) / T(x): the section half
#     width -- a flat bottom, sides bulging slightly above the feather line and a domed top;
#     Eh, Et close the heel and the toe roundly, xb(z) tilts the heel curve.
# The side surface ("body", feather line -> cone top rim) is parametrised by half-planes
# around an axis through the cone top and the sole (u) and normalised arc length along each
# meridian (v), sampled by ray casting, and interpolated by one bicubic B-spline surface,
# periodic in u.  Sole = a (3 x 2) B-spline surface z = sole(x, y) trimmed by the feather line;
# top = the plane z = zcut(x) trimmed by the rim.  Right-foot last: +y is the medial side.

LAST_L = 270.0
LAST_DESIGN = dict(
    length=LAST_L,
    ball_x_target=0.70 * LAST_L,
    heel_height_target=25.0,
    toe_spring_target=13.5,
    ball_width_target=LAST_L / 2.5,
    girth_ratio_target=2.1,
    cone_height_target=(100.0, 120.0),
)


class _Profile:
    """Cubic B-spline function of x on [a, b]; its control values are the piecewise-linear
    table sampled at the Greville abscissae (shape preserving: no wiggles)."""

    def __init__(self, table, npoles=30, a=-10.0, b=280.0):
        from scipy.interpolate import BSpline

        self.knots, self.mults = _uniform_clamped_knots(npoles, 3, a, b)
        self.flat = np.array([k for k, m in zip(self.knots, self.mults) for _ in range(m)])
        self.greville = _greville(self.knots, self.mults, 3)
        tab = np.asarray(table, float)
        self.coef = np.interp(self.greville, tab[:, 0], tab[:, 1])
        self._bs = BSpline(self.flat, self.coef, 3, extrapolate=True)
        self.a, self.b = a, b

    def shift(self, dz: float) -> None:
        from scipy.interpolate import BSpline

        self.coef = self.coef + dz
        self._bs = BSpline(self.flat, self.coef, 3, extrapolate=True)

    def __call__(self, x):
        return self._bs(np.clip(np.asarray(x, float), self.a, self.b))


_H = _Profile(
    [
        (-10, 26.2),
        (0, 25.7),
        (20, 25.1),
        (45, 24.2),
        (70, 21.8),
        (95, 16.6),
        (120, 9.9),
        (145, 4.3),
        (165, 1.3),
        (185, 0.15),
        (200, 0.0),
        (212, 0.3),
        (230, 2.2),
        (250, 6.6),
        (270, 13.6),
        (280, 17.5),
    ]
)
_ZTOP = _Profile(
    [
        (-10, 121),
        (20, 123),
        (45, 123.5),
        (70, 122),
        (88, 117),
        (100, 110),
        (115, 100),
        (135, 85),
        (155, 70),
        (175, 56.5),
        (189, 49),
        (205, 44),
        (225, 40),
        (245, 36),
        (260, 32.5),
        (270, 30),
        (280, 28),
    ]
)
_YM = _Profile(
    [
        (-10, 32),
        (20, 32),
        (40, 32),
        (70, 31),
        (100, 30),
        (120, 31.5),
        (140, 36),
        (158, 44),
        (172, 50.5),
        (186, 55.6),
        (197, 56.8),
        (212, 54.6),
        (228, 48),
        (245, 40),
        (258, 33),
        (270, 28),
        (280, 26),
    ]
)
_YL = _Profile(
    [
        (-10, -33),
        (20, -33),
        (40, -33.5),
        (70, -35),
        (100, -38),
        (120, -41),
        (140, -45),
        (158, -51.5),
        (172, -55.3),
        (186, -55.9),
        (197, -54.6),
        (212, -50.2),
        (228, -43),
        (245, -34),
        (258, -24),
        (270, -16),
        (280, -12),
    ]
)
_H.shift(-float(_H(np.linspace(-10.0, 280.0, 29001)).min()))  # the ball tread touches z = 0
_A_HEEL, _A_TOE, _A_TOE_Z = 60.0, 45.0, 35.0  # lengths of the heel / toe roundings (mm)
_CAMBER = 1.5  # the sole rises by this much at |y| = 80 mm
_SOLE_YMAX = 80.0


def _ends(d, a):
    s = np.clip(np.asarray(d, float) / a, 0.0, 1.0)
    return np.sqrt(np.maximum(0.0, 1.0 - (1.0 - s) ** 4))


def _omega(t):
    t = np.clip(t, 0.0, 1.0)
    return np.sqrt(np.maximum(0.0, 1.0 - t**1.8)) * (0.92 + 0.50 * t - 0.45 * t * t)


def _xback(z):
    z = np.asarray(z, float)
    return 0.003 * (z - 45.0) ** 2 + 5.0 * np.exp(-(((z - 24.0) / 8.0) ** 2))


_ZCUT0, _ZCUT_SLOPE = 110.0, 0.06


def _zcut(x):
    return _ZCUT0 + _ZCUT_SLOPE * np.asarray(x, float)


def _sole_z(x, y):
    return _H(x) + _CAMBER * (np.asarray(y, float) / _SOLE_YMAX) ** 2


def _all_profiles(x):
    """h, ztop, ym, yl at x in one B-spline evaluation (the four share their knots)."""
    global _PROFILES
    if _PROFILES is None:
        from scipy.interpolate import BSpline

        c = np.stack([_H.coef, _ZTOP.coef, _YM.coef, _YL.coef], axis=1)
        _PROFILES = BSpline(_H.flat, c, 3, extrapolate=True)
    v = _PROFILES(np.clip(np.asarray(x, float), _H.a, _H.b))
    return v[..., 0], v[..., 1], v[..., 2], v[..., 3]


_PROFILES = None


def _halfwidth(x, z, prof=None):
    h, ztop, ym, yl = prof if prof is not None else _all_profiles(x)
    T = (ztop - h) * _ends(LAST_L - x, _A_TOE_Z)
    t = np.where(T > 0, (z - h) / np.maximum(T, 1e-12), 2.0)
    A = 0.5 * (ym - yl) * _heel_taper(x, z)
    return A * _ends(x - _xback(z), _A_HEEL) * _ends(LAST_L - x, _A_TOE) * _omega(t) * (t <= 1.0)


def _smootherstep(a, b, x):
    s = np.clip((np.asarray(x, float) - a) / (b - a), 0.0, 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


def _heel_taper(x, z):
    """The heel and cone narrow towards the top (up to 15 % at the cone top)."""
    return 1.0 - 0.15 * _smootherstep(40.0, 112.0, z) * (1.0 - _smootherstep(60.0, 125.0, x))


def _last_constraints(P):
    """(..., 3) stack of constraint values: V = all <= 0 (sole, cone top, side)."""
    x, y, z = P[..., 0], P[..., 1], P[..., 2]
    prof = _all_profiles(x)
    h, _, ym, yl = prof
    sole = h + _CAMBER * (y / _SOLE_YMAX) ** 2
    return np.stack([sole - z, z - _zcut(x), np.abs(y - 0.5 * (ym + yl)) - _halfwidth(x, z, prof)], -1)


def _inside(P):
    return _last_constraints(P).max(-1) <= 0.0


class _Caster:
    """Rays in half-planes around the axis through the cone top and the sole."""

    def __init__(self):
        top = np.array([50.0, 0.0, 113.0])
        bot = np.array([150.0, 0.0, float(_H(150.0))])
        self.ax = (top - bot) / np.linalg.norm(top - bot)
        e1 = np.array([1.0, 0.0, 0.0]) - self.ax[0] * self.ax
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = np.array([0.0, 1.0, 0.0])  # phi increases from the toe towards the medial side
        self.c0 = bot + 0.35 * (top - bot)

    def dirs(self, phi, th):
        phi, th = np.asarray(phi, float), np.asarray(th, float)
        d = np.cos(phi)[..., None] * self.e1 + np.sin(phi)[..., None] * self.e2
        return np.cos(th)[..., None] * (-self.ax) + np.sin(th)[..., None] * d

    def cast(self, dirs, step=2.0, smax=320.0, iters=48):
        s = np.arange(0.0, smax + step, step)
        ins = _inside(self.c0 + dirs[..., None, :] * s[:, None])
        if not ins[..., 0].all():
            raise RuntimeError("ray origin outside the last")
        first = np.argmax(~ins, axis=-1)
        crossings = (np.diff(ins.astype(np.int8), axis=-1) != 0).sum(-1)
        if (crossings != 1).any():
            raise RuntimeError("the last is not star-shaped from the ray origin")
        lo, hi = s[first - 1], s[first]
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            m = _inside(self.c0 + dirs * mid[..., None])
            lo, hi = np.where(m, mid, lo), np.where(m, hi, mid)
        p = self.c0 + dirs * (0.5 * (lo + hi))[..., None]
        return p, np.argmax(_last_constraints(p), -1)

    def transition(self, phi, th_lo, th_hi, cls_lo, iters=40):
        """Per meridian, the angle where the exit point leaves class ``cls_lo``."""
        lo, hi = th_lo.copy(), th_hi.copy()
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            _, c = self.cast(self.dirs(phi, mid), step=4.0)
            lo, hi = np.where(c == cls_lo, mid, lo), np.where(c == cls_lo, hi, mid)
        return 0.5 * (lo + hi)


LAST_NU, LAST_NV = 144, 36  # data grid of the body surface (u around, v feather -> rim)


@functools.cache
def _last_body_data():
    """(grid (nu, nv, 3) of points on the designed side surface, v params, meridian lengths)."""
    cs = _Caster()
    nu, nv = LAST_NU, LAST_NV
    phi = 2 * math.pi * np.arange(nu) / nu
    th = np.linspace(1e-3, math.pi - 1e-3, 181)
    PH, TH = np.meshgrid(phi, th, indexing="ij")
    _, cls = cs.cast(cs.dirs(PH, TH), step=1.0)  # fine march: checks star-shapedness
    # classes along each meridian must read 0 (sole) ... 2 (side) ... 1 (top)
    ifeather = np.empty(nu, int)
    itop = np.empty(nu, int)
    for i in range(nu):
        c = cls[i]
        side = np.nonzero(c == 2)[0]
        a, b = side[0], side[-1]
        if not ((c[:a] == 0).all() and (c[a : b + 1] == 2).all() and (c[b + 1 :] == 1).all()):
            raise RuntimeError(f"meridian {i}: unexpected boundary order {c}")
        ifeather[i], itop[i] = a, b
    th_f = cs.transition(phi, th[ifeather - 1], th[ifeather], 0)
    th_t = cs.transition(phi, th[itop], th[itop + 1], 2)
    # dense samples along each meridian's side part, arc length, resample
    m = 300
    s = np.linspace(0.0, 1.0, m)
    THd = th_f[:, None] + (th_t - th_f)[:, None] * s[None, :]
    Pd, _ = cs.cast(cs.dirs(np.repeat(phi[:, None], m, 1), THd), step=4.0)
    seg = np.linalg.norm(np.diff(Pd, axis=1), axis=-1)
    arc = np.concatenate([np.zeros((nu, 1)), np.cumsum(seg, axis=1)], axis=1)
    lengths = arc[:, -1]
    vk, vm = _uniform_clamped_knots(nv, 3, 0.0, 1.0)
    vp = _greville(vk, vm, 3)
    THr = np.array([np.interp(vp * lengths[i], arc[i], THd[i]) for i in range(nu)])
    THr[:, 0], THr[:, -1] = th_f, th_t
    P, _ = cs.cast(cs.dirs(np.repeat(phi[:, None], nv, 1), THr), step=4.0)
    # put the end rows exactly on the sole and on the cone-top plane
    P[:, 0, 2] = _sole_z(P[:, 0, 0], P[:, 0, 1])
    n = np.array([-_ZCUT_SLOPE, 0.0, 1.0]) / math.hypot(_ZCUT_SLOPE, 1.0)
    d = (P[:, -1] - np.array([0.0, 0.0, _ZCUT0])) @ n
    P[:, -1] -= d[:, None] * n
    return P, vp, lengths


@functools.cache
def _last_body_surface_cached() -> Geom_BSplineSurface:
    P, _, _ = _last_body_data()
    surf, _ = _interpolate_grid(P)
    return surf


def build_last_body_surface() -> Geom_BSplineSurface:
    """The last's side surface: bicubic, periodic in u (u=0 at the toe, u=0.25 medial,
    u=0.5 heel, u=0.75 lateral), v = 0 on the feather line, v = 1 on the cone-top rim."""
    return _last_body_surface_cached().Copy()


def _sole_surface() -> Geom_BSplineSurface:
    """z = h(x) + c (y/80)^2 exactly, as a (3 x 2) B-spline with u = x, v = y (mm)."""
    k, m = _H.knots, _H.mults
    poles = np.empty((len(_H.coef), 3, 3))
    ys = (-_SOLE_YMAX, 0.0, _SOLE_YMAX)
    offs = (_CAMBER, -_CAMBER, _CAMBER)  # Bezier form of c ((y/80)^2)
    for i, (gx, cz) in enumerate(zip(_H.greville, _H.coef)):
        for j in range(3):
            poles[i, j] = (gx, ys[j], cz + offs[j])
    return Geom_BSplineSurface(
        _pole_grid(poles),
        _real_array(k),
        _real_array([-_SOLE_YMAX, _SOLE_YMAX]),
        _int_array(m),
        _int_array([3, 3]),
        3,
        2,
        False,
        False,
    )


LAST_SPLIT_U = (0.0, 0.5)  # body faces: medial u in [0, 0.5], lateral u in [0.5, 1]


def build_shoe_last() -> TopoDS_Shape:
    """Closed solid: sole face, medial and lateral side faces, cone-top face (4 faces)."""
    body = _last_body_surface_cached()
    ua, ub = LAST_SPLIT_U
    side_faces = [face_from_surface(_segment(body, ua, ub)), face_from_surface(_segment(body, ub, ua + 1.0))]
    uk = [body.UKnot(i) for i in range(1, body.NbUKnots() + 1)]
    umu = [body.UMultiplicity(i) for i in range(1, body.NbUKnots() + 1)]
    poles = _surface_poles(body)
    # sole: trimmed by the feather line (the body's v = 0 curve) seen in the sole's (x, y) parameters
    sole = _sole_surface()
    feather2d = _periodic_curve_2d(poles[:, 0, :2], uk, umu)
    mw = BRepBuilderAPI_MakeWire()
    for a, b in ((ua, ub), (ub, ua + 1.0)):
        e = BRepBuilderAPI_MakeEdge(feather2d, sole, a, b).Edge()
        BRepLib.BuildCurves3d_s(e, 1e-5)
        mw.Add(e)
    sole_face = BRepBuilderAPI_MakeFace(sole, mw.Wire(), True).Face()
    sole_face.Reverse()  # outward normal points down
    # cone top: plane through the body's v = 1 curve
    rim = _periodic_curve_3d(poles[:, -1, :], uk, umu)
    mw = BRepBuilderAPI_MakeWire()
    for a, b in ((ua, ub), (ub, ua + 1.0)):
        mw.Add(BRepBuilderAPI_MakeEdge(rim, a, b).Edge())
    pln = gp_Pln(gp_Pnt(0.0, 0.0, _ZCUT0), gp_Dir(-_ZCUT_SLOPE, 0.0, 1.0))
    top_face = BRepBuilderAPI_MakeFace(pln, mw.Wire(), True).Face()
    shell = sew([sole_face] + side_faces + [top_face], 0.1)
    fix = ShapeFix_Shell(shell)
    fix.Perform()
    shell = fix.Shell()
    solid = BRepBuilderAPI_MakeSolid(shell).Solid()
    sf = ShapeFix_Solid(solid)
    sf.Perform()
    out = sf.Solid()
    exp = TopExp_Explorer(out, TopAbs_SOLID)
    return TopoDS.Solid_s(exp.Current())


# =========================================================================== 7: shoe upper
#
# The upper covers the last's side surface between a bottom line 4 mm (arc length) above the
# feather line and a top line where the body meets the "collar surface" z = collar(x)
# (heel collar ~67 mm above the seat, dipping below the ankle, throat on the vamp at
# x ~ 165): the opening is a loafer-like collar + throat loop.  Points S(u, v(u, s)) + 1.5 n are interpolated by one
# bicubic surface (periodic in u; s = 0 bottom line, s = 1 top line) and cut into four faces:
# vamp (around u = 0, the toe), medial quarter, counter (heel, u = 0.5), lateral quarter.

UPPER_OFFSET = 1.5
UPPER_FEATHER_GAP = 4.0  # mm of arc length above the last's feather line
UPPER_NU, UPPER_NV = 160, 30


def _collar_z(x):
    """Height of the upper's top line above the ground plane, as a function of x (mm)."""
    x = np.asarray(x, float)
    return 84.0 - 0.13 * x + 8.0 * np.exp(-((x / 30.0) ** 2))


UPPER_SPLIT_U = (0.1, 0.4, 0.6, 0.9)  # medial [0.1,0.4], counter [0.4,0.6], lateral [0.6,0.9], vamp [0.9,1.1]


def _iso_u_points(surf, u, vs):
    return np.array([(lambda p: (p.X(), p.Y(), p.Z()))(surf.Value(float(u), float(v))) for v in vs])


@functools.cache
def _upper_data():
    body = _last_body_surface_cached()
    nu, nv = UPPER_NU, UPPER_NV
    us = np.arange(nu) / nu
    vd = np.linspace(0.0, 1.0, 801)
    vb, vc = np.empty(nu), np.empty(nu)
    for i, u in enumerate(us):
        P = _iso_u_points(body, u, vd)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
        vb[i] = np.interp(UPPER_FEATHER_GAP, arc, vd)
        f = P[:, 2] - _collar_z(P[:, 0])
        k = np.nonzero(np.diff(np.sign(f)) != 0)[0]
        if len(k) != 1:
            raise RuntimeError(f"collar plane crosses meridian u={u} {len(k)} times")
        lo, hi = vd[k[0]], vd[k[0] + 1]
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            p = body.Value(float(u), float(mid))
            if p.Z() - float(_collar_z(p.X())) < 0:
                lo = mid
            else:
                hi = mid
        vc[i] = 0.5 * (lo + hi)
    vk, vm = _uniform_clamped_knots(nv, 3, 0.0, 1.0)
    sp = _greville(vk, vm, 3)
    data = np.empty((nu, nv, 3))
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    for i, u in enumerate(us):
        for j, s_ in enumerate(sp):
            v = vb[i] + s_ * (vc[i] - vb[i])
            body.D1(float(u), float(v), p, du, dv)
            n = du.Crossed(dv)
            n.Normalize()
            data[i, j] = (p.X() + UPPER_OFFSET * n.X(), p.Y() + UPPER_OFFSET * n.Y(), p.Z() + UPPER_OFFSET * n.Z())
    return data, vb, vc


@functools.cache
def _upper_surface_cached() -> Geom_BSplineSurface:
    data, _, _ = _upper_data()
    surf, _ = _interpolate_grid(data)
    return surf


def build_upper_surface() -> Geom_BSplineSurface:
    """The upper's surface: bicubic, periodic in u (same u as the last body: 0 toe, 0.25 medial,
    0.5 heel, 0.75 lateral), s = 0 on the bottom (lasting) line, s = 1 on the collar/throat line."""
    return _upper_surface_cached().Copy()


def upper_offset_error(n_u: int = 200, n_v: int = 25) -> tuple:
    """(min, max) distance from the upper surface to the last's body surface on a grid."""
    from OCP.Extrema import Extrema_ExtAlgo_Tree
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf

    up, body = _upper_surface_cached(), _last_body_surface_cached()
    pr = GeomAPI_ProjectPointOnSurf()
    pr.Init(body, 0.0, 1.0, 0.0, 1.0, 1e-9, Extrema_ExtAlgo_Tree)
    ds = []
    for u in (np.arange(n_u) + 0.37) / n_u:
        for v in np.linspace(0.0, 1.0, n_v):
            pr.Perform(up.Value(float(u), float(v)))
            ds.append(pr.LowerDistance())
    return min(ds), max(ds)


def build_shoe_upper() -> TopoDS_Shape:
    """Open shell of 4 B-spline faces (vamp, medial, counter, lateral) sewn along 3 iso-u seams
    plus the vamp/medial seam; free edges: the top (collar + throat) loop and the bottom loop."""
    surf = _upper_surface_cached()
    a, b, c, d = UPPER_SPLIT_U
    ranges = [(d, a + 1.0), (a, b), (b, c), (c, d)]  # vamp, medial, counter, lateral
    faces = [face_from_surface(_segment(surf, u0, u1)) for u0, u1 in ranges]
    return sew(faces, 1e-5)


def _bbox(shape):
    b = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, b, False, False)
    return b.Get()


def _x_section(shape, x):
    """Edges of the section of ``shape`` by the plane at ``x``: (width, z_min, perimeter)."""
    sec = BRepAlgoAPI_Section(shape, gp_Pln(gp_Pnt(x, 0.0, 0.0), gp_Dir(1.0, 0.0, 0.0)), False)
    sec.ComputePCurveOn1(False)
    sec.Approximation(True)
    sec.Build()
    out = sec.Shape()
    x0, y0, z0, x1, y1, z1 = _bbox(out)
    g = GProp_GProps()
    BRepGProp.LinearProperties_s(out, g)
    return y1 - y0, z0, g.Mass()


def measure_last(shape) -> dict:
    """Length, ball (widest x-section), ball width and girth, heel height, toe spring, height."""
    x0, y0, z0, x1, y1, z1 = _bbox(shape)
    L = x1 - x0
    xs = np.arange(x0 + 0.60 * L, x0 + 0.80 * L, 2.0)
    widths = [(_x_section(shape, float(x))[0], float(x)) for x in xs]
    w, xb = max(widths)
    fine = np.arange(xb - 2.0, xb + 2.0001, 0.25)
    w, xb = max((_x_section(shape, float(x))[0], float(x)) for x in fine)
    _, _, girth = _x_section(shape, xb)
    heel_x = x0 + 0.1 * L
    _, heel_z, _ = _x_section(shape, heel_x)
    _, toe_z, _ = _x_section(shape, x1 - 1.0)
    return dict(
        length=L,
        x_min=x0,
        x_max=x1,
        ground_z=z0,
        ball_x=xb - x0,
        ball_x_frac=(xb - x0) / L,
        ball_width=w,
        ball_width_ratio=L / w,
        ball_girth=girth,
        girth_ratio=girth / w,
        heel_height=heel_z - z0,
        heel_x=heel_x - x0,
        toe_spring=toe_z - z0,
        height=z1 - z0,
        width_max=y1 - y0,
    )


# =========================================================================== previews


def _tessellate(shape, deflection, with_normals=False):
    """Triangles (n, 3, 3) of a BRepMesh tessellation (and, optionally, exact unit normals
    of the faces at the triangle corners, outward for solids)."""
    from OCP.BRepLib import BRepLib_ToolTriangulatedShape

    BRepMesh_IncrementalMesh(shape, deflection, False, 0.15, False)
    tris, nrms = [], []
    for f in faces_of(shape):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(f, loc)
        if tri is None:
            continue
        tr = loc.Transformation()
        nodes = np.array(
            [(lambda p: (p.X(), p.Y(), p.Z()))(tri.Node(i).Transformed(tr)) for i in range(1, tri.NbNodes() + 1)]
        )
        idx = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)]) - 1
        rev = f.Orientation() == TopAbs_REVERSED
        if rev:
            idx = idx[:, ::-1]
        tris.append(nodes[idx])
        if with_normals:
            BRepLib_ToolTriangulatedShape.ComputeNormals_s(f, tri)
            nn = np.array(
                [(lambda d: (d.X(), d.Y(), d.Z()))(tri.Normal(i).Transformed(tr)) for i in range(1, tri.NbNodes() + 1)]
            )
            nrms.append(nn[idx])  # ComputeNormals already accounts for the face orientation
    t = np.concatenate(tris) if tris else np.zeros((0, 3, 3))
    if with_normals:
        return t, (np.concatenate(nrms) if nrms else np.zeros((0, 3, 3)))
    return t


def _edge_polylines(shape, n=120):
    out = []
    for r, e in zip(edge_report(shape), edges_of(shape)):
        if r["kind"] == "degenerate":
            continue
        c = BRepAdaptor_Curve(e)
        ts = np.linspace(c.FirstParameter(), c.LastParameter(), n)
        pts = np.array([(lambda p: (p.X(), p.Y(), p.Z()))(c.Value(float(t))) for t in ts])
        out.append((r, pts))
    return out


def render_preview(
    shape,
    path,
    views=((25, -60),),
    title="",
    deflection=0.3,
    size=(640, 480),
    color=(0.82, 0.70, 0.55),
    labels=True,
    grid=None,
    zoom=1.0,
):
    """Off-screen VTK render of ``shape`` (parallel projection) from each (elevation, azimuth)
    in ``views`` (degrees; azimuth measured in the xy plane from +x, the camera looks back at
    the shape from that direction).  Free edges red, shared edges blue, seams grey; edge
    indices (MapShapes order) are written at the edge midpoints in the first view."""
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")  # headless
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray

    def polydata(points, cells, kind):
        pd = vtk.vtkPolyData()
        pts = vtk.vtkPoints()
        pts.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=np.float64), deep=True))
        pd.SetPoints(pts)
        ca = vtk.vtkCellArray()
        offsets = np.arange(0, cells.size + 1, cells.shape[1], dtype=np.int64)
        ca.SetData(
            numpy_to_vtkIdTypeArray(offsets, deep=True),
            numpy_to_vtkIdTypeArray(np.ascontiguousarray(cells, dtype=np.int64).ravel(), deep=True),
        )
        (pd.SetPolys if kind == "poly" else pd.SetLines)(ca)
        return pd

    tris, tnrm = _tessellate(shape, deflection, with_normals=True)
    mesh = polydata(tris.reshape(-1, 3), np.arange(3 * len(tris)).reshape(-1, 3), "poly")
    mesh.GetPointData().SetNormals(numpy_to_vtk(np.ascontiguousarray(tnrm.reshape(-1, 3)), deep=True))
    line_actors = []
    label_pos = []
    for r, pts in _edge_polylines(shape):
        seg = np.c_[np.arange(len(pts) - 1), np.arange(1, len(pts))]
        m = vtk.vtkPolyDataMapper()
        m.SetInputData(polydata(pts, seg, "line"))
        m.SetResolveCoincidentTopologyToPolygonOffset()
        a = vtk.vtkActor()
        a.SetMapper(m)
        col, w = {"free": ((0.85, 0.05, 0.05), 3.5), "seam": ((0.35, 0.35, 0.35), 1.5)}.get(
            r["kind"], ((0.05, 0.1, 0.55), 2.0)
        )
        a.GetProperty().SetColor(*col)
        a.GetProperty().SetLineWidth(w)
        a.GetProperty().LightingOff()
        line_actors.append(a)
        label_pos.append((r["index"], pts))
    rw = vtk.vtkRenderWindow()
    rw.SetOffScreenRendering(1)
    rw.SetSize(*size)
    rw.SetMultiSamples(8)
    nr, nc = grid if grid else (1, len(views))
    lo, hi = tris.reshape(-1, 3).min(0), tris.reshape(-1, 3).max(0)
    ctr = 0.5 * (lo + hi)
    for k, (elev, azim) in enumerate(views):
        ren = vtk.vtkRenderer()
        row, col_ = divmod(k, nc)
        top = 1.0 - (0.06 if title else 0.0)
        h = top / nr
        ren.SetViewport(col_ / nc, top - (row + 1) * h, (col_ + 1) / nc, top - row * h)
        ren.SetBackground(1, 1, 1)
        sm = vtk.vtkPolyDataMapper()
        sm.SetInputData(mesh)
        sm.SetResolveCoincidentTopologyToPolygonOffset()
        sm.SetRelativeCoincidentTopologyPolygonOffsetParameters(2.0, 8.0)
        sa = vtk.vtkActor()
        sa.SetMapper(sm)
        p = sa.GetProperty()
        p.SetColor(*color)
        p.SetSpecular(0.25)
        p.SetSpecularPower(30)
        p.SetDiffuse(0.8)
        p.SetAmbient(0.15)
        bp = vtk.vtkProperty()  # inside of open shells: a little darker
        bp.SetColor(*(0.75 * np.array(color)))
        bp.SetAmbient(0.25)
        sa.SetBackfaceProperty(bp)
        ren.AddActor(sa)
        for a in line_actors:
            ren.AddActor(a)
        e, a_ = math.radians(elev), math.radians(azim)
        d = np.array([math.cos(e) * math.cos(a_), math.cos(e) * math.sin(a_), math.sin(e)])
        if labels and k == 0:
            for idx, pts in label_pos:
                # label at the edge point nearest the camera (among its middle 80 %)
                inner = pts[len(pts) // 10 : len(pts) - len(pts) // 10] if len(pts) > 10 else pts
                pos = inner[np.argmax(inner @ d)] if np.ptp(inner @ d) > 1e-6 else inner[len(inner) // 2]
                pos = pos + 0.03 * float(np.ptp(tris.reshape(-1, 3), axis=0).max()) * d  # in front of the surface
                t = vtk.vtkBillboardTextActor3D()
                t.SetInput(str(idx))
                t.SetPosition(*pos)
                t.GetTextProperty().SetFontSize(14)
                t.GetTextProperty().SetColor(0, 0, 0)
                t.GetTextProperty().BoldOn()
                ren.AddActor(t)
        cam = ren.GetActiveCamera()
        up = np.array((0.0, 1.0, 0.0) if abs(elev) > 85 else (0.0, 0.0, 1.0))
        cam.SetFocalPoint(*ctr)
        cam.SetPosition(*(ctr + 1000.0 * d))
        cam.SetViewUp(*up)
        cam.ParallelProjectionOn()
        ren.ResetCamera()
        # tight framing: fit the projected extent of the mesh into the viewport
        sx = np.cross(up, d)
        sx /= np.linalg.norm(sx)
        sy = np.cross(d, sx)
        flat = tris.reshape(-1, 3) - ctr
        wx, wy = np.ptp(flat @ sx), np.ptp(flat @ sy)
        cx, cy = 0.5 * ((flat @ sx).max() + (flat @ sx).min()), 0.5 * ((flat @ sy).max() + (flat @ sy).min())
        foc = ctr + cx * sx + cy * sy
        cam.SetFocalPoint(*foc)
        cam.SetPosition(*(foc + 1000.0 * d))
        vw, vh = size[0] / nc, size[1] * (top / nr)
        cam.SetParallelScale(0.5 * max(wy, wx * vh / vw) * 1.08 / zoom)
        ren.ResetCameraClippingRange()
        rw.AddRenderer(ren)
    if title:
        ren = vtk.vtkRenderer()
        ren.SetViewport(0, 1.0 - 0.06, 1, 1)
        ren.SetBackground(1, 1, 1)
        ta = vtk.vtkTextActor()
        ta.SetInput(title)
        ta.GetTextProperty().SetFontSize(15)
        ta.GetTextProperty().SetColor(0, 0, 0)
        ta.SetPosition(8, 4)
        ren.AddActor(ta)
        rw.AddRenderer(ren)
    rw.Render()
    w2i = vtk.vtkWindowToImageFilter()
    w2i.SetInput(rw)
    w2i.Update()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    pw = vtk.vtkPNGWriter()
    pw.SetFileName(str(path))
    pw.SetCompressionLevel(9)
    pw.SetInputConnection(w2i.GetOutputPort())
    pw.Write()
    rw.Finalize()


# =========================================================================== real-world shapes

LOFT_SECTIONS = 20  # iso-v rings of the last's side surface the lofted last goes through ...
LOFT_TOP_V = 0.8  # ... from the feather line (v = 0) up to this ring, its top line (z ~ 92 mm)


def build_lofted_last() -> TopoDS_Shape:
    """The last's side surface as a designer's CAD system lofts it: ``BRepOffsetAPI_ThruSections``
    (smooth, approximated) through 20 of its closed iso-v rings, from the feather line (v = 0) up
    to the top line (v = 0.8, ~20 mm below the cone top): one closed face whose two rims are free
    edges, with a seam. The
    loft comes out clamped (closed but not periodic); OCCT's STEP reader makes it u-periodic on
    read, as it does with real lasts exported from Rhino."""
    body = _last_body_surface_cached()
    ts = BRepOffsetAPI_ThruSections(False, False)
    for v in np.linspace(0.0, LOFT_TOP_V, LOFT_SECTIONS):
        ring = body.VIso(float(v))
        ts.AddWire(BRepBuilderAPI_MakeWire(BRepBuilderAPI_MakeEdge(ring).Edge()).Wire())
    ts.Build()
    return ts.Shape()


TWO_BODIES_BOX = (80.0, -20.0, 0.0, 40.0, 40.0, 20.0)  # corner x, y, z and size dx, dy, dz (mm)


def build_two_bodies() -> TopoDS_Shape:
    """A file of two bodies that do not touch: the sphere cap's shell and a closed box solid
    beside it (x from 80 to 120), in one compound (as a multi-body STEP from a CAD system)."""
    x, y, z, dx, dy, dz = TWO_BODIES_BOX
    box = BRepPrimAPI_MakeBox(gp_Pnt(x, y, z), dx, dy, dz).Shape()
    comp = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(comp)
    builder.Add(comp, build_sphere_cap())
    builder.Add(comp, box)
    return comp


def write_iges_faces(shape, path) -> None:
    """IGES as a surfacer writes it: every face a trimmed surface (entity 144) of its own, with
    its own boundary curves (``write.iges.brep.mode`` 0), so the faces come back loose (sharing
    no edges). Fixed header (author, dates) so reruns are identical."""
    from OCP.IGESControl import IGESControl_Controller, IGESControl_Writer

    IGESControl_Controller.Init_s()
    Interface_Static.SetIVal_s("write.iges.brep.mode", 0)
    Interface_Static.SetCVal_s("write.iges.header.author", "wrinkle_cq")
    Interface_Static.SetCVal_s("write.iges.header.company", "wrinkle_cq")
    w = IGESControl_Writer("MM", 0)
    w.AddShape(shape)
    w.ComputeModel()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    tmp = str(path) + ".tmp"
    if not w.Write(tmp):
        raise RuntimeError(f"{path}: IGES write failed")
    import re

    text = Path(tmp).read_text()
    text = re.sub(r"15H\d{8}\.\d{6}", "15H20240101.000000", text)  # the global section's two dates
    Path(tmp).write_text(text)
    os.replace(tmp, path)


IGES_FIXTURES = {"loose_upper": "shoe_upper"}  # IGES file stem -> the STEP fixture it holds as loose faces


# =========================================================================== fixture table


def round_trip(shape, name="shape") -> TopoDS_Shape:
    """``shape`` written to STEP (as the files are) and read back, so that its MapShapes face
    and edge order is the one the README quotes (the builders' own order may differ)."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"{name}.step"
        write_step(shape, p, name)
        return read_step(p)


def fixture_shape(name: str) -> TopoDS_Shape:
    """Build fixture ``name`` and return it as read back from STEP (README indices apply)."""
    return round_trip(FIXTURES[name](), name)


FIXTURES = {
    "sphere_cap": build_sphere_cap,
    "cylinder": build_cylinder,
    "torus": build_torus,
    "ellipsoid_mold": build_ellipsoid_mold,
    "patchwork": build_patchwork,
    "shoe_last": build_shoe_last,
    "shoe_upper": build_shoe_upper,
    "lofted_last": build_lofted_last,
    "two_bodies": build_two_bodies,
}

# (faces, edges) of each file as read back; --check compares against these
EXPECTED_COUNTS = {
    "sphere_cap": (1, 3),
    "cylinder": (1, 3),
    "torus": (1, 2),
    "ellipsoid_mold": (4, 12),
    "patchwork": (4, 13),
    "shoe_last": (4, 6),
    "shoe_upper": (4, 12),
    "lofted_last": (1, 3),
    "two_bodies": (7, 15),
}

PREVIEW_VIEWS = {
    "sphere_cap": dict(views=((30, -60), (90, -90)), size=(760, 380)),
    "cylinder": dict(views=((25, -60), (-35, 120)), size=(760, 380)),
    "torus": dict(views=((35, -60), (90, -90)), size=(760, 380)),
    "ellipsoid_mold": dict(views=((30, -60), (90, -90)), size=(760, 380)),
    "patchwork": dict(views=((35, -60), (90, -90)), size=(760, 380)),
    "shoe_last": dict(views=((0, -90), (90, -90), (20, -35), (25, -140)), grid=(2, 2), size=(900, 560)),
    "shoe_upper": dict(views=((0, -90), (90, -90), (20, -35), (25, -140)), grid=(2, 2), size=(900, 560)),
    "lofted_last": dict(views=((0, -90), (90, -90), (20, -35), (25, -140)), grid=(2, 2), size=(900, 560)),
    "two_bodies": dict(views=((30, -60), (90, -90)), size=(760, 380)),
}


def _mid(e):
    c = BRepAdaptor_Curve(e)
    p = c.Value(0.5 * (c.FirstParameter() + c.LastParameter()))
    return np.array([p.X(), p.Y(), p.Z()])


def _centroid(f):
    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(f, g)
    c = g.CentreOfMass()
    return np.array([c.X(), c.Y(), c.Z()]), g.Mass()


def _edge_v_on_face(e, f):
    """Surface v parameter at the middle of edge e on face f."""
    c2 = BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0)
    a, b = BRep_Tool.Range_s(e, f)
    return c2.Value(0.5 * (a + b)).Y()


def _inner_point(f, n=21):
    """A point of face f: the grid point of its UV box closest to the box centre that
    classifies IN (the centroid of a non-convex face may lie outside it)."""
    from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
    from OCP.TopAbs import TopAbs_IN

    ad = BRepAdaptor_Surface(f)
    u0, u1, v0, v1 = ad.FirstUParameter(), ad.LastUParameter(), ad.FirstVParameter(), ad.LastVParameter()
    cl = BRepTopAdaptor_FClass2d(f, 1e-7)
    best = None
    for a in np.linspace(0.02, 0.98, n):
        for b in np.linspace(0.02, 0.98, n):
            u, v = u0 + a * (u1 - u0), v0 + b * (v1 - v0)
            if cl.Perform(gp_Pnt2d(u, v)) == TopAbs_IN:
                d = (a - 0.5) ** 2 + (b - 0.5) ** 2
                if best is None or d < best[0]:
                    best = (d, u, v)
    p = ad.Value(best[1], best[2])
    return np.array([p.X(), p.Y(), p.Z()])


def face_names(name, shape) -> list[str]:
    faces = faces_of(shape)
    cents = [_inner_point(f) if name == "patchwork" else _centroid(f)[0] for f in faces]
    out = []
    for f, c in zip(faces, cents):
        t = _surface_type_name(f)
        if name == "ellipsoid_mold":
            out.append(f"quadrant x{'+' if c[0] > 0 else '-'} y{'+' if c[1] > 0 else '-'}")
        elif name == "patchwork":
            cx, cy = PATCH_CYL_CENTRE
            inside = math.hypot(c[0] - cx, c[1] - cy) < PATCH_CYL_R
            side = c[0] * math.cos(PATCH_PLANE_ANGLE) + c[1] * math.sin(PATCH_PLANE_ANGLE) - PATCH_PLANE_OFFSET
            out.append(f"{'inside' if inside else 'outside'} cylinder, {'+' if side > 0 else '-'} side of plane")
        elif name == "shoe_last":
            if t.startswith("Plane"):
                out.append("cone top")
            elif "3x2" in t:
                out.append("sole (bottom)")
            else:
                out.append("medial side" if c[1] > 0 else "lateral side")
        elif name == "lofted_last":
            out.append("the last's side surface (one lofted face, u-periodic as read)")
        elif name == "two_bodies":
            out.append("sphere cap (body 1)" if t.startswith("Sphere") else "box (body 2, a closed solid)")
        elif name == "shoe_upper":
            xs = [cc[0] for cc in cents]
            if c[0] == max(xs):
                out.append("vamp (toe)")
            elif c[0] == min(xs):
                out.append("counter (heel)")
            else:
                out.append("medial quarter" if c[1] > 0 else "lateral quarter")
        else:
            out.append("whole surface")
    return out


def edge_roles(name, shape) -> list[str]:
    """A short description of every edge (MapShapes order)."""
    rep = edge_report(shape)
    faces = faces_of(shape)
    fn = face_names(name, shape)
    roles = []
    for r, e in zip(rep, edges_of(shape)):
        k = r["kind"]
        m = _mid(e) if k != "degenerate" else None
        if k == "degenerate":
            role = f"degenerate edge (pole) of face {r['faces'][0]}"
        elif name == "sphere_cap":
            role = (
                "seam (longitude 0)"
                if k == "seam"
                else ("rim at the equator z = 0" if abs(m[2]) < 1 else "rim at latitude 60 deg, z = 43.30")
            )
        elif name == "cylinder":
            role = "seam (angle 0)" if k == "seam" else ("bottom rim z = 0" if m[2] < 1 else "top rim z = 80")
        elif name == "torus":
            role = (
                "seam u = 0: tube circle r = 20"
                if r["length"] < 200
                else "seam v = 0: outer equator, radius R + r = 80"
            )
        elif name == "ellipsoid_mold":
            lon = math.degrees(math.atan2(m[1] / ELLIPSOID_ABC[1], m[0] / ELLIPSOID_ABC[0])) % 360
            role = (
                f"rim arc z = 0 around longitude {lon:.0f} deg"
                if k == "free"
                else f"meridian at longitude {round(lon / 90) * 90 % 360} deg"
            )
        elif name == "patchwork":
            if k == "free":
                side = (
                    "x = -100"
                    if abs(m[0] + 100) < 1e-3
                    else "x = +100"
                    if abs(m[0] - 100) < 1e-3
                    else "y = -75"
                    if abs(m[1] + 75) < 1e-3
                    else "y = +75"
                )
                role = f"outer boundary, side {side}"
            else:
                cx, cy = PATCH_CYL_CENTRE
                if abs(math.hypot(m[0] - cx, m[1] - cy) - PATCH_CYL_R) < 1e-3:
                    role = "seam on the cylinder (curved, not iso-parametric)"
                else:
                    inside = math.hypot(m[0] - cx, m[1] - cy) < PATCH_CYL_R
                    role = (
                        f"seam on the plane ({'inside' if inside else 'outside'} the cylinder; straight in xy, not iso)"
                    )
        elif name == "shoe_last":
            names = {fn[i] for i in r["faces"]}
            if "sole (bottom)" in names:
                role = f"feather line, {'medial' if m[1] > 0 else 'lateral'} half"
            elif "cone top" in names:
                role = f"cone-top rim, {'medial' if m[1] > 0 else 'lateral'} half"
            else:
                role = "side seam at the toe (u = 0)" if m[0] > 100 else "side seam at the heel (u = 0.5)"
        elif name == "lofted_last":
            role = (
                "seam (toe, u = 0)"
                if k == "seam"
                else ("feather line (v = 0)" if m[2] < 40 else "top line (v = 0.8), the opening")
            )
        elif name == "two_bodies":
            if "sphere" in fn[r["faces"][0]]:
                role = (
                    "cap: seam (longitude 0)"
                    if k == "seam"
                    else (
                        "cap: rim at the equator z = 0" if abs(m[2]) < 1 else "cap: rim at latitude 60 deg, z = 43.30"
                    )
                )
            else:
                role = "box edge (shared)"
        elif name == "shoe_upper":
            if k == "free":
                v = _edge_v_on_face(e, faces[r["faces"][0]])
                where = "top line (collar/throat opening)" if v > 0.5 else "bottom line (lasting margin)"
                role = f"{where}, {fn[r['faces'][0]]}"
            else:
                role = f"seam {fn[r['faces'][0]]} / {fn[r['faces'][1]]}"
        else:
            role = k
        roles.append(role)
    return roles


def _group_of(name, role, kind):
    if kind == "degenerate":
        return None
    if name in ("sphere_cap", "cylinder", "lofted_last", "two_bodies"):
        return role if kind == "free" else None
    if name == "torus":
        return "seams (closed surface: no free boundary)"
    if name == "ellipsoid_mold":
        return "rim loop z = 0 (the free boundary)" if kind == "free" else "meridian seams (shared, interior)"
    if name == "patchwork":
        if kind == "free":
            return "outer boundary loop (free edges)"
        if "cylinder" in role.split("(")[0]:
            return "cylinder seam loop (shared; curved, not iso-parametric)"
        return "plane seam chain (shared; straight in xy, not iso-parametric)"
    if name == "shoe_last":
        key = role.split(",")[0]
        return (
            "side seams (medial/lateral split, shared)"
            if key.startswith("side seam")
            else key + " loop (shared crease)"
        )
    if name == "shoe_upper":
        key = role.split(",")[0]
        return "interior seams (shared)" if key.startswith("seam") else key + " loop (free edges)"
    return None


def boundary_chains(name, shape) -> list[tuple[str, list[int], bool]]:
    """Named chains of edges that make good wrinkle boundaries: (label, indices in chain
    order, closed loop?)."""
    roles = edge_roles(name, shape)
    rep = edge_report(shape)
    groups = {}
    for i, (role, r) in enumerate(zip(roles, rep)):
        g = _group_of(name, role, r["kind"])
        if g is not None:
            groups.setdefault(g, []).append(i)
    vmap = _map(shape, TopAbs_VERTEX)
    edges = edges_of(shape)
    out = []
    for label, idx in groups.items():
        for chain in [[i] for i in idx] if "meridian" in label else edge_chains(shape, idx):
            cnt = {}
            for j in chain:
                for v in (TopExp.FirstVertex_s(edges[j]), TopExp.LastVertex_s(edges[j])):
                    k = vmap.FindIndex(v)
                    cnt[k] = cnt.get(k, 0) + 1
            out.append((label, chain, all(c % 2 == 0 for c in cnt.values())))
    return out


# =========================================================================== truth checks


def _curvature_check(shape, K_of, H_of, n=7) -> tuple[float, float]:
    """Max |K - K_truth| and | |H| - |H_truth| | over an n x n grid of every face."""
    from OCP.BRepLProp import BRepLProp_SLProps

    dk = dh = 0.0
    for f in faces_of(shape):
        ad = BRepAdaptor_Surface(f)
        u0, u1, v0, v1 = ad.FirstUParameter(), ad.LastUParameter(), ad.FirstVParameter(), ad.LastVParameter()
        for a in np.linspace(0.05, 0.95, n):
            for b in np.linspace(0.05, 0.95, n):
                u, v = u0 + a * (u1 - u0), v0 + b * (v1 - v0)
                pr = BRepLProp_SLProps(ad, u, v, 2, 1e-9)
                p = pr.Value()
                xyz = np.array([p.X(), p.Y(), p.Z()])
                dk = max(dk, abs(pr.GaussianCurvature() - K_of(xyz, u, v)))
                dh = max(dh, abs(abs(pr.MeanCurvature()) - abs(H_of(xyz, u, v))))
    return dk, dh


def _ellipsoid_KH(p):
    a, b, c = ELLIPSOID_ABC
    x, y, z = p
    q = x * x / a**4 + y * y / b**4 + z * z / c**4
    K = 1.0 / (a * a * b * b * c * c * q * q)
    H = (x * x + y * y + z * z - a * a - b * b - c * c) / (2.0 * (a * b * c) ** 2 * q**1.5)
    return K, H


def truth_checks(name, shape, out_dir=None) -> dict:
    """Closed-form / construction checks of one fixture as read back."""
    res = {}
    R, r = TORUS_R, TORUS_r
    if name == "sphere_cap":
        res["dK"], res["dH"] = _curvature_check(shape, lambda p, u, v: 1 / SPHERE_R**2, lambda p, u, v: 1 / SPHERE_R)
        res["max |r - 50|"] = max(abs(np.linalg.norm(_mid(e)) - SPHERE_R) for e in edges_of(shape))
    elif name == "cylinder":
        res["dK"], res["dH"] = _curvature_check(shape, lambda p, u, v: 0.0, lambda p, u, v: 1 / (2 * CYL_R))
    elif name == "torus":
        res["dK"], res["dH"] = _curvature_check(
            shape,
            lambda p, u, v: math.cos(v) / (r * (R + r * math.cos(v))),
            lambda p, u, v: (R + 2 * r * math.cos(v)) / (2 * r * (R + r * math.cos(v))),
        )
    elif name == "ellipsoid_mold":
        res["max |x2/a2+y2/b2+z2/c2-1|"] = ellipsoid_residual(shape)
        res["dK"], res["dH"] = _curvature_check(
            shape, lambda p, u, v: _ellipsoid_KH(p)[0], lambda p, u, v: _ellipsoid_KH(p)[1]
        )
        res["all rational B-spline"] = all(
            "rational" in t and "non" not in t for t in (_surface_type_name(f) for f in faces_of(shape))
        )
        res["degenerate pole edges"] = sum(1 for x in edge_report(shape) if x["kind"] == "degenerate")
    elif name == "patchwork":
        ref = _patchwork_surface_cached()
        P0 = _surface_poles(ref)
        dp = 0.0
        for f in faces_of(shape):
            loc = TopLoc_Location()
            sf = BRep_Tool.Surface_s(f, loc)
            dp = max(dp, float(np.abs(_surface_poles(sf) - P0).max()))
            dp = max(dp, max(abs(sf.UKnot(i) - ref.UKnot(i)) for i in range(1, ref.NbUKnots() + 1)))
            dp = max(dp, max(abs(sf.VKnot(i) - ref.VKnot(i)) for i in range(1, ref.NbVKnots() + 1)))
        res["max |pole/knot - unsplit|"] = dp
        rep = edge_report(shape)
        res["interior edges with exactly 2 faces"] = all(x["n_anc"] in (1, 2) for x in rep)
    elif name == "shoe_last":
        g = GProp_GProps()
        BRepGProp.VolumeProperties_s(shape, g)
        res["volume_cm3"] = g.Mass() / 1000.0
        res["free edges"] = sum(1 for x in edge_report(shape) if x["kind"] == "free")
        res["max edge tolerance"] = max(BRep_Tool.Tolerance_s(e) for e in edges_of(shape))
        res["max gap edge curve to its faces"] = max_edge_face_gap(shape)
        res.update({k: v for k, v in measure_last(shape).items()})
    elif name == "lofted_last":
        surf = BRep_Tool.Surface_s(faces_of(shape)[0])
        res["u-periodic as read"] = bool(surf.IsUPeriodic())
        res["poles"] = f"{surf.NbUPoles()} x {surf.NbVPoles()}"
        res["max gap edge curve to its faces"] = max_edge_face_gap(shape)
        res["max distance to the designed side surface"] = lofted_last_deviation(shape)
    elif name == "two_bodies":
        solids = _map(shape, TopAbs_SOLID)
        g = GProp_GProps()
        BRepGProp.VolumeProperties_s(solids.FindKey(1), g)
        res["solids"] = solids.Extent()
        res["box volume mm3"] = g.Mass()
        res["free edges"] = sum(1 for x in edge_report(shape) if x["kind"] == "free")
    elif name == "shoe_upper":
        res["max edge tolerance"] = max(BRep_Tool.Tolerance_s(e) for e in edges_of(shape))
        res["max gap edge curve to its faces"] = max_edge_face_gap(shape)
        last_path = Path(out_dir) / "shoe_last.step" if out_dir else None
        if last_path and last_path.exists():
            res["offset to last (min, max)"] = upper_offset_to_last(shape, read_step(last_path))
    return res


def _projector(surf):
    """A point-on-surface projector over the whole of ``surf``, set up once for many points
    (``GeomAPI_ProjectPointOnSurf(point, surf)`` for each point, with the extrema grid built once:
    same bounds, tolerance and algorithm as that constructor)."""
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.Precision import Precision

    u0, u1, v0, v1 = surf.Bounds()
    pr = GeomAPI_ProjectPointOnSurf()
    pr.Init(surf, u0, u1, v0, v1, Precision.Confusion_s())
    return pr


def lofted_last_deviation(shape, n=25) -> float:
    """Max distance from an n x n grid of the lofted face to the side surface it was lofted from."""

    body = _last_body_surface_cached()
    ad = BRepAdaptor_Surface(faces_of(shape)[0])
    u0, u1, v0, v1 = ad.FirstUParameter(), ad.LastUParameter(), ad.FirstVParameter(), ad.LastVParameter()
    pr = _projector(body)
    worst = 0.0
    for a in np.linspace(0.0, 1.0, n):
        for b in np.linspace(0.0, 1.0, n):
            pr.Perform(ad.Value(u0 + a * (u1 - u0), v0 + b * (v1 - v0)))
            if pr.NbPoints():
                worst = max(worst, pr.LowerDistance())
    return worst


def max_edge_face_gap(shape, n=60) -> float:
    """Max distance from points of every edge's 3D curve to the surfaces of its faces."""

    faces = faces_of(shape)
    projectors = {}
    worst = 0.0
    for r, e in zip(edge_report(shape), edges_of(shape)):
        if r["kind"] == "degenerate":
            continue
        c = BRepAdaptor_Curve(e)
        for fi in r["faces"]:
            if fi not in projectors:
                projectors[fi] = _projector(BRep_Tool.Surface_s(faces[fi]))
            pr = projectors[fi]
            for t in np.linspace(c.FirstParameter(), c.LastParameter(), n):
                pr.Perform(c.Value(float(t)))
                if pr.NbPoints():
                    worst = max(worst, pr.LowerDistance())
    return worst


def upper_offset_to_last(upper, last, n_u=120, n_v=16) -> tuple:
    """(min, max) distance from a grid of points on the upper's faces to the last's side faces."""
    from OCP.Extrema import Extrema_ExtAlgo_Tree
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf

    sides = [f for f in faces_of(last) if "3x3" in _surface_type_name(f)]
    projs = []
    for f in sides:
        ad = BRepAdaptor_Surface(f)
        pr = GeomAPI_ProjectPointOnSurf()
        pr.Init(
            BRep_Tool.Surface_s(f),
            ad.FirstUParameter(),
            ad.LastUParameter(),
            ad.FirstVParameter(),
            ad.LastVParameter(),
            1e-9,
            Extrema_ExtAlgo_Tree,
        )
        projs.append(pr)
    ds = []
    for f in faces_of(upper):
        ad = BRepAdaptor_Surface(f)
        u0, u1, v0, v1 = ad.FirstUParameter(), ad.LastUParameter(), ad.FirstVParameter(), ad.LastVParameter()
        for a in (np.arange(n_u // 4) + 0.5) / (n_u // 4):
            for b in np.linspace(0.0, 1.0, n_v):
                p = ad.Value(u0 + a * (u1 - u0), v0 + b * (v1 - v0))
                best = math.inf
                for pr in projs:
                    pr.Perform(p)
                    if pr.NbPoints():
                        best = min(best, pr.LowerDistance())
                ds.append(best)
    return (min(ds), max(ds))


# =========================================================================== README text

TRUTH_TEXT = {
    "sphere_cap": (
        "Analytic `Geom_SphericalSurface`, R = 50 mm, centre at the origin, axis z. The face is the "
        "zone latitude 0..60 deg (z from 0 to 50 sin 60 = 43.301 mm), longitude 0..360 deg (seam at "
        "longitude 0, in the xz plane, x > 0). No pole. Truth: K = 1/R^2 = 4.0e-4 mm^-2, "
        "|H| = 1/R = 0.02 mm^-1 (OCC's `BRepLProp` gives H = -0.02 with the outward normal). "
        "Geodesics are great circles; the rims are the latitude circles (the equator rim is a "
        "geodesic, the 60 deg rim is not: geodesic curvature tan(60 deg)/R)."
    ),
    "cylinder": (
        "Analytic `Geom_CylindricalSurface`, R = 30 mm, axis z, z from 0 to 80, full turn (seam at "
        "angle 0, x > 0). Open tube in a shell. Truth: K = 0, |H| = 1/(2R) = 1/60 mm^-1; developable "
        "(geodesics are helices / straight lines once unrolled, width 2 pi R = 188.496 mm)."
    ),
    "torus": (
        "Analytic `Geom_ToroidalSurface`, major R = 60, minor r = 20, axis z; one closed face with "
        "two seams (u = 0: a tube circle; v = 0: the outer equator). Truth with OCC's parameters "
        "P(u, v) = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v): "
        "K = cos v / (r (R + r cos v)), |H| = (R + 2 r cos v) / (2 r (R + r cos v)); "
        "K > 0 outside (|v| < 90 deg), K < 0 inside. Area 4 pi^2 R r = 47374.8 mm^2."
    ),
    "ellipsoid_mold": (
        "Upper half (z >= 0) of x^2/60^2 + y^2/40^2 + z^2/30^2 = 1 (a, b, c = 60, 40, 30 mm), "
        "exact: four sphere quadrants (longitude k*90..(k+1)*90 deg) sewn, converted with "
        "`BRepBuilderAPI_NurbsConvert` and scaled with `gp_GTrsf` + `BRepBuilderAPI_GTransform`. "
        "Faces are rational biquadratic B-splines (C0 at their double knots, as any exact conic "
        "NURBS). **Each quadrant face has a degenerate edge at the top pole (0, 0, 30)**: the four "
        "degenerate edges share the pole vertex, so the pole is a parametric singularity (the "
        "surface itself is smooth there). Truth at a point p = (x, y, z): with "
        "q = x^2/a^4 + y^2/b^4 + z^2/c^4, K = 1 / (a^2 b^2 c^2 q^2), "
        "H = (x^2 + y^2 + z^2 - a^2 - b^2 - c^2) / (2 (a b c)^2 q^(3/2)) (negative = OCC's sign "
        "with the outward normal). At the pole K = c^2/(a^2 b^2) = 1/6400, at (60,0,0) "
        "K = a^2/(b^2 c^2) = 1/1600."
    ),
    "patchwork": (
        "One smooth bicubic non-rational C2 `Geom_BSplineSurface` (9 x 8 poles, 5 x 4 knot spans, "
        "u = x on [-100, 100], v = y on [-75, 75] exactly, z = a gentle saddle + bump within "
        "-12.5..+6.7 mm; `build_patchwork_surface()` returns it unsplit) cut by "
        "`BRepAlgoAPI_Splitter` with the vertical plane x cos 35 + y sin 35 = 10 (at 35 deg to the "
        "iso-lines) and the vertical cylinder centre (-30, 15), R = 45, into 4 trimmed faces that all "
        "carry the very same surface (poles and knots equal to the unsplit surface to 1e-11 after "
        "the STEP round trip). A geodesic crossing the seams must equal the geodesic on the unsplit "
        "surface. The cylinder seam has an extra vertex where the splitting cylinder's own seam was."
    ),
    "shoe_last": (
        "A right-foot shoe last (+y = medial, big-toe side; heel at x = 0, toe at x = 270; ground "
        "plane z = 0 touches the ball tread). Closed solid of 4 faces: the sole (a (3 x 2) "
        "non-rational B-spline z = h(x) + 1.5 (y/80)^2 trimmed by the feather line), the medial and "
        "lateral sides (two segments, u in [0, 0.5] and [0.5, 1], of one bicubic B-spline surface "
        "periodic in u, interpolating 144 x 36 points of the designed side surface; every "
        "iso-v section of it is a closed curve with the same degree, knots and pole count) and the "
        "planar cone top z = 110 + 0.06 x. The feather line (sole/side) and the cone-top rim are "
        "sharp creases, like on a real last. No degenerate edges."
    ),
    "shoe_upper": (
        "An open upper-like shell offset 1.5 mm outward from the last's side surface, from a bottom "
        "(lasting) line 4 mm of arc length above the last's feather line to a top line where the "
        "side surface meets z = 84 - 0.13 x + 8 exp(-(x/30)^2) (heel collar about 67 mm above the "
        "seat, dipping under the ankle, throat on the vamp at x ~ 165): a loafer-like collar + "
        "throat opening. One bicubic non-rational B-spline (periodic in u, 160 x 30 interpolated "
        "offset points) split along iso-u lines into vamp, medial quarter, counter and lateral "
        "quarter, sewn (each interior seam shared by 2 faces). Distance from the upper to the "
        "last's side faces: 1.5 mm +- 0.003 (measured on the files)."
    ),
}


TRUTH_TEXT["lofted_last"] = (
    "The last's side surface as a CAD system lofts it: `BRepOffsetAPI_ThruSections` (smooth, "
    "approximated) through 20 closed iso-v rings of `build_last_body_surface()`, from the feather "
    "line (v = 0) up to the top line (v = 0.8, about 20 mm below the cone top). One face, two free "
    "edges (the rims) and a seam. The "
    "loft is written clamped (closed, not periodic); **OCCT's STEP reader makes its surface "
    "u-periodic on read**, as it does with real lasts exported from Rhino, with a multiplicity-3 "
    "knot at the seam (C0 in its parametrisation, smooth in space). The paper's Fig. 9 case runs "
    "along its top line (the opening). Truth: it lies within the loft's approximation tolerance of "
    "the designed side surface (below)."
)
TRUTH_TEXT["two_bodies"] = (
    "Two bodies in one file that do not touch: the sphere cap's shell (faces and edges as in "
    "`sphere_cap.step`, in front) and a closed box solid 40 x 40 x 20 mm beside it (x from 80 to "
    "120). A wrinkle on the cap must leave the box untouched. The same sphere cap as above: "
    "K = 1/R^2, R = 50."
)

USAGE_TEXT = """## IGES: loose faces

`../iges/loose_upper.igs` (written by `write_iges_faces`) holds the four faces of
`shoe_upper.step` as an IGES surfacer writes them: each face a trimmed surface (entity 144)
with boundary curves of its own, so that as read the faces share no edges (16 free edges, 4
components). wrinkle_cq sews them on read (`wrinkle_cq.geometry.sewing`, tolerance 1e-4 of the model size):
one shell again, 12 edges, the same 8 free edges (top line 3, 6, 9, 11 ... in the sewn file's
own order; `wrinkle-cq inspect` lists them).

## Using the fixtures in tests

```python
import importlib.util, pathlib
path = pathlib.Path("examples/make_fixtures.py")
spec = importlib.util.spec_from_file_location("make_fixtures", path)
mf = importlib.util.module_from_spec(spec); spec.loader.exec_module(mf)

surf = mf.build_patchwork_surface()      # unsplit Geom_BSplineSurface (reference for geodesics)
shape = mf.read_step("fixtures/step/patchwork.step")  # or wrinkle_cq.read_step
same = mf.fixture_shape("patchwork")     # built now, round-tripped through STEP: same indices
body = mf.build_last_body_surface()      # the last's side surface (periodic in u)
upper = mf.build_upper_surface()         # the upper's surface before it was cut into faces
```

* Importing the module builds nothing; `build_shoe_last()` takes ~10 s (ray casting of the
  design), the others well under a second.
* **The builders' own shapes may list faces/edges in a different order** than the files
  (true for `ellipsoid_mold`, `patchwork`, `shoe_last`, `shoe_upper`): use the files,
  `fixture_shape(name)` or `round_trip(shape)` when an index from this README matters.
* The last's parameters (`_H`, `_ZTOP`, `_YM`, `_YL` profile tables, `LAST_DESIGN`,
  `UPPER_*`) are at module level; `measure_last(shape)` re-measures any last-like solid.
* Files are byte-identical between runs on this machine (fixed STEP header, product name and
  time stamp; no randomness). Another platform's libm may change the last digits of the
  shoe-last/upper poles (their design is sampled with numpy `exp`/`pow`).

## Compromises and known limits

* **Ball girth.** 2.47 x the ball width, not the 2.1 x of the brief: 2.1 x is not reachable
  with a realistic ball section (see the note above); the width L/2.5, ball position, heel
  height, toe spring and cone height are met.
* **How the last is lofted.** Its side surface is one surface whose iso-v curves are closed
  rings (feather line -> cone-top rim) with identical degree/knots/pole count, not planar
  cross-sections perpendicular to x; the toe and heel are closed smoothly by that surface
  itself (no collapse point), the bottom by the sole face and the top by the planar cone
  top. The sole is a different surface from the sides: the feather-line edges carry a
  tolerance (see "max gap" above: 0.006 mm), the other edges are exact.
* **The upper** is fitted by exact tensor-product interpolation of offset points (numpy +
  OCC collocation), not `GeomAPI_PointsToBSplineSurface`; its distance to the last's sides is
  1.5 mm within the range printed above. It is a loafer-like slip-on upper (one opening,
  no lacing slot, no tongue) with no bottom.
* `patchwork.step` is large for its size (~290 KB) because the splitter's intersection
  edges carry approximated 3D curves and pcurves.
"""


def _fmt(v):
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, (float, np.floating)):
        return f"{v:.3g}" if (abs(v) < 1e-3 or abs(v) >= 1e4) and v != 0 else f"{v:.4g}"
    if isinstance(v, tuple):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return str(v)


def fixture_report(name, path) -> dict:
    shape = read_step(path)
    sm = summary(shape)
    return dict(
        name=name,
        path=Path(path),
        size=Path(path).stat().st_size,
        shape=shape,
        summary=sm,
        expected=EXPECTED_COUNTS.get(name),
        counts_ok=EXPECTED_COUNTS.get(name) == (sm["faces"], sm["edges"]),
        truth=truth_checks(name, shape, Path(path).parent),
    )


def print_summary(reports) -> bool:
    ok = True
    print()
    print(
        f"{'file':22s} {'KB':>6s} {'type':6s} {'faces':>5s} {'edges':>5s}  {'free':>4s} {'shared':>6s} "
        f"{'seam':>4s} {'degen':>5s}  {'valid':5s} {'counts':6s}"
    )
    for r in reports:
        s = r["summary"]
        k = s["edge_kinds"]
        print(
            f"{r['path'].name:22s} {r['size'] / 1024:6.0f} {s['type']:6s} {s['faces']:5d} {s['edges']:5d}  "
            f"{k.get('free', 0):4d} {k.get('shared', 0):6d} {k.get('seam', 0):4d} {k.get('degenerate', 0):5d}  "
            f"{_fmt(s['valid']):5s} {_fmt(r['counts_ok']):6s}"
        )
        ok &= s["valid"] and r["counts_ok"] and r["size"] < 1024 * 1024
    print()
    for r in reports:
        print(f"{r['name']}: " + ", ".join(f"{k} = {_fmt(v)}" for k, v in r["truth"].items()))
    return ok


def write_readme(path, reports) -> None:
    L = []
    L.append("# Test fixtures\n")
    L.append(
        "Made by `python examples/make_fixtures.py` (deterministic: a rerun writes byte-identical "
        "files; `--check` re-reads and checks them, `--previews fixtures/previews` renders the PNGs, "
        "`--readme fixtures/README.md` regenerates this file). All STEP files are AP214, "
        "millimetres, written by `STEPControl_Writer` with a fixed header.\n"
    )
    L.append(
        "**Indices.** Face and edge indices below are the order of `TopExp.MapShapes_s(shape, "
        "TopAbs_FACE / TopAbs_EDGE, map)` on the shape returned by `STEPControl_Reader.OneShape()` "
        "after `TransferRoots()`, from 0 -- the same as `wrinkle_cq.faces_of` / `edges_of`. "
        "Edge kinds: *free* = one face (open boundary), *shared* = two faces, *seam* = the same "
        "face on both sides (closed periodic surface), *degenerate* = collapsed to a point.\n"
    )
    L.append("| file | KB | shape | faces (types) | edges | free / shared / seam / degenerate | valid |")
    L.append("| --- | ---: | --- | --- | ---: | --- | --- |")
    for r in reports:
        s = r["summary"]
        k = s["edge_kinds"]
        types = {}
        for t in s["face_types"]:
            types[t] = types.get(t, 0) + 1
        ts = ", ".join(f"{n} x {t}" for t, n in types.items())
        L.append(
            f"| `step/{r['path'].name}` | {r['size'] / 1024:.0f} | {s['type']} | {s['faces']} ({ts}) | "
            f"{s['edges']} | {k.get('free', 0)} / {k.get('shared', 0)} / {k.get('seam', 0)} / "
            f"{k.get('degenerate', 0)} | {_fmt(s['valid'])} |"
        )
    L.append("")
    L.append("## Good wrinkle boundaries (edge chains)\n")
    L.append("| file | chain | edges (in order along the chain) | closed loop |")
    L.append("| --- | --- | --- | --- |")
    for r in reports:
        for label, chain, closed in boundary_chains(r["name"], r["shape"]):
            L.append(f"| `{r['path'].name}` | {label} | {', '.join(map(str, chain))} | {'yes' if closed else 'no'} |")
    L.append("")
    for r in reports:
        name, shape = r["name"], r["shape"]
        L.append(f"## {r['path'].name}\n")
        L.append(TRUTH_TEXT[name] + "\n")
        L.append(f"![{name}](previews/{name}.png)\n")
        fn = face_names(name, shape)
        L.append("| face | type | area mm^2 | role |")
        L.append("| ---: | --- | ---: | --- |")
        for i, (f, t) in enumerate(zip(faces_of(shape), r["summary"]["face_types"])):
            L.append(f"| {i} | {t} | {_centroid(f)[1]:.1f} | {fn[i]} |")
        L.append("")
        L.append("| edge | kind | faces | length mm | closed | role |")
        L.append("| ---: | --- | --- | ---: | --- | --- |")
        for e, role in zip(edge_report(shape), edge_roles(name, shape)):
            L.append(
                f"| {e['index']} | {e['kind']} | {', '.join(map(str, e['faces']))} | {e['length']:.2f} | "
                f"{'yes' if e['closed'] else 'no'} | {role} |"
            )
        L.append("")
        L.append("Checks on the file: " + "; ".join(f"{k} = {_fmt(v)}" for k, v in r["truth"].items()) + ".\n")
        if name == "shoe_last":
            m = r["truth"]
            L.append("Measured proportions (on the B-rep read back; `measure_last()`):\n")
            L.append("| quantity | value | target in the brief |")
            L.append("| --- | ---: | --- |")
            L.append(f"| length (x extent) | {m['length']:.1f} mm | ~270 |")
            L.append(
                f"| ball = widest x-section, from the heel | {m['ball_x']:.1f} mm = {m['ball_x_frac']:.3f} L | ~0.7 L |"
            )
            L.append(
                f"| ball width (y extent of that section) | {m['ball_width']:.1f} mm = L / {m['ball_width_ratio']:.2f} | L / 2.5 = 108 |"  # noqa: E501
            )
            L.append(
                f"| ball girth (perimeter of that x-section) | {m['ball_girth']:.1f} mm = {m['girth_ratio']:.2f} x width | 2.1 x width (see note) |"  # noqa: E501
            )
            L.append(f"| heel height (bottom at x = 0.1 L above the ground) | {m['heel_height']:.1f} mm | ~25 |")
            L.append(
                f"| toe spring (bottom 1 mm behind the toe tip above the ground) | {m['toe_spring']:.1f} mm | 12-15 |"
            )
            L.append(f"| height (ground to cone top) | {m['height']:.1f} mm | 100-120 |")
            L.append(f"| volume | {m['volume_cm3']:.0f} cm^3 | |")
            L.append("")
            L.append(
                "Note on the girth: the perimeter of any convex section is at least twice its width "
                "plus about twice its height, so a girth of 2.1 x width would need a ball section only "
                "~20-25 mm high. Real lasts measure about 2.4-2.5 x (e.g. girth ~245-250 mm for a ball "
                "width ~98-100 mm); this last keeps a realistic ~49 mm high ball section and so has "
                f"{m['girth_ratio']:.2f} x. The perpendicular x-section is used; a shoemaker's ball "
                "girth is taken on an oblique ring over the ball joints.\n"
            )
    L.append(USAGE_TEXT)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text("\n".join(L) + "\n")


# =========================================================================== main


def main(argv=None) -> int:
    root = Path(__file__).resolve().parent.parent
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(root / "fixtures" / "step"), help="folder for the STEP files")
    ap.add_argument("--iges-out", default=str(root / "fixtures" / "iges"), help="folder for the IGES files")
    ap.add_argument(
        "--check",
        action="store_true",
        help="do not build: re-read the files in --out, check validity, counts and truths, print a table",
    )
    ap.add_argument("--previews", metavar="DIR", help="also render one PNG per fixture into DIR")
    ap.add_argument("--readme", metavar="PATH", help="also (re)write the fixtures README at PATH")
    ap.add_argument("--only", nargs="+", choices=list(FIXTURES), help="only these fixtures")
    args = ap.parse_args(argv)
    out = Path(args.out)
    names = args.only or list(FIXTURES)
    ok = True
    if not args.check:
        for name in names:
            shape = FIXTURES[name]()
            built = summary(shape)
            path = out / f"{name}.step"
            write_step(shape, path, name)
            back = summary(read_step(path))
            same = (built["faces"], built["edges"]) == (back["faces"], back["edges"])
            ok &= built["valid"] and back["valid"] and same
            print(
                f"wrote {path} ({path.stat().st_size / 1024:.0f} KB): built {built['faces']} faces / "
                f"{built['edges']} edges valid={built['valid']}; read back {back['faces']} / {back['edges']} "
                f"valid={back['valid']}{'' if same else '  COUNTS DIFFER'}",
                flush=True,
            )
        if not args.only:
            iges_out = Path(args.iges_out)
            for stem, src in IGES_FIXTURES.items():
                write_iges_faces(read_step(out / f"{src}.step"), iges_out / f"{stem}.igs")
                print(f"wrote {iges_out / (stem + '.igs')} (the faces of {src}.step, loose)")
    reports = []
    for name in names:
        path = out / f"{name}.step"
        if not path.exists():
            print(f"missing: {path}")
            ok = False
            continue
        reports.append(fixture_report(name, path))
    ok &= print_summary(reports)
    if args.previews:
        for r in reports:
            png = Path(args.previews) / f"{r['name']}.png"
            render_preview(
                r["shape"],
                png,
                title=f"{r['path'].name}  (red: free edges, blue: shared, grey: seams; numbers: edge indices)",
                **PREVIEW_VIEWS[r["name"]],
            )
            print(f"preview {png} ({png.stat().st_size / 1024:.0f} KB)")
    if args.readme:
        if set(names) != set(FIXTURES):
            print("--readme needs all fixtures (no --only)")
            return 2
        write_readme(args.readme, reports)
        print(f"wrote {args.readme}")
    print("OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
