"""rhino3dm Breps of any topology (trimmed curved faces, holes, seams, poles, shared edges),
built by writing openNURBS' binary archive record of an ``ON_Brep``; and such records read back.

rhino3dm's Python API builds only untrimmed faces (``Brep.CreateFromSurface``) and trimmed
planes (``Brep.CreateTrimmedPlane``): it has no trim, loop or edge constructors, and it does not
expose the trims' 2D curves. Every rhino3dm object, though, round-trips through ``Encode()`` /
``Decode()``: a dict whose ``"data"`` is the base64 of the object's openNURBS binary archive
record. :func:`build_brep` writes that record for an ``ON_Brep`` (the topology tables by hand,
the surfaces' and curves' own records as rhino3dm encodes them) and decodes it with
``rhino3dm.CommonObject.Decode``; :func:`parse_brep` reads such a record into its tables.
numpy and the standard library only; rhino3dm is imported when a Brep is built or read.
:mod:`wrinkle_cq.io.rhino` converts OCCT faces to these parts (:func:`wrinkle_cq.io.rhino.write_3dm`).

Archive layout (openNURBS ``opennurbs_archive.cpp``, ``opennurbs_brep_io.cpp``)
--------------------------------------------------------------------------
All numbers little-endian; ``int`` 4 bytes, ``double`` 8 bytes, ``bool``/``char`` 1 byte.

* A *chunk* is ``typecode (u32) | length (i64) | data``; for archive versions >= 50 the
  length is 8 bytes. Typecodes with ``TCODE_SHORT`` (0x80000000) carry a value instead of a
  length and have no data. Typecodes with ``TCODE_CRC`` (0x8000) end their data with a CRC-32
  (zlib's) of the chunk's *own* bytes: the bytes of nested chunks (their headers, data and
  CRCs) are not part of the parent's CRC. The length counts the CRC.
* An object record (``ON_BinaryArchive::WriteObject``)::

      TCODE_OPENNURBS_CLASS (0x00027FFA)
        TCODE_OPENNURBS_CLASS_UUID (0x0002FFFB): class uuid (16) + crc
        TCODE_OPENNURBS_CLASS_DATA (0x0002FFFC): the class's Write() + crc
        [TCODE_OPENNURBS_CLASS_USERDATA ...]
        TCODE_OPENNURBS_CLASS_END (0x80027FFF, short, value 0)

  ``Encode()`` of a rhino3dm object returns exactly this record.
* ``ON_Brep::Write`` (chunk version 3.3 for archives > 50)::

      char version (0x33)
      ON_CurveArray  m_C2   anonymous chunk: char 0x10, int count, per curve int 1 + record
      ON_CurveArray  m_C3   (same)
      ON_SurfaceArray m_S   (same)
      vertices, edges, trims, loops: anonymous chunk: char 0x10, int count, records
      faces: anonymous chunk: char 0x11 (0x12 for archives >= 70), int count, records,
             count uuids, [0x12: bool per-face colours]
      point bbox min, point bbox max
      render meshes: anonymous chunk, one char 0 per face
      analysis meshes: anonymous chunk, one char 0 per face
      int m_is_solid (0: unknown, recomputed)
      region topology: anonymous chunk int 1, int 1 (BeginWrite3dmAnonymousChunk(1)), bool 0

  with the records (``ON_BrepVertex::Write`` ... ``ON_BrepFace::Write``):

  - vertex: int index, point, int[] edges (a closed edge twice), double tolerance
  - edge: int index, int c3i, int proxy-reversed, interval proxy domain, int vi[2],
    int[] trims, double tolerance, interval domain
  - trim: int index, int c2i, interval proxy domain, int ei, int vi[2], int bRev3d,
    int type, int iso, int li, double tolerance[2], interval domain, char[8]
    (byte 0: proxy reversed), char[24] zero, double legacy 2d tol, double legacy 3d tol
  - loop: int index, int[] trims, int type, int fi
  - face: int index, int[] loops, int si, int bRev, int material channel

  (``int[]`` is ``int count`` then the ints; an interval two doubles; a point three.)

Conventions
-----------
* Lengths, points and tolerances are in model units (the unit of the file the Brep will go
  into); 2D trim curves are in the surface's (u, v) parameter space.
* Every edge uses its 3D curve's whole domain, in the curve's direction; every trim its 2D
  curve's whole domain, in the curve's direction (no proxy reversal, no sub-domains).
* A trim's ``reversed`` (openNURBS ``m_bRev3d``) is True when the trim runs against its edge:
  the trim starts at the edge's end vertex.
* Loops are ordered lists of trims whose 2D curves chain end to start (exactly: openNURBS'
  ``IsValid`` allows 1e-10 relative). An outer loop runs counter-clockwise in (u, v), an inner
  loop clockwise (openNURBS' definition; the loop type is written as given, the direction is
  the caller's: :func:`signed_area_uv`, :func:`check_parts`).
* Trim types (boundary, mated, seam, singular) and iso flags are computed from the topology
  and the 2D curves unless given, the iso flags by openNURBS' own rule (``IsValid`` compares).
* A face's ``reversed`` (``m_bRev``) is True when the face's normal is opposite to its
  surface's normal.

Size: one binary record, whose writer and reader mirror each other field by field (about 910
lines); split, a change to the layout would have two homes.
"""

from __future__ import annotations

import base64
import enum
import functools
import struct
import uuid as _uuid
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    import rhino3dm

