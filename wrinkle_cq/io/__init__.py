"""Files: STEP/IGES/BREP/3dm in and out, names and colours, paths that never lose data.

``formats`` (the table of formats: kind -> sniff, reader, metadata reader, writer), one module per
format (``step``, ``iges``, ``brep``, ``rhino`` with ``opennurbs`` for ``.3dm``), ``xstep`` (what
OCCT's translators share), ``shapes`` (shapes from files: ``read_model``, ``read_curve``),
``metadata`` (names, colours, layers; which input face an output face belongs to), ``paths``
(file identity, the up-front path plan, atomic writers) and ``inspection`` (what ``inspect`` shows).

Imports ``geometry`` (and the base modules) only; no import circle inside.
"""
