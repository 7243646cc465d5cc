"""Flat patterns of a face set (``flatten``: LSCM + ARAP, DXF/SVG/PNG).

Imports ``geometry``, ``io``, ``geodesics`` and ``wrinkle``.
"""