__all__ = [
    "BrepTables",
    "Edge",
    "Face",
    "Iso",
    "Loop",
    "LoopType",
    "Trim",
    "TrimType",
    "Vertex",
    "brep_record",
    "build_brep",
    "check_parts",
    "parse_brep",
    "signed_area_uv",
]

# ----------------------------------------------------------------------------- typecodes

TCODE_SHORT = 0x80000000
TCODE_CRC = 0x8000
TCODE_ANONYMOUS_CHUNK = 0x40000000 | TCODE_CRC
TCODE_OPENNURBS_CLASS = 0x00020000 | 0x7FFA
TCODE_OPENNURBS_CLASS_UUID = 0x00020000 | TCODE_CRC | 0x7FFB
TCODE_OPENNURBS_CLASS_DATA = 0x00020000 | TCODE_CRC | 0x7FFC
TCODE_OPENNURBS_CLASS_END = 0x00020000 | TCODE_SHORT | 0x7FFF

#: ON_Brep's class id {60B5DBC5-E660-11d3-BFE4-0010830122F0}
ON_BREP_CLASS_ID = _uuid.UUID("60B5DBC5-E660-11d3-BFE4-0010830122F0")


class TrimType(enum.IntEnum):
    """``ON_BrepTrim::TYPE``."""

    unknown = 0
    boundary = 1  # the only trim of its edge
    mated = 2  # its edge has trims in other loops (a shared edge between faces)
    seam = 3  # another trim of the same loop uses the edge (closed surfaces)
    singular = 4  # a collapsed surface side (a pole): no edge, both ends one vertex
    crvonsrf = 5
    ptonsrf = 6
    slit = 7


class LoopType(enum.IntEnum):
    """``ON_BrepLoop::TYPE``."""

    unknown = 0
    outer = 1  # counter-clockwise in (u, v)
    inner = 2  # clockwise
    slit = 3
    crvonsrf = 4
    ptonsrf = 5


class Iso(enum.IntEnum):
    """``ON_Surface::ISO``: W/S/E/N: the trim lies on the surface domain's west (u = u0),
    south (v = v0), east (u = u1) or north (v = v1) side; x/y: constant u/v inside."""

    not_iso = 0
    x_iso = 1
    y_iso = 2
    W_iso = 3
    S_iso = 4
    E_iso = 5
    N_iso = 6


# ----------------------------------------------------------------------------- interface


@dataclass
class Vertex:
    """A Brep vertex: its 3D point and tolerance (model units; 0 = exact)."""

    point: Sequence[float]
    tolerance: float = 0.0


@dataclass
class Edge:
    """A Brep edge: ``curve`` indexes ``curves3d``; it runs over the curve's whole domain from
    vertex ``v0`` (at the curve's start) to ``v1`` (at its end; ``v0 == v1`` for a closed
    curve). ``tolerance``: the largest distance between the edge and its trims' images on
    their surfaces (model units; 0 = exact, as Rhino writes for exact edges)."""

    curve: int
    v0: int
    v1: int
    tolerance: float = 0.0


@dataclass
class Trim:
    """A Brep trim: ``curve`` indexes ``curves2d`` (used over its whole domain, in its own
    direction); ``edge`` indexes ``edges`` (-1 for a singular trim, which then needs
    ``vertex``); ``reversed``: the trim runs from the edge's end to its start (``m_bRev3d``);
    ``loop`` indexes ``loops``. ``type``: boundary (the edge's only trim), mated (the edge is
    shared with another loop), seam (another trim of the same loop uses the edge), singular
    (no edge); None to compute it from the topology. ``iso``: None to compute it from the 2D
    curve and the face's surface domain. ``tolerance``: openNURBS' ``m_tolerance[2]``, the 2D
    (u, v) tolerances of the trim against its edge (0 = exact)."""

    curve: int
    edge: int
    reversed: bool
    loop: int
    type: TrimType | None = None
    iso: Iso | None = None
    tolerance: tuple[float, float] = (0.0, 0.0)
    vertex: int | None = None  # singular trims only


@dataclass
class Loop:
    """A Brep loop of face ``face``: outer (counter-clockwise in uv) or inner (clockwise),
    its trims in order (each ending where the next starts)."""

    face: int
    type: LoopType
    trims: list[int]


@dataclass
class Face:
    """A Brep face on ``surfaces[surface]``, its loops (outer first); ``reversed``: the face's
    normal is opposite to the surface's."""

    surface: int
    loops: list[int]
    reversed: bool = False


# ----------------------------------------------------------------------------- writing


class _Writer:
    """Bytes of one chunk's own data (nested chunks are spliced in by :meth:`chunk` and do
    not count towards this chunk's CRC)."""

    def __init__(self):
        self.parts: list[tuple[bool, bytes]] = []  # (own bytes?, bytes)

    def raw(self, b: bytes):
        self.parts.append((True, bytes(b)))

    def char(self, v: int):
        self.raw(struct.pack("<B", v))

    def bool_(self, v: bool):
        self.char(1 if v else 0)

    def int_(self, *v: int):
        self.raw(struct.pack(f"<{len(v)}i", *v))

    def double(self, *v: float):
        self.raw(struct.pack(f"<{len(v)}d", *v))

    def int_array(self, a):
        self.int_(len(a), *[int(x) for x in a])

    def uuid(self, u: _uuid.UUID):
        self.raw(u.bytes_le)  # Data1 u32, Data2 u16, Data3 u16 little-endian, Data4 8 bytes

    def version(self, major: int, minor: int):
        self.char(16 * major + minor)

    def chunk(self, typecode: int, body: _Writer):
        self.parts.append((False, _chunk(typecode, body)))

    def record(self, b: bytes):
        """A whole nested chunk as bytes (an object record)."""
        self.parts.append((False, bytes(b)))

    def data(self, with_crc: bool) -> bytes:
        out = b"".join(b for _, b in self.parts)
        if with_crc:
            own = b"".join(b for mine, b in self.parts if mine)
            out += struct.pack("<I", zlib.crc32(own) & 0xFFFFFFFF)
        return out


