"""Shaded previews of wrinkled shapes, as PNG, drawn in numpy (no OpenGL, no display).

The shape is tessellated finely (wrinkles are small), scan-converted with a z-buffer and
shaded per pixel with interpolated normals; the wrinkle boundary curve is drawn in red, and
two views are put side by side (Pillow writes the title and encodes the PNG).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.TopAbs import TopAbs_REVERSED

from ..geometry.tessellation import face_triangulation
from ..geometry.topology import as_topods, faces_of
from ..io.paths import write_atomic


def _triangles(shape, deflection: float):
    BRepMesh_IncrementalMesh(shape, deflection, False, 0.1, True)
    pts, tris, off = [], [], 0
    for f in faces_of(shape):
        mesh = face_triangulation(f)
        if mesh is None:
            continue
        nodes, idx = mesh[:2]
        if f.Orientation() == TopAbs_REVERSED:
            idx = idx[:, ::-1]
        pts.append(nodes)
        tris.append(idx + off)
        off += len(nodes)
    return np.concatenate(pts), np.concatenate(tris)


def _camera(elev: float, azim: float) -> np.ndarray:
    """Rows: screen right, screen up and the direction towards the viewer (unit vectors), for
    a camera at (elevation, azimuth) degrees with +Z up."""
    el, az = np.radians(elev), np.radians(azim)
    d = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    right = np.cross([0.0, 0.0, 1.0], d)
    if np.linalg.norm(right) < 1e-9:  # looking straight down or up
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    return np.array([right, np.cross(d, right), d])


def vertex_normals(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Unit vertex normals (n, 3): the area-weighted sum of the triangles' normals at each vertex
    (the triangles' orientation: counter-clockwise seen from the outside)."""
    fn = np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]])  # |fn| = 2 x area
    vn = np.zeros_like(P)
    for k in range(3):
        np.add.at(vn, T[:, k], fn)
    return vn / np.maximum(np.linalg.norm(vn, axis=1), 1e-300)[:, None]


