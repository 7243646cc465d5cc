"""The compiled tracer's vocabulary, without numba: the statuses of a traced geodesic and the
named layouts of the arrays the kernel (:mod:`wrinkle_cq.geodesics.compiled_kernel`) reads and
writes in place, so that the kernel, its driver (:mod:`wrinkle_cq.geodesics.compiled`) and
:class:`~wrinkle_cq.geodesics.tracer.Tracer` spell fields by name, not by position.

The layouts are namedtuples of numpy arrays (numba types them as named tuples: fields by
name in the compiled code, and numba's cache keys on these classes, hence their one home here).
"""

from __future__ import annotations

from collections import namedtuple

# statuses of a traced geodesic
RUNNING, DONE, FREE, SINGULAR, HANDOFF, OVERFLOW, TOO_MANY, POLE = 0, 1, 2, 3, 4, 5, 6, 7

#: the per-geodesic state of a batch (G rows each), changed in place by the kernel: face (G,),
#: ODE state ``y`` (G, 4) = (u, v, u', v'), arc length ``s`` (G,) mm, next trial step ``h`` (G,) mm,
#: span sides ``hint`` (G, 2) after a knot event at a turning point, length ``L`` (G,) mm, start
#: direction ``d3`` (G, 3), ``status`` (G,), for ``HANDOFF`` the edge side ``es_out`` and edge
#: parameter ``t_out``; to resume bit for bit: f(y) ``kst`` (G, 4), P, Su, Sv ``pst`` (G, 3, 3) and
#: the steps taken ``nst`` (G,)
FanState = namedtuple(
    "FanState", ["face", "y", "s", "h", "hint", "L", "d3", "status", "es_out", "t_out", "kst", "pst", "nst"]
)

#: the record buffers of a batch of n geodesics of at most ``cap`` points: points recorded per
#: geodesic ``count`` (n,), then (n, cap, ...) faces ``rf``, uv ``ruv``, points ``rP`` mm, unit
#: tangents ``rT``, unit normals ``rN`` (NaN at a degenerate point), arc lengths ``rs`` mm
Records = namedtuple("Records", ["count", "rf", "ruv", "rP", "rT", "rN", "rs"])

#: one geodesic's recorded points of one kernel call: faces (n,), uv (n, 2), P (n, 3) mm,
#: unit tangents T (n, 3), unit normals N (n, 3), arc lengths s (n,) mm
Block = namedtuple("Block", ["faces", "uv", "P", "T", "N", "s"])