def _chunk(typecode: int, body: _Writer) -> bytes:
    data = body.data(bool(typecode & TCODE_CRC))
    return struct.pack("<Iq", typecode, len(data)) + data


def _object_record(obj) -> bytes:
    """The openNURBS object record (TCODE_OPENNURBS_CLASS chunk) rhino3dm writes for ``obj``."""
    return base64.b64decode(obj.Encode()["data"])


def _curve2d(c) -> rhino3dm.NurbsCurve:
    if c.Dimension == 2:
        return c
    d = c.Duplicate()
    if not d.ChangeDimension(2):
        raise ValueError("a 2D trim curve could not be made two-dimensional")
    return d


# openNURBS' ON_ZERO_TOLERANCE, ON_SQRT_EPSILON, ON_EPSILON
_ZERO_TOLERANCE = 2.3283064365386962890625e-10
_SQRT_EPSILON = 1.490116119385e-8
_EPSILON = 2.2204460492503131e-16


def _parameter_tolerance(surface, d: int, t: float) -> tuple[float, float]:
    """openNURBS' ``GetParameterTolerance(dir, t)`` of ``surface``: the parameter interval
    around ``t`` that counts as ``t`` (an ON_NurbsSurface measures it on its first or last
    span when ``t`` lies in one)."""
    dom = surface.Domain(d)
    t0, t1 = dom.T0, dom.T1
    knots = getattr(surface, "KnotsU" if d == 0 else "KnotsV", None)
    if knots is not None:
        order, count = (
            surface.OrderU if d == 0 else surface.OrderV,
            surface.Points.CountU if d == 0 else surface.Points.CountV,
        )
        if t < knots[order - 1]:
            t1 = knots[order - 1]
        elif t > knots[count - 2]:
            t0 = knots[count - 2]
    t = min(max(t, t0), t1)
    dt = (t1 - t0) * 8.0 * _SQRT_EPSILON + (abs(t0) + abs(t1)) * _EPSILON
    if dt >= t1 - t0:
        dt = 0.5 * (t1 - t0)
    return t - dt, t + dt


def _is_linear(c, pts: np.ndarray, tolerance: float) -> bool:
    """openNURBS' ``ON_NurbsCurve::IsLinear(tolerance)`` of a curve with Euclidean control
    points ``pts`` (n, 2)."""
    order, n = c.Order, len(pts)
    knots = c.Knots
    k = [knots[i] for i in range(len(knots))]
    if not (k[0] == k[order - 2] and k[n - 1] == k[order + n - 3]):  # not clamped
        return False
    a, b = pts[0], pts[-1]
    d = b - a
    dd = float(d @ d)
    if not dd > 0:
        return False
    if n == 2:
        return True
    if not tolerance > 0:
        tolerance = _ZERO_TOLERANCE
    d = d / dd
    t0 = 0.0
    for p in pts[1:-1]:
        v0, v1 = p - a, p - b
        if v0 @ v0 <= v1 @ v1:
            t = float(v0 @ d)
            if t < -0.01:
                return False
        else:
            t = 1.0 + float(v1 @ d)
            if t > 1.01:
                return False
        q = (1.0 - t) * a + t * b
        if np.sum((p - q) ** 2) > tolerance * tolerance:
            return False
        if t > t0 and t0 < 1.0:
            t0 = min(t, 1.0)
        if not (t0 <= t <= 1.0) and not np.linalg.norm(q - ((1.0 - t0) * a + t0 * b)) <= tolerance:
            return False
    return True


