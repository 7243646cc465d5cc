"""Geodesics on a shell: traced (DOP853, lockstep numpy or compiled), crossing seams, hopping poles.

``fan`` (results: ``Geodesic``, ``Fan``, folds), ``tracer`` (``Tracer``, ``geodesic``,
``geodesic_fan``), ``defaults`` (the tracers' default settings), ``lockstep`` (the numpy tracer),
``seams`` (trim crossings, paper Fig. 7), ``dop853`` (the coefficients and the step policy both
tracers read), ``kernels`` and the compiled tracer (numba: ``compiled``, its driver, over
``compiled_kernel``, ``compiled_trim`` and ``compiled_state``), ``pack``, ``poles``, ``euler`` (the
paper's first-order baseline).

Imports ``geometry`` (and the base modules) only.
"""
