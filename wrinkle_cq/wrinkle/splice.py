"""Replacing the wrinkle region of a shell by the wrinkled patch, and sewing.

The region is cut out of the shell along its outer boundary (the geodesic offset curve at the
extent, and for an open C the two end geodesics) with ``BRepAlgoAPI_Splitter``; the faces on
C's side of the cut are dropped, the patch face is added, and ``BRepBuilderAPI_Sewing`` joins
it to the untouched faces (the displacement is zero on the cut, so the patch meets them there
within the fit accuracy). Faces outside the region are copied unchanged.
"""

from __future__ import annotations

from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.TopTools import TopTools_ListOfShape

from ..errors import GeometryError
from ..geometry.nearest import nearest_on_shell
from ..geometry.shell import Shell
from ..geometry.topology import faces_of


def _free_length(sh: Shell) -> float:
    """Total length (mm) of the free edges of a shell."""
    return sum(sh.edge_info(ei).length for ei in sh.free_edges)


def _valid(out, shell: Shell) -> bool:
    """Whether the spliced shape is valid (``BRepCheck_Analyzer``). An input that is not valid
    itself (sewn IGES often has faces whose wires touch within the sewing tolerance) is held to
    what the splice made: every face of the output that is not an input face must be valid."""
    if BRepCheck_Analyzer(out).IsValid():
        return True
    if BRepCheck_Analyzer(shell.shape).IsValid():
        return False
    from OCP.TopTools import TopTools_MapOfShape

    old = TopTools_MapOfShape()
    for f in shell.faces:
        old.Add(f)
    return all(BRepCheck_Analyzer(f).IsValid() for f in faces_of(out) if not old.Contains(f))


def region_faces(split: Shell, seeds: list[int], cut_edges: set[int]) -> list[int]:
    """Faces reached from the ``seeds`` faces without crossing a cut edge (breadth first)."""
    todo, seen = list(seeds), set(seeds)
    while todo:
        fi = todo.pop()
        for ei in split.face_edges[fi]:
            if ei in cut_edges:
                continue
            for g in split.edge_faces[ei]:
                if g not in seen:
                    seen.add(g)
                    todo.append(g)
    return sorted(seen)


class Split:
    """A shape split along edges (``BRepAlgoAPI_Splitter``, the edges as tools, ``fuzzy`` mm):
    ``shell`` the result, :meth:`images` the result's edge indices of an input or tool edge."""

    def __init__(self, shape, tools, fuzzy: float, what: str):
        sp = BRepAlgoAPI_Splitter()
        args, tl = TopTools_ListOfShape(), TopTools_ListOfShape()
        args.Append(shape)
        for e in tools:
            tl.Append(getattr(e, "wrapped", e))
        sp.SetArguments(args)
        sp.SetTools(tl)
        sp.SetFuzzyValue(fuzzy)
        sp.Build()
        if not sp.IsDone():
            raise GeometryError(f"{what} (splitter failed)")
        self._sp = sp
        self.shell = Shell(sp.Shape())

    def images(self, edge) -> list[int]:
        """Indices in :attr:`shell` of the pieces of ``edge`` (itself when it was not split)."""
        e0 = getattr(edge, "wrapped", edge)
        mod = self._sp.Modified(e0)
        found = (self.shell.find_edge(x) for x in (list(mod) if mod.Size() else [e0]))
        return [k for k in found if k is not None]


def splice(
    shell: Shell,
    boundary_edges: list[int],
    cut_edges_shapes: list,
    patch_faces,
    tolerance: float,
    region_area: float | None = None,
    seed_points=None,
):
    """The shell with the region (the faces on C's side of the cut) replaced by the patch
    face(s) (one, or a list: both sides of an interior C). ``region_area`` (mm², the area of
    the unwrinkled region): when given, a cut that does not close (the faces to drop cover
    more than 1.2 x that area) is refused instead of dropping untouched faces. ``seed_points``
    ((n, 3) mm, on C): the region's faces are also those holding these points (C given as a
    curve on the surface rather than edges).

    Returns ``(shape, removed)``: the sewn shape and the number of (split) faces removed.
    """
    cut = Split(
        shell.shape, cut_edges_shapes, max(1e-6, 0.1 * tolerance), "could not cut the wrinkle region out of the shell"
    )
    split = cut.shell
    # C's edges in the split shell: the seeds of the region
    seeds = {f for ei in boundary_edges for k in cut.images(shell.edges[ei]) for f in split.edge_faces[k]}
    cuts = {k for e in cut_edges_shapes for k in cut.images(e)}
    if seed_points is not None:
        fs, _, _, dist = nearest_on_shell(split, seed_points, within=max(1e-3, tolerance))
        seeds.update(int(f) for f, d in zip(fs, dist) if d <= max(1e-4, tolerance))
    if not seeds:
        raise GeometryError("the boundary curve was lost while cutting the region out of the shell")
    inside = region_faces(split, sorted(seeds), cuts)
    if len(inside) == split.n_faces:
        raise GeometryError("the cut does not separate the wrinkle region from the rest of the shell")
    if region_area is not None:
        dropped = sum(split.face_area(fi) for fi in inside)
        if dropped > 1.2 * region_area + 1e-6:
            raise GeometryError(
                f"the cut along the offset curve does not close: the faces it would replace cover "
                f"{dropped:.1f} mm², the wrinkle region {region_area:.1f} mm²; nothing replaced"
            )
    sew = BRepBuilderAPI_Sewing(max(2.0 * tolerance, 1e-4))
    for fi in range(split.n_faces):
        if fi not in inside:
            sew.Add(split.faces[fi])
    for pf in patch_faces if isinstance(patch_faces, (list, tuple)) else [patch_faces]:
        sew.Add(pf)
    sew.Perform()
    out = sew.SewedShape()
    if out.IsNull() or not _valid(out, shell):
        raise GeometryError("the sewn shell is not valid (BRepCheck_Analyzer)")
    # the patch must close the hole: new free boundary beyond C's own growth means a tear
    c_len = sum(shell.edge_info(ei).length for ei in boundary_edges)
    grown = _free_length(Shell(out)) - _free_length(shell)
    if grown > 0.5 * c_len + 10.0 * tolerance:
        raise GeometryError(
            f"the wrinkled patch did not sew to the shell: {grown:.1f} mm of new free boundary "
            f"(C is {c_len:.1f} mm long)"
        )
    return out, len(inside)
