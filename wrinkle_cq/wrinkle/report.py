"""What the wrinkle operators give back: :class:`WrinkleResult` and the report fields both share
(the DESIGN.md report schema).
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool

from ..geometry.curves import spline_through
from ..geometry.display import Viewable
from ..geometry.shell import surface_area
from ..geometry.topology import as_topods, faces_of, make_compound, to_cq


class WrinkleResult(Viewable):
    """What an operator gives back.

    Attributes
    ----------
    shape : the wrinkled shell (a CadQuery shape; the patch alone with ``patch_only``)
    patch : the wrinkled B-spline face(s) (CadQuery; None when nothing was wrinkled)
    curve : C, the curve the wrinkles run along, as edges on the smooth input (CadQuery; None
        when not known)
    report : dict in the DESIGN.md report schema
    source : the shell before wrinkling (CadQuery)

    The OCCT shapes are ``topods_shape``, ``topods_patch``, ``topods_curve``, ``topods_source``;
    the CadQuery wrappers are made when first asked for (importing CadQuery then, not before).

    It shows wherever a CadQuery shape does (:mod:`wrinkle_cq.geometry.display`): with CadQuery
    loaded it is a ``cadquery.Assembly`` named after the operator, of the parts ``untouched``
    (the faces the operator left as they were, grey), ``patch`` (the wrinkled face(s) as sewn
    into the shell, orange) and ``C`` (blue edges), so ``show_object(r)`` in CQ-editor,
    ``show(r)`` in ocp_vscode and a Jupyter cell show them named. ``print(r)`` gives the
    figures in a few lines, ``repr(r)`` in one.
    """

    def __init__(self, shape, patch, report: dict | None = None, source=None, curve=None):
        self.topods_shape = None if shape is None else as_topods(shape)
        self.topods_patch = None if patch is None else as_topods(patch)
        self.topods_source = None if source is None else as_topods(source)
        self.topods_curve = None if curve is None else as_topods(curve)
        self.report = {} if report is None else report
        self.view_ready()

    @property
    def shape(self):
        return None if self.topods_shape is None else to_cq(self.topods_shape)

    @property
    def patch(self):
        return None if self.topods_patch is None else to_cq(self.topods_patch)

    @property
    def source(self):
        return None if self.topods_source is None else to_cq(self.topods_source)

    @property
    def curve(self):
        return None if self.topods_curve is None else to_cq(self.topods_curve)

    def view_name(self) -> str:
        return f"{self.report.get('operator') or 'wrinkle'} wrinkle"

    def view_parts(self) -> list:
        """The untouched faces, the patch as sewn into the shell (the faces of ``shape`` on the
        patch's surfaces; the patch itself when ``shape`` holds none of them) and C."""
        untouched, patch = self.split_faces()
        return [
            ("untouched", untouched, self.UNTOUCHED),
            ("patch", patch, self.PATCH),
            ("C", self.topods_curve, self.CURVE),
        ]

    def split_faces(self) -> tuple:
        """``(untouched, patch)``: compounds of the faces of ``shape`` the operator left as they
        were and of those it made (None for an empty one). A face is the patch's when its
        surface is one of the patch's surfaces (sewing keeps the surfaces, not the faces)."""
        faces = faces_of(self.topods_shape) if self.topods_shape is not None else []
        if self.topods_patch is None:
            return _one(faces), None
        # (while these handles live, OCP gives back the same Python object for the same surface)
        surfaces = [BRep_Tool.Surface_s(f) for f in faces_of(self.topods_patch)]
        made = [any(BRep_Tool.Surface_s(f) is s for s in surfaces) for f in faces]
        kept = [f for f, m in zip(faces, made) if not m]
        sewn = [f for f, m in zip(faces, made) if m]
        return _one(kept), (_one(sewn) or self.topods_patch)

    def summary(self) -> list[tuple[str, str]]:
        """The figures a console shows, one ``(label, text)`` pair a line: C, fit, area, and for
        the energy operator the pavings and the material predicted and measured (mm, mm²)."""
        r = self.report
        rows = []
        b = r.get("boundary") or {}
        if b.get("length") is not None:
            how = "closed" if b.get("closed") else "open"
            src = (
                f"edges {', '.join(str(e) for e in b['edges'])}"
                if b.get("edges")
                else (b.get("curve") or {}).get("kind") or "a curve"
            )
            rows.append(("C", f"{b['length']:.1f} mm, {how} ({src})"))
        fit = r.get("fit")
        if fit:
            ok = "within" if fit["max_deviation"] <= fit["tolerance"] else "MISSES"
            rows.append(("fit", f"{fit['max_deviation']:.4f} mm, {ok} the tolerance {fit['tolerance']:g} mm"))
        area = r.get("area") or {}
        if area.get("before") is not None and area.get("after") is not None:
            d = area["after"] - area["before"]
            pct = 100.0 * d / area["before"] if area["before"] else 0.0
            rows.append(("area", f"{area['before']:.1f} -> {area['after']:.1f} mm² ({d:+.1f} mm², {pct:+.2f} %)"))
        if r.get("operator") == "energy":
            n = len(r.get("pavings") or [])
            rows.append(("wrinkles", f"{r.get('wrinkles', 0):g} ({n} pavings)" if n else "none: the region drapes"))
            if "area_increase_predicted" in r:
                rows.append(
                    (
                        "material",
                        f"{r['area_increase_predicted']:.1f} mm² more predicted, "
                        f"{area.get('increase_measured', 0.0):.1f} mm² measured",
                    )
                )
        elif r.get("operator") == "parametric":
            p = r.get("parameters") or {}
            if p:
                rows.append(
                    (
                        "wrinkles",
                        f"{p.get('count', 0):g}, amplitude {p.get('amplitude', 0):g} mm, "
                        f"extent {p.get('extent', 0):g} mm",
                    )
                )
        for w in r.get("warnings") or []:
            rows.append(("warning", w))
        return rows

    def __repr__(self):
        keep = ("C", "fit", "area", "wrinkles", "material")
        body = "; ".join(f"{k} {v}" for k, v in self.summary() if k in keep)
        return f"WrinkleResult({self.report.get('operator') or '?'}: {body})"

    def __str__(self):
        rows = self.summary()
        width = max([len(k) for k, _ in rows], default=0)
        return "\n".join([f"{self.view_name()}"] + [f"  {k:<{width}}  {v}" for k, v in rows])


def _one(shapes):
    """The one shape, a compound of several, or None for none."""
    return None if not shapes else shapes[0] if len(shapes) == 1 else make_compound(shapes)


def common_report(operator: str, parameters: dict, setup, spliced, timings: dict, warnings: list) -> dict:
    """The report fields both operators share (DESIGN.md schema) for a :class:`~wrinkle_cq.wrinkle.
    setup.Setup` and its :class:`~wrinkle_cq.wrinkle.patch.Spliced` result. ``boundary.edges``
    are the input's edge indices; areas are those of the wrinkled shell (the component C is on),
    and ``faces_kept_unchanged`` counts the input's other faces written unchanged."""
    b, fans, patches = setup.b, spliced.fans, spliced.patches
    return {
        "operator": operator,
        "parameters": parameters,
        "boundary": {
            "length": b.length,
            "edges": setup.input_chain,
            "closed": b.closed,
            **({"curve": setup.curve} if setup.curve is not None else {}),
        },
        "geodesics": [
            {
                "s": float(si),
                "side": f.side,
                "points": g.points.tolist(),
                "arclength": g.arclength.tolist(),
                "faces": [int(x) for x in g.faces],
                "stop": g.stop,
            }
            for f in fans
            for si, g in zip(f.s, f)
        ],
        "fit": spliced.fit,
        "area": {
            "before": surface_area(setup.shell.shape),
            "after": surface_area(spliced.out),
            "patch": sum(surface_area(pf) for pf in patches),
        },
        "faces_replaced": spliced.removed,
        "faces_kept_unchanged": setup.full.n_faces - setup.shell.n_faces,
        "fold_distance": min([f.fold_distance for f in fans if f.fold_distance is not None], default=None),
        "warnings": warnings,
        "timings": timings,
    }


def result(spliced, report: dict, setup, patch_only: bool) -> WrinkleResult:
    """The :class:`WrinkleResult` of a spliced (or, with ``patch_only``, a bare) patch."""
    patches = spliced.patches
    patch_shape = patches[0] if len(patches) == 1 else make_compound(patches)
    shape = spliced.out if patch_only else setup.whole(spliced.out)
    return WrinkleResult(shape, patch_shape, report, setup.full.shape, curve_of(setup))


def curve_of(setup, spacing: float = 1.0):
    """C as edges on the smooth shell: C's own edges, or (a curve kept on the surface) the
    spline through its points every ``spacing`` mm (at least 16)."""
    if setup.chain:
        return make_compound([setup.shell.edges[i] for i in setup.chain])
    b = setup.b
    s = b.equispaced(max(16, int(np.ceil(b.length / spacing))))
    pts = b.sample(s).point
    return spline_through(np.vstack([pts, pts[:1]]) if b.closed else pts)
