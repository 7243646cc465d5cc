"""Picking the boundary curve C without edge indices.

Two choices a designer makes by eye, as functions of a :class:`~wrinkle_cq.geometry.shell.Shell` that
return an :class:`~wrinkle_cq.geometry.shell.EdgeChain` (edge indices), and as the ``cq.Workplane``
methods ``freeBoundary`` and ``chain`` (:mod:`wrinkle_cq.apps.plugin`):

* :func:`free_chain` -- one of the shape's free boundary chains (the top line, the lasting
  margin), chosen by its index as ``wrinkle-cq inspect`` lists them, by the extreme of its
  centroid along an axis (CadQuery's ``">Z"``/``"<Y"``), or by the point it passes nearest;
* :func:`chain_through` -- the whole chain an edge belongs to: the free chain of a free edge, or,
  for an interior edge, the edges that continue it smoothly (turning by at most
  :data:`SMOOTH_DEG` at each vertex, and only where the continuation is unique).

Faces and bodies are picked by the names the file gives them (:func:`faces_named`: a Rhino
object's name, a STEP product's or face's), and :class:`ChainSelection` holds a free chain and
the body it lies on in words, so that one job file serves a size run whose edge indices differ
from last to last (``free_chain = ">Z"``, ``body = "Last Upper R"``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import IndexOutOfRangeError, ParameterError, ShapeError
from ..geometry.curves import is_point
from ..geometry.shell import EdgeChain, Shell, chain_points

SMOOTH_DEG = 5.0  # an edge continues another when the tangent turns by at most this (deg)
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _direction(which: str) -> np.ndarray:
    """CadQuery's direction strings: ``">Z"`` (largest along +Z), ``"<X"``, ``">-Y"``..."""
    s = which.strip().upper()
    if len(s) < 2 or s[0] not in "<>":
        raise ParameterError(
            f"free chain {which!r}: expected an index, a direction such as '>Z' or '<X', or a point (x, y, z)"
        )
    sign = 1.0 if s[0] == ">" else -1.0
    axis = s[1:]
    if axis.startswith("-"):
        sign, axis = -sign, axis[1:]
    if axis not in _AXES:
        raise ParameterError(f"free chain {which!r}: the axis must be X, Y or Z")
    return sign * np.asarray(_AXES[axis])


