"""CQ-editor's run loop, replayed in plain Python (cq_editor/widgets/debugger.py, 0.7):

* the script runs as module ``__cq_main__`` with ``show_object``, ``debug``, ``log`` and ``cq``
  injected;
* "Reload imported modules" (on by default): every module first imported during a run is
  deleted from ``sys.modules`` afterwards (its ``module_manager``);
* "Reload CQ" (``--reload-cq``): before each run, CadQuery's modules are reloaded in the order
  its ``reload_cq`` uses (a fresh ``Workplane`` class).

    python tests/cq_editor_replay.py SCRIPT [--runs 3] [--reload-cq]

Prints one line per run (``run N ok: K objects``) and exits 1 at the first failure.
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
    for mod in (cq.types, cq.occ_impl.geom, cq.occ_impl.shapes, cq.occ_impl.shapes, cq.occ_impl.importers.dxf,
                cq.occ_impl.importers, cq.occ_impl.solver, cq.occ_impl.assembly, cq.occ_impl.sketch_solver, cq.hull,
                cq.selectors, cq.sketch, cq.occ_impl.exporters.svg, cq.cq, cq.occ_impl.exporters.dxf,
                cq.occ_impl.exporters.amf, cq.occ_impl.exporters.json, cq.occ_impl.exporters, cq.assembly, cq):
        reload(mod)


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
        module.__dict__["show_object"] = lambda obj, name=None, options={}: shown.append((obj, name))
        module.__dict__["debug"] = lambda obj, name=None: shown.append((obj, name))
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
        print(f"run {run} ok: {len(shown)} objects{'' if valid else ' (NOT VALID)'}")
        if not shown or not valid:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