def _iso(c2, surface) -> Iso:
    """The iso flag of 2D curve ``c2`` on ``surface`` as openNURBS computes it
    (``ON_Surface::IsIsoparametric``, which ``IsValid`` compares with the trim's flag): the
    control points' box within a parameter tolerance of a side (W/S/E/N) or of one u or v
    (x/y), and the curve a straight line."""
    if not hasattr(c2, "Points"):  # a LineCurve, ArcCurve, PolyCurve...: its NURBS form
        c2 = c2.ToNurbsCurve()
    cvs = c2.Points
    pts = np.array([[q.X, q.Y, q.W] for q in (cvs[i] for i in range(len(cvs)))])
    if c2.IsRational:  # rhino3dm's control points are homogeneous
        pts[:, :2] /= pts[:, 2:3]
    pts = pts[:, :2]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ds, dt = hi - lo
    (s0, s1), (t0, t1) = [(surface.Domain(d).T0, surface.Domain(d).T1) for d in (0, 1)]
    stol, ttol = (s1 - s0) / 32.0, (t1 - t0) / 32.0
    iso = Iso.not_iso
    if s0 < s1 and t0 < t1 and (ds <= stol or dt <= ttol):
        if ds * (t1 - t0) <= dt * (s1 - s0):  # u = constant?
            if hi[0] <= s0 + stol:
                a, b = _parameter_tolerance(surface, 0, s0)
                iso = Iso.W_iso if a <= lo[0] and hi[0] <= b else iso
            elif lo[0] >= s1 - stol:
                a, b = _parameter_tolerance(surface, 0, s1)
                iso = Iso.E_iso if a <= lo[0] and hi[0] <= b else iso
            if iso == Iso.not_iso and (s0 < hi[0] or lo[0] < s1):
                a, b = _parameter_tolerance(surface, 0, 0.5 * (lo[0] + hi[0]))
                iso = Iso.x_iso if a <= lo[0] and hi[0] <= b else iso
        else:  # v = constant? (openNURBS' comparisons, strict on the low side)
            if hi[1] <= t0 + ttol:
                a, b = _parameter_tolerance(surface, 1, t0)
                iso = Iso.S_iso if a < lo[1] and hi[1] <= b else iso
            elif lo[1] >= t1 - ttol:
                a, b = _parameter_tolerance(surface, 1, t1)
                iso = Iso.N_iso if a < lo[1] and hi[1] <= b else iso
            if iso == Iso.not_iso and (t0 < hi[0] or lo[0] < t1):  # (sic: openNURBS tests x here)
                a, b = _parameter_tolerance(surface, 1, 0.5 * (lo[1] + hi[1]))
                iso = Iso.y_iso if a < lo[1] and hi[1] <= b else iso
    if iso != Iso.not_iso:
        across, along = (ds, dt) if iso in (Iso.x_iso, Iso.W_iso, Iso.E_iso) else (dt, ds)
        tol = _ZERO_TOLERANCE if across < _ZERO_TOLERANCE and _ZERO_TOLERANCE * 1024.0 <= along else across
        if not _is_linear(c2, pts, tol):
            iso = Iso.not_iso
    return iso


def _as(cls, x):
    if isinstance(x, cls):
        return x
    if isinstance(x, dict):
        return cls(**x)
    return cls(*x)


def _normalise(curves2d, vertices, edges, trims, loops, faces):
    """The parts as dataclasses (from dataclasses, dicts or tuples), the 2D curves of
    dimension 2."""
    return (
        [_curve2d(c) for c in curves2d],
        [_as(Vertex, v) for v in vertices],
        [_as(Edge, e) for e in edges],
        [_as(Trim, t) for t in trims],
        [_as(Loop, lp) for lp in loops],
        [_as(Face, f) for f in faces],
    )


def _trim_types(trims: Sequence[Trim]) -> list[TrimType]:
    """Each trim's type: as given, else singular (no edge), seam (another trim of its loop
    uses its edge), mated (a trim of another loop does), or boundary."""
    users: dict[int, list[Trim]] = {}
    for t in trims:
        users.setdefault(t.edge, []).append(t)
    out = []
    for t in trims:
        if t.type is not None:
            out.append(TrimType(t.type))
        elif t.edge < 0:
            out.append(TrimType.singular)
        else:
            others = [o for o in users[t.edge] if o is not t]
            out.append(
                TrimType.seam
                if any(o.loop == t.loop for o in others)
                else TrimType.mated
                if others
                else TrimType.boundary
            )
    return out


def _bbox(surfaces, curves3d):
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in list(surfaces) + list(curves3d):
        bb = g.GetBoundingBox()
        lo = np.minimum(lo, [bb.Min.X, bb.Min.Y, bb.Min.Z])
        hi = np.maximum(hi, [bb.Max.X, bb.Max.Y, bb.Max.Z])
    return lo, hi


@functools.lru_cache(maxsize=1)
def _envelope() -> tuple:
    import rhino3dm

    d = rhino3dm.LineCurve(rhino3dm.Point3d(0, 0, 0), rhino3dm.Point3d(1, 0, 0)).Encode()
    return tuple((k, v) for k, v in d.items() if k != "data")


def _encode_envelope() -> dict:
    """The ``Encode()`` dict less its ``data`` (this rhino3dm's archive versions)."""
    return dict(_envelope())


class _CrossReferences(NamedTuple):
    """What ``ON_Brep``'s tables list that the parts leave implicit: each vertex's edges (a
    closed edge twice, as ``ON_Brep::NewEdge`` lists it), each edge's trims, each trim's face."""

    vertex_edges: list[list[int]]
    edge_trims: list[list[int]]
    trim_face: dict[int, int]


def _cross_references(vertices, edges, trims, loops) -> _CrossReferences:
    """The :class:`_CrossReferences` of the parts; ValueError for a trim that a loop lists but
    that names another loop."""
    v_edges: list[list[int]] = [[] for _ in vertices]
    for ei, e in enumerate(edges):
        v_edges[e.v0].append(ei)
        v_edges[e.v1].append(ei)  # a closed edge is listed twice, as ON_Brep::NewEdge does
    e_trims: list[list[int]] = [[] for _ in edges]
    for ti, t in enumerate(trims):
        if t.edge >= 0:
            e_trims[t.edge].append(ti)
    trim_face = {}
    for li, lp in enumerate(loops):
        for ti in lp.trims:
            if trims[ti].loop != li:
                raise ValueError(f"trim {ti} is listed in loop {li} but says loop {trims[ti].loop}")
            trim_face[ti] = lp.face
    return _CrossReferences(v_edges, e_trims, trim_face)


def _curve_array(curves) -> _Writer:
    """An ``ON_CurveArray`` (or ``ON_SurfaceArray``): version 1.0, the count, per object 1 and its record."""
    w = _Writer()
    w.version(1, 0)
    w.int_(len(curves))
    for c in curves:
        w.int_(1)
        w.record(_object_record(c))
    return w


