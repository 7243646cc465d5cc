"""wrinkle_cq: wrinkle shape operators on smooth B-rep surfaces (CadQuery/OpenCascade).

Public API (see DESIGN.md): reading and writing shapes, exact vectorised surface
evaluation, shell topology, geodesics (one, or a fan in lockstep) and geodesic
offset curves; the wrinkle operators build on these.

The names below are loaded when first used (PEP 562): ``import wrinkle_cq`` costs a few
milliseconds and a command loads only what it uses (OCCT, numpy, numba; Pillow and matplotlib
only to draw, libigl and ezdxf only to flatten, dask only when asked). ``cq.Workplane.wrinkle``,
``wrinkleEnergy`` and ``flatten`` are registered as soon as CadQuery is loaded
(:mod:`wrinkle_cq.apps.plugin`).
"""

from __future__ import annotations

import importlib

from .errors import (
    GeometryError,
    IndexOutOfRangeError,
    InputFileError,
    OutputFileError,
    ParameterError,
    ShapeError,
    WrinkleError,
)

__version__ = "0.1.0"

# public name -> the module that defines it
_EXPORTS = {
    **{n: ".geometry.topology" for n in ("as_topods", "edges_of", "faces_of", "to_cq")},
    **{
        n: ".io.shapes"
        for n in ("Model", "read_3dm", "read_brep", "read_curve", "read_iges", "read_model", "read_shape", "read_step")
    },
    "write_brep": ".io.brep",
    "write_step": ".io.step",
    "write_3dm": ".io.rhino",
    "Boundary": ".geometry.boundary",
    **{n: ".geometry.curves" for n in ("Section", "Through", "spline_through")},
    "CurveFile": ".io.shapes",
    **{n: ".geometry.shell" for n in ("EdgeChain", "Shell")},
    **{n: ".geometry.surface" for n in ("FaceSurface", "SurfaceSample")},
    "Projection": ".geometry.projection",
    **{n: ".geodesics.fan" for n in ("Fan", "Geodesic")},
    **{n: ".geodesics.tracer" for n in ("geodesic", "geodesic_fan")},
    **{n: ".wrinkle.imprint" for n in ("Imprint", "imprint")},
    **{n: ".wrinkle.offset" for n in ("OffsetCurve", "geodesic_offset", "geodesic_offset_curve")},
    **{n: ".wrinkle.operators" for n in ("energy_wrinkle", "parametric_wrinkle")},
    "WrinkleResult": ".wrinkle.report",
    **{n: ".wrinkle.energy" for n in ("Paving", "pave", "sine_amplitude")},
    "Strips": ".wrinkle.strips",
    "Pattern": ".pattern.export",
    "flatten": ".pattern.flatten",
    **{n: ".pattern.forme" for n in ("Forme", "forme")},
    "load_jobs": ".apps.jobs",
    "run_batch": ".apps.batch",
}
# the layers (subpackages) and the base modules, loaded when first used
_SUBMODULES = {"apps", "bench", "errors", "geodesics", "geometry", "io", "pattern", "validation", "wrinkle"}


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'wrinkle_cq' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS) | _SUBMODULES)


__all__ = [
    "WrinkleError",
    "InputFileError",
    "OutputFileError",
    "ShapeError",
    "IndexOutOfRangeError",
    "ParameterError",
    "GeometryError",
    "read_step",
    "read_iges",
    "read_brep",
    "read_3dm",
    "read_shape",
    "read_model",
    "Model",
    "read_curve",
    "write_step",
    "write_brep",
    "write_3dm",
    "as_topods",
    "faces_of",
    "edges_of",
    "Shell",
    "EdgeChain",
    "FaceSurface",
    "SurfaceSample",
    "Projection",
    "Boundary",
    "Section",
    "Through",
    "CurveFile",
    "spline_through",
    "Imprint",
    "imprint",
    "Geodesic",
    "Fan",
    "geodesic",
    "geodesic_fan",
    "OffsetCurve",
    "geodesic_offset",
    "geodesic_offset_curve",
    "WrinkleResult",
    "parametric_wrinkle",
    "energy_wrinkle",
    "to_cq",
    "Paving",
    "pave",
    "sine_amplitude",
    "Strips",
    "Pattern",
    "flatten",
    "Forme",
    "forme",
    "load_jobs",
    "run_batch",
]

from .apps import plugin as _plugin  # noqa: E402 - registers the Workplane methods when CadQuery loads

_plugin.install()
