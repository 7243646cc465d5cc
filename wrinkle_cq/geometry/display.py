"""What the package gives back shows wherever a CadQuery shape does: :class:`Viewable`.

The viewers CadQuery users look in pick objects apart by their kind: CQ-editor's ``show_object``
by ``isinstance`` (a ``cadquery.Workplane``, ``Shape``, ``Assembly``, ``Sketch`` or a raw
``TopoDS_Shape``; anything else is refused), ocp_vscode / the OCP viewer (``ocp_tessellate``) by
duck typing (an object with ``obj``, ``loc``, ``name`` and ``children`` is a CadQuery assembly),
a Jupyter cell by ``_repr_javascript_``. The one kind all of them show as named parts in their
own colours is ``cadquery.Assembly``. So a :class:`Viewable` (a :class:`~wrinkle_cq.wrinkle.report.
WrinkleResult`, a flat :class:`~wrinkle_cq.pattern.export.Pattern`) *is* a ``cadquery.Assembly``
once CadQuery is loaded: its children are the parts :meth:`Viewable.view_parts` names (each a
CadQuery shape with a colour), it has no ``obj`` of its own, and its ``loc`` places it
(``r.loc = cq.Location((0, 300, 0))`` shows it 300 mm along y); ``cq.Assembly().add(r, ...)``
nests it like any assembly.

CadQuery is not imported for this (the command line never loads it): an object made while
CadQuery is loaded becomes an assembly at once (in CQ-editor and any script using CadQuery
shapes), one made before becomes one the first time an assembly's name is looked up on it
(:data:`ASSEMBLY_NAMES`: what the viewers look for), importing CadQuery then. The assembly
class is the ``cadquery.Assembly`` loaded at that moment (CQ-editor's "Reload CQ" makes a new
one each run).
"""

from __future__ import annotations

import sys

from .topology import to_cq

#: the names of ``cadquery.Assembly`` (its attributes, methods and Jupyter's display hook) that
#: make an object made before CadQuery was loaded an assembly when looked up on it
ASSEMBLY_NAMES = frozenset(
    {
        "obj",
        "loc",
        "name",
        "color",
        "material",
        "metadata",
        "parent",
        "children",
        "constraints",
        "objects",
        "add",
        "remove",
        "save",
        "export",
        "toCompound",
        "shapes",
        "traverse",
        "solve",
        "constrain",
        "addSubshape",
        "_repr_javascript_",
        "_copy",
        "_flatten",
        "_query",
        "_subloc",
    }
)

# the assembly class made for each Viewable class, with the cadquery.Assembly it was made from
_CLASSES: dict = {}


def _assembly_class(plain: type, assembly: type) -> type:
    """``plain`` (a Viewable class) with ``assembly`` (``cadquery.Assembly``) as a second base,
    made once per ``cadquery.Assembly`` class."""
    made = _CLASSES.get(plain)
    if made is not None and made[0] is assembly:
        return made[1]
    cls = type(
        plain.__name__,
        (plain, assembly),
        {
            "__module__": plain.__module__,
            "__qualname__": plain.__qualname__,
            "_plain_class": plain,
            "_assembly_base": assembly,
            "_copy": _copy_as_assembly,
        },
    )
    _CLASSES[plain] = (assembly, cls)
    return cls


def _copy_as_assembly(self):
    """A plain ``cadquery.Assembly`` copy (what ``Assembly.add`` puts in a parent): the Viewable's
    own constructor does not take an assembly's arguments."""
    assembly = self._assembly_base
    plain = assembly.__new__(assembly)
    plain.__dict__.update({k: v for k, v in vars(self).items() if k in self.__dict__["_view_state"]})
    return assembly._copy(plain)


class Viewable:
    """A result that is also a ``cadquery.Assembly`` of named, coloured parts once CadQuery is
    loaded (see the module's text). Subclasses give :meth:`view_parts` and :meth:`view_name` and
    call :meth:`view_ready` at the end of their constructor."""

    #: the parts' colours: (r, g, b) in [0, 1]
    UNTOUCHED = (0.78, 0.78, 0.76)  # the faces an operator left as they were: light grey
    PATCH = (0.93, 0.45, 0.13)  # what it made: orange
    CURVE = (0.12, 0.35, 0.85)  # the curve C: blue
    REFERENCE = (0.16, 0.62, 0.34)  # reference lines (as the pattern's PNG draws them): green

    def view_parts(self) -> list:
        """``[(name, TopoDS_Shape or None, (r, g, b))]``: the parts to show (None: left out)."""
        raise NotImplementedError

    def view_name(self) -> str:
        """The assembly's name."""
        return type(self).__name__

    def view_ready(self) -> None:
        """Become the assembly now if CadQuery is loaded (else when an assembly name is looked
        up); an assembly already has its parts made again from the object as it is now (its
        ``loc`` kept): call it after changing the object."""
        cq = sys.modules.get("cadquery")
        if cq is not None and hasattr(cq, "Assembly"):
            self._become_assembly(cq, again=True)

    def _become_assembly(self, cq, again: bool = False) -> None:
        state = self.__dict__.get("_view_state")
        if state is not None and not (again and state):
            return  # an assembly already (or being made one)
        assembly = cq.Assembly if state is None else self._assembly_base
        self.__dict__["_view_state"] = frozenset()  # (set first: no recursion through __getattr__)
        try:
            parts = [
                assembly(to_cq(shape), name=name, color=cq.Color(*rgb))
                for name, shape, rgb in self.view_parts()
                if shape is not None
            ]
            name = self.view_name()
        except BaseException:
            if state is None:
                del self.__dict__["_view_state"]
            else:
                self.__dict__["_view_state"] = state
            raise
        loc = None
        if state:  # made again: the previous assembly's state goes, its location stays
            loc = self.__dict__.get("loc")
            for key in state:
                self.__dict__.pop(key, None)
        before = set(self.__dict__)
        self.__class__ = _assembly_class(getattr(type(self), "_plain_class", type(self)), assembly)
        assembly.__init__(self, None, loc=loc, name=name)
        for part in parts:
            assembly.add(self, part)
        self.__dict__["_view_state"] = frozenset(set(self.__dict__) - before)

    def __getattr__(self, name: str):
        # reached only for a name not found the usual way
        state = self.__dict__.get("_view_state")
        if state is None and name in ASSEMBLY_NAMES:
            import cadquery as cq

            self._become_assembly(cq)
            return getattr(self, name)
        lookup = getattr(type(self), "_assembly_base", None)
        if state and "objects" in self.__dict__ and hasattr(lookup, "__getattr__"):
            try:
                return lookup.__getattr__(self, name)  # an assembly: its children by name
            except AttributeError:
                pass
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __reduce_ex__(self, protocol):
        # pickled as the plain object (its own attributes), an assembly again when loaded with CadQuery
        state = self.__dict__.get("_view_state") or frozenset()
        plain = getattr(type(self), "_plain_class", type(self))
        own = {k: v for k, v in vars(self).items() if k not in state and k != "_view_state"}
        return _restore, (plain, own)


def _restore(plain: type, state: dict):
    """A pickled Viewable: its own attributes, an assembly again if CadQuery is loaded."""
    obj = object.__new__(plain)
    obj.__dict__.update(state)
    obj.view_ready()
    return obj
