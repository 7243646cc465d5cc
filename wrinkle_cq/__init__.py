"""wrinkle_cq: wrinkle shape operators on smooth B-rep surfaces (CadQuery/OpenCascade).

Public API (see DESIGN.md): reading and writing shapes, exact vectorised surface
evaluation, shell topology, geodesics (one, or a fan in lockstep) and geodesic
offset curves; the wrinkle operators build on these.
"""

from .errors import (
    GeometryError,
    IndexOutOfRangeError,
    InputFileError,
    OutputFileError,
    ParameterError,
    ShapeError,
    WrinkleError,
)
from .io import as_topods, edges_of, faces_of, read_brep, read_iges, read_shape, read_step, write_brep, write_step
from .boundary import Boundary
from .geodesics import Fan, Geodesic, geodesic, geodesic_fan
from .offset import OffsetCurve, geodesic_offset, geodesic_offset_curve
from .shell import EdgeChain, Shell
from .surface import FaceSurface, Projection, SurfaceSample

from .api import WrinkleResult, energy_wrinkle, parametric_wrinkle
from .energy import Paving, pave, sine_amplitude
from .strips import Strips
from .flatten import Pattern, flatten
from .io import to_cq
from . import plugin as _plugin

__version__ = "0.1.0"
_plugin.register()

__all__ = [
    "WrinkleError", "InputFileError", "OutputFileError", "ShapeError", "IndexOutOfRangeError",
    "ParameterError", "GeometryError",
    "read_step", "read_iges", "read_brep", "read_shape", "write_step", "write_brep",
    "as_topods", "faces_of", "edges_of",
    "Shell", "EdgeChain", "FaceSurface", "SurfaceSample", "Projection",
    "Boundary", "Geodesic", "Fan", "geodesic", "geodesic_fan",
    "OffsetCurve", "geodesic_offset", "geodesic_offset_curve",
    "WrinkleResult", "parametric_wrinkle", "energy_wrinkle", "to_cq", "Paving", "pave", "sine_amplitude", "Strips", "Pattern", "flatten",
]
