"""wrinkle_cq: wrinkle shape operators on smooth B-rep surfaces (CadQuery/OpenCascade).

Public API (see DESIGN.md): reading and writing shapes, exact vectorised surface
evaluation, shell topology, geodesics (one, or a fan in lockstep) and geodesic
offset curves; the wrinkle operators build on these.

The names below are loaded when first used (PEP 562): ``import wrinkle_cq`` costs a few
milliseconds and a command loads only what it uses (OCCT, numpy, numba; Pillow and matplotlib
only to draw, libigl and ezdxf only to flatten, dask only when asked). ``cq.Workplane.wrinkle``,
``wrinkleEnergy`` and ``flatten`` are registered as soon as CadQuery is loaded
(:mod:`wrinkle_cq.plugin`).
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
    **{n: ".io" for n in ("as_topods", "edges_of", "faces_of", "read_3dm", "read_brep", "read_iges", "read_shape", "read_step",
                          "write_brep", "write_step", "to_cq")},
    "Boundary": ".boundary",
    **{n: ".curves" for n in ("CurveFile", "Section", "Through", "read_curve", "spline_through")},
    **{n: ".imprint" for n in ("Imprint", "imprint")},
    **{n: ".fan" for n in ("Fan", "Geodesic")},
    **{n: ".geodesics" for n in ("geodesic", "geodesic_fan")},
    **{n: ".offset" for n in ("OffsetCurve", "geodesic_offset", "geodesic_offset_curve")},
    **{n: ".shell" for n in ("EdgeChain", "Shell")},
    **{n: ".surface" for n in ("FaceSurface", "Projection", "SurfaceSample")},
    **{n: ".api" for n in ("WrinkleResult", "energy_wrinkle", "parametric_wrinkle")},
    **{n: ".energy" for n in ("Paving", "pave", "sine_amplitude")},
    "Strips": ".strips",
    **{n: ".pattern" for n in ("Pattern", "flatten")},  # (the module is not "flatten": a submodule
    # of that name would shadow the function once imported)
}
_SUBMODULES = {
    "api", "batch", "bench", "boundary", "cli", "differential", "dop853", "energy", "errors",
    "geodesic_compiled", "geodesic_euler", "geodesic_kernels", "geodesics", "inspection", "interrupts", "io",
    "metadata", "nurbs", "nurbs_kernels", "offset", "parametric", "paths", "pattern", "plugin", "poles", "preview", "rebuild", "region",
    "rhino", "selectors", "curves", "imprint", "fan", "seams", "opennurbs",
    "sewing", "shell", "splice", "strips", "surface", "validation",
}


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
    "WrinkleError", "InputFileError", "OutputFileError", "ShapeError", "IndexOutOfRangeError",
    "ParameterError", "GeometryError",
    "read_step", "read_iges", "read_brep", "read_3dm", "read_shape", "write_step", "write_brep",
    "as_topods", "faces_of", "edges_of",
    "Shell", "EdgeChain", "FaceSurface", "SurfaceSample", "Projection",
    "Boundary", "Section", "Through", "CurveFile", "read_curve", "spline_through", "Imprint", "imprint",
    "Geodesic", "Fan", "geodesic", "geodesic_fan",
    "OffsetCurve", "geodesic_offset", "geodesic_offset_curve",
    "WrinkleResult", "parametric_wrinkle", "energy_wrinkle", "to_cq", "Paving", "pave", "sine_amplitude", "Strips",
    "Pattern", "flatten",
]

from . import plugin as _plugin  # noqa: E402 - registers the Workplane methods when CadQuery loads

_plugin.install()
