"""Geodesics on a shell: traced (DOP853, lockstep numpy or compiled), crossing seams, hopping poles.

``fan`` (results: ``Geodesic``, ``Fan``, folds), ``tracer`` (``Tracer``, ``geodesic``,
``geodesic_fan``), ``seams`` (trim crossings, paper Fig. 7), ``dop853`` (the coefficients and the
step policy both tracers read), ``kernels`` and ``compiled`` (numba), ``poles``, ``euler`` (the
paper's first-order baseline).

Imports ``geometry`` (and the base modules) only.
"""
