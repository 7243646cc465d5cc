"""Shaded off-screen previews (VTK, which cadquery installs) of wrinkled shapes, as PNG.

The shape is tessellated finely (wrinkles are small), shaded with smooth normals, the wrinkle
boundary curve is drawn in red, and two views are rendered side by side.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.TopAbs import TopAbs_REVERSED
from OCP.TopLoc import TopLoc_Location

from .io import as_topods, faces_of, write_atomic


def _triangles(shape, deflection: float):
    BRepMesh_IncrementalMesh(shape, deflection, False, 0.1, True)
    pts, tris, off = [], [], 0
    for f in faces_of(shape):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(f, loc)
        if tri is None:
            continue
        tr = loc.Transformation()
        nodes = np.array([[p.X(), p.Y(), p.Z()] for p in (tri.Node(i).Transformed(tr) for i in range(1, tri.NbNodes() + 1))])
        idx = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)]) - 1
        if f.Orientation() == TopAbs_REVERSED:
            idx = idx[:, ::-1]
        pts.append(nodes)
        tris.append(idx + off)
        off += len(nodes)
    return np.concatenate(pts), np.concatenate(tris)


def render(shape, path, curves=(), title: str = "", size=(1200, 560), views=((30, -60), (60, 200))) -> Path:
    """Write a PNG of ``shape`` (and red ``curves``, each an (n, 3) polyline) from each
    (elevation, azimuth) in ``views``, degrees. Written atomically."""
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")  # headless
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray

    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    topo = as_topods(shape)
    box = Bnd_Box()
    BRepBndLib.Add_s(topo, box)
    x0, y0, z0, x1, y1, z1 = box.Get()
    lo, hi = np.array([x0, y0, z0]), np.array([x1, y1, z1])
    size_mm = float(np.linalg.norm(hi - lo))
    P, T = _triangles(topo, max(0.02, 0.0002 * size_mm))  # fine enough for wrinkles, light for big shapes
    pd = vtk.vtkPolyData()
    vp = vtk.vtkPoints()
    vp.SetData(numpy_to_vtk(np.ascontiguousarray(P), deep=True))
    pd.SetPoints(vp)
    cells = vtk.vtkCellArray()
    cells.SetData(numpy_to_vtkIdTypeArray(np.arange(0, 3 * len(T) + 1, 3, dtype=np.int64), deep=True),
                  numpy_to_vtkIdTypeArray(np.ascontiguousarray(T, dtype=np.int64).ravel(), deep=True))
    pd.SetPolys(cells)
    nf = vtk.vtkPolyDataNormals()
    nf.SetInputData(pd)
    nf.SetFeatureAngle(60)
    nf.SplittingOff()
    nf.Update()
    rw = vtk.vtkRenderWindow()
    rw.SetOffScreenRendering(1)
    rw.SetSize(*size)
    rw.SetMultiSamples(8)
    ctr = 0.5 * (lo + hi)
    for k, (elev, azim) in enumerate(views):
        ren = vtk.vtkRenderer()
        ren.SetViewport(k / len(views), 0, (k + 1) / len(views), 0.93 if title else 1.0)
        ren.SetBackground(1, 1, 1)
        m = vtk.vtkPolyDataMapper()
        m.SetInputConnection(nf.GetOutputPort())
        a = vtk.vtkActor()
        a.SetMapper(m)
        a.GetProperty().SetColor(0.82, 0.70, 0.55)
        a.GetProperty().SetSpecular(0.3)
        a.GetProperty().SetSpecularPower(30)
        back = vtk.vtkProperty()
        back.SetColor(0.6, 0.5, 0.4)
        a.SetBackfaceProperty(back)
        ren.AddActor(a)
        for c in curves:
            c = np.asarray(c, dtype=float)
            lp = vtk.vtkPoints()
            lp.SetData(numpy_to_vtk(np.ascontiguousarray(c), deep=True))
            line = vtk.vtkPolyLine()
            line.GetPointIds().SetNumberOfIds(len(c))
            for i in range(len(c)):
                line.GetPointIds().SetId(i, i)
            la = vtk.vtkCellArray()
            la.InsertNextCell(line)
            lpd = vtk.vtkPolyData()
            lpd.SetPoints(lp)
            lpd.SetLines(la)
            lm = vtk.vtkPolyDataMapper()
            lm.SetInputData(lpd)
            lac = vtk.vtkActor()
            lac.SetMapper(lm)
            lac.GetProperty().SetColor(0.85, 0.05, 0.05)
            lac.GetProperty().SetLineWidth(3)
            lac.GetProperty().LightingOff()
            ren.AddActor(lac)
        cam = ren.GetActiveCamera()
        el, az = np.radians(elev), np.radians(azim)
        d = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        cam.SetFocalPoint(*ctr)
        cam.SetPosition(*(ctr + 3 * size_mm * d))
        cam.SetViewUp(0, 0, 1)
        ren.ResetCamera()
        cam.Zoom(1.25)
        rw.AddRenderer(ren)
    if title:
        ren = vtk.vtkRenderer()
        ren.SetViewport(0, 0.93, 1, 1)
        ren.SetBackground(1, 1, 1)
        ta = vtk.vtkTextActor()
        ta.SetInput(title)
        ta.GetTextProperty().SetFontSize(18)
        ta.GetTextProperty().SetColor(0, 0, 0)
        ta.SetPosition(10, 8)
        ren.AddActor(ta)
        rw.AddRenderer(ren)
    rw.Render()
    w2i = vtk.vtkWindowToImageFilter()
    w2i.SetInput(rw)
    w2i.Update()

    # encoded in memory, written by Python: libpng writing a file itself prints its own
    # complaints on stderr and leaves a truncated file when the disk fills
    pw = vtk.vtkPNGWriter()
    pw.WriteToMemoryOn()
    pw.SetInputConnection(w2i.GetOutputPort())
    pw.Write()
    from vtkmodules.util.numpy_support import vtk_to_numpy

    png = vtk_to_numpy(pw.GetResult()).tobytes()

    def _write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(png)

    from .paths import check_png

    out = write_atomic(Path(path), _write, check=check_png)  # (VTK reports a full disk by no error at all)
    rw.Finalize()
    return out


def plot_energy(report: dict, path, title: str = "") -> None:
    """The energy operator's strips and pavings as a PNG (matplotlib, off-screen): K* per
    strip (Gauss-Bonnet and quadrature), the threshold, each paving's span, sign and amplitude."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .io import write_atomic

    st = report["strips"]
    k = np.arange(len(st))
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    ax.bar(k, [x["K"] for x in st], color="#7fa7d9", label="K* per strip (used)")
    ax.plot(k, [abs(x["K_quadrature"]) for x in st], "k.", ms=4, label="|∬K dA| by quadrature")
    thr = report["parameters"]["threshold"]
    for p in report["pavings"]:
        ax.axvspan(p["first"] - 0.5, p["last"] + 0.5, color="#d95f02" if p["sign"] > 0 else "#1b9e77", alpha=0.12)
        bx.bar(0.5 * (p["first"] + p["last"]), p["sign"] * p["amplitude"], width=p["last"] - p["first"] + 0.9,
               color="#d95f02" if p["sign"] > 0 else "#1b9e77")
    ax.set_ylabel("K* (dimensionless)")
    ax.set_title(title or f"{len(report['pavings'])} pavings, {report['wrinkles']:g} wrinkles "
                          f"(threshold {thr:g}, beta {report['parameters']['beta']:g})", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    bx.axhline(0, color="k", lw=0.5)
    bx.set_ylabel("signed amplitude (mm)")
    bx.set_xlabel("strip index along C")
    fig.tight_layout()
    from .paths import check_png

    try:
        write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"), check=check_png)
    finally:
        plt.close(fig)
