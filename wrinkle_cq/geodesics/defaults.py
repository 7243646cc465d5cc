"""The geodesic tracers' default settings, named once (mm): every tracer, entry point and
caller that wants the defaults reads them here (:class:`~wrinkle_cq.geodesics.tracer.Tracer`,
:func:`~wrinkle_cq.geodesics.tracer.geodesic`, the compiled kernel, the wrinkle operators).

The step policy of DOP853 itself (safety factor, step-change limits, the step budget) is
:mod:`wrinkle_cq.geodesics.dop853`'s.
"""

from __future__ import annotations

TOL = 1e-9  #: local error per DOP853 step, mm
MAX_STEP = 5.0  #: longest DOP853 step, mm
FIRST_STEP = 1.0  #: the first trial step of a geodesic (at most MAX_STEP and its length), mm
EULER_STEP = 0.1  #: the step of the paper's first-order ``euler`` baseline, mm
LENGTH_SLACK = 1e-9  #: a geodesic this close to its length is done, mm
