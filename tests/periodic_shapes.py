"""Periodic B-spline geometry for the tests, built with OCCT itself (no mocks): lofts through
closed sections (``BRepOffsetAPI_ThruSections``: ruled, and smooth then read back from STEP,
where OCCT's reader makes the closed surface periodic) and periodic surfaces built directly
(u-, v- and doubly periodic, rational)."""

from __future__ import annotations

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire
from OCP.BRepOffsetAPI import BRepOffsetAPI_ThruSections
from OCP.Geom import Geom_BSplineSurface
from OCP.GeomAPI import GeomAPI_Interpolate
from OCP.gp import gp_Pnt
from OCP.TColgp import TColgp_Array2OfPnt, TColgp_HArray1OfPnt
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_Array2OfReal

import wrinkle_cq as wq

SECTIONS = [(0.0, 40.0, 20.0), (30.0, 50.0, 30.0), (60.0, 35.0, 25.0), (90.0, 45.0, 20.0)]


def ring(z: float, a: float, b: float, n: int = 12):
    """A closed, periodic interpolating B-spline curve around the z axis at height ~z (mm)."""
    arr = TColgp_HArray1OfPnt(1, n)
    for i in range(n):
        t = 2 * np.pi * i / n
        arr.SetValue(i + 1, gp_Pnt(a * np.cos(t) * (1 + 0.1 * np.sin(3 * t)), b * np.sin(t), z + 3 * np.cos(2 * t)))
    it = GeomAPI_Interpolate(arr, True, 1e-9)
    it.Perform()
    return it.Curve()


def loft(ruled: bool, sections=SECTIONS):
    """``BRepOffsetAPI_ThruSections`` through closed ring sections: a shell (open at both ends)."""
    ts = BRepOffsetAPI_ThruSections(False, ruled)
    for z, a, b in sections:
        ts.AddWire(BRepBuilderAPI_MakeWire(BRepBuilderAPI_MakeEdge(ring(z, a, b)).Edge()).Wire())
    ts.Build()
    return ts.Shape()


def loft_via_step(tmp_path, ruled: bool = False):
    """The smooth loft written to STEP and read back: its closed surface comes back u-periodic
    (with a multiplicity-3 knot at the seam, C0 in its parametrisation)."""
    path = tmp_path / f"loft_{'ruled' if ruled else 'smooth'}.step"
    wq.write_step(loft(ruled), path)
    return wq.read_step(path)


def periodic_surface(uper: bool, vper: bool, rational: bool = True):
    """A directly built (rational) bicubic/biquadratic B-spline surface, periodic in u and/or v,
    on non-uniform knots (a twisted tube for u, a wavy band for v, a torus-like shape for both)."""
    nu, nv, p, q = 7, 6, 3, 2
    P = TColgp_Array2OfPnt(1, nu, 1, nv)
    W = TColStd_Array2OfReal(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            a, b = 2 * np.pi * i / nu, 2 * np.pi * j / nv
            if uper and vper:
                r = 40 + 12 * np.cos(b)
                pt = (r * np.cos(a), r * np.sin(a), 12 * np.sin(b) + 2 * np.sin(a + b))
            elif uper:
                pt = ((30 + 5 * j) * np.cos(a + 0.1 * j), (20 + 3 * j) * np.sin(a + 0.1 * j), 10 * j + 2 * np.sin(a))
            else:
                pt = (12.0 * i, (30 + 4 * np.sin(a)) * np.cos(b), (30 + 4 * np.sin(a)) * np.sin(b))
            P.SetValue(i + 1, j + 1, gp_Pnt(*pt))
            W.SetValue(i + 1, j + 1, 1.0 + (0.3 * np.sin(i + 2 * j) if rational else 0.0))

    def knots(n, deg, periodic, scale):
        if periodic:
            vals = [k * scale + 0.1 * k * k for k in range(n + 1)]
            mults = [1] * (n + 1)
        else:
            inner = n - deg - 1
            vals = [k * scale for k in range(inner + 2)]
            mults = [deg + 1] + [1] * inner + [deg + 1]
        kv, mv = TColStd_Array1OfReal(1, len(vals)), TColStd_Array1OfInteger(1, len(vals))
        for k, (x, m) in enumerate(zip(vals, mults)):
            kv.SetValue(k + 1, float(x))
            mv.SetValue(k + 1, m)
        return kv, mv

    uk, um = knots(nu, p, uper, 1.5)
    vk, vm = knots(nv, q, vper, 0.7)
    return Geom_BSplineSurface(P, W, uk, vk, um, vm, p, q, uper, vper)


def periodic_face(uper: bool, vper: bool, rational: bool = True):
    """The whole surface of :func:`periodic_surface` as one face (seam edges where periodic)."""
    return BRepBuilderAPI_MakeFace(periodic_surface(uper, vper, rational), 1e-7).Face()
