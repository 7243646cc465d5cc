"""CadQuery ``Workplane`` methods (cadquery-plugins convention): importing ``wrinkle_cq``
registers ``Workplane.wrinkle``, ``Workplane.wrinkleEnergy`` and ``Workplane.flatten`` and never replaces a method of that name that is not ours,
so re-imports (CQ-editor re-runs scripts) are harmless."""

from __future__ import annotations

import cadquery as cq


def wrinkle(self, amplitude: float, extent: float, count: float, side: str = "auto", decay: str = "linear",
            tolerance: float = 0.01, patch_only: bool = False, **kw) -> cq.Workplane:
    """Parametric wrinkles (paper section 3) along the edges selected on the stack.

    The solid or shell the edges belong to is taken from the Workplane's context
    (``findSolid``), or from the first parent object holding faces; the result is a new
    Workplane holding the wrinkled shape (``newObject``). ``amplitude``, ``extent`` in mm,
    ``count`` wrinkles along the chain; see :func:`wrinkle_cq.api.parametric_wrinkle`.

    Example::

        import cadquery as cq
        import wrinkle_cq as wq

        shape = wq.to_cq(wq.read_step("fixtures/step/shoe_upper.step"))
        top = [cq.Edge(wq.edges_of(shape)[i]) for i in (3, 6, 9, 11)]  # indices as `inspect` lists
        wrinkled = cq.Workplane().add(shape).newObject(top).wrinkle(2.0, 10.0, 10)
    """
    from .api import parametric_wrinkle

    edges, base = _edges_and_base(self, "wrinkle")
    res = parametric_wrinkle(base, edges, amplitude, extent, count, side=side, decay=decay,
                             tolerance=tolerance, patch_only=patch_only, **kw)
    return self.newObject([res.shape])


def wrinkleEnergy(self, extent: float, strips: int = 30, beta: float | None = None, threshold: float | None = None,
                  sign: str = "alternate", side: str = "auto", **kw) -> cq.Workplane:
    """Surface-energy wrinkles (paper section 4) along the edges selected on the stack: strips
    by geodesics, Gauss-Bonnet K*, least-material paving, one half-wave per paving; see
    :func:`wrinkle_cq.api.energy_wrinkle`. Returns a new Workplane with the wrinkled shape
    (the input shape when no paving reaches the threshold).

    Example::

        mold = wq.to_cq(wq.read_step("fixtures/step/ellipsoid_mold.step"))
        rim = [cq.Edge(wq.edges_of(mold)[i]) for i in (2, 5, 8, 11)]
        wrinkled = cq.Workplane().add(mold).newObject(rim).wrinkleEnergy(15.0, 30, beta=0.05, threshold=0.1)
    """
    from .api import energy_wrinkle

    edges, base = _edges_and_base(self, "wrinkleEnergy")
    res = energy_wrinkle(base, edges, extent, strips, beta, threshold, sign=sign, side=side, **kw)
    return self.newObject([res.shape])


def flatten(self, cut=None, **kw) -> cq.Workplane:
    """Flat cutting pattern of the faces selected on the stack (or of the whole shape on it):
    a new Workplane holding the outline as closed polyline wires in the XY plane (mm); the
    :class:`wrinkle_cq.flatten.Pattern` (DXF export, distortion report) is its ``pattern``
    attribute. See :func:`wrinkle_cq.flatten.flatten`.

    Example::

        wp = cq.Workplane().add(wq.to_cq(wq.read_step("fixtures/step/shoe_upper.step"))).flatten(cut="auto")
        wp.pattern.dxf("upper.dxf")
    """
    from .errors import ShapeError
    from .flatten import flatten as _flatten
    from .io import faces_of

    sel = [o for o in self.vals() if isinstance(o, cq.Face)]
    if sel:
        base = self.findSolid(searchStack=False, searchParents=True) if self.parent is not None else None
        if base is None:
            raise ShapeError("the selected faces' shape was not found on the Workplane")
        all_faces = faces_of(base)
        idx = [next(i for i, f in enumerate(all_faces) if f.IsSame(s.wrapped)) for s in sel]
    else:
        shapes = [o for o in self.vals() if isinstance(o, cq.Shape) and o.Faces()]
        if not shapes:
            raise ShapeError("no faces on the Workplane to flatten")
        base, idx = shapes[0], None
    pat = _flatten(base, idx, cut=cut, **kw)
    wires = [cq.Wire.makePolygon([cq.Vector(float(x), float(y), 0.0) for x, y in loop], close=True)
             for loop in pat.outline]
    out = self.newObject(wires)
    out.pattern = pat
    return out


def _edges_and_base(wp, name):
    """The edges selected on the stack and the shape they belong to (the Workplane's solid,
    or the first parent object holding faces)."""
    from .errors import ShapeError

    self = wp
    edges = [o for o in self.vals() if isinstance(o, cq.Edge)]
    if not edges:
        raise ShapeError(f"select the boundary edges first (e.g. .edges(...)) before .{name}()")
    base = None
    try:
        base = self.findSolid(searchStack=False, searchParents=True)
    except ValueError:
        base = None
    if base is None:
        obj = self.parent
        while obj is not None and base is None:
            shapes = [v for v in obj.vals() if isinstance(v, cq.Shape) and v.Faces()]
            base = shapes[0] if shapes else None
            obj = obj.parent
    if base is None:
        raise ShapeError("no shape with faces found on the Workplane to wrinkle")
    return edges, base


def register() -> None:
    """Attach the methods to ``cq.Workplane`` (idempotent)."""
    for name, fn in (("wrinkle", wrinkle), ("wrinkleEnergy", wrinkleEnergy), ("flatten", flatten)):
        current = getattr(cq.Workplane, name, None)
        if current is None or getattr(current, "__module__", "") == __name__:
            setattr(cq.Workplane, name, fn)
