"""Where a wrinkle goes: the shell component that holds C, the boundary on it and the sides to
trace (:func:`prepare`); both operators start from the :class:`Setup` it returns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..errors import ParameterError, ShapeError
from ..geometry.boundary import Boundary, ProjectedBoundary
from ..geometry.shell import EdgeChain, Shell
from ..geometry.topology import replace_faces
from ..validation import check_number, positive
from .checks import check_shell
from .imprint import boundary_on
from .parametric import DECAYS

SIDES = ("auto", "left", "right", "both")  # which side(s) of C a wrinkle (or an offset) takes
METHODS = ("rk", "euler")  # geodesics by the lockstep DOP853 tracer, or the paper's Euler baseline


@dataclass
class Setup:
    """What both operators start from: ``full`` (the shell of the whole input, with C imprinted
    when C was given as a curve), ``shell`` (the connected component holding C, the one that is
    wrinkled; ``full`` itself when the input is one connected shell), ``b`` the boundary on it,
    ``chain`` C's edges in ``shell``'s indices (empty for a curve kept on the surface),
    ``input_chain`` the same in the input's indices (as ``inspect`` lists them), ``sides``, and
    ``curve`` (how a curve C was given and imprinted, for the report; None for edges)."""

    full: Any
    shell: Any
    b: Any
    chain: list
    input_chain: list
    sides: list
    curve: dict | None = None

    def whole(self, out):
        """The input with the wrinkled component ``out`` in place of the component, every other
        shell, solid and face kept unchanged (:func:`~wrinkle_cq.geometry.shell.replace_faces`)."""
        if self.shell is self.full:
            return out
        return replace_faces(self.full.shape, self.shell.faces, out)

    def open_ends_inside(self) -> tuple[bool, bool]:
        """For an open C given as a curve: whether each end lies inside the surface (not on the
        free boundary): the ends where the wrinkles fade out by default."""
        if self.curve is None or self.b.closed:
            return (False, False)
        return tuple(not f for f in self.curve["ends_on_free_boundary"])

    def tapers(self, taper, default: float) -> tuple[float, float]:
        """Taper lengths (mm) at C's two ends: ``taper`` at both ends of an open C, or (None) the
        ``default`` at each end that lies inside the surface (half of it at an end pulled back off
        the free boundary; capped at L/2), 0 elsewhere."""
        b = self.b
        if taper is not None:
            lam = check_number("taper", taper)
            if b.closed and lam > 0:
                raise ParameterError("taper is for the ends of an open C; this C is a closed loop")
            return (0.0, 0.0) if b.closed else (lam, lam)
        inside = self.open_ends_inside()
        pulled = self.curve.get("pulled_back", (0.0, 0.0)) if self.curve else (0.0, 0.0)
        # an end pulled back off the free boundary fades over half the default (it is nearly there)
        return tuple(
            min(default * (0.5 if p > 0 else 1.0), 0.5 * b.length) if k else 0.0 for k, p in zip(inside, pulled)
        )


def _boundary_faces(b) -> list[int]:
    """Faces C lies on (the faces of its edges, or those a projected curve landed on)."""
    if isinstance(b, Boundary):
        return sorted({f for e in b.chain.edges for f in b.shell.edge_faces[e]})
    return b.faces


def prepare(shape, edges, side, decay, tolerance, method, curve_tolerance=1.0, patch_only=False, extent=None) -> Setup:
    """Shell, boundary, chain and the sides to trace (shared checks); on an input of several
    shells or solids, the connected component that holds C. ``edges`` may also be a curve
    (:func:`~wrinkle_cq.wrinkle.imprint.curve_spec`): it is imprinted first, and ``side="auto"`` then
    means both sides."""
    full = Shell.of(shape)
    if decay not in DECAYS:
        raise ParameterError(f"decay must be one of {', '.join(DECAYS)}, got {decay!r}")
    if method not in METHODS:
        raise ParameterError(f"method must be 'rk' or 'euler', got {method!r}")
    positive("tolerance", tolerance)
    if full.n_faces == 0:
        raise ShapeError("the shape has no faces")
    full, b, curve = boundary_on(full, edges, curve_tolerance, None if extent is None else positive("extent", extent))
    given_as_curve = curve is not None
    if given_as_curve and side == "auto":
        side = "both"
    input_chain = [int(e) for e in b.chain.edges] if isinstance(b, Boundary) and not given_as_curve else []
    comp = full.component_of(_boundary_faces(b))
    shell = full
    if len(comp) < full.n_faces:  # several bodies: wrinkle the one C is on
        shell = full.subshell(comp)
        if isinstance(b, Boundary):
            sub = EdgeChain(
                tuple(shell.edge_index(full.edges[e]) for e in b.chain.edges), b.chain.forward, b.chain.closed
            )
            b = Boundary(shell, chain=sub)
        else:
            b = ProjectedBoundary(shell, b.wire, max_distance=1e-3)
    check_shell(shell)
    chain = list(b.chain.edges) if isinstance(b, Boundary) else []
    interior = [ei for ei in chain if len(shell.edge_faces[ei]) > 1]
    name = {c: i for c, i in zip(chain, input_chain)}
    if isinstance(b, Boundary):
        b.check_smooth(name)
    what = "the curve" if given_as_curve else f"edge {name.get(interior[0], interior[0])}" if interior else ""
    if (interior or isinstance(b, ProjectedBoundary)) and side != "both" and not (patch_only and given_as_curve):
        where = (
            f" (faces {[comp[f] for f in shell.edge_faces[interior[0]]]})" if interior and not given_as_curve else ""
        )
        raise ParameterError(
            f"{what} is interior{where}: a one-sided wrinkle there would tear the surface; use side='both'"
            + (" (or patch_only for a one-sided patch)" if given_as_curve else "")
        )
    if side == "both" and not interior and not isinstance(b, ProjectedBoundary):
        raise ParameterError("side='both' is for interior curves; this boundary is a free edge: use side='auto'")
    sides = ["left", "right"] if side == "both" else [side]
    return Setup(full, shell, b, chain, input_chain, sides, curve)
