"""The distortion report of a flat pattern: areas (exact B-rep, mesh, flat), per boundary edge
lengths, the length and area errors and the flipped triangles.

Distortion (per triangle): the singular values σ1 ≥ σ2 of the 2x2 map from the 3D triangle
(in its own plane) to its flat image (:func:`~wrinkle_cq.pattern.export.triangle_stretch`).
Length error ``max |σ - 1|``, area error ``σ1 σ2 - 1``; the means are weighted by the 3D
triangle areas. Units: mm and mm².
"""

from __future__ import annotations

import numpy as np

from .export import triangle_stretch


def distortion_report(shell, faces, bchains, P, U, T, sv, U_lscm, deflection) -> dict:
    """The report of the flat map ``U`` (n, 2) mm of the mesh ``P`` (n, 3), ``T`` of ``faces``:
    ``sv`` its triangles' singular values, ``U_lscm`` the LSCM start, ``bchains`` {boundary edge
    index: node chain} (their ``flat`` lengths left None for the caller)."""

    def tri_area(X):
        if X.shape[1] == 2:
            a, b = X[T[:, 1]] - X[T[:, 0]], X[T[:, 2]] - X[T[:, 0]]
            return 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        return 0.5 * np.linalg.norm(np.cross(X[T[:, 1]] - X[T[:, 0]], X[T[:, 2]] - X[T[:, 0]]), axis=1)

    a3 = tri_area(P)
    a_flat = float(tri_area(U).sum())
    exact = float(sum(shell.face_area(f) for f in faces))
    lerr = np.max(np.abs(sv - 1.0), axis=1)
    aerr = sv[:, 0] * sv[:, 1] - 1.0
    sv_l = triangle_stretch(P, U_lscm, T)
    edges = [
        {
            "edge": ei,
            "exact": shell.edge_info(ei).length,
            "mesh": float(np.sum(np.linalg.norm(np.diff(P[ch], axis=0), axis=1))),
            "flat": None,
        }
        for ei, ch in bchains.items()
    ]
    a = U[T[:, 1]] - U[T[:, 0]]
    b = U[T[:, 2]] - U[T[:, 0]]
    flipped = int(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] <= 0))
    return {
        "faces": list(faces),
        "triangles": int(len(T)),
        "vertices": int(len(P)),
        "deflection": float(deflection),
        "area": {
            "exact": exact,
            "mesh": float(a3.sum()),
            "flat": a_flat,
            "flat_vs_exact": a_flat / exact - 1.0,
            "flat_vs_mesh": a_flat / float(a3.sum()) - 1.0,
        },
        "length_error": {"max": float(lerr.max()), "mean": float(np.sum(lerr * a3) / a3.sum())},
        "area_error": {"max": float(np.max(np.abs(aerr))), "mean": float(np.sum(aerr * a3) / a3.sum())},
        "stretch": {"sigma_max": float(sv[:, 0].max()), "sigma_min": float(sv[:, 1].min())},
        "lscm_start": {"length_error_max": float(np.max(np.abs(sv_l - 1.0)))},
        "flipped_triangles": flipped,
        "boundary_edges": edges,
    }
