"""Flat patterns of a face set: ``flatten`` (LSCM + ARAP on the ``mesh`` of the faces, ``cut`` to a
disc, the ``distortion`` report), ``arap`` (our weighted ARAP), ``export`` (the ``Pattern`` and its
DXF/SVG/PNG files), and the forme of a last's upper: ``forme`` (with its ``centre_line``, the
``registration`` of the halves and the mean, the ``forme_report``).

Imports ``geometry``, ``io``, ``geodesics`` and ``wrinkle``.
"""
