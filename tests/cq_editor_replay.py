"""CQ-editor's run loop, replayed in plain Python (cq_editor/widgets/debugger.py, 0.7):

* the script runs as module ``__cq_main__`` with ``show_object``, ``debug``, ``log`` and ``cq``
  injected;
* "Reload imported modules" (on by default): every module first imported during a run is
  deleted from ``sys.modules`` afterwards (its ``module_manager``);
* "Reload CQ" (``--reload-cq``): before each run, CadQuery's modules are reloaded in the order
  its ``reload_cq`` uses (a fresh ``Workplane`` class).

    python tests/cq_editor_replay.py SCRIPT [--runs 3] [--reload-cq]

Every shown object is then made into what CQ-editor displays (:func:`displayed`: its
``make_AIS``/``to_compound``, cq_editor/cq_utils.py), which refuses what CQ-editor refuses.

Prints one line per run (``run N ok: K objects``, then each object's displayed parts as
``name=F faces/E edges``) and exits 1 at the first failure.
"""

import argparse
import sys
import traceback
import types
from contextlib import contextmanager
from importlib import reload

import cadquery as cq  # CQ-editor has CadQuery loaded before any script runs


@contextmanager
def module_manager():
    loaded = set(sys.modules)
    try:
        yield
    finally:
        for name in set(sys.modules) - loaded:
            del sys.modules[name]


def reload_cq():
    for mod in (
        cq.types,
        cq.occ_impl.geom,
        cq.occ_impl.shapes,
        cq.occ_impl.shapes,
        cq.occ_impl.importers.dxf,
        cq.occ_impl.importers,
        cq.occ_impl.solver,
        cq.occ_impl.assembly,
        cq.occ_impl.sketch_solver,
        cq.hull,
        cq.selectors,
        cq.sketch,
        cq.occ_impl.exporters.svg,
        cq.cq,
        cq.occ_impl.exporters.dxf,
        cq.occ_impl.exporters.amf,
        cq.occ_impl.exporters.json,
        cq.occ_impl.exporters,
        cq.assembly,
        cq,
    ):
        reload(mod)


def displayed(obj) -> list:
    """What CQ-editor 0.7 displays for a shown object (cq_editor/cq_utils.py ``make_AIS``): an
    Assembly's XCAF document (``toCAF``, drawn by ``XCAFPrs_AISObject``) or, for anything else,
    the compound ``to_compound`` makes (a Workplane's values, a Shape, a TopoDS_Shape; a
    ValueError for any other type, as there). Returns ``[(part name, faces, edges)]``: the
    assembly's components, or one unnamed compound."""
    from cadquery.occ_impl.assembly import toCAF
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDF import TDF_Label, TDF_LabelSequence
    from OCP.TopoDS import TopoDS_Shape
    from OCP.XCAFDoc import XCAFDoc_ShapeTool

    def count(shape):
        return len(shape.Faces()), len(shape.Edges())

    if isinstance(obj, cq.Assembly):
        label, _doc = toCAF(obj)
        if XCAFDoc_ShapeTool.IsReference_s(label):  # a placed assembly (its loc): the assembly it places
            ref = TDF_Label()
            XCAFDoc_ShapeTool.GetReferredShape_s(label, ref)
            label = ref
        comps = TDF_LabelSequence()
        XCAFDoc_ShapeTool.GetComponents_s(label, comps)
        parts = []
        for i in range(1, comps.Length() + 1):
            lab, name = comps.Value(i), TDataStd_Name()
            lab.FindAttribute(TDataStd_Name.GetID_s(), name)
            parts.append((name.Get().ToExtString(), *count(cq.Shape.cast(XCAFDoc_ShapeTool.GetShape_s(lab)))))
        if obj.obj is not None or not parts:
            parts.insert(0, (None, *count(obj.toCompound())))
        return parts
    if isinstance(obj, cq.Workplane):
        vals = obj.vals()
    elif isinstance(obj, cq.Shape):
        vals = [obj]
    elif isinstance(obj, TopoDS_Shape):
        vals = [cq.Shape.cast(obj)]
    else:
        raise ValueError(f"Invalid type {type(obj)}")  # CQ-editor's own message
    return [(None, *count(cq.Compound.makeCompound(vals)))]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("script")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--reload-cq", action="store_true")
    args = ap.parse_args()
    code = compile(open(args.script).read(), args.script, "exec")
    for run in range(args.runs):
        if args.reload_cq:
            reload_cq()
        module = types.ModuleType("__cq_main__")
        module.__dict__["__file__"] = args.script
        shown = []
        module.__dict__["show_object"] = lambda obj, name=None, options={}: shown.append((obj, name))  # noqa: B023
        module.__dict__["debug"] = lambda obj, name=None: shown.append((obj, name))  # noqa: B023
        module.__dict__["log"] = lambda x: None
        module.__dict__["cq"] = sys.modules["cadquery"]
        try:
            with module_manager():
                exec(code, module.__dict__, module.__dict__)
        except Exception:  # noqa: BLE001 - reported as CQ-editor's traceback pane would
            print(f"run {run} FAILED")
            traceback.print_exc()
            return 1
        valid = all(getattr(o, "isValid", lambda: True)() for o, _ in shown)
        try:
            parts = [displayed(o) for o, _ in shown]
        except Exception:  # noqa: BLE001 - CQ-editor shows nothing for such an object
            print(f"run {run} FAILED: CQ-editor cannot display an object")
            traceback.print_exc()
            return 1
        print(f"run {run} ok: {len(shown)} objects{'' if valid else ' (NOT VALID)'}")
        for (_, name), ps in zip(shown, parts):
            print(f"  {name}: " + ", ".join(f"{n or '(compound)'}={f} faces/{e} edges" for n, f, e in ps))
        if not shown or not valid or not all(f + e for p in parts for _, f, e in p):
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
