"""What the wrinkle operators give back: :class:`WrinkleResult` and the report fields both share
(the DESIGN.md report schema).
"""

from __future__ import annotations

from ..geometry.shell import surface_area
from ..geometry.topology import as_topods, make_compound, to_cq


class WrinkleResult:
    """``shape``: the wrinkled shell (a CadQuery shape; the patch alone with ``patch_only``),
    ``patch``: the wrinkled B-spline face(s) (CadQuery), ``report``: a dict in the DESIGN.md
    report schema, ``source``: the shell before wrinkling (CadQuery).

    The OCCT shapes are ``topods_shape``, ``topods_patch``, ``topods_source``; the CadQuery
    wrappers are made when first asked for (importing CadQuery then, not before)."""

    def __init__(self, shape, patch, report: dict | None = None, source=None):
        self.topods_shape = None if shape is None else as_topods(shape)
        self.topods_patch = None if patch is None else as_topods(patch)
        self.topods_source = None if source is None else as_topods(source)
        self.report = {} if report is None else report

    @property
    def shape(self):
        return None if self.topods_shape is None else to_cq(self.topods_shape)

    @property
    def patch(self):
        return None if self.topods_patch is None else to_cq(self.topods_patch)

    @property
    def source(self):
        return None if self.topods_source is None else to_cq(self.topods_source)

    def __repr__(self):
        return f"WrinkleResult(operator={self.report.get('operator')!r}, fit={self.report.get('fit')})"


def common_report(operator: str, parameters: dict, setup, spliced, timings: dict, warnings: list) -> dict:
    """The report fields both operators share (DESIGN.md schema) for a :class:`~wrinkle_cq.wrinkle.
    setup.Setup` and its :class:`~wrinkle_cq.wrinkle.patch.Spliced` result. ``boundary.edges``
    are the input's edge indices; areas are those of the wrinkled shell (the component C is on),
    and ``faces_kept_unchanged`` counts the input's other faces written unchanged."""
    b, fans, patches = setup.b, spliced.fans, spliced.patches
    return {
        "operator": operator,
        "parameters": parameters,
        "boundary": {"length": b.length, "edges": setup.input_chain, "closed": b.closed,
                     **({"curve": setup.curve} if setup.curve is not None else {})},
        "geodesics": [{"s": float(si), "side": f.side, "points": g.points.tolist(), "arclength": g.arclength.tolist(),
                       "faces": [int(x) for x in g.faces], "stop": g.stop} for f in fans for si, g in zip(f.s, f)],
        "fit": spliced.fit,
        "area": {"before": surface_area(setup.shell.shape), "after": surface_area(spliced.out),
                 "patch": sum(surface_area(pf) for pf in patches)},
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
    return WrinkleResult(shape, patch_shape, report, setup.full.shape)
