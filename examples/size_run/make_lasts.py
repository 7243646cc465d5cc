"""A graded size run of lasts, as a last library holds them in Rhino: ``last_<size>.3dm``.

Each last is the bundled shoe last (``examples/make_fixtures.py``: its bicubic u-periodic side
surface, cambered sole and cone-top plane) graded to one size and written as the lasts of a
Rhino insole-design library are: three Brep objects that are not joined, "Last Sole R", "Last
Upper R" (the whole side surface, one closed untrimmed NURBS face whose seam runs up the back
of the heel) and "Last Top R", on the layer "05 LD Last R", coloured by layer. The top line is
the upper's top edge, the feather line its bottom edge (``free_chain = ">Z"`` and ``"<Z"`` of
the body "Last Upper R"); sole and top stand 0.3 mm off the upper, as in the library's files,
so each object is its own body.

Grading (Paris point): 6.67 mm of length a size (x scaled by the length ratio), widths by half
that rate, heights kept. The lady's sizes (``PINCHED``) have a narrower heel top: y shrinks by
up to ``HEEL_PINCH`` towards the back of the heel and the top line, nothing at the feather line.
There the top line bends sharply round the heel, and its 10 mm geodesic offset crosses the
upper's closed seam where the cut along it once missed the seam (issue 22: the women's lasts
whose cut "does not separate the wrinkle region").

Deterministic (OCCT's exact constructions and one interpolation). Run::

    python examples/size_run/make_lasts.py                    # sizes 36..41 beside this file
    python examples/size_run/make_lasts.py --out DIR --sizes 36,40
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # make_fixtures.py, in examples/

import make_fixtures as mf  # noqa: E402

SIZES = (36, 37, 38, 39, 40, 41)
BASE_SIZE = 40  # the bundled last (270 mm) is this size
STEP_MM = 20.0 / 3.0  # Paris point: 2/3 cm of last length a size
PINCHED = (36, 37, 38)  # lady's sizes: the narrow heel top
HEEL_PINCH = 0.25  # y shrinks by this fraction at the back of the heel's top
HEEL_PINCH_LENGTH = 50.0  # mm from the heel's back over which the pinch fades out
GAP = 0.3  # mm: sole and top stand off the upper (unjoined objects)
LAYER, LAYER_COLOUR = "05 LD Last R", (0, 0, 255, 255)
NAMES = ("Last Sole R", "Last Upper R", "Last Top R")


def _smootherstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * t * (t * (6 * t - 15) + 10)


def _upper_surface(pinch: float):
    """The side surface through the bundled last's data points, y narrowed at the heel top by
    ``pinch`` (0: the bundled surface); its u origin moved to the back of the heel (u = 0.5)."""
    P, vp, _ = mf._last_body_data()
    P = P.copy()
    x = P[:, :, 0] - P[:, :, 0].min()
    P[:, :, 1] *= 1.0 - pinch * (1.0 - _smootherstep(x / HEEL_PINCH_LENGTH)) * _smootherstep((vp - 0.3) / 0.7)[None, :]
    body, _ = mf._interpolate_grid(P)
    return body


def last_faces(size: int):
    """The three faces (sole, upper, top) of the last of ``size``, graded, each on its own."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepBuilderAPI import (
        BRepBuilderAPI_GTransform,
        BRepBuilderAPI_MakeEdge,
        BRepBuilderAPI_MakeFace,
        BRepBuilderAPI_MakeWire,
        BRepBuilderAPI_Transform,
    )
    from OCP.BRepGProp import BRepGProp
    from OCP.GeomAbs import GeomAbs_Plane
    from OCP.GeomAdaptor import GeomAdaptor_Surface
    from OCP.gp import gp_Dir, gp_GTrsf, gp_Mat, gp_Pln, gp_Pnt, gp_Trsf, gp_Vec
    from OCP.GProp import GProp_GProps

    body = _upper_surface(HEEL_PINCH if size in PINCHED else 0.0)
    # the top: the cone-top plane inside the upper's top line (the pinch keeps z: still planar)
    pln = gp_Pln(gp_Pnt(0.0, 0.0, mf._ZCUT0), gp_Dir(-mf._ZCUT_SLOPE, 0.0, 1.0))
    rim = BRepBuilderAPI_MakeWire(BRepBuilderAPI_MakeEdge(body.VIso(1.0)).Edge()).Wire()
    top = BRepBuilderAPI_MakeFace(pln, rim, True).Face()

    # the sole: the bundled last's (the feather line is not pinched)
    def centre_z(f):
        g = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, g)
        return g.CentreOfMass().Z()

    curved = [
        f
        for f in mf.faces_of(mf.build_shoe_last())
        if GeomAdaptor_Surface(BRep_Tool.Surface_s(f)).GetType() != GeomAbs_Plane
    ]
    sole = min(curved, key=centre_z)
    body.SetUOrigin(body.NbUKnots() // 2 + 1)  # u = 0.5 (the back of the heel) becomes the seam
    upper = mf.face_from_surface(body)

    k = 1.0 + (size - BASE_SIZE) * STEP_MM / mf.LAST_L
    grade = gp_GTrsf()
    grade.SetVectorialPart(gp_Mat(k, 0, 0, 0, 1 + 0.5 * (k - 1), 0, 0, 0, 1.0))
    out = []
    for f, dz in ((sole, -GAP), (upper, 0.0), (top, GAP)):
        t = gp_Trsf()
        t.SetTranslation(gp_Vec(0.0, 0.0, dz))
        moved = BRepBuilderAPI_Transform(f, t, True).Shape()
        out.append(BRepBuilderAPI_GTransform(moved, grade, True).Shape())
    return out


def write_last(size: int, path: Path) -> Path:
    """``last_<size>.3dm`` at ``path``: the three objects named, on the layer, coloured by it."""
    import rhino3dm
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    import wrinkle_cq as wq

    comp = TopoDS_Compound()
    bb = BRep_Builder()
    bb.MakeCompound(comp)
    for f in last_faces(size):
        bb.Add(comp, f)
    wq.write_3dm(comp, path)
    model = rhino3dm.File3dm.Read(str(path))
    layer = model.Layers.AddLayer(LAYER, LAYER_COLOUR)
    if len(model.Objects) != len(NAMES):
        raise RuntimeError(f"{path}: {len(model.Objects)} objects written, expected {len(NAMES)}")
    for obj, name in zip(model.Objects, NAMES):
        obj.Attributes.Name = name
        obj.Attributes.LayerIndex = layer
        obj.Attributes.ColorSource = rhino3dm.ObjectColorSource.ColorFromLayer
    tmp = path.with_name(f".{path.name}.tmp")
    if not model.Write(str(tmp), 7):
        raise RuntimeError(f"{tmp}: not written")
    tmp.replace(path)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE), help="folder for last_<size>.3dm (default: beside this file)")
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)), help="comma-separated sizes (default 36..41)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for size in (int(s) for s in args.sizes.split(",")):
        p = write_last(size, out / f"last_{size}.3dm")
        print(f"wrote {p} ({p.stat().st_size / 1024:.0f} KB){' (lady: narrow heel top)' if size in PINCHED else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