def _table(records) -> _Writer:
    """A topology table: version 1.0, the count, then each record's writer ``write(w)``."""
    w = _Writer()
    w.version(1, 0)
    w.int_(len(records))
    for write in records:
        write(w)
    return w


def _vertex_writer(vi: int, v: Vertex, v_edges: list[int]):
    """``ON_BrepVertex::Write`` of vertex ``vi``, whose edges are ``v_edges``."""

    def write(w):
        w.int_(vi)
        w.double(*[float(x) for x in v.point])
        w.int_array(v_edges)
        w.double(v.tolerance)

    return write


def _edge_writer(ei: int, e: Edge, curve, e_trims: list[int]):
    """``ON_BrepEdge::Write`` of edge ``ei`` over the whole of its 3D ``curve``, its trims ``e_trims``."""
    dom = curve.Domain

    def write(w):
        w.int_(ei, e.curve, 0)  # index, c3i, proxy curve not reversed
        w.double(dom.T0, dom.T1)  # proxy domain: the whole curve
        w.int_(e.v0, e.v1)
        w.int_array(e_trims)
        w.double(e.tolerance)
        w.double(dom.T0, dom.T1)  # the edge's domain

    return write


def _trim_writer(ti: int, t: Trim, c2, edges: Sequence[Edge], trim_type: TrimType, surface_of):
    """``ON_BrepTrim::Write`` of trim ``ti`` over the whole of its 2D curve ``c2``, of type
    ``trim_type``; ``surface_of(ti)``: the surface of its face (asked for the iso flag when the
    trim gives none). ValueError for a singular trim without its vertex."""
    dom = c2.Domain
    if t.edge >= 0:
        e = edges[t.edge]
        vi = (e.v1, e.v0) if t.reversed else (e.v0, e.v1)
    else:
        if t.vertex is None:
            raise ValueError(f"singular trim {ti} needs its vertex")
        vi = (t.vertex, t.vertex)
    iso = t.iso
    if iso is None:
        iso = _iso(c2, surface_of(ti))

    def write(w):
        w.int_(ti, t.curve)
        w.double(dom.T0, dom.T1)  # proxy domain
        w.int_(t.edge, vi[0], vi[1], 1 if t.reversed else 0, int(trim_type), int(iso), t.loop)
        w.double(float(t.tolerance[0]), float(t.tolerance[1]))
        w.double(dom.T0, dom.T1)  # the trim's domain
        w.raw(bytes(8))  # byte 0: proxy curve reversed (no)
        w.raw(bytes(24))  # reserved
        w.double(0.0, 0.0)  # m__legacy_2d_tol, m__legacy_3d_tol (as Rhino writes them)

    return write


def _loop_writer(li: int, lp: Loop):
    """``ON_BrepLoop::Write`` of loop ``li``."""

    def write(w):
        w.int_(li)
        w.int_array(lp.trims)
        w.int_(int(lp.type), lp.face)

    return write


def _face_table(faces: Sequence[Face], archive3dm: int) -> _Writer:
    """The face table: version 1.1 (1.2 with the per-face colours flag for archives >= 70),
    the faces' records (``ON_BrepFace::Write``), their ids (nil)."""
    face_minor = 2 if archive3dm >= 70 else 1
    fw = _Writer()
    fw.version(1, face_minor)
    fw.int_(len(faces))
    for fi, f in enumerate(faces):
        fw.int_(fi)
        fw.int_array(f.loops)
        fw.int_(f.surface, 1 if f.reversed else 0, 0)  # si, bRev, material channel
    for _ in faces:
        fw.uuid(_uuid.UUID(int=0))  # face ids: nil
    if face_minor >= 2:
        fw.bool_(False)  # no per-face colours
    return fw


def _no_meshes(faces) -> _Writer:
    """A cached-mesh table (render or analysis) with no mesh for any face."""
    m = _Writer()
    for _ in faces:
        m.char(0)  # no cached mesh
    return m


def _region_topology() -> _Writer:
    """The (absent) region topology chunk of archives > 50."""
    rt = _Writer()
    rt.int_(1, 1)  # BeginWrite3dmAnonymousChunk(1): int major 1, int minor 1 (the reader needs >= 1)
    rt.bool_(False)  # no region topology
    return rt


def _class_record(data: _Writer) -> bytes:
    """The TCODE_OPENNURBS_CLASS record of an ``ON_Brep`` whose ``Write()`` is ``data``."""
    uid = _Writer()
    uid.uuid(ON_BREP_CLASS_ID)
    cls = _Writer()
    cls.chunk(TCODE_OPENNURBS_CLASS_UUID, uid)
    cls.chunk(TCODE_OPENNURBS_CLASS_DATA, data)
    cls.record(struct.pack("<Iq", TCODE_OPENNURBS_CLASS_END, 0))
    return _chunk(TCODE_OPENNURBS_CLASS, cls)


