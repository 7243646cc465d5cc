"""Geometry: one trimmed face, the shell, the curve C (mm; OCP at the edges, numpy inside).

Exact vectorised evaluation of every surface kind (``surface_eval``, ``nurbs``, ``nurbs_kernels``)
and of one trimmed face (``surface``), differential quantities (``differential``), shapes and their
indices (``topology``), the shell's topology (``shell``) and nearest points (``nearest``), sewing
and orienting loose faces (``sewing``), the curve C by arc length (``boundary``) and curves built
from what a designer has (``curves``).

Imports nothing of the package above it: only ``wrinkle_cq.errors`` and ``wrinkle_cq.validation``.
"""
