"""The preview renderer (numpy/numba z-buffer, no OpenGL) against exact pictures: a sphere's
silhouette is a disk of known radius, the nearer of two spheres hides the farther, the shading
follows the normal, and the compiled scan conversion equals the vectorised reference."""

from __future__ import annotations

import io

import numpy as np
import pytest
from OCP.BRepPrimAPI import BRepPrimAPI_MakeSphere
from OCP.gp import gp_Pnt
from PIL import Image

from wrinkle_cq.apps import preview as pv


def _sphere(c=(0.0, 0.0, 0.0), r=10.0):
    return BRepPrimAPI_MakeSphere(gp_Pnt(*c), r).Shape()


def _project(P, cam, width, height, scale):
    xy = (P @ cam[:2].T) * scale + [0.5 * width, 0.5 * height]
    xy[:, 1] = height - xy[:, 1]
    return xy, P @ cam[2]


@pytest.mark.parametrize("elev, azim", [(30, -60), (90, 0), (-20, 135)])
def test_sphere_silhouette_is_the_exact_disk(elev, azim):
    R, scale, W, H = 10.0, 20.0, 480, 440
    P, T = pv._triangles(_sphere(r=R), 0.005)
    cam = pv._camera(elev, azim)
    assert np.allclose(cam @ cam.T, np.eye(3), atol=1e-12)  # right, up, towards the viewer
    xy, z = _project(P, cam, W, H, scale)
    tri, bary, zbuf = pv.rasterize_compiled(xy, z, T, W, H)
    covered = int((tri >= 0).sum())
    exact = np.pi * (R * scale) ** 2  # 31,416 pixels
    assert abs(covered - exact) <= 0.005 * exact
    # the visible depth is the front hemisphere's: z = sqrt(R^2 - x^2 - y^2) (mesh within 0.005 mm)
    yy, xx = np.nonzero(tri >= 0)
    x = (xx + 0.5 - 0.5 * W) / scale
    y = (0.5 * H - (yy + 0.5)) / scale
    inner = x * x + y * y < (0.9 * R) ** 2
    assert np.abs(zbuf[yy, xx][inner] - np.sqrt(R * R - x[inner] ** 2 - y[inner] ** 2)).max() <= 0.02


@pytest.mark.quick
def test_the_nearer_sphere_hides_the_farther_and_the_reference_agrees():
    W, H, scale = 400, 300, 8.0
    P1, T1 = pv._triangles(_sphere((0, 0, 0), 10.0), 0.01)
    P2, T2 = pv._triangles(_sphere((6, 0, 15), 6.0), 0.01)  # nearer the viewer looking down
    P = np.vstack([P1, P2])
    T = np.vstack([T1, T2 + len(P1)])
    cam = pv._camera(90, 0)
    xy, z = _project(P, cam, W, H, scale)
    fast = pv.rasterize_compiled(xy, z, T, W, H)
    ref = pv.rasterize(xy, z, T, W, H, chunk=100_000)
    assert np.array_equal(fast[0], ref[0])
    assert np.allclose(fast[1], ref[1], atol=1e-6) and np.array_equal(fast[2], ref[2])
    yy, xx = np.nonzero(fast[0] >= 0)
    x = (xx + 0.5 - 0.5 * W) / scale
    y = (0.5 * H - (yy + 0.5)) / scale
    front = (x - 6) ** 2 + y**2 < 5.5**2  # inside the small sphere's disk: it is the one seen
    assert np.all(fast[0][yy, xx][front] >= len(T1))


@pytest.mark.quick
def test_render_writes_a_shaded_png_with_the_red_curve(tmp_path):
    R = 10.0
    t = np.linspace(0, 2 * np.pi, 200)
    equator = np.column_stack([R * np.cos(t), R * np.sin(t), np.zeros_like(t)])
    out = pv.render(
        _sphere(r=R),
        tmp_path / "s.png",
        curves=[equator],
        title="a sphere",
        size=(600, 300),
        views=((30, -60), (90, 0)),
    )
    img = np.asarray(Image.open(io.BytesIO(out.read_bytes())).convert("RGB")).astype(int)
    assert img.shape == (300, 600, 3)
    red = (img[:, :, 0] > 180) & (img[:, :, 1] < 60) & (img[:, :, 2] < 60)
    assert red[:, :300].sum() > 100  # the equator, seen from 30 deg up
    left = img[40:, :300]
    shaded = (np.abs(left - 255).sum(axis=2) > 30) & ~red[40:, :300]
    assert shaded.sum() > 0.1 * shaded.size
    # lit from the viewer's side: the sphere's centre is brighter than its rim
    lum = img[:, :, :].sum(axis=2)
    ys, xs = np.nonzero(shaded)
    cy, cx = int(np.median(ys)) + 40, int(np.median(xs))
    rim = lum[40:, :300][shaded].min()
    assert lum[cy, cx] > rim
