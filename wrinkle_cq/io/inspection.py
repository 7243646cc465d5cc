"""What ``wrinkle-cq inspect`` shows: faces and edges of a shape, so a user can
choose a boundary. The dictionary follows the ``inspect --json`` schema of DESIGN.md."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..geometry.shell import Shell


def _centroids_areas(faces) -> tuple[np.ndarray, np.ndarray]:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    c, a = [], []
    for f in faces:
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, props)
        p = props.CentreOfMass()
        c.append((p.X(), p.Y(), p.Z()))
        a.append(props.Mass())
    return np.asarray(c, dtype=float).reshape(-1, 3), np.asarray(a, dtype=float)


def face_metadata(shell: Shell, meta) -> list:
    """The input file's :class:`~wrinkle_cq.io.metadata.FaceMeta` of each face of ``shell`` as read
    (the same face, sewn or not: same area to 1e-6 and centroid within 1e-6 of the model's size),
    or None. Cheap (one OCCT area integral per face) so that ``inspect`` stays light."""
    if meta is None or not meta.faces:
        return [None] * shell.n_faces
    c_in, a_in = _centroids_areas([fm.face for fm in meta.faces])
    c_out, a_out = _centroids_areas(shell.faces)
    size = max(float(np.ptp(np.vstack([c_in, c_out]), axis=0).max()), 1.0)
    out = []
    for c, a in zip(c_out, a_out):
        d = np.linalg.norm(c_in - c, axis=1)
        ok = (d <= 1e-6 * size) & (np.abs(a_in - a) <= 1e-6 * max(a, 1e-12))
        out.append(meta.faces[int(np.flatnonzero(ok)[0])] if ok.any() else None)
    return out


def is_trimmed(shell: Shell, fi: int) -> bool:
    """True when the face's boundary is not just the border of its uv box (curved or partial trim)."""
    return not shell.surface(fi).is_rectangle


def describe(shape: Any, sewing=None, meta=None) -> dict:
    """``{faces: [{index, type, area, trimmed, uv_bounds, name, layer, color}], edges: [{index,
    length, free, faces, start, end, midpoint}], free_chains, shells: [{faces, free_chains,
    closed, names}], sewing}`` (mm, mm^2), indices as everywhere in wrinkle_cq. ``shells`` are the
    connected components (bodies); ``sewing`` what was done on read
    (:class:`~wrinkle_cq.geometry.sewing.SewReport`); ``meta`` the file's
    :class:`~wrinkle_cq.io.metadata.Metadata`: each face's object (or face) name, layer and colour
    (r, g, b in 0..1), None where the file has none."""
    shell = Shell.of(shape)
    owners = face_metadata(shell, meta)
    faces = []
    for fi in range(shell.n_faces):
        surf = shell.surface(fi)
        fm = owners[fi]
        faces.append(
            {
                "index": fi,
                "type": surf.type_name,
                "area": shell.face_area(fi),
                "trimmed": is_trimmed(shell, fi),
                "uv_bounds": [float(x) for x in surf.uv_bounds],
                "reversed": surf.reversed,
                "name": None if fm is None else fm.name,
                "layer": None if fm is None else fm.layer,
                "color": None if fm is None or fm.color is None else [round(float(c), 6) for c in fm.color],
            }
        )
    edges = []
    for ei in range(shell.n_edges):
        info = shell.edge_info(ei)
        edges.append(
            {
                "index": ei,
                "length": info.length,
                "free": info.free,
                "seam": info.seam,
                "degenerated": info.degenerated,
                "faces": info.faces,
                "start": [float(x) for x in info.start],
                "end": [float(x) for x in info.end],
                "midpoint": [float(x) for x in info.midpoint],
            }
        )
    chains = [{"edges": list(c.edges), "closed": c.closed} for c in shell.chains()]
    shells = []
    for comp in shell.components:
        own = set(comp)
        mine = [c for c in chains if own & set(shell.edge_faces[c["edges"][0]])]
        names = sorted({faces[f]["name"] for f in comp if faces[f]["name"]})
        shells.append({"faces": comp, "free_chains": [c["edges"] for c in mine], "closed": not mine, "names": names})
    return {
        "faces": faces,
        "edges": edges,
        "free_chains": chains,
        "shells": shells,
        "sewing": None if sewing is None else sewing.to_dict(),
    }


def _p(xyz) -> str:
    return "(" + ", ".join(f"{x:9.3f}" for x in xyz) + ")"


def format_table(info: dict, title: str = "") -> str:
    """A readable text table of :func:`describe`'s result."""
    lines = []
    if title:
        lines.append(title)
    nf, ne = len(info["faces"]), len(info["edges"])
    nfree = sum(e["free"] for e in info["edges"])
    lines.append(f"{nf} faces, {ne} edges ({nfree} free)")
    sw = info.get("sewing")
    if sw and sw["sewn"]:
        lines.append(
            f"sewn on read: tolerance {sw['tolerance']:.4g} mm ({sw['relative']:.2g} of the model size), "
            f"{sw['free_edges_before']} free edges before, {sw['free_edges_after']} after"
        )
    elif sw and sw["tolerance"] > 0:
        lines.append(f"sewing tolerance {sw['tolerance']:.4g} mm: nothing to sew (no loose faces)")
    elif sw:
        lines.append("not sewn (--sew-tolerance 0): as in the file")
    if sw and sw.get("reoriented"):
        lines.append(f"{sw['reoriented']} face(s) reversed on read so that each body's faces agree in orientation")
    shells = info.get("shells", [])
    if len(shells) > 1:
        lines.append(f"{len(shells)} shells (bodies, not connected to each other):")
        for k, sh in enumerate(shells):
            fl = sh["faces"]
            span = f"{fl[0]}..{fl[-1]}" if fl == list(range(fl[0], fl[-1] + 1)) else ",".join(map(str, fl))
            named = f" {', '.join(repr(n) for n in sh['names'])}" if sh.get("names") else ""
            lines.append(
                f"  shell {k}:{named} faces {span} ({len(fl)}), "
                + ("closed" if sh["closed"] else f"{len(sh['free_chains'])} free chain(s)")
            )
    lines.append("")
    named = any(f.get("name") or f.get("layer") for f in info["faces"])
    lines.append(
        f"{'face':>5}  {'type':<10} {'area mm2':>12}  {'trimmed':<7}  uv bounds"
        + ("                                  name / layer / colour" if named else "")
    )
    for f in info["faces"]:
        u0, u1, v0, v1 = f["uv_bounds"]
        row = (
            f"{f['index']:>5}  {f['type']:<10} {f['area']:>12.3f}  {('yes' if f['trimmed'] else 'no'):<7}  "
            f"u [{u0:.6g}, {u1:.6g}]  v [{v0:.6g}, {v1:.6g}]"
        )
        if named:
            col = f.get("color")
            rgb = "" if col is None else " #" + "".join(f"{int(round(255 * c)):02x}" for c in col)
            row = f"{row:<72}  {f.get('name') or '-'} / {f.get('layer') or '-'} /{rgb or ' -'}"
        lines.append(row)
    lines.append("")
    lines.append(f"{'edge':>5}  {'length mm':>10}  {'kind':<10} {'faces':<10} {'start':<33} {'end':<33} midpoint")
    for e in info["edges"]:
        kind = "free" if e["free"] else "seam" if e["seam"] else "degen" if e["degenerated"] else "shared"
        faces = ",".join(str(i) for i in e["faces"])
        lines.append(
            f"{e['index']:>5}  {e['length']:>10.3f}  {kind:<10} {faces:<10} {_p(e['start'])} {_p(e['end'])} {_p(e['midpoint'])}"  # noqa: E501
        )
    if info.get("free_chains"):
        lines.append("")
        lines.append("free boundary chains:")
        for c in info["free_chains"]:
            lines.append(f"  edges {','.join(str(i) for i in c['edges'])}  ({'closed' if c['closed'] else 'open'})")
    return "\n".join(lines)
