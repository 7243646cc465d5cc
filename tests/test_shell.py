"""Shell topology: adjacency, free edges, chains, pcurves."""

from __future__ import annotations

import cadquery as cq
import numpy as np
import pytest
from OCP.BRep import BRep_Tool

import wrinkle_cq as wq


@pytest.mark.quick
def test_box_adjacency_and_chains():
    box = cq.Workplane().box(10, 20, 30).val()
    shell = wq.Shell(box)
    assert shell.n_faces == 6 and shell.n_edges == 12
    assert all(len(f) == 2 for f in shell.edge_faces)  # closed solid: every edge shared
    assert shell.free_edges == []
    top = wq.Shell(cq.Workplane().box(10, 20, 30).faces(">Z").val())
    assert top.free_edges == [0, 1, 2, 3]
    (chain,) = top.chains()
    assert chain.closed and sorted(chain.edges) == [0, 1, 2, 3]
    # consecutive edges share a vertex, in the stated directions
    ends = [top.vertices(e) if fwd else top.vertices(e)[::-1] for e, fwd in zip(chain.edges, chain.forward)]
    for (a0, a1), (b0, b1) in zip(ends, ends[1:] + ends[:1]):  # noqa: B007
        assert a1 == b0


def test_open_chain_and_errors():
    top = wq.Shell(cq.Workplane().box(10, 20, 30).faces(">Z").val())
    c = top.chain([2, 1])  # any order
    assert not c.closed and sorted(c.edges) == [1, 2]
    opposite = [e for e in range(4) if not set(top.vertices(e)) & set(top.vertices(0))][0]
    with pytest.raises(wq.ShapeError, match="not connected .gap 10 mm|not connected .gap 20 mm"):
        top.chain([0, opposite])
    with pytest.raises(wq.IndexOutOfRangeError, match="out of range"):
        top.chain([9])
    with pytest.raises(wq.ShapeError, match="given twice"):
        top.chain([1, 1])


@pytest.mark.quick
def test_seams_degenerated_and_pcurves():
    sphere = wq.Shell(cq.Workplane().sphere(5).val())
    kinds = [(sphere.is_seam(e), sphere.is_degenerated(e)) for e in range(sphere.n_edges)]
    assert kinds.count((True, False)) == 1 and kinds.count((False, True)) == 2
    assert sphere.free_edges == []
    cyl = wq.Shell(cq.Workplane().cylinder(10, 3).faces("not %PLANE").val())
    seam = [e for e in range(cyl.n_edges) if cyl.is_seam(e)][0]
    assert cyl.neighbours(0, seam) == [0]
    from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED

    a, f0, l0 = cyl.pcurve(seam, 0, TopAbs_FORWARD)
    b, f1, l1 = cyl.pcurve(seam, 0, TopAbs_REVERSED)
    ua, ub = a.Value(0.5 * (f0 + l0)).X(), b.Value(0.5 * (f1 + l1)).X()
    assert abs(abs(ua - ub) - 2 * np.pi) < 1e-9  # the two sides of the seam
    # pcurve and 3D curve agree (same parameter)
    for e in cyl.free_edges:
        c2, f, l = cyl.pcurve(e, 0)
        c3 = BRep_Tool.Curve_s(cyl.edges[e], 0.0, 0.0)
        t = 0.3 * f + 0.7 * l
        p2 = c2.Value(t)
        p = cyl.surface(0).point([p2.X()], [p2.Y()])[0]
        q = c3.Value(t)
        assert np.allclose(p, [q.X(), q.Y(), q.Z()], atol=1e-9)


def test_index_lookup_and_foreign_shapes():
    box = cq.Workplane().box(1, 1, 1).val()
    shell = wq.Shell(box)
    for i, e in enumerate(shell.edges):
        assert shell.edge_index(e) == i
    with pytest.raises(wq.ShapeError, match="does not belong"):
        shell.edge_index(cq.Workplane().box(2, 2, 2).edges().vals()[0].wrapped)
    with pytest.raises(wq.IndexOutOfRangeError):
        shell.check_face(6)
