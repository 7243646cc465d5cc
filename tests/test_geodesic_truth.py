"""Independent truths for geodesics on real fixture geometry: the unsplit surface under
trimmed seams (patchwork) and exact polyhedral distances on a fine mesh (shoe last)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from conftest import ROOT, fixture_path
from OCP.BRep import BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.TopLoc import TopLoc_Location
from scipy.spatial import cKDTree

import wrinkle_cq as wq
from wrinkle_cq.geodesics.tracer import geodesic, geodesic_fan, project_to_shell


def _fixture_module():
    spec = importlib.util.spec_from_file_location("make_fixtures", ROOT / "examples" / "make_fixtures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.quick
@pytest.mark.parametrize(
    "start,direction", [((-90, -60), (1, 0.8, 0)), ((-90, 50), (1, -0.6, 0)), ((-95, 0), (1, 0.1, 0))]
)
def test_patchwork_seams_match_unsplit_surface(start, direction):
    surf = _fixture_module().build_patchwork_surface()
    u0, u1, v0, v1 = surf.Bounds()
    whole = wq.Shell(BRepBuilderAPI_MakeFace(surf, u0, u1, v0, v1, 1e-7).Face())
    split = wq.Shell(wq.read_step(fixture_path("patchwork")))
    _, _, P, _ = project_to_shell(whole, np.array([start[0], start[1], 0.0]), max_distance=100)
    a = geodesic(whole, P, direction, 160, tol=1e-12)
    b = geodesic(split, P, direction, 160, tol=1e-12)
    assert np.count_nonzero(np.diff(b.faces)) >= 2
    assert a.stop == b.stop == "length"
    assert np.linalg.norm(a.end - b.end) <= 1e-6
    # and to the free boundary, crossing at least three seams
    a = geodesic(whole, P, direction, 400, tol=1e-12)
    b = geodesic(split, P, direction, 400, tol=1e-12)
    assert a.stop == b.stop == "free-boundary"
    assert abs(a.length - b.length) <= 1e-6 and np.linalg.norm(a.end - b.end) <= 1e-6


def _mesh(shape, shell, deflection, angle, edges):
    """Fine tessellation with merged nodes, and the node indices on ``edges``."""
    BRepTools.Clean_s(shape)
    BRepMesh_IncrementalMesh(shape, deflection, False, angle, True)
    V, F, src, off = [], [], [], 0
    for fi, face in enumerate(shell.faces):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        tr = loc.Transformation()
        nodes = np.array(
            [[p.X(), p.Y(), p.Z()] for p in (tri.Node(i).Transformed(tr) for i in range(1, tri.NbNodes() + 1))]
        )
        V.append(nodes)
        F.append(np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)]) - 1 + off)
        for ei in edges:
            if fi in shell.edge_faces[ei]:
                poly = BRep_Tool.PolygonOnTriangulation_s(shell.edges[ei], tri, loc)
                src.append(np.array([poly.Node(i) for i in range(1, poly.NbNodes() + 1)]) - 1 + off)
        off += len(nodes)
    V, F, src = np.concatenate(V), np.concatenate(F), np.concatenate(src)
    _, first, inv = np.unique(np.round(V, 6), axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    V, F, src = V[first], inv[F], np.unique(inv[src])
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])]
    return V, F, src


def _interpolate(V, F, values, points):
    """Linear interpolation of vertex values at points lying on the mesh."""
    tree = cKDTree(V[F].mean(axis=1))
    out = np.full(len(points), np.nan)
    for k, p in enumerate(points):
        for j in tree.query(p, 12)[1]:
            a, b, c = V[F[j]]
            n = np.cross(b - a, c - a)
            n /= np.linalg.norm(n)
            q = p - np.dot(p - a, n) * n
            lam = np.linalg.lstsq(np.column_stack([b - a, c - a]), q - a, rcond=None)[0]
            w = np.array([1 - lam.sum(), lam[0], lam[1]])
            if w.min() >= -1e-6:
                out[k] = w @ values[F[j]]
                break
    return out


def test_fan_distances_match_exact_polyhedral_geodesics():
    """On the shoe last, the fan's end points lie at geodesic distance e from C: the exact
    polyhedral distance (MMP, pygeodesic) from the mesh's C converges to e at O(h^2)."""
    pgd = pytest.importorskip("pygeodesic.geodesic")
    shape = wq.read_step(fixture_path("shoe_last")).wrapped
    shell = wq.Shell(shape)
    e = 30.0
    fan = geodesic_fan(shell, [0, 1], e, count=24, side="left", tol=1e-10)
    ends = np.array([g.end for g in fan])
    errs, hs = [], []
    for deflection, angle in ((0.08, 0.08), (0.02, 0.04)):
        V, F, src = _mesh(shape, shell, deflection, angle, [0, 1])
        alg = pgd.PyGeodesicAlgorithmExact(V, F.astype(np.int32))
        dist, _ = alg.geodesicDistances(src.astype(np.int32), None)
        d = _interpolate(V, F, dist, ends)
        assert np.all(np.isfinite(d))
        errs.append(np.abs(d - e).max())
        hs.append(np.mean(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1)))
    assert errs[1] <= 0.06  # mm, on a 270 mm last
    assert errs[1] <= 1.5 * errs[0] * (hs[1] / hs[0]) ** 2  # converging at second order in h
