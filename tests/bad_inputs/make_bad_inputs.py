"""Generate the bad-input corpus: ``python tests/bad_inputs/make_bad_inputs.py [OUT_DIR]``
(deterministic up to the STEP header's time stamp; default: this folder).

Files that are not geometry (empty, random bytes, text, truncated STEP, garbage IGES/BREP), STEP
files without faces (points only, curves only), and shapes the operators must refuse with a
clear message (a non-manifold edge, a boundary that is a sphere's pole,
huge and tiny coordinates). ``cases.toml`` beside this script lists the jobs run on them and
the cause each error must name.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from OCP.BRepBuilderAPI import (
    BRepBuilderAPI_MakeEdge,
    BRepBuilderAPI_MakeFace,
    BRepBuilderAPI_MakePolygon,
    BRepBuilderAPI_MakeVertex,
    BRepBuilderAPI_Sewing,
    BRepBuilderAPI_Transform,
)
from OCP.Geom import Geom_SphericalSurface
from OCP.gp import gp_Ax2, gp_Ax3, gp_Circ, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))

from wrinkle_cq.geometry.topology import make_compound as _compound  # noqa: E402
from wrinkle_cq.io.shapes import read_step  # noqa: E402
from wrinkle_cq.io.step import write_step  # noqa: E402


def _moved(shape, trsf):
    return BRepBuilderAPI_Transform(shape, trsf, True).Shape()


def main(out: Path = HERE) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "empty.step").write_bytes(b"")
    (out / "random_bytes.step").write_bytes(np.random.default_rng(0).bytes(4096))
    (out / "text_named.step").write_text("this is a text file, not a STEP file\n" * 20)
    cap = (ROOT / "fixtures" / "step" / "sphere_cap.step").read_bytes()
    (out / "truncated.step").write_bytes(cap[: int(0.4 * len(cap))])
    (out / "garbage.igs").write_bytes(np.random.default_rng(1).bytes(2048))
    (out / "garbage.brep").write_text("DBRep_DrawableShape\nnot really\n")
    (out / "folder.step").mkdir(exist_ok=True)
    (out / "folder.step" / "README").write_text("a folder named like a STEP file\n")
    pts = [BRepBuilderAPI_MakeVertex(gp_Pnt(10.0 * i, 0.0, 0.0)).Vertex() for i in range(5)]
    write_step(_compound(pts), out / "points_only.step")
    circ = BRepBuilderAPI_MakeEdge(gp_Circ(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), 20.0)).Edge()
    line = BRepBuilderAPI_MakeEdge(gp_Pnt(0, 0, 0), gp_Pnt(50, 0, 0)).Edge()
    write_step(_compound([circ, line]), out / "curves_only.step")
    shell = read_step(ROOT / "fixtures" / "step" / "sphere_cap.step").wrapped
    # three square faces sharing the edge x = 0..50 on the x axis: a non-manifold edge
    faces = []
    for ang in (0.0, 2.0, 4.0):
        c, s = math.cos(ang), math.sin(ang)
        poly = BRepBuilderAPI_MakePolygon(
            gp_Pnt(0, 0, 0), gp_Pnt(50, 0, 0), gp_Pnt(50, 50 * c, 50 * s), gp_Pnt(0, 50 * c, 50 * s), True
        )
        faces.append(BRepBuilderAPI_MakeFace(poly.Wire(), True).Face())
    sew = BRepBuilderAPI_Sewing(1e-6)
    sew.SetNonManifoldMode(True)
    for f in faces:
        sew.Add(f)
    sew.Perform()
    write_step(sew.SewedShape(), out / "nonmanifold.step")
    # a cap from latitude 60 deg to the pole: its boundary includes the degenerate pole edge
    polar = BRepBuilderAPI_MakeFace(
        Geom_SphericalSurface(gp_Ax3(), 50.0), 0.0, 2 * math.pi, math.pi / 3, math.pi / 2, 1e-7
    ).Face()
    write_step(polar, out / "pole_cap.step")
    t = gp_Trsf()
    t.SetTranslation(gp_Vec(1e6, 1e6, 1e6))
    write_step(_moved(shell, t), out / "huge.step")
    t = gp_Trsf()
    t.SetScale(gp_Pnt(0, 0, 0), 1e-3 / 50.0)  # the cap's radius becomes 1e-3 mm
    write_step(_moved(shell, t), out / "tiny.step")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