def brep_record(surfaces, curves3d, curves2d, vertices, edges, trims, loops, faces, archive3dm: int = 60) -> bytes:
    """The openNURBS object record of the ``ON_Brep`` made of these parts (see
    :func:`build_brep` for the arguments); ``archive3dm``: the archive version that the record
    is written for (the ``"archive3dm"`` of the ``Encode()`` dict it goes into)."""
    curves2d, vertices, edges, trims, loops, faces = _normalise(curves2d, vertices, edges, trims, loops, faces)
    refs = _cross_references(vertices, edges, trims, loops)
    types = _trim_types(trims)
    lo, hi = _bbox(surfaces, curves3d)

    data = _Writer()
    data.version(3, 3 if archive3dm > 50 else 2)
    data.chunk(TCODE_ANONYMOUS_CHUNK, _curve_array(curves2d))
    data.chunk(TCODE_ANONYMOUS_CHUNK, _curve_array(curves3d))
    data.chunk(TCODE_ANONYMOUS_CHUNK, _curve_array(surfaces))
    vertex_records = [_vertex_writer(i, v, refs.vertex_edges[i]) for i, v in enumerate(vertices)]
    data.chunk(TCODE_ANONYMOUS_CHUNK, _table(vertex_records))
    edge_records = [_edge_writer(i, e, curves3d[e.curve], refs.edge_trims[i]) for i, e in enumerate(edges)]
    data.chunk(TCODE_ANONYMOUS_CHUNK, _table(edge_records))

    def surface_of(ti):
        return surfaces[faces[refs.trim_face[ti]].surface]

    trim_records = [_trim_writer(i, t, curves2d[t.curve], edges, types[i], surface_of) for i, t in enumerate(trims)]
    data.chunk(TCODE_ANONYMOUS_CHUNK, _table(trim_records))
    data.chunk(TCODE_ANONYMOUS_CHUNK, _table([_loop_writer(i, lp) for i, lp in enumerate(loops)]))
    data.chunk(TCODE_ANONYMOUS_CHUNK, _face_table(faces, archive3dm))
    data.double(*lo, *hi)
    for _mesh_kind in ("render", "analysis"):
        data.chunk(TCODE_ANONYMOUS_CHUNK, _no_meshes(faces))
    data.int_(0)  # m_is_solid: unknown (Rhino computes it when asked)
    if archive3dm > 50:
        data.chunk(TCODE_ANONYMOUS_CHUNK, _region_topology())
    return _class_record(data)


def signed_area_uv(curves) -> float:
    """Signed area (shoelace, uv units squared) enclosed by a chain of rhino3dm 2D curves,
    sampled (8 points a span, at least 16 a curve): > 0 counter-clockwise."""
    pts = []
    for c in curves:
        d = c.Domain
        n = max(16, 8 * c.SpanCount) if hasattr(c, "SpanCount") else 64
        for x in np.linspace(d.T0, d.T1, n, endpoint=False):
            p = c.PointAt(x)
            pts.append((p.X, p.Y))
    if len(pts) < 3:
        return 0.0
    p = np.array(pts)
    q = np.roll(p, -1, axis=0)
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))


def check_parts(surfaces, curves3d, curves2d, vertices, edges, trims, loops, faces, tolerance: float) -> list[str]:
    """Geometric problems of the parts that rhino3dm's ``IsValid`` does not look for (it checks
    the topology): each edge's curve must start and end at its vertices, each trim's start
    mapped onto its face's surface must be its start vertex, within ``tolerance`` plus the
    vertex's and edge's own tolerances (model units); outer loops must run counter-clockwise
    in (u, v), inner loops clockwise. Returns one line per problem (empty: none found). Not
    checked: that an edge follows its trims between its ends (rhino3dm has no closest-point
    query; compare samples yourself)."""
    curves2d, vertices, edges, trims, loops, faces = _normalise(curves2d, vertices, edges, trims, loops, faces)
    out = []

    def dist(p, q):
        return float(np.linalg.norm(np.subtract([p.X, p.Y, p.Z], q)))

    for ei, e in enumerate(edges):
        c = curves3d[e.curve]
        for end, vi in ((c.PointAtStart, e.v0), (c.PointAtEnd, e.v1)):
            d = dist(end, vertices[vi].point)
            if d > tolerance + vertices[vi].tolerance + e.tolerance:
                out.append(f"edge {ei}: its curve's end is {d:.3g} from vertex {vi}")
    loop_face = {li: lp.face for li, lp in enumerate(loops)}
    for ti, t in enumerate(trims):
        surf = surfaces[faces[loop_face[t.loop]].surface]
        uv = curves2d[t.curve].PointAtStart
        p = surf.PointAt(uv.X, uv.Y)
        if t.edge >= 0:
            e = edges[t.edge]
            vi, etol = (e.v1 if t.reversed else e.v0), e.tolerance
        else:
            vi, etol = t.vertex, 0.0
        d = dist(p, vertices[vi].point)
        if d > tolerance + vertices[vi].tolerance + etol:
            out.append(f"trim {ti}: its start on the surface is {d:.3g} from its vertex {vi}")
    for li, lp in enumerate(loops):
        a = signed_area_uv([curves2d[trims[ti].curve] for ti in lp.trims])
        if lp.type == LoopType.outer and not a > 0:
            out.append(f"loop {li}: an outer loop running clockwise in (u, v) (area {a:.3g})")
        if lp.type == LoopType.inner and not a < 0:
            out.append(f"loop {li}: an inner loop running counter-clockwise in (u, v) (area {a:.3g})")
    return out


