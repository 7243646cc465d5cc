"""Sewing loose faces into shells, keeping the file's face order.

IGES files from surfacers (and some STEP files) hold faces that share no edges: each face
has its own copy of every boundary curve, a small gap apart. :func:`sew` joins such faces
with ``BRepBuilderAPI_Sewing`` so that neighbouring faces share their edges (one shell),
which is what the geodesics (crossing seams) and the splice (cutting and re-sewing) need.

* The tolerance is relative to the model by default: ``1e-4`` of its bounding-box
  diagonal (``DEFAULT_RELATIVE``); ``0`` keeps the shape as it is.
* Nothing changes unless sewing joins something: when the sewn shape has as many free
  edges as the input, the input is returned untouched (its edge indices stay the file's).
* Faces that already share edges but disagree in orientation (IGES patches often do) are
  reversed to agree with their body's first face (:func:`orient`): the same surfaces, with
  normals that no longer flip from patch to patch. ``0`` keeps this as the file has it too.
* Face order and indices stay those of the file: the shape is rebuilt with the same
  structure (compounds, solids, shells, faces in the same order), each face replaced by its
  sewn image; only the edge indices change (shared edges are now one edge).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Builder
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing
from OCP.TopAbs import TopAbs_COMPOUND, TopAbs_COMPSOLID, TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID
from OCP.TopoDS import TopoDS, TopoDS_Compound, TopoDS_Iterator, TopoDS_Shell, TopoDS_Solid

from ..errors import ParameterError
from .shell import Shell

DEFAULT_RELATIVE = 1e-4  # sewing tolerance as a fraction of the model's bounding-box diagonal


@dataclass
class SewReport:
    """What :func:`sew` did: ``tolerance`` used (mm; 0 = not asked), ``relative`` (the
    tolerance over the model size), ``sewn`` (whether the result differs from the input),
    and the free edges before and after."""

    tolerance: float
    relative: float | None
    sewn: bool
    free_edges_before: int | None  # None: not sewn (tolerance 0), not counted
    free_edges_after: int | None
    reoriented: int = 0  # faces reversed so that each body's faces agree (orient)

    def to_dict(self) -> dict:
        return asdict(self)


def model_size(shape) -> float:
    """Bounding-box diagonal of a shape (mm)."""
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box)
    return 0.0 if box.IsVoid() else float(np.sqrt(box.SquareExtent()))


def check_tolerance(tolerance) -> float | None:
    """A sewing tolerance as given by a user: None (relative default) or a number >= 0 mm."""
    if tolerance is None:
        return None
    try:
        t = float(tolerance)
    except (TypeError, ValueError):
        raise ParameterError(f"sew tolerance must be a number >= 0 mm, got {tolerance!r}") from None
    if not np.isfinite(t) or t < 0 or t > 1e6:
        raise ParameterError(f"sew tolerance must be between 0 and 1e6 mm (0: no sewing), got {tolerance}")
    return t


def _free_edge_count(shape) -> int:
    return len(Shell(shape).free_edges)


def _rebuild(shape, image):
    """``shape`` with the same structure, each face replaced by ``image(face)``; sub-shapes
    none of whose faces changed are kept as they are (the same TShape)."""
    kind = shape.ShapeType()
    if kind == TopAbs_FACE:
        return image(shape)
    builder = BRep_Builder()
    if kind in (TopAbs_COMPOUND, TopAbs_COMPSOLID):
        out = TopoDS_Compound()
        builder.MakeCompound(out)
    elif kind == TopAbs_SOLID:
        out = TopoDS_Solid()
        builder.MakeSolid(out)
    elif kind == TopAbs_SHELL:
        out = TopoDS_Shell()
        builder.MakeShell(out)
    else:  # wires, edges, vertices: nothing to sew
        return shape
    changed = False
    it = TopoDS_Iterator(shape)
    while it.More():
        child = it.Value()
        new = _rebuild(child, image)
        changed |= not new.IsSame(child) or new.Orientation() != child.Orientation()
        builder.Add(out, new)
        it.Next()
    if not changed:
        return shape
    out.Orientation(shape.Orientation())
    return out


def _edge_uses(shell, fi: int) -> dict:
    """{edge index: True if face fi uses the edge FORWARD} as the face uses it (the wire's and the
    face's orientation composed); seam edges (used both ways) are left out."""
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FORWARD
    from OCP.TopExp import TopExp_Explorer

    uses: dict = {}
    exp = TopExp_Explorer(shell.faces[fi], TopAbs_EDGE)
    while exp.More():
        e = exp.Current()
        k = shell.edge_index(e)
        fwd = e.Orientation() == TopAbs_FORWARD
        uses[k] = None if k in uses and uses[k] != fwd else fwd
        exp.Next()
    return {k: v for k, v in uses.items() if v is not None}


def orient(shape) -> tuple:
    """The faces of each connected component oriented alike, as sewing leaves them: a shared
    edge is used one way by one face and the other way by the other. IGES patches that arrive
    sharing edges often disagree, which flips their normals (and 'left' and 'right' of a curve)
    from one patch to the next. Breadth first from each component's first face; a component
    that cannot be oriented (a Moebius band) is left as it is.

    Returns ``(shape, flipped)``: the shape with the same structure and face order (the very
    same shape when nothing has to change) and the number of faces reversed."""
    shell = Shell(shape)
    uses = [_edge_uses(shell, fi) for fi in range(shell.n_faces)]
    flip = np.zeros(shell.n_faces, dtype=bool)
    for comp in shell.components:
        seen, todo, orientable = {comp[0]}, [comp[0]], True
        while todo:
            f = todo.pop()
            for ei, fwd_f in uses[f].items():
                for g in shell.edge_faces[ei]:
                    if g == f or ei not in uses[g]:
                        continue
                    # consistent when the two uses differ, each read through its face's flip
                    want = (fwd_f != flip[f]) == uses[g][ei]  # g must be flipped to differ
                    if g in seen:
                        orientable &= bool(want == flip[g])
                        continue
                    flip[g] = want
                    seen.add(g)
                    todo.append(g)
        if not orientable:
            flip[comp] = False
    if not flip.any():
        return shape, 0

    def image(face):
        i = shell.face_index(face)
        return TopoDS.Face_s(face.Reversed()) if flip[i] else face

    return _rebuild(shape, image), int(flip.sum())


def sew(shape, tolerance: float | None = None) -> tuple:
    """Sew the loose faces of ``shape`` (see the module docstring).

    Parameters
    ----------
    shape : TopoDS_Shape (any: compound of faces, shells, solids)
    tolerance : mm; None = ``DEFAULT_RELATIVE`` x the model size; 0 = do not sew

    Returns
    -------
    (shape, SewReport) : the sewn shape (or ``shape`` itself when nothing was joined)
    """
    tol = check_tolerance(tolerance)
    size = model_size(shape)
    if tol is None:
        tol = DEFAULT_RELATIVE * size
    rel = tol / size if size > 0 else None
    if tol <= 0:
        return shape, SewReport(0.0, 0.0, False, None, None)
    shape, flipped = orient(shape)
    out, report = _sew(shape, tol, rel)
    report.reoriented = flipped
    return out, report


def _sew(shape, tol: float, rel):
    before = _free_edge_count(shape)
    if before == 0:
        return shape, SewReport(tol, rel, False, 0, 0)
    sewing = BRepBuilderAPI_Sewing(tol)
    sewing.Add(shape)
    sewing.Perform()
    sewn = sewing.SewedShape()
    if sewn.IsNull():
        return shape, SewReport(tol, rel, False, before, before)

    def image(face):
        new = sewing.ModifiedSubShape(face)  # (``Modified`` answers for the top-level shapes only)
        if new.ShapeType() != TopAbs_FACE:  # (a face sewing dropped or split: keep the original)
            return face
        return TopoDS.Face_s(new)

    out = _rebuild(shape, image)
    after = _free_edge_count(out)
    if after >= before:
        return shape, SewReport(tol, rel, False, before, before)
    return out, SewReport(tol, rel, True, before, after)
