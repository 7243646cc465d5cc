"""The nearest points of a shell to 3D points: projection onto its faces, inside their trims.

:func:`nearest_on_shell` projects onto each face near a point (:meth:`FaceSurface.project
<wrinkle_cq.geometry.surface.FaceSurface.project>`) and keeps the nearest foot inside a trim;
:func:`face_boxes` are the faces' boxes it (and the tracer's start check) skips far faces by.
Units mm.
"""

from __future__ import annotations

import numpy as np


def face_boxes(shell) -> np.ndarray:
    """(n_faces, 6) axis-aligned boxes (xmin, ymin, zmin, xmax, ymax, zmax) mm of the faces,
    cached on the shell (``BRepBndLib``: they may be loose, never too small)."""
    boxes = shell.__dict__.get("_face_boxes")
    if boxes is None:
        from OCP.Bnd import Bnd_Box
        from OCP.BRepBndLib import BRepBndLib

        boxes = np.empty((shell.n_faces, 6))
        for fi, f in enumerate(shell.faces):
            b = Bnd_Box()
            BRepBndLib.Add_s(f, b)
            boxes[fi] = b.Get()
        shell.__dict__["_face_boxes"] = boxes
    return boxes


def nearest_on_shell(shell, pts, faces_to_try=None, guess=None, within: float = np.inf):
    """For each point (n, 3): the nearest point of the shell inside a face's trim (of the
    faces ``faces_to_try``, default all). Returns ``(faces (n,), uv (n, 2), foot (n, 3),
    distance (n,))``; distance is inf where no face's projection lands inside its trim (or on
    its edge, within the boundary polygon's accuracy).
    ``guess``: ``(faces (n,), uv (n, 2))`` start values where a point's face is tried.
    ``within`` (mm): faces whose box is farther than this from a point are not tried for it
    (a model of hundreds of faces projects each point onto the few near it)."""
    pts = np.asarray(pts, dtype=float)
    boxes = face_boxes(shell) if np.isfinite(within) else None
    faces = np.full(len(pts), -1)
    uv = np.zeros((len(pts), 2))
    best = np.full(len(pts), np.inf)
    foot = np.zeros_like(pts)
    edge_faces, edge_uv, edge_best, edge_foot = faces.copy(), uv.copy(), best.copy(), foot.copy()
    for fi in range(shell.n_faces) if faces_to_try is None else faces_to_try:
        near = np.ones(len(pts), dtype=bool)
        if boxes is not None:
            lo, hi = boxes[fi, :3] - within, boxes[fi, 3:] + within
            near = np.all((pts >= lo) & (pts <= hi), axis=1)
            if not near.any():
                continue
        surf = shell.surface(fi)
        m = np.zeros(len(pts), dtype=bool) if guess is None else guess[0] == fi  # Newton from the guess there
        for sel, start in ((m & near, None if guess is None else guess[1][m & near]), (~m & near, None)):
            if not sel.any():
                continue
            pr = surf.project(pts[sel], start)
            better = np.zeros(len(pts), dtype=bool)
            better[sel] = pr.inside & (pr.distance < best[sel])
            b = better[sel]
            faces[better], uv[better], best[better], foot[better] = fi, pr.uv[b], pr.distance[b], pr.point[b]
            # a foot on the trim's edge itself (a section's end on the free boundary) may be
            # classified out: kept, where no face has the point inside, if it is within the
            # boundary polygon's own accuracy of the edge
            out = ~pr.inside & (pr.distance < edge_best[sel])
            if out.any():
                idx = np.flatnonzero(sel)[out]
                on_edge = surf.boundary_distance(pr.uv[out, 0], pr.uv[out, 1]) <= surf.boundary_band[64] + 1e-9
                idx, k = idx[on_edge], np.flatnonzero(out)[on_edge]
                edge_faces[idx], edge_uv[idx], edge_best[idx], edge_foot[idx] = (
                    fi,
                    pr.uv[k],
                    pr.distance[k],
                    pr.point[k],
                )
    take = ~np.isfinite(best) & np.isfinite(edge_best)
    faces[take], uv[take], best[take], foot[take] = edge_faces[take], edge_uv[take], edge_best[take], edge_foot[take]
    return faces, uv, foot, best
