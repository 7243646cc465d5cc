"""CadQuery ``Workplane`` methods (cadquery-plugins convention): importing ``wrinkle_cq``
registers ``Workplane.wrinkle``, ``Workplane.wrinkleEnergy``, ``Workplane.flatten``, ``Workplane.forme`` (the
results carry their report), and the selections ``Workplane.freeBoundary`` and
``Workplane.chain`` (C without edge indices), and never
replaces a method of that name that is not ours, so re-imports (CQ-editor re-runs scripts) are
harmless.

Importing ``wrinkle_cq`` does not import CadQuery (a second, with VTK): when CadQuery is loaded
already the methods are registered at once, otherwise the moment it is (:func:`install`, an
import hook), and again every time CadQuery is loaded anew (CQ-editor's "Reload CQ" imports a
fresh ``cadquery`` whose ``Workplane`` has none of them).
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING

# (at the top: register() runs from the import hook when a host reloads CadQuery, after the host
# may have unloaded this package; an import there would load a second copy of it)
from .operators import OPERATORS

if TYPE_CHECKING:
    import cadquery as cq


def operator_method(op) -> Callable:
    """The ``cq.Workplane`` method of an operator (:mod:`wrinkle_cq.apps.operators`): its
    positional parameters ``op.method_args``, then any of its keywords. C: the edges selected on
    the stack, or ``curve=`` (:func:`_edges_and_base`); faces: those selected, or the whole shape
    on the stack (:func:`_faces_on_stack`). Returns a new Workplane holding ``op.shows(result)``,
    with ``op.attach(result)`` as attributes (a wrinkle's ``result`` and ``report``, a
    pattern's ``pattern``, a forme's ``forme``)."""

    def method(self, *args, curve=None, **kw):
        if len(args) > len(op.method_args):
            raise TypeError(
                f"{op.method}() takes at most {len(op.method_args)} positional arguments "
                f"({', '.join(op.method_args)}), got {len(args)}"
            )
        kw.update(zip(op.method_args, args))
        if op.takes_c:
            c, base = _edges_and_base(self, op.method, curve)
            res = op.fn(base, c, **kw)
        else:
            if curve is not None:
                if "curve" not in op.params:
                    raise TypeError(f"{op.method}() takes faces, not a curve")
                kw["curve"] = curve  # a faces operator's own curve (the forme's centre line)
            base, idx = _faces_on_stack(self, op.method_verb or op.method)
            res = op.fn(base, idx, **kw)
        out = self.newObject(op.shows(res))
        for name, value in op.attach(res).items():
            setattr(out, name, value)
        return out

    method.__name__ = method.__qualname__ = op.method
    method.__module__ = __name__
    method.__doc__ = op.method_doc
    return method


def freeBoundary(self, which=None) -> cq.Workplane:
    """Select a free boundary chain of the shape on the stack (or of the Workplane's solid): a new
    Workplane holding its edges, ready for ``.wrinkle()``/``.wrinkleEnergy()``.

    ``which``: None -- every free edge; an int -- that chain of ``wrinkle-cq inspect``'s list;
    ``">Z"``, ``"<X"``, ``">-Y"`` -- the chain whose centroid lies farthest along (``>``) or against
    (``<``) the axis; a point ``(x, y, z)`` in mm -- the chain passing nearest to it. See
    :func:`wrinkle_cq.apps.selectors.free_chain`.

    Example::

        upper = wq.read_step("fixtures/step/shoe_upper.step")
        top_line = cq.Workplane().add(upper).freeBoundary(">Z")     # the top line, not the lasting margin
        wrinkled = top_line.wrinkle(amplitude=2.0, extent=10.0, count=10)
    """
    from .selectors import free_chain

    base = _base_shape(self, "freeBoundary", stack=True)
    return _select_chains(self, base, free_chain(_shell(base), which))


def chain(self, max_turn: float = 5.0) -> cq.Workplane:
    """Grow the edges selected on the stack to the whole chain through them: the free chain of
    a free edge, or the interior edges continuing them smoothly (tangents turning by at most
    ``max_turn`` degrees, where the continuation is unique). See
    :func:`wrinkle_cq.apps.selectors.chain_through`.

    Example::

        cq.Workplane().add(upper).edges(cq.selectors.NearestToPointSelector((0, 40, 60))).chain()
    """
    from .selectors import chain_through

    edges, base = _edges_and_base(self, "chain")
    return _select_chains(self, base, [chain_through(_shell(base), edges, max_turn)])


def _shell(base):
    from ..geometry.shell import Shell

    return Shell(base)


def _select_chains(wp, base, chains) -> cq.Workplane:
    """A new Workplane holding the chains' edges (in chain order) of ``base``, with ``base`` on
    the parent chain so that ``.wrinkle()`` finds it."""
    import cadquery as cq

    from ..geometry.topology import edges_of

    all_edges = edges_of(base)
    if wp.vals() and not any(isinstance(v, cq.Edge) for v in wp.vals()):
        parent = wp
    else:  # (edges were selected: keep the shape itself one step up)
        parent = wp.newObject([base])
    return parent.newObject([cq.Edge(all_edges[e]) for c in chains for e in c.edges])


def _faces_on_stack(wp, what: str):
    """The shape and face indices a pattern is made of: the faces selected on the stack (in
    their solid's indexing), or the first shape on it with all its faces (indices None)."""
    import cadquery as cq

    from ..errors import ShapeError
    from ..geometry.topology import faces_of

    sel = [o for o in wp.vals() if isinstance(o, cq.Face)]
    if sel:
        base = wp.findSolid(searchStack=False, searchParents=True) if wp.parent is not None else None
        if base is None:
            raise ShapeError("the selected faces' shape was not found on the Workplane")
        all_faces = faces_of(base)
        return base, [next(i for i, f in enumerate(all_faces) if f.IsSame(s.wrapped)) for s in sel]
    shapes = [o for o in wp.vals() if isinstance(o, cq.Shape) and o.Faces()]
    if not shapes:
        raise ShapeError(f"no faces on the Workplane to {what}")
    return shapes[0], None


def _edges_and_base(wp, name, curve=None):
    """C and the shape it is on (the Workplane's solid, or the first parent object holding
    faces; with ``curve``, the shape on the stack first). C: ``curve`` when given; else the
    edges selected on the stack, or, when they (or wires on the stack) are not the shape's, the
    curve they make (:func:`wrinkle_cq.wrinkle.imprint.curve_spec`)."""
    import cadquery as cq

    from ..errors import ShapeError

    if curve is not None:
        try:
            base = _base_shape(wp, name, stack=True)
        except ShapeError:
            base = _base_shape(wp, name, stack=False)
        return curve, base
    edges = [o for o in wp.vals() if isinstance(o, cq.Edge)]
    wires = [o for o in wp.vals() if isinstance(o, cq.Wire)]
    if not edges and not wires:
        raise ShapeError(
            f"select the boundary edges first (e.g. .edges(...) or .freeBoundary()), or pass curve=, before .{name}()"
        )
    from ..geometry.topology import as_topods, edges_of

    try:
        base = _base_shape(wp, name, stack=False)
    except ShapeError:  # a curve added beside the shape on the same stack
        base = _base_shape(wp, name, stack=True)

    mine = [e for e in edges_of(as_topods(base)) if any(e.IsSame(x.wrapped) for x in edges)]
    if wires or (edges and not mine):  # a curve of the user's, not edges of the shape
        from ..geometry.curves import chain_wire

        if wires and not edges:
            return wires[0], base
        return cq.Wire(
            chain_wire([x.wrapped for x in edges] + [e for w in wires for e in edges_of(w.wrapped)], "the curve")
        ), base
    return edges, base


def _base_shape(wp, name, stack: bool):
    """The shape with faces that the Workplane works on: on the stack (``stack``), the
    Workplane's solid, or the first parent object holding faces."""
    import cadquery as cq

    from ..errors import ShapeError

    def with_faces(obj):
        shapes = [
            v for v in obj.vals() if isinstance(v, cq.Shape) and not isinstance(v, (cq.Edge, cq.Wire)) and v.Faces()
        ]
        return shapes[0] if shapes else None

    base = with_faces(wp) if stack else None
    if base is None:
        try:
            base = wp.findSolid(searchStack=False, searchParents=True)
        except ValueError:
            base = None
    obj = wp.parent
    while base is None and obj is not None:
        base = with_faces(obj)
        obj = obj.parent
    if base is None:
        raw = [v for v in wp.vals() if type(v).__module__.startswith("OCP")]
        hint = " (it holds a raw OCP shape: add wq.to_cq(shape) instead)" if raw else ""
        raise ShapeError(f"no shape with faces found on the Workplane for .{name}(){hint}")
    return base


def register(cq=None) -> None:
    """Attach the methods to ``cq.Workplane`` (idempotent; ``cq``: the cadquery module, default
    the one loaded)."""
    if cq is None:
        import cadquery as cq
    ops = [(op.method, operator_method(op)) for op in OPERATORS.values() if op.method]
    for name, fn in ops + [("freeBoundary", freeBoundary), ("chain", chain)]:
        current = getattr(cq.Workplane, name, None)
        if current is None or getattr(current, "__module__", "") == __name__:
            setattr(cq.Workplane, name, fn)


# compiled third-party packages a host may unload but that cannot be loaded twice in one process
# (numpy 2's submodules refuse to; scipy's Cython modules come back bound to the old scipy)
_KEPT = (
    "numpy",
    "scipy",
    "numba",
    "llvmlite",
    "igl",
    "ezdxf",
    "matplotlib",
    "mpl_toolkits",
    "PIL",
    "vtk",
    "vtkmodules",
    "contourpy",
    "kiwisolver",
    "tqdm",
    "dask",
    "distributed",
    "pygeodesic",
)
_KEEP: dict = {}  # module name -> the module object, kept across a host's unloading


class _Loaded(importlib.abc.Loader):
    """Hands back a module already loaded once (nothing runs again)."""

    def __init__(self, module):
        self.module = module

    def create_module(self, spec):
        return self.module

    def exec_module(self, module):
        pass


class _ImportHook(importlib.abc.MetaPathFinder):
    """An import hook for hosts such as CQ-editor.

    * when ``cadquery`` is imported (the first time, or again: CQ-editor's "Reload CQ"),
      :func:`register` runs right after its module has executed;
    * the compiled packages in ``_KEPT`` that a host deleted from ``sys.modules`` (CQ-editor's
      "Reload imported modules" deletes every module first imported during a run) come back as
      the very module objects they were, instead of being loaded a second time, which numpy 2
      refuses and which leaves scipy's compiled modules bound to a scipy that is gone.
    """

    busy = False
    wrinkle_cq_hook = True  # (found again by this mark when wrinkle_cq itself is re-imported)

    def find_spec(self, fullname, path=None, target=None):
        top = fullname.partition(".")[0]
        if self.busy or (fullname != "cadquery" and top not in _KEPT):
            return None
        if fullname in _KEEP:
            return importlib.util.spec_from_loader(fullname, _Loaded(_KEEP[fullname]))
        self.busy = True
        try:
            spec = importlib.util.find_spec(fullname)
        finally:
            self.busy = False
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run = spec.loader.exec_module

        def exec_module(module):
            run(module)
            if fullname == "cadquery":
                register(module)
            else:
                _KEEP[fullname] = module

        spec.loader.exec_module = exec_module
        return spec


def install() -> None:
    """Install the import hook (once per process: it outlives re-imports of wrinkle_cq, and so
    does what it keeps) and register now if CadQuery is loaded."""
    global _KEEP
    old = [f for f in sys.meta_path if getattr(f, "wrinkle_cq_hook", False)]
    if old:  # wrinkle_cq was imported before (and unloaded by a host): keep its hook's memory
        _KEEP = old[0].keep
        sys.meta_path[:] = [f for f in sys.meta_path if f not in old]
    hook = _ImportHook()
    hook.keep = _KEEP
    sys.meta_path.insert(0, hook)
    for name, mod in list(sys.modules.items()):  # what is loaded already is kept too
        if name.partition(".")[0] in _KEPT and isinstance(mod, type(sys)):
            _KEEP.setdefault(name, mod)
    cq = sys.modules.get("cadquery")
    if cq is not None and hasattr(cq, "Workplane"):
        register(cq)
