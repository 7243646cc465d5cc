"""Shapes and their indices: the one definition of face and edge indices.

Indices are the order of ``TopExp.MapShapes_s`` on the shape as read, starting at 0.
:func:`faces_of` and :func:`edges_of` are the only places that define them; every command and
the Python API go through these two functions, so an index printed by ``wrinkle-cq inspect``
means the same thing everywhere. :func:`as_topods` unwraps CadQuery, build123d and OCP shapes;
:func:`replace_faces` puts a new shape in the place of some faces, the rest kept in order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from OCP.BRep import BRep_Builder
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Compound, TopoDS_Edge, TopoDS_Face, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape

from ..errors import ShapeError

if TYPE_CHECKING:
    import cadquery as cq

# --------------------------------------------------------------------------- shapes


def as_topods(shape: Any) -> TopoDS_Shape:
    """Return the ``TopoDS_Shape`` inside a CadQuery ``Shape``/``Workplane``,
    a build123d shape or a raw OCP shape.

    A ``Workplane`` contributes the shapes on its stack (one shape is returned
    as is; several are put in a compound).
    """
    if isinstance(shape, TopoDS_Shape):
        if shape.IsNull():
            raise ShapeError("the shape is empty (null TopoDS_Shape)")
        return shape
    # cadquery.Workplane: collect the shapes on the stack.
    vals = getattr(shape, "vals", None)
    if callable(vals) and hasattr(shape, "newObject"):
        items = [as_topods(v) for v in shape.vals() if hasattr(v, "wrapped")]
        if not items:
            raise ShapeError("the Workplane holds no shape")
        if len(items) == 1:
            return items[0]
        return make_compound(items)
    wrapped = getattr(shape, "wrapped", None)
    if isinstance(wrapped, TopoDS_Shape):
        return as_topods(wrapped)
    raise ShapeError(f"not a shape: {type(shape).__name__} (expected a CadQuery, build123d or OCP shape)")


def make_compound(shapes) -> TopoDS_Shape:
    """A ``TopoDS_Compound`` holding ``shapes`` (raw OCP shapes)."""
    comp = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(comp)
    for s in shapes:
        builder.Add(comp, s)
    return comp


def to_cq(shape: Any) -> cq.Shape:
    """The matching CadQuery ``Shape`` subclass of a raw ``TopoDS_Shape`` (a CadQuery shape is
    returned as it is; a Workplane or build123d shape gives its ``TopoDS_Shape``'s)."""
    import cadquery as cq

    if isinstance(shape, cq.Shape):
        return shape
    return cq.Shape.cast(as_topods(shape))


# --------------------------------------------------------------------------- indices


def _indexed(shape: TopoDS_Shape, kind) -> TopTools_IndexedMapOfShape:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, m)
    return m


def list_items(shapes) -> list:
    """The items of a ``TopTools_ListOfShape`` as a Python list. (Iterating one from Python costs
    ~0.2 ms a list in OCP 7.9, seconds for a model's edge-to-face map; most lists hold one or
    two shapes, read here by ``First``/``Last``.)"""
    n = shapes.Size()
    if n == 0:
        return []
    if n == 1:
        return [shapes.First()]
    if n == 2:
        return [shapes.First(), shapes.Last()]
    return list(shapes)


def faces_of(shape: Any) -> list[TopoDS_Face]:
    """All faces of ``shape`` in index order (``TopExp.MapShapes_s``, from 0)."""
    m = _indexed(as_topods(shape), TopAbs_FACE)
    return [TopoDS.Face_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


def edges_of(shape: Any) -> list[TopoDS_Edge]:
    """All edges of ``shape`` in index order (``TopExp.MapShapes_s``, from 0)."""
    m = _indexed(as_topods(shape), TopAbs_EDGE)
    return [TopoDS.Edge_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


def replace_faces(shape, faces, new):
    """``shape`` with the faces ``faces`` (``TopoDS`` faces, e.g. one component) replaced by
    the shape ``new``, everything else kept as it is, in order: the top-level sub-shapes
    (bodies) that hold none of them unchanged, the first one that does replaced by ``new``,
    and the rest of any body they were part of kept as a compound of its other faces."""
    from OCP.TopAbs import TopAbs_COMPOUND, TopAbs_COMPSOLID
    from OCP.TopoDS import TopoDS_Iterator
    from OCP.TopTools import TopTools_MapOfShape

    gone = TopTools_MapOfShape()
    for f in faces:
        gone.Add(f)
    top = as_topods(shape)
    children = []
    if top.ShapeType() in (TopAbs_COMPOUND, TopAbs_COMPSOLID):
        it = TopoDS_Iterator(top)
        while it.More():
            children.append(it.Value())
            it.Next()
    else:
        children = [top]
    out, placed = [], False
    for child in children:
        cf = faces_of(child)
        hit = [f for f in cf if gone.Contains(f)]
        if not hit:
            out.append(child)
            continue
        if not placed:
            out.append(as_topods(new))
            placed = True
        rest = [f for f in cf if not gone.Contains(f)]
        if rest:
            out.append(make_compound(rest))
    if not placed:
        out.append(as_topods(new))
    return out[0] if len(out) == 1 else make_compound(out)
