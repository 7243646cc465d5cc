"""The ways in: ``cli`` (``wrinkle-cq``), ``batch`` (job files, the worker pool), ``plugin``
(``cq.Workplane`` methods), ``selectors`` (C without edge indices), ``preview`` (PNG) and
``interrupts`` (clean stops).

Imports any layer below, by public names only.
"""
