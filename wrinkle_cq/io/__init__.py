"""Files: STEP/IGES/BREP/3dm in and out, names and colours, paths that never lose data.

``shapes`` (reading and atomic writing), ``metadata`` (XCAF names, colours, units), ``rhino`` and
``opennurbs`` (``.3dm``), ``paths`` (file identity, the up-front path plan, atomic writers) and
``inspection`` (what ``inspect`` shows).

Imports ``geometry`` (and the base modules) only.
"""
