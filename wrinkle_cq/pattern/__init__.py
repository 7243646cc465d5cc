"""Flat patterns of a face set: ``flatten`` (tessellation, cuts, LSCM + ARAP, the distortion
report) and ``export`` (the ``Pattern`` and its DXF/SVG/PNG files).

Imports ``geometry``, ``io``, ``geodesics`` and ``wrinkle``.
"""