def free_chain(shell: Shell, which: Any = None, faces: Sequence[int] | None = None) -> list[EdgeChain]:
    """The free boundary chain(s) of ``shell`` picked by ``which``.

    Parameters
    ----------
    shell : the shape's :class:`~wrinkle_cq.geometry.shell.Shell`
    which : None -- every free chain (in ``inspect``'s order); an int -- that chain of
        ``inspect``'s list; ``">Z"``, ``"<X"``, ``">-Y"`` ... -- the chain whose centroid (the
        length-weighted mean of its points) is farthest along (``>``) or against (``<``) the
        axis; a point ``(x, y, z)`` in mm -- the chain passing nearest to it.
    faces : face indices: only the free chains lying on these faces are candidates (and an
        index counts among them); None: every free chain

    Returns
    -------
    list of EdgeChain (one, unless ``which`` is None)

    Raises
    ------
    ShapeError : the shape has no free boundary, or two chains tie for a direction
    IndexOutOfRangeError, ParameterError : a bad ``which``
    """
    chains = shell.chains()
    if faces is not None:
        on = {int(f) for f in faces}
        chains = [c for c in chains if all(set(shell.edge_faces[e]) <= on for e in c.edges)]
        if not chains:
            raise ShapeError(f"faces {sorted(on)} have no free boundary of their own: select the edges of C instead")
    if not chains:
        raise ShapeError("the shape has no free boundary (it is closed): select the edges of C instead")
    if which is None:
        return chains
    if isinstance(which, (bool, np.bool_)):
        raise ParameterError(f"free chain {which!r}: expected an index, a direction such as '>Z', or a point")
    if isinstance(which, (int, np.integer)):
        if not 0 <= which < len(chains):
            raise IndexOutOfRangeError(
                f"free chain {which} out of range (the shape has {len(chains)} free chain(s): 0..{len(chains) - 1})"
            )
        return [chains[int(which)]]
    samples = [chain_points(shell, c) for c in chains]
    if isinstance(which, str):
        d = _direction(which)
        score = np.array([float(np.average(p @ d, weights=w)) for p, w in samples])
        order = np.argsort(-score)
        size = max(float(np.ptp(np.vstack([p for p, _ in samples]), axis=0).max()), 1e-9)
        if len(chains) > 1 and score[order[0]] - score[order[1]] <= 1e-6 * size:
            a, b = chains[order[0]], chains[order[1]]
            raise ShapeError(
                f"free chains with edges {list(a.edges)} and {list(b.edges)} are equally far along "
                f"{which!r}: pick one by index or by a point"
            )
        return [chains[int(order[0])]]
    try:
        p = np.asarray(which, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise ParameterError(
            f"free chain {which!r}: expected an index, a direction such as '>Z', or a point (x, y, z)"
        ) from None
    if not np.all(np.isfinite(p)):
        raise ParameterError(f"free chain point {which!r} is not finite")
    dist = [float(np.min(np.linalg.norm(pts - p, axis=1))) for pts, _ in samples]
    return [chains[int(np.argmin(dist))]]


def _end_tangents(shell: Shell, ei: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents of edge ``ei`` at its first and last vertex, both pointing along the edge
    from first to last (the forward orientation of :meth:`Shell.vertices`)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.gp import gp_Pnt, gp_Vec
    from OCP.TopAbs import TopAbs_FORWARD
    from OCP.TopoDS import TopoDS

    ad = BRepAdaptor_Curve(TopoDS.Edge_s(shell.edges[ei].Oriented(TopAbs_FORWARD)))
    out = []
    for t in (ad.FirstParameter(), ad.LastParameter()):
        p, v = gp_Pnt(), gp_Vec()
        ad.D1(t, p, v)
        d = np.array([v.X(), v.Y(), v.Z()])
        out.append(d / max(np.linalg.norm(d), 1e-300))
    return out[0], out[1]


def chain_through(shell: Shell, edges: Sequence[Any], max_turn: float = SMOOTH_DEG) -> EdgeChain:
    """The whole chain that ``edges`` (indices or edge objects, one connected chain) belong to.

    Free edges grow to their free chain (:meth:`Shell.chains`). Interior edges grow at each end
    vertex by the one edge there that continues the chain with a tangent turning by at most
    ``max_turn`` degrees; growth stops at a vertex with no such edge or more than one (a
    branch), at a free or degenerated edge, or when the chain closes.
    """
    start = shell.chain(edges)
    free = [e for e in start.edges if shell.is_free(e)]
    if free and len(free) != len(start.edges):
        raise ShapeError(f"edges {sorted(start.edges)} mix free and interior edges: select one kind")
    if free:
        return next(c for c in shell.chains() if start.edges[0] in c.edges)
    if start.closed:
        return start
    at: dict[int, list[int]] = {}
    for e in range(shell.n_edges):
        if not shell.is_degenerated(e):
            for v in set(shell.vertices(e)):
                at.setdefault(v, []).append(e)
    cos_max = np.cos(np.radians(max_turn))
    seq, fwd = list(start.edges), list(start.forward)

    def out_tangent(e: int, forward: bool, at_end: bool) -> np.ndarray:
        t0, t1 = _end_tangents(shell, e)
        t = t1 if at_end == forward else t0
        return t if forward else -t

    def grow(at_tail: bool) -> bool:
        e, f = (seq[-1], fwd[-1]) if at_tail else (seq[0], fwd[0])
        v0, v1 = shell.vertices(e)
        v = (v1 if f else v0) if at_tail else (v0 if f else v1)
        t = out_tangent(e, f, at_tail)  # the chain's direction at that end
        cands = []
        for c in at.get(v, []):
            if c in seq or shell.is_free(c) or shell.is_seam(c):
                continue
            c0, c1 = shell.vertices(c)
            cf = (c0 == v) if at_tail else (c1 == v)  # traversal direction along the chain
            tc = out_tangent(c, cf, not at_tail)
            if float(t @ tc) >= cos_max:
                cands.append((c, cf))
        if len(cands) != 1:
            return False
        c, cf = cands[0]
        if at_tail:
            seq.append(c)
            fwd.append(cf)
        else:
            seq.insert(0, c)
            fwd.insert(0, cf)
        return True

    while grow(True):
        pass
    closed = len(seq) > 1 and _shared_end(shell, seq, fwd)
    if not closed:
        while grow(False):
            pass
    return EdgeChain(tuple(seq), tuple(fwd), closed)


def _shared_end(shell: Shell, seq, fwd) -> bool:
    """True when the chain's last vertex is its first (a loop)."""
    a0, a1 = shell.vertices(seq[0])
    b0, b1 = shell.vertices(seq[-1])
    return (a0 if fwd[0] else a1) == (b1 if fwd[-1] else b0)


def faces_named(shell: Shell, meta, name: str) -> list[int]:
    """Indices of the faces of ``shell`` that the file names ``name`` (exactly, or ignoring case
    and surrounding blanks when nothing matches exactly): a Rhino object's name, a STEP face's or
    product's (``meta``: the file's :class:`~wrinkle_cq.io.metadata.Metadata`).

    Raises
    ------
    ParameterError : no face has that name (the names the file has are listed)
    """
    from ..io.inspection import face_metadata

    names = [None if fm is None else fm.name for fm in face_metadata(shell, meta)]
    hits = [i for i, n in enumerate(names) if n == name]
    if not hits:
        key = str(name).strip().casefold()
        hits = [i for i, n in enumerate(names) if n is not None and n.strip().casefold() == key]
    if not hits:
        known = sorted({n for n in names if n})
        raise ParameterError(
            f"no face or body is named {name!r}"
            + (f" (the file has: {', '.join(repr(n) for n in known)})" if known else " (the file names none)")
        )
    return hits


@dataclass(frozen=True)
class ChainSelection:
    """C given in words: the free chain ``which`` (as :func:`free_chain` takes it: an index, a
    direction such as ``">Z"``, or a point in mm) of the body named ``body`` (None: of the whole
    shape). :meth:`edges` turns it into edge indices once the shape is read."""

    which: Any
    body: str | None = None

    def edges(self, shape, meta=None) -> list[int]:
        """The chain's edge indices (as ``inspect`` lists them) on ``shape``; ``meta`` the file's
        names (needed for ``body``)."""
        shell = Shell.of(shape)
        faces = faces_named(shell, meta, self.body) if self.body is not None else None
        return list(free_chain(shell, self.which, faces)[0].edges)

    def describe(self) -> str:
        return f"free chain {self.which!r}" + (f" of {self.body!r}" if self.body is not None else "")

    def files(self) -> list:
        return []

    @staticmethod
    def from_job(v, base=None) -> dict:
        """A job's ``free_chain``: a direction such as ``">Z"``, a chain index or a point [x, y, z]
        (mm), as :attr:`~wrinkle_cq.apps.jobs.Job.curve` stores it (else a ParameterError)."""
        if isinstance(v, str) and v.strip():
            return {"free_chain": parse_which(v)}
        if isinstance(v, int) and not isinstance(v, bool) and v >= 0:
            return {"free_chain": v}
        if is_point(v):
            return {"free_chain": [float(c) for c in v]}
        raise ParameterError(f"must be a direction such as '>Z', a chain index or a point [x, y, z] (mm), got {v!r}")

    @classmethod
    def from_stored(cls, d: dict) -> ChainSelection:
        w = d["free_chain"]
        return cls(tuple(w) if isinstance(w, list) else w, d.get("body"))


def parse_which(text: str):
    """A free chain as written on a command line or in a job file: ``"2"`` (an index), ``">Z"``
    (a direction), ``"x,y,z"`` (a point, mm)."""
    t = str(text).strip()
    if t.lstrip("+-").isdigit():
        return int(t)
    if "," in t:
        try:
            return tuple(float(v) for v in t.split(","))
        except ValueError:
            raise ParameterError(f"free chain {text!r}: a point is three numbers x,y,z (mm)") from None
    return t


def resolve_words(shape, input_path, c=None, body: str | None = None, faces=None):
    """C and a face list given in words, turned into indices on ``shape`` as read from
    ``input_path`` (whose names are read only when a word needs them).

    ``c``: a :class:`ChainSelection` becomes its edge indices (anything else is returned as it
    is); ``body``: the faces of that name; ``faces``: indices and names mixed (a name stands for
    all its faces). Returns ``(c, faces)``; ``faces`` None when neither ``body`` nor ``faces``
    was given."""
    needs = (
        isinstance(c, ChainSelection)
        and c.body is not None
        or body is not None
        or any(isinstance(f, str) for f in faces or ())
    )
    if not needs and not isinstance(c, ChainSelection):
        return c, faces
    from ..io.formats import read_metadata

    shell = Shell(shape)
    meta = read_metadata(input_path) if needs else None
    if isinstance(c, ChainSelection):
        c = c.edges(shell, meta)
    if body is not None:
        faces = faces_named(shell, meta, body)
    elif faces is not None:
        out: list[int] = []
        for f in faces:
            for i in faces_named(shell, meta, f) if isinstance(f, str) else [int(f)]:
                if i not in out:
                    out.append(i)
        faces = out
    return c, faces
