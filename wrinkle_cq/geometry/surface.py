"""One trimmed face: exact, vectorised evaluation over numpy arrays of (u, v).

:class:`FaceSurface` wraps a ``TopoDS_Face`` of any kind OCCT has; its surface is evaluated by
:class:`~wrinkle_cq.geometry.surface_eval.SurfaceEvaluator` (closed forms, exact NURBS, one
builder per kind in :data:`~wrinkle_cq.geometry.surface_eval.SURFACE_KINDS`; the per-point OCP
path kept as the reference, :meth:`FaceSurface.reference_derivatives`, that the tests compare
against). This module adds the differential geometry of the face (:class:`SurfaceSample`, the
limits at degenerate points); the trim test is :class:`~wrinkle_cq.geometry.trim.Trim`, projection
:func:`~wrinkle_cq.geometry.projection.project`; a face answers both.

Conventions (see also :mod:`wrinkle_cq.geometry.differential`)
---------------------------------------------------------------
* Units mm; ``(u, v)`` are the face surface's own parameters (angles in radians
  for analytic surfaces), with the face location applied.
* The unit normal is ``Su x Sv`` normalised and negated for a ``TopAbs_REVERSED``
  face, so it points to the B-rep's outside.
* At a C0 knot line (double knot of a converted analytic surface) ``uside`` /
  ``vside`` = +1 (default) take the derivative from the right, -1 from the left.
* Degenerate points (sphere poles, collapsed edges, ``|Su x Sv| = 0``) never give
  NaN: the normal, the curvatures and the Christoffel symbols are their limits,
  taken a tiny step into the face, and :attr:`SurfaceSample.singular` marks them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepTools import BRepTools
from OCP.GeomAdaptor import GeomAdaptor_Surface
from OCP.TopAbs import TopAbs_REVERSED
from OCP.TopoDS import TopoDS, TopoDS_Edge, TopoDS_Face

from ..errors import GeometryError, ShapeError
from . import differential as dg
from .projection import Projection, SeedGrid, project
from .surface_eval import SurfaceEvaluator
from .trim import Trim

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

#: Short, user-facing names of OCCT surface kinds (``FaceSurface.type_name``).
SURFACE_TYPE_NAMES = {
    "Plane": "plane",
    "Cylinder": "cylinder",
    "Cone": "cone",
    "Sphere": "sphere",
    "Torus": "torus",
    "BezierSurface": "bezier",
    "BSplineSurface": "bspline",
    "SurfaceOfRevolution": "revolution",
    "SurfaceOfExtrusion": "extrusion",
    "OffsetSurface": "offset",
    "OtherSurface": "other",
}


# ============================================================================ the face


@dataclass
class SurfaceSample:
    """Differential geometry of a face at n parameter points (mm, 1/mm).

    ``christoffel[:, k, i, j]`` is ``Gamma^k_ij`` (see :mod:`wrinkle_cq.geometry.differential`).
    ``singular`` marks degenerate points whose normal/curvatures are one-sided limits.
    """

    point: np.ndarray
    su: np.ndarray
    sv: np.ndarray
    suu: np.ndarray
    suv: np.ndarray
    svv: np.ndarray
    normal: np.ndarray
    E: np.ndarray
    F: np.ndarray
    G: np.ndarray
    L: np.ndarray
    M: np.ndarray
    N: np.ndarray
    K: np.ndarray
    H: np.ndarray
    christoffel: np.ndarray
    singular: np.ndarray


class FaceSurface:
    """Vectorised evaluation of one trimmed face (see the module docstring).

    Parameters
    ----------
    face : TopoDS_Face (or anything with ``.wrapped`` holding one)
    """

    def __init__(self, face):
        face = getattr(face, "wrapped", face)
        if not isinstance(face, TopoDS_Face):
            try:
                face = TopoDS.Face_s(face)
            except Exception:  # noqa: BLE001 - any failure means "not a face"
                raise ShapeError(f"not a face: {type(face).__name__}") from None
        self.face: TopoDS_Face = face
        self.reversed: bool = face.Orientation() == TopAbs_REVERSED
        surf = BRep_Tool.Surface_s(face)  # face location applied
        if surf is None:
            raise ShapeError("the face has no surface")
        self.geom = surf
        self.evaluator = SurfaceEvaluator(GeomAdaptor_Surface(surf))
        self.kind: str = self.evaluator.kind
        self.type_name: str = SURFACE_TYPE_NAMES.get(self.kind, self.kind.lower())
        if self.type_name == "bspline" and self.evaluator.bspline.rational:
            self.type_name = "nurbs"
        self.uv_bounds: tuple[float, float, float, float] = tuple(BRepTools.UVBounds_s(face))
        self.u_period = surf.UPeriod() if surf.IsUPeriodic() else None
        self.v_period = surf.VPeriod() if surf.IsVPeriodic() else None
        self.trim = Trim(face, self.uv_bounds, self.u_period, self.v_period)
        self._seeds: SeedGrid | None = None

    # -- raw derivatives ---------------------------------------------------------

    def derivatives(
        self,
        u: ArrayLike,
        v: ArrayLike,
        nder: int = 2,
        uside: int = 1,
        vside: int = 1,
        uspan: np.ndarray | None = None,
        vspan: np.ndarray | None = None,
    ) -> np.ndarray:
        """``D[i, j] = d^(i+j)S/du^i dv^j`` (i + j <= nder), shape (nder+1, nder+1, n, 3), mm.

        For B-spline faces ``uspan``/``vspan`` may force the knot span (see
        :meth:`wrinkle_cq.geometry.nurbs.BSplineSurfaceData.derivatives`)."""
        return self.evaluator.derivatives(u, v, nder, uside, vside, uspan, vspan)

    def reference_derivatives(self, u: ArrayLike, v: ArrayLike, nder: int = 2) -> np.ndarray:
        """Same as :meth:`derivatives` by the per-point ``BRepAdaptor_Surface.D2`` path."""
        return SurfaceEvaluator.reference(BRepAdaptor_Surface(self.face), u, v, nder)

    def point(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Points S(u, v), shape (n, 3) mm."""
        return self.derivatives(u, v, 0)[0, 0]

    # -- differential geometry --------------------------------------------------------

    def _nudge(self, u, v, rel: float = 1e-5):
        """Move uv a small step (``rel`` of the uv box) towards the middle of the face's uv box."""
        u0, u1, v0, v1 = self.uv_bounds
        du, dv = rel * max(u1 - u0, 1e-12), rel * max(v1 - v0, 1e-12)
        um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
        return u + np.where(um >= u, du, -du), v + np.where(vm >= v, dv, -dv)

    def sample(self, u: ArrayLike, v: ArrayLike, uside: int = 1, vside: int = 1) -> SurfaceSample:
        """All first- and second-order quantities at (u, v); see :class:`SurfaceSample`.

        At degenerate points (``|Su x Sv| = 0``: poles, collapsed edges) the
        normal is the exact limit ``+-(Suv x Sv)`` (or ``+-(Su x Suv)``) with the
        sign of the normal just inside the face; ``K``, ``H``, the second
        fundamental form and the Christoffel symbols are taken 1e-5 of the uv box
        inside the face (``K`` and ``H`` are then accurate to about 1e-6
        relative; the Christoffel symbols of a pole are large, as they truly
        diverge there). ``singular`` marks these points.
        """
        u = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
        v = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        D = self.derivatives(u, v, 2, uside, vside)
        out = self._geometry(D)
        sing = out.singular
        if np.any(sing):
            pick = lambda side: side if np.ndim(side) == 0 else np.asarray(side)[sing]  # noqa: E731
            un, vn = self._nudge(u[sing], v[sing])
            lim = self._geometry(self.derivatives(un, vn, 2, pick(uside), pick(vside)))
            if np.any(lim.singular):
                raise GeometryError(
                    f"face ({self.kind}) is degenerate over a whole neighbourhood of uv "
                    f"{u[sing][lim.singular][0]:.6g}, {v[sing][lim.singular][0]:.6g}"
                )
            for name in ("L", "M", "N", "K", "H", "christoffel"):
                getattr(out, name)[sing] = getattr(lim, name)
            su, sv, suv = out.su[sing], out.sv[sing], out.suv[sing]
            cand = np.where((dg.dot(su, su) <= dg.dot(sv, sv))[:, None], np.cross(suv, sv), np.cross(su, suv))
            cn = np.linalg.norm(cand, axis=1)
            good = cn > 1e-12 * np.maximum(dg.dot(sv, sv) + dg.dot(su, su), 1e-300)
            cand = cand / np.where(good, cn, 1.0)[:, None]
            cand *= np.sign(dg.dot(cand, lim.normal) + 1e-300)[:, None]
            out.normal[sing] = np.where(good[:, None], cand, lim.normal)
        return out

    def _geometry(self, D) -> SurfaceSample:
        P, su, sv, suu, suv, svv = D[0, 0], D[1, 0], D[0, 1], D[2, 0], D[1, 1], D[0, 2]
        n, area = dg.unit_normal(su, sv, self.reversed)
        E, F, G = dg.first_fundamental_form(su, sv)
        scale = np.maximum(E + G, np.finfo(float).tiny)
        singular = area * area <= 1e-24 * scale * scale
        detg = np.where(singular, 1.0, area * area)  # = E G - F^2, without its cancellation
        L, M, N = dg.second_fundamental_form(suu, suv, svv, n)
        K = (L * N - M * M) / detg
        H = (E * N - 2.0 * F * M + G * L) / (2.0 * detg)
        # Christoffel symbols need an invertible metric: give singular rows a dummy one.
        su_s = np.where(singular[:, None], np.array([1.0, 0, 0]), su)
        sv_s = np.where(singular[:, None], np.array([0, 1.0, 0]), sv)
        gam = dg.christoffel(su_s, sv_s, suu, suv, svv)
        return SurfaceSample(P, su, sv, suu, suv, svv, n, E, F, G, L, M, N, K, H, gam, singular)

    def normal(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Unit normals (n, 3), oriented by the face (see module docstring)."""
        return self.sample(u, v).normal

    def gaussian_curvature(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Gaussian curvature K (n,), 1/mm^2."""
        return self.sample(u, v).K

    def mean_curvature(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Mean curvature H (n,), 1/mm, positive where the face bends towards its normal."""
        return self.sample(u, v).H

    # -- trim (:class:`~wrinkle_cq.geometry.trim.Trim`) ----------------------------------------

    def wrap_uv(self, u: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Bring u, v of periodic surfaces into the face's own period (starting at its uv bounds)."""
        return self.trim.wrap_uv(u, v)

    def inside(self, u: ArrayLike, v: ArrayLike, tol: float = 1e-9, wrap: bool = True) -> np.ndarray:
        """True where (u, v) lies inside the face's trim (boundary included); see
        :meth:`Trim.inside <wrinkle_cq.geometry.trim.Trim.inside>`."""
        return self.trim.inside(u, v, tol, wrap)

    def boundary_polygons(self, samples_per_edge: int = 64) -> list[np.ndarray]:
        """The face's wires as closed uv polygons (each (m, 2)), from the edges' pcurves."""
        return self.trim.polygons(samples_per_edge)

    def boundary_segments(
        self, samples_per_edge: int = 64
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[TopoDS_Edge]]:
        """The face boundary as uv chords tagged with their edge; see
        :meth:`Trim.segments <wrinkle_cq.geometry.trim.Trim.segments>`."""
        return self.trim.segments(samples_per_edge)

    def boundary_distance(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Distance in uv from (u, v) to the nearest boundary polygon chord (after wrapping)."""
        return self.trim.distance(u, v)

    @property
    def boundary_band(self) -> dict[int, float]:
        """Per ``samples_per_edge``: twice the polygons' largest chord-to-pcurve distance."""
        return self.trim.band

    @property
    def is_rectangle(self) -> bool:
        """True when the face's boundary is just the border of its uv box."""
        return self.trim.is_rectangle

    # -- projection (:func:`~wrinkle_cq.geometry.projection.project`) ----------------------------

    def project(
        self,
        points: ArrayLike,
        uv_guess: ArrayLike | None = None,
        *,
        tol: float = 1e-10,
        max_iter: int = 60,
        classify: bool = True,
    ) -> Projection:
        """Closest points on the (untrimmed) face surface to 3D ``points`` (n, 3) mm, by Newton from
        ``uv_guess`` or from the nearest point of a sampled uv grid; see
        :func:`~wrinkle_cq.geometry.projection.project`."""
        if uv_guess is None and self._seeds is None:
            self._seeds = SeedGrid(self)
        return project(self, points, uv_guess, tol=tol, max_iter=max_iter, classify=classify, seeds=self._seeds)
