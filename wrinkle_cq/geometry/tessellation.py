"""A face's triangulation (as ``BRepMesh_IncrementalMesh`` left it) as numpy arrays (mm).

One home for reading OCCT's ``Poly_Triangulation`` of a face: the nodes with the face's location
applied and the triangles as 0-based node indices, in the triangulation's own order (a caller
that needs them oriented by the face flips those of a ``TopAbs_REVERSED`` face).
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.TopLoc import TopLoc_Location


def face_triangulation(face):
    """``(nodes (n, 3) mm, triangles (m, 3) int64, triangulation, location)`` of a meshed face, or
    None when the face has no triangulation."""
    loc = TopLoc_Location()
    tri = BRep_Tool.Triangulation_s(face, loc)
    if tri is None:
        return None
    trsf = loc.Transformation()
    nodes = np.array(
        [(lambda p: (p.X(), p.Y(), p.Z()))(tri.Node(i).Transformed(trsf)) for i in range(1, tri.NbNodes() + 1)]
    )
    tris = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)], dtype=np.int64) - 1
    return nodes, tris, tri, loc