def build_brep(
    surfaces, curves3d, curves2d, vertices, edges, trims, loops, faces, check_tolerance: float | None = None
) -> rhino3dm.Brep:
    """A ``rhino3dm.Brep`` made of these parts (model units throughout).

    Parameters
    ----------
    surfaces : list of rhino3dm.NurbsSurface (or any rhino3dm Surface)
    curves3d : list of rhino3dm.NurbsCurve (3D edge curves; any rhino3dm Curve)
    curves2d : list of rhino3dm.NurbsCurve, the trims' curves in their surface's (u, v) space
        (3D curves with z = 0 are made two-dimensional)
    vertices : list of :class:`Vertex` or ``(point, tolerance)``
    edges : list of :class:`Edge` or ``(curve3d, v0, v1, tolerance)``
    trims : list of :class:`Trim` or ``(curve2d, edge, reversed, loop, type, iso, tolerance)``
    loops : list of :class:`Loop` or ``(face, type, [trims])``
    faces : list of :class:`Face` or ``(surface, [loops], reversed)``

    check_tolerance : if given, :func:`check_parts` first (vertices against edge and trim
        ends within this distance, loop directions); ValueError on a problem

    Returns the decoded Brep; check ``IsValid`` (the property ``IsValidWithLog`` gives
    ``(ok, log)``): the topology is written as given, and rhino3dm's validity check is
    topological. Raises ValueError if rhino3dm cannot decode the record.
    """
    if check_tolerance is not None:
        problems = check_parts(surfaces, curves3d, curves2d, vertices, edges, trims, loops, faces, check_tolerance)
        if problems:
            raise ValueError("the Brep's parts do not fit: " + "; ".join(problems))
    import rhino3dm

    env = _encode_envelope()
    rec = brep_record(
        surfaces, curves3d, curves2d, vertices, edges, trims, loops, faces, archive3dm=int(env.get("archive3dm", 60))
    )
    d = dict(env)
    d["data"] = base64.b64encode(rec).decode("ascii")
    brep = rhino3dm.CommonObject.Decode(d)
    if not isinstance(brep, rhino3dm.Brep):
        raise ValueError(f"rhino3dm did not decode the Brep record (got {type(brep).__name__})")
    return brep


# ----------------------------------------------------------------------------- reading


class _Reader:
    def __init__(self, b: bytes, pos: int = 0, end: int | None = None):
        self.b, self.pos, self.end = b, pos, len(b) if end is None else end

    def take(self, n: int) -> bytes:
        if self.pos + n > self.end:
            raise ValueError("read past the end of a chunk")
        out = self.b[self.pos : self.pos + n]
        self.pos += n
        return out

    def char(self) -> int:
        return self.take(1)[0]

    def int_(self, n: int = 1):
        v = struct.unpack(f"<{n}i", self.take(4 * n))
        return v[0] if n == 1 else list(v)

    def double(self, n: int = 1):
        v = struct.unpack(f"<{n}d", self.take(8 * n))
        return v[0] if n == 1 else list(v)

    def int_array(self) -> list[int]:
        n = self.int_()
        return self.int_(n) if n > 1 else ([self.int_()] if n == 1 else [])

    def chunk(self, expect: int | None = None) -> tuple[int, _Reader, bytes]:
        """The next chunk: (typecode, a reader over its data less the CRC, its whole bytes)."""
        start = self.pos
        tc, length = struct.unpack("<Iq", self.take(12))
        if expect is not None and tc != expect:
            raise ValueError(f"chunk typecode {tc:#x}, expected {expect:#x}")
        if tc & TCODE_SHORT:
            return tc, _Reader(self.b, self.pos, self.pos), self.b[start : self.pos]
        data_start = self.pos
        self.take(length)
        end = self.pos - (4 if tc & TCODE_CRC else 0)
        return tc, _Reader(self.b, data_start, end), self.b[start : self.pos]


@dataclass
class BrepTables:
    """An ``ON_Brep`` record read back: its geometry (decoded rhino3dm objects) and tables in
    :func:`build_brep`'s terms, plus the raw fields not in that interface (``extra``)."""

    surfaces: list
    curves3d: list
    curves2d: list
    vertices: list[Vertex]
    edges: list[Edge]
    trims: list[Trim]
    loops: list[Loop]
    faces: list[Face]
    extra: dict = field(default_factory=dict)


def _record_of(brep_or_record) -> tuple[dict, bytes]:
    """The ``Encode()`` envelope (the dict less ``data``; rhino3dm's defaults for bare bytes)
    and the record's bytes of a ``rhino3dm.Brep``, an ``Encode()`` dict or bytes."""
    import rhino3dm

    if isinstance(brep_or_record, rhino3dm.Brep):
        brep_or_record = brep_or_record.Encode()
    env = {"version": 10000, "archive3dm": 60, "opennurbs": 0}
    if isinstance(brep_or_record, dict):
        env = {k: v for k, v in brep_or_record.items() if k != "data"}
        raw = base64.b64decode(brep_or_record["data"])
    else:
        raw = bytes(brep_or_record)
    return env, raw


def _brep_data(raw: bytes) -> tuple[_Reader, tuple[int, int]]:
    """A reader over the ``ON_Brep::Write`` data of record ``raw`` past its version byte, and
    that version; ValueError for another class or a chunk version other than 3.x."""
    top = _Reader(raw)
    _, cls, _ = top.chunk(TCODE_OPENNURBS_CLASS)
    _, uid, _ = cls.chunk(TCODE_OPENNURBS_CLASS_UUID)
    if _uuid.UUID(bytes_le=uid.take(16)) != ON_BREP_CLASS_ID:
        raise ValueError("not an ON_Brep record")
    _, data, _ = cls.chunk(TCODE_OPENNURBS_CLASS_DATA)
    v = data.char()
    if v >> 4 != 3:
        raise ValueError(f"ON_Brep chunk version {v >> 4}.{v & 15} is not 3.x")
    return data, (v >> 4, v & 15)


