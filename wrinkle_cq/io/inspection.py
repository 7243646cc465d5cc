"""What ``wrinkle-cq inspect`` shows: faces and edges of a shape, so a user can
choose a boundary. The dictionary follows the ``inspect --json`` schema of DESIGN.md."""

from __future__ import annotations

from typing import Any

from ..geometry.shell import Shell


def is_trimmed(shell: Shell, fi: int) -> bool:
    """True when the face's boundary is not just the border of its uv box (curved or partial trim)."""
    return not shell.surface(fi).is_rectangle


def describe(shape: Any, sewing=None) -> dict:
    """``{faces: [{index, type, area, trimmed, uv_bounds}], edges: [{index, length, free,
    faces, start, end, midpoint}], free_chains, shells: [{faces, free_chains, closed}],
    sewing}`` (mm, mm^2), indices as everywhere in wrinkle_cq. ``shells`` are the connected
    components (bodies); ``sewing`` what was done on read (:class:`~wrinkle_cq.geometry.sewing.SewReport`)."""
    shell = shape if isinstance(shape, Shell) else Shell(shape)
    faces = []
    for fi in range(shell.n_faces):
        surf = shell.surface(fi)
        faces.append({
            "index": fi,
            "type": surf.type_name,
            "area": shell.face_area(fi),
            "trimmed": is_trimmed(shell, fi),
            "uv_bounds": [float(x) for x in surf.uv_bounds],
            "reversed": surf.reversed,
        })
    edges = []
    for ei in range(shell.n_edges):
        info = shell.edge_info(ei)
        edges.append({
            "index": ei,
            "length": info.length,
            "free": info.free,
            "seam": info.seam,
            "degenerated": info.degenerated,
            "faces": info.faces,
            "start": [float(x) for x in info.start],
            "end": [float(x) for x in info.end],
            "midpoint": [float(x) for x in info.midpoint],
        })
    chains = [{"edges": list(c.edges), "closed": c.closed} for c in shell.chains()]
    shells = []
    for comp in shell.components:
        own = set(comp)
        mine = [c for c in chains if own & set(shell.edge_faces[c["edges"][0]])]
        shells.append({"faces": comp, "free_chains": [c["edges"] for c in mine], "closed": not mine})
    return {"faces": faces, "edges": edges, "free_chains": chains, "shells": shells,
            "sewing": None if sewing is None else sewing.to_dict()}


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
        lines.append(f"sewn on read: tolerance {sw['tolerance']:.4g} mm ({sw['relative']:.2g} of the model size), "
                     f"{sw['free_edges_before']} free edges before, {sw['free_edges_after']} after")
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
            lines.append(f"  shell {k}: faces {span} ({len(fl)}), "
                         + ("closed" if sh["closed"] else f"{len(sh['free_chains'])} free chain(s)"))
    lines.append("")
    lines.append(f"{'face':>5}  {'type':<10} {'area mm2':>12}  {'trimmed':<7}  uv bounds")
    for f in info["faces"]:
        u0, u1, v0, v1 = f["uv_bounds"]
        lines.append(f"{f['index']:>5}  {f['type']:<10} {f['area']:>12.3f}  {('yes' if f['trimmed'] else 'no'):<7}  "
                     f"u [{u0:.6g}, {u1:.6g}]  v [{v0:.6g}, {v1:.6g}]")
    lines.append("")
    lines.append(f"{'edge':>5}  {'length mm':>10}  {'kind':<10} {'faces':<10} {'start':<33} {'end':<33} midpoint")
    for e in info["edges"]:
        kind = "free" if e["free"] else "seam" if e["seam"] else "degen" if e["degenerated"] else "shared"
        faces = ",".join(str(i) for i in e["faces"])
        lines.append(f"{e['index']:>5}  {e['length']:>10.3f}  {kind:<10} {faces:<10} {_p(e['start'])} {_p(e['end'])} {_p(e['midpoint'])}")
    if info.get("free_chains"):
        lines.append("")
        lines.append("free boundary chains:")
        for c in info["free_chains"]:
            lines.append(f"  edges {','.join(str(i) for i in c['edges'])}  ({'closed' if c['closed'] else 'open'})")
    return "\n".join(lines)