def rasterize(xy: np.ndarray, depth: np.ndarray, T: np.ndarray, width: int, height: int, chunk: int = 262_144):
    """Z-buffered scan conversion of triangles, vectorised over (triangle, pixel) pairs.

    Parameters
    ----------
    xy : (n, 2) vertex positions in pixels (x right, y down); depth : (n,) larger = nearer
    T : (m, 3) vertex indices; width, height : image size in pixels

    Returns
    -------
    (tri, bary, z) per pixel: ``tri`` (height, width) the visible triangle (-1: background),
    ``bary`` (height, width, 3) its barycentric coordinates at the pixel centre, ``z`` its depth.

    A pixel belongs to a triangle when its centre is inside it (edge functions >= 0 for
    either orientation); the nearest triangle wins.
    """
    a, b, c = xy[T[:, 0]], xy[T[:, 1]], xy[T[:, 2]]
    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    lo = np.floor(np.minimum(np.minimum(a, b), c) - 0.5).astype(np.int64)
    hi = np.ceil(np.maximum(np.maximum(a, b), c) - 0.5).astype(np.int64)
    lo = np.clip(lo, 0, [width - 1, height - 1])
    hi = np.clip(hi, 0, [width - 1, height - 1])
    w, h = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    ok = (np.abs(area) > 1e-12) & (w > 0) & (h > 0)
    zbuf = np.full(width * height, -np.inf)
    tri = np.full(width * height, -1, dtype=np.int32)
    bary = np.zeros((width * height, 3), dtype=np.float32)
    ids = np.flatnonzero(ok)
    counts = (w * h)[ids]
    bounds = np.searchsorted(np.cumsum(counts), np.arange(chunk, counts.sum() + chunk, chunk))
    start = 0
    for stop in np.unique(np.append(bounds, len(ids))):
        sel = ids[start:stop]
        start = stop
        if len(sel) == 0:
            continue
        cnt = (w * h)[sel]
        t = np.repeat(sel, cnt)
        k = np.arange(len(t)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        px = lo[t, 0] + k % w[t]
        py = lo[t, 1] + k // w[t]
        qx, qy = px + 0.5, py + 0.5
        A, B, C = a[t], b[t], c[t]
        l0 = ((B[:, 0] - qx) * (C[:, 1] - qy) - (B[:, 1] - qy) * (C[:, 0] - qx)) / area[t]
        l1 = ((C[:, 0] - qx) * (A[:, 1] - qy) - (C[:, 1] - qy) * (A[:, 0] - qx)) / area[t]
        l2 = 1.0 - l0 - l1
        inside = (l0 >= -1e-9) & (l1 >= -1e-9) & (l2 >= -1e-9)
        t, px, py, l0, l1, l2 = t[inside], px[inside], py[inside], l0[inside], l1[inside], l2[inside]
        z = l0 * depth[T[t, 0]] + l1 * depth[T[t, 1]] + l2 * depth[T[t, 2]]
        pix = py * width + px
        np.maximum.at(zbuf, pix, z)  # the nearest depth per pixel, then who has it
        won = z >= zbuf[pix]
        pix = pix[won]
        tri[pix] = t[won]
        bary[pix] = np.column_stack([l0[won], l1[won], l2[won]])
    return tri.reshape(height, width), bary.reshape(height, width, 3), zbuf.reshape(height, width)


def _raster_kernel():
    """The compiled scan conversion (numba, cached on disk): :func:`rasterize`'s rule, one
    triangle at a time over its pixel box; ~20x faster than the vectorised reference."""
    global _RASTER
    if _RASTER is None:
        from numba import njit

        @njit(cache=True, error_model="numpy")
        def raster(xy, depth, T, width, height, zbuf, tri, bary):
            for t in range(T.shape[0]):
                i0, i1, i2 = T[t, 0], T[t, 1], T[t, 2]
                ax, ay, bx, by, cx, cy = xy[i0, 0], xy[i0, 1], xy[i1, 0], xy[i1, 1], xy[i2, 0], xy[i2, 1]
                area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
                if abs(area) <= 1e-12:
                    continue
                x0 = max(0, min(width - 1, int(np.floor(min(ax, bx, cx) - 0.5))))
                x1 = max(0, min(width - 1, int(np.ceil(max(ax, bx, cx) - 0.5))))
                y0 = max(0, min(height - 1, int(np.floor(min(ay, by, cy) - 0.5))))
                y1 = max(0, min(height - 1, int(np.ceil(max(ay, by, cy) - 0.5))))
                for py in range(y0, y1 + 1):
                    qy = py + 0.5
                    for px in range(x0, x1 + 1):
                        qx = px + 0.5
                        l0 = ((bx - qx) * (cy - qy) - (by - qy) * (cx - qx)) / area
                        l1 = ((cx - qx) * (ay - qy) - (cy - qy) * (ax - qx)) / area
                        l2 = 1.0 - l0 - l1
                        if l0 < -1e-9 or l1 < -1e-9 or l2 < -1e-9:
                            continue
                        z = l0 * depth[i0] + l1 * depth[i1] + l2 * depth[i2]
                        k = py * width + px
                        if z > zbuf[k]:
                            zbuf[k] = z
                            tri[k] = t
                            bary[k, 0] = l0
                            bary[k, 1] = l1
                            bary[k, 2] = l2

        _RASTER = raster
    return _RASTER


_RASTER = None


def rasterize_compiled(xy: np.ndarray, depth: np.ndarray, T: np.ndarray, width: int, height: int):
    """:func:`rasterize` by the compiled kernel (same rule and outputs; at a pixel where two
    triangles have the same depth the first one drawn wins here, either one there)."""
    zbuf = np.full(width * height, -np.inf)
    tri = np.full(width * height, -1, dtype=np.int32)
    bary = np.zeros((width * height, 3), dtype=np.float32)
    _raster_kernel()(
        np.ascontiguousarray(xy, dtype=float),
        np.ascontiguousarray(depth, dtype=float),
        np.ascontiguousarray(T, dtype=np.int64),
        int(width),
        int(height),
        zbuf,
        tri,
        bary,
    )
    return tri.reshape(height, width), bary.reshape(height, width, 3), zbuf.reshape(height, width)


_FRONT = np.array([0.82, 0.70, 0.55])  # leather
_BACK = np.array([0.60, 0.50, 0.40])
_RED = np.array([0.85, 0.05, 0.05])


def _shade(P, T, N, cam, width, height, scale, offset, curves, line_px):
    """One view as an (height, width, 3) float image: Lambert + Blinn-Phong shading by a
    headlight (per pixel, from interpolated vertex normals), back faces darker, curves on top
    where not hidden by the surface."""
    xy = (P @ cam[:2].T) * scale + offset
    xy[:, 1] = height - xy[:, 1]  # y down
    depth = P @ cam[2]
    tri, bary, zbuf = rasterize_compiled(xy, depth, T, width, height)
    img = np.ones((height, width, 3), dtype=np.float32)
    hit = tri >= 0
    t, bw = tri[hit], bary[hit].astype(float)
    del bary
    n = np.einsum("pk,pkj->pj", bw, N[T[t]])
    del bw
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    view = cam[2]
    facing = n @ view
    back = facing < 0
    n[back] *= -1.0
    light = view + 0.35 * cam[1] + 0.25 * cam[0]
    light /= np.linalg.norm(light)
    half = light + view
    half /= np.linalg.norm(half)
    diff = np.clip(n @ light, 0.0, 1.0)
    spec = np.clip(n @ half, 0.0, 1.0) ** 30
    base = np.where(back[:, None], _BACK, _FRONT)
    img[hit] = np.clip(base * (0.25 + 0.75 * diff[:, None]) + 0.3 * spec[:, None], 0.0, 1.0)
    size = float(np.ptp(P, axis=0).max()) if len(P) else 1.0
    r = int(np.ceil(line_px / 2))
    disk = np.array([(i, j) for i in range(-r, r + 1) for j in range(-r, r + 1) if i * i + j * j <= r * r])
    for c in curves:
        c = np.asarray(c, dtype=float)
        cxy = (c @ cam[:2].T) * scale + offset
        cxy[:, 1] = height - cxy[:, 1]
        cz = c @ cam[2]
        seg = np.linalg.norm(np.diff(cxy, axis=0), axis=1)
        k = np.maximum(np.ceil(seg / 0.5).astype(int), 1)
        f = np.concatenate([np.arange(m) / m for m in k])
        i0 = np.repeat(np.arange(len(seg)), k)
        q = cxy[i0] + f[:, None] * (cxy[i0 + 1] - cxy[i0])
        qz = cz[i0] + f * (cz[i0 + 1] - cz[i0])
        px, py = np.floor(q[:, 0]).astype(int), np.floor(q[:, 1]).astype(int)
        inb = (px >= 0) & (px < width) & (py >= 0) & (py < height)
        px, py, qz = px[inb], py[inb], qz[inb]
        seen = qz >= zbuf[py, px] - 0.01 * size  # on the surface or in front of it
        px, py = px[seen], py[seen]
        X = (px[:, None] + disk[None, :, 0]).ravel()
        Y = (py[:, None] + disk[None, :, 1]).ravel()
        keep = (X >= 0) & (X < width) & (Y >= 0) & (Y < height)
        img[Y[keep], X[keep]] = _RED
    return img


def render(shape, path, curves=(), title: str = "", size=(1200, 560), views=((30, -60), (60, 200))) -> Path:
    """Write a PNG of ``shape`` (and red ``curves``, each an (n, 3) polyline, mm) from each
    (elevation, azimuth) in ``views``, degrees, side by side, with ``title`` above. Written
    atomically.

    The shape is tessellated (``BRepMesh``, deflection 2e-4 of its size, at least 0.02 mm),
    projected orthographically and scan-converted with a z-buffer in numpy (:func:`rasterize`)
    at twice the resolution, then reduced (anti-aliasing); Pillow draws the title and encodes
    the PNG. No OpenGL: an off-screen OpenGL context alone costs ~100 MB of memory."""
    from io import BytesIO

    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    from PIL import Image, ImageDraw, ImageFont

    topo = as_topods(shape)
    box = Bnd_Box()
    BRepBndLib.Add_s(topo, box)
    x0, y0, z0, x1, y1, z1 = box.Get()
    lo, hi = np.array([x0, y0, z0]), np.array([x1, y1, z1])
    size_mm = float(np.linalg.norm(hi - lo))
    P, T = _triangles(topo, max(0.02, 0.0002 * size_mm))  # fine enough for wrinkles, light for big shapes
    N = vertex_normals(P, T)
    ss = 2  # supersampling
    W, H = int(size[0]), int(size[1])
    top = int(round(0.07 * H)) if title else 0
    vw, vh = W // len(views), H - top
    canvas = Image.new("RGB", (W, H), (255, 255, 255))
    ctr = 0.5 * (lo + hi)
    for k, (elev, azim) in enumerate(views):
        cam = _camera(elev, azim)
        q = (P - ctr) @ cam[:2].T
        ext = np.maximum(np.abs(q).max(axis=0), 1e-9) if len(q) else np.ones(2)
        scale = 0.45 * min(ss * vw / ext[0], ss * vh / ext[1])
        offset = np.array([0.5 * ss * vw, 0.5 * ss * vh]) - (ctr @ cam[:2].T) * scale
        img = _shade(P, T, N, cam, ss * vw, ss * vh, scale, offset, curves, 3 * ss)
        tile = Image.fromarray((img * 255 + 0.5).astype(np.uint8), "RGB").reduce(ss)
        canvas.paste(tile, (k * vw, top))
    if title:
        ImageDraw.Draw(canvas).text(
            (10, max(2, top // 2 - 10)), title, fill=(0, 0, 0), font=ImageFont.load_default(size=18)
        )
    buf = BytesIO()
    canvas.save(buf, format="PNG")
    png = buf.getvalue()

    def _write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(png)

    from ..io.paths import check_png

    return write_atomic(Path(path), _write, check=check_png)


def plot_energy(report: dict, path, title: str = "") -> None:
    """The energy operator's strips and pavings as a PNG (matplotlib, off-screen): K* per
    strip (Gauss-Bonnet and quadrature), the threshold, each paving's span, sign and amplitude
    (the paper's rule beside it), and each paving's extra material: the target ``beta K* A``
    against the increase measured on the output (mm²), unreachable pavings marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..io.paths import write_atomic

    st = report["strips"]
    k = np.arange(len(st))
    fig, (ax, bx, mx) = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, gridspec_kw={"height_ratios": [3, 2, 2]})
    ax.bar(k, [x["K"] for x in st], color="#7fa7d9", label="K* per strip (used)")
    ax.plot(k, [abs(x["K_quadrature"]) for x in st], "k.", ms=4, label="|∬K dA| by quadrature")
    thr = report["parameters"]["threshold"]
    for p in report["pavings"]:
        ax.axvspan(p["first"] - 0.5, p["last"] + 0.5, color="#d95f02" if p["sign"] > 0 else "#1b9e77", alpha=0.12)
        mid, wid = 0.5 * (p["first"] + p["last"]), p["last"] - p["first"] + 0.9
        bx.bar(mid, p["sign"] * p["amplitude"], width=wid, color="#d95f02" if p["sign"] > 0 else "#1b9e77")
        if "amplitude_paper" in p:
            bx.plot([mid - 0.45 * wid, mid + 0.45 * wid], [p["sign"] * p["amplitude_paper"]] * 2, "k-", lw=1)
        mx.bar(mid - 0.225 * wid, p["area_increase_predicted"], width=0.45 * wid, color="#7570b3")
        mx.bar(
            mid + 0.225 * wid,
            p.get("area_increase_measured", np.nan),
            width=0.45 * wid,
            color="#e7298a" if p.get("reachable", True) else "#999999",
        )
    ax.set_ylabel("K* (dimensionless)")
    ax.set_title(
        title
        or f"{len(report['pavings'])} pavings, {report['wrinkles']:g} wrinkles "
        f"(threshold {thr:g}, beta {report['parameters']['beta']:g})",
        fontsize=10,
    )
    ax.legend(fontsize=8, loc="upper right")
    bx.axhline(0, color="k", lw=0.5)
    bx.set_ylabel("signed amplitude (mm)")
    bx.plot([], [], "k-", lw=1, label="the paper's amplitude")
    bx.legend(fontsize=8, loc="best")
    tgt, got = report.get("area_increase_predicted", np.nan), report.get("area_increase_measured", np.nan)
    from matplotlib.patches import Patch

    keys = [
        Patch(color="#7570b3", label=f"target beta K* A (total {tgt:.1f} mm²)"),
        Patch(color="#e7298a", label=f"measured on the output by OCCT (total {got:.1f} mm²)"),
    ]
    if report.get("unreachable"):
        keys.append(Patch(color="#999999", label="measured, target out of reach"))
    top = max(
        [p["area_increase_predicted"] for p in report["pavings"]]
        + [p.get("area_increase_measured", 0.0) for p in report["pavings"]]
        + [1e-9]
    )
    mx.set_ylim(min([0.0] + [p.get("area_increase_measured", 0.0) for p in report["pavings"]]) * 1.1, 1.45 * top)
    mx.legend(handles=keys, fontsize=8, loc="upper right", ncol=len(keys))
    mx.set_ylabel("extra material (mm²)")
    mx.set_xlabel("strip index along C")
    fig.tight_layout()
    from ..io.paths import check_png

    try:
        write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"), check=check_png)
    finally:
        plt.close(fig)