def _read_objects(data: _Reader, env: dict) -> list:
    """An ``ON_CurveArray`` / ``ON_SurfaceArray`` chunk: its objects decoded by rhino3dm (None
    where the array holds none)."""
    import rhino3dm

    _, r, _ = data.chunk(TCODE_ANONYMOUS_CHUNK)
    r.char()
    out = []
    for _ in range(r.int_()):
        if r.int_() != 1:
            out.append(None)
            continue
        _, _, rec = r.chunk(TCODE_OPENNURBS_CLASS)
        d = dict(env)
        d["data"] = base64.b64encode(rec).decode("ascii")
        out.append(rhino3dm.CommonObject.Decode(d))
    return out


def _read_table(data: _Reader) -> tuple[_Reader, int, int]:
    """A topology table's chunk: (a reader over its records, their count, its version byte)."""
    _, r, _ = data.chunk(TCODE_ANONYMOUS_CHUNK)
    ver = r.char()
    return r, r.int_(), ver


def _read_vertices(data: _Reader) -> tuple[list[Vertex], list[dict]]:
    """The vertex table: the vertices and their raw fields (index, edges)."""
    vertices, raw_v = [], []
    r, n, _ = _read_table(data)
    for _ in range(n):
        idx, p, ei, tol = r.int_(), r.double(3), r.int_array(), r.double()
        vertices.append(Vertex(tuple(p), tol))
        raw_v.append({"index": idx, "edges": ei})
    return vertices, raw_v


def _read_edges(data: _Reader) -> tuple[list[Edge], list[dict]]:
    """The edge table: the edges and their raw fields (index, proxy, trims, domain)."""
    edges, raw_e = [], []
    r, n, _ = _read_table(data)
    for _ in range(n):
        idx, c3i, prev = r.int_(3)
        pdom = r.double(2)
        vi = r.int_(2)
        ti = r.int_array()
        tol = r.double()
        dom = r.double(2)
        edges.append(Edge(c3i, vi[0], vi[1], tol))
        raw_e.append({"index": idx, "proxy_reversed": prev, "proxy_domain": pdom, "trims": ti, "domain": dom})
    return edges, raw_e


def _read_trims(data: _Reader) -> tuple[list[Trim], list[dict]]:
    """The trim table: the trims and their raw fields (index, proxy, vertices, domain,
    reserved bytes, legacy tolerances)."""
    trims, raw_t = [], []
    r, n, _ = _read_table(data)
    for _ in range(n):
        idx, c2i = r.int_(2)
        pdom = r.double(2)
        ei, v0, v1, rev, typ, iso, li = r.int_(7)
        tol = r.double(2)
        dom = r.double(2)
        b8, b24 = r.take(8), r.take(24)
        leg = r.double(2)
        trims.append(Trim(c2i, ei, bool(rev), li, TrimType(typ), Iso(iso), tuple(tol), v0 if ei < 0 else None))
        raw_t.append(
            {
                "index": idx,
                "proxy_domain": pdom,
                "vi": (v0, v1),
                "domain": dom,
                "proxy_reversed": b8[0],
                "reserved": b8[1:] + b24,
                "legacy_tol": leg,
            }
        )
    return trims, raw_t


def _read_loops(data: _Reader) -> list[Loop]:
    """The loop table."""
    loops = []
    r, n, _ = _read_table(data)
    for _ in range(n):
        r.int_()  # index
        ti = r.int_array()
        typ, fi = r.int_(2)
        loops.append(Loop(fi, LoopType(typ), ti))
    return loops


def _read_faces(data: _Reader) -> tuple[list[Face], list[int], dict]:
    """The face table: the faces, their material channels and the table's raw fields
    (``face_table_version``, ``face_uuids`` from version 1.1)."""
    faces, mat = [], []
    r, n, fver = _read_table(data)
    for _ in range(n):
        r.int_()  # index
        li = r.int_array()
        si, rev, m = r.int_(3)
        faces.append(Face(si, li, bool(rev)))
        mat.append(m)
    extra: dict = {"face_table_version": (fver >> 4, fver & 15)}
    if fver & 15 >= 1:
        extra["face_uuids"] = [_uuid.UUID(bytes_le=r.take(16)) for _ in range(n)]
    return faces, mat, extra


def parse_brep(brep_or_record) -> BrepTables:
    """Read an ``ON_Brep`` record (bytes, an ``Encode()`` dict or a ``rhino3dm.Brep``) into its
    tables. Only the layout :func:`brep_record` writes (chunk version 3.x) is understood."""
    env, raw = _record_of(brep_or_record)
    data, version = _brep_data(raw)
    c2, c3, srf = _read_objects(data, env), _read_objects(data, env), _read_objects(data, env)
    vertices, raw_v = _read_vertices(data)
    edges, raw_e = _read_edges(data)
    trims, raw_t = _read_trims(data)
    loops = _read_loops(data)
    faces, mat, face_extra = _read_faces(data)
    extra: dict = {"brep_version": version, **face_extra}
    extra.update(vertex_raw=raw_v, edge_raw=raw_e, trim_raw=raw_t, face_material_channel=mat, bbox=data.double(6))
    return BrepTables(srf, c3, c2, vertices, edges, trims, loops, faces, extra)
