"""The wrinkle operators end to end (Python way in): shape in, :class:`WrinkleResult` out.

``parametric_wrinkle`` is the paper's §3 operator: fan of geodesics from C (``geodesics``),
(s, t) grid (``region``), displacement (``parametric``), B-spline patch (``rebuild``) and,
unless ``patch_only``, the shell with the region replaced by the patch (``splice``).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps

from ..errors import GeometryError, ParameterError, ShapeError
from ..geodesics.euler import trace_euler
from ..geodesics.fan import Fan, fold_distance
from ..geodesics.tracer import Tracer, shell_of
from ..geometry.boundary import Boundary, ProjectedBoundary
from ..geometry.curves import edge_through
from ..geometry.shell import EdgeChain, replace_faces
from ..geometry.topology import as_topods, make_compound, to_cq
from ..validation import check_count, check_number, positive
from .energy import pave, sine_amplitude
from .imprint import boundary_on
from .offset import geodesic_offset_curve
from .parametric import DECAYS, WaveProfile, check_parameters, displace, taper as taper_window
from .rebuild import fit_patch, fit_patch_breaks, max_deviation, split_at_breaks
from .region import region_from_fan
from .splice import splice
from .strips import cell_areas, strips_from_fan


class WrinkleResult:
    """``shape``: the wrinkled shell (a CadQuery shape; the patch alone with ``patch_only``),
    ``patch``: the wrinkled B-spline face(s) (CadQuery), ``report``: a dict in the DESIGN.md
    report schema, ``source``: the shell before wrinkling (CadQuery).

    The OCCT shapes are ``topods_shape``, ``topods_patch``, ``topods_source``; the CadQuery
    wrappers are made when first asked for (importing CadQuery then, not before)."""

    def __init__(self, shape, patch, report: dict | None = None, source=None):
        self.topods_shape = None if shape is None else as_topods(shape)
        self.topods_patch = None if patch is None else as_topods(patch)
        self.topods_source = None if source is None else as_topods(source)
        self.report = {} if report is None else report

    @property
    def shape(self):
        return None if self.topods_shape is None else to_cq(self.topods_shape)

    @property
    def patch(self):
        return None if self.topods_patch is None else to_cq(self.topods_patch)

    @property
    def source(self):
        return None if self.topods_source is None else to_cq(self.topods_source)

    def __repr__(self):
        return f"WrinkleResult(operator={self.report.get('operator')!r}, fit={self.report.get('fit')})"


def _area(shape) -> float:
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(getattr(shape, "wrapped", shape), props)
    return float(props.Mass())


@dataclass
class _Setup:
    """What both operators start from: ``full`` (the shell of the whole input, with C imprinted
    when C was given as a curve), ``shell`` (the connected component holding C, the one that is
    wrinkled; ``full`` itself when the input is one connected shell), ``b`` the boundary on it,
    ``chain`` C's edges in ``shell``'s indices (empty for a curve kept on the surface),
    ``input_chain`` the same in the input's indices (as ``inspect`` lists them), ``sides``, and
    ``curve`` (how a curve C was given and imprinted, for the report; None for edges)."""

    full: Any
    shell: Any
    b: Any
    chain: list
    input_chain: list
    sides: list
    curve: dict | None = None

    def whole(self, out):
        """The input with the wrinkled component ``out`` in place of the component, every other
        shell, solid and face kept unchanged (:func:`~wrinkle_cq.shell.replace_faces`)."""
        if self.shell is self.full:
            return out
        return replace_faces(self.full.shape, self.shell.faces, out)

    def open_ends_inside(self) -> tuple[bool, bool]:
        """For an open C given as a curve: whether each end lies inside the surface (not on the
        free boundary): the ends where the wrinkles fade out by default."""
        if self.curve is None or self.b.closed:
            return (False, False)
        return tuple(not f for f in self.curve["ends_on_free_boundary"])


def _boundary_faces(b) -> list[int]:
    """Faces C lies on (the faces of its edges, or those a projected curve landed on)."""
    if isinstance(b, Boundary):
        return sorted({f for e in b.chain.edges for f in b.shell.edge_faces[e]})
    return b.faces


def _setup(shape, edges, side, decay, tolerance, method, curve_tolerance=1.0, patch_only=False,
           extent=None) -> _Setup:
    """Shell, boundary, chain and the sides to trace (shared checks); on an input of several
    shells or solids, the connected component that holds C. ``edges`` may also be a curve
    (:func:`~wrinkle_cq.curves.curve_spec`): it is imprinted first, and ``side="auto"`` then
    means both sides."""
    full = shell_of(shape)
    if decay not in DECAYS:
        raise ParameterError(f"decay must be one of {', '.join(DECAYS)}, got {decay!r}")
    if method not in ("rk", "euler"):
        raise ParameterError(f"method must be 'rk' or 'euler', got {method!r}")
    positive("tolerance", tolerance)
    if full.n_faces == 0:
        raise ShapeError("the shape has no faces")
    full, b, curve = boundary_on(full, edges, curve_tolerance, None if extent is None else positive("extent", extent))
    given_as_curve = curve is not None
    if given_as_curve and side == "auto":
        side = "both"
    input_chain = [int(e) for e in b.chain.edges] if isinstance(b, Boundary) and not given_as_curve else []
    comp = full.component_of(_boundary_faces(b))
    shell = full
    if len(comp) < full.n_faces:  # several bodies: wrinkle the one C is on
        shell = full.subshell(comp)
        if isinstance(b, Boundary):
            sub = EdgeChain(tuple(shell.edge_index(full.edges[e]) for e in b.chain.edges), b.chain.forward,
                            b.chain.closed)
            b = Boundary(shell, chain=sub)
        else:
            b = ProjectedBoundary(shell, b.wire, max_distance=1e-3)
    _check_shell(shell)
    chain = list(b.chain.edges) if isinstance(b, Boundary) else []
    interior = [ei for ei in chain if len(shell.edge_faces[ei]) > 1]
    name = {c: i for c, i in zip(chain, input_chain)}
    if isinstance(b, Boundary):
        b.check_smooth(name)
    what = "the curve" if given_as_curve else f"edge {name.get(interior[0], interior[0])}" if interior else ""
    if (interior or isinstance(b, ProjectedBoundary)) and side != "both" \
            and not (patch_only and given_as_curve):
        where = f" (faces {[comp[f] for f in shell.edge_faces[interior[0]]]})" if interior and not given_as_curve else ""
        raise ParameterError(
            f"{what} is interior{where}: a one-sided wrinkle there would tear the surface; use side='both'"
            + (" (or patch_only for a one-sided patch)" if given_as_curve else ""))
    if side == "both" and not interior and not isinstance(b, ProjectedBoundary):
        raise ParameterError("side='both' is for interior curves; this boundary is a free edge: use side='auto'")
    sides = ["left", "right"] if side == "both" else [side]
    return _Setup(full, shell, b, chain, input_chain, sides, curve)


def _check_shell(shell) -> None:
    """The wrinkle operators need a manifold shell near the origin (one connected component)."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.Add_s(shell.shape, box)
    x0, y0, z0, x1, y1, z1 = box.Get()
    size = float(np.sqrt(box.SquareExtent()))
    far = float(np.linalg.norm([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)]))
    if size > 0 and far > 1e3 * size:
        raise GeometryError(f"the model ({size:.3g} mm across) lies {far:.3g} mm from the origin, over 1000 times its "
                            "size: the fit check loses precision there (a 100 mm cap 1.7e6 mm away misses 0.01 mm by "
                            "2.5 mm); move it near the origin first")
    nm = shell.non_manifold_edges()
    if nm:
        raise ShapeError(f"edge {nm[0]} is shared by {len(shell.edge_faces[nm[0]])} faces (non-manifold): the "
                         "wrinkle operators need a manifold shell; split the model into manifold shells")


def _check_memory(N: int, M: int, sides: int) -> None:
    """Refuse, before allocating, a grid that would not fit in the machine's memory (an
    estimate: the region and check grids with their points, normals, uv and faces, ~2 KB a
    sample all told, counting the geodesics' logs)."""
    need = float(N) * float(M) * 3.0 * sides * 2048.0
    try:
        have = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return
    if need > 0.8 * have:
        raise ParameterError(f"the wrinkle grid ({N} x {M} samples per side) would need about {need / 2**30:.1f} GiB, "
                             f"more than this machine's {have / 2**30:.1f} GiB; use fewer samples (samples_t, "
                             "samples_per_wave) or a shorter boundary")


def _trace(shell, tracer, method, frames, e):
    if method == "rk":
        return tracer.trace(frames.face, frames.uv, frames.direction, np.full(len(frames.face), e))
    return [trace_euler(shell, int(f), uv, d, e, step=0.1) for f, uv, d in zip(frames.face, frames.uv, frames.direction)]


def _checked_fan(geos, s, sd, b, e, patch_only, warnings, closed):
    """A fan with its fold distance; refuses an extent past the fold, and (unless
    ``patch_only``) geodesics that meet a free boundary before the extent."""
    fan = Fan(geos, s=s, side=sd, boundary=b)
    fan.fold_distance, fan.fold_pair = fold_distance(fan, closed=closed)
    if fan.fold_distance is not None and fan.fold_distance < e:
        limit = np.floor(fan.fold_distance * 10) / 10
        i, j = fan.fold_pair
        if limit <= 0:
            raise GeometryError(f"the geodesics from C cross right at C ({fan.fold_distance:.3g} mm from it, between "
                                f"s = {fan.s[i]:.1f} and {fan.s[j]:.1f} mm): C bends too sharply there for any extent; "
                                "smooth C or wrinkle the other side")
        raise GeometryError(f"extent {e:g} mm folds at {fan.fold_distance:.1f} mm on this surface "
                            f"(neighbouring geodesics from s = {fan.s[i]:.1f} and {fan.s[j]:.1f} mm cross); "
                            f"use <= {limit:g} mm")
    short = [(si, g) for si, g in zip(s, fan) if g.length < e - 1e-9]
    if short:
        si, g = min(short, key=lambda x: x[1].length)
        msg = (f"{len(short)} geodesic(s) from C reach a free boundary before the extent {e:g} mm (the shortest, "
               f"from s = {si:.1f} mm, at {g.length:.2f} mm)")
        limit = np.floor(g.length * 10) / 10
        if not patch_only and limit <= 0:
            raise GeometryError(f"{msg}: it runs out of the surface at once, where C meets the free boundary (an end "
                                "of C on a corner of the boundary: the next free edge turns away from the geodesic); "
                                "use a C whose ends meet the boundary at right angles, or patch_only (--patch-only)")
        if not patch_only:
            raise GeometryError(f"{msg}: the region cannot be cut out of the shell there; use extent <= "
                                f"{limit:g} mm, or patch_only (--patch-only)")
        warnings.append(f"{msg}; the decay is kept as (1 - t/e), so the patch does not meet zero there")
    return fan


def _interpolation_guess(surf, n_mid: int, M: int, closed: bool):
    """uv of the check points on an interpolating fit whose knots are the grid's parameters
    (one knot per grid row and column): midway between rows, at and midway between columns;
    None for another knot layout (the projection then seeds itself)."""
    uk = np.array([surf.UKnot(i) for i in range(1, surf.NbUKnots() + 1)])
    vk = np.array([surf.VKnot(j) for j in range(1, surf.NbVKnots() + 1)])
    if len(uk) != n_mid + 1 or len(vk) != M:
        return None
    u_mid = 0.5 * (uk[:-1] + uk[1:])
    v2 = np.empty(2 * M - 1)
    v2[0::2], v2[1::2] = vk, 0.5 * (vk[:-1] + vk[1:])
    return np.column_stack([np.repeat(u_mid, len(v2)), np.tile(v2, n_mid)])


def _crease_blend(reg, bisector):
    """The region with its displacement directions blended from the bisector of the two
    sides' normals on C (t = 0) to the face normal at the extent:
    ``normalize(N(P) + (1 - t/e) (N_bis(s) - N_C(s)))``. Both patches of an interior C then
    move C the same way (no tear at a crease); on a smooth C (N_bis = N_C) nothing changes."""
    from dataclasses import replace

    w = (1.0 - np.clip(reg.tt / reg.extent, 0.0, 1.0))[..., None]
    d = reg.normals + w * (bisector - reg.normals[:, 0])[:, None, :]
    return replace(reg, normals=d / np.linalg.norm(d, axis=2)[..., None])


def _wrinkle(shell, b, chain, sides, e, profile, a_max, *, decay, tolerance, N, M, patch_only, method,
             fans=None, timings, warnings, raise_on_fit=True, fit=None, pieces=None, samples_hint=""):
    """The shared back end of both operators: displace the region of each side by
    ``profile(s) * decay(t/e) * N`` (``profile`` maps arc lengths on C (mm) to a signed
    amplitude (mm), ``a_max`` its largest magnitude), fit one B-spline patch per side, check it
    at points not used for fitting and, unless ``patch_only``, splice it into the shell.

    ``fit(grid, region)``: the surface through the displaced grid, parameterised by (s, t)
    (default: :func:`~wrinkle_cq.rebuild.fit_patch`); ``pieces(surface)``: split it into the
    faces to sew (default: one face).

    Returns (out, patches, fans, fit report, faces removed), or None when the fit misses the
    tolerance and not ``raise_on_fit`` (the caller refines the grid)."""
    _check_memory(N, M, len(sides))
    tracer = Tracer(shell, 1e-9, 5.0)
    s = b.equispaced(N)
    ds = b.length / N if b.closed else b.length / (N - 1)
    s_mid = (s + 0.5 * ds)[: N if b.closed else N - 1]
    out_fans, surfs, devs, nchk, region_area, fit_methods = [], [], [], 0, 0.0, []
    bisector = {}
    if len(sides) == 2:  # both sides of an interior C: one displacement direction on C itself
        for key, sv in (("grid", s), ("check", s_mid)):
            nl, nr = (b.start_frames(sv, sd).normal for sd in sides)
            if np.min(np.sum(nl * nr, axis=1)) <= 0.05:
                raise GeometryError("the faces on the two sides of C meet at a crease of 90 deg or more: there is no "
                                    "common wrinkle direction along C; wrinkle one side with patch_only")
            bisector[key] = (nl + nr) / np.linalg.norm(nl + nr, axis=1)[:, None]
    for i, sd in enumerate(sides):
        if fans is not None:
            fan = fans[i]
        else:
            t0s = time.perf_counter()
            fan = _checked_fan(_trace(shell, tracer, method, b.start_frames(s, sd), e), s, sd, b, e, patch_only,
                               warnings, b.closed)
            timings[f"fan {sd}"] = time.perf_counter() - t0s
        t1 = time.perf_counter()
        reg = region_from_fan(fan, e, M)
        # amplitude against the local radius of curvature (a larger bulge would self-intersect)
        kmax = 0.0
        for fv in np.unique(reg.faces):
            m = reg.faces == fv
            smp = shell.surface(int(fv)).sample(reg.uv[m][:, 0], reg.uv[m][:, 1])
            kmax = max(kmax, float(np.max(np.abs(smp.H) + np.sqrt(np.maximum(smp.H ** 2 - smp.K, 0.0)))))
        if kmax > 0 and a_max >= 1.0 / kmax:
            raise GeometryError(f"amplitude {a_max:g} mm exceeds the smallest radius of curvature in the region "
                                f"({1.0 / kmax:.2f} mm): the wrinkled surface would intersect itself")
        region_area += float(cell_areas(reg.points).sum())
        if bisector:
            reg = _crease_blend(reg, bisector["grid"])
        grid = reg.points + displace(reg, profile(reg.s), decay)
        timings[f"region+displace {sd}"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        surf = fit(grid, reg) if fit is not None else fit_patch(grid, tolerance, closed=b.closed)
        timings[f"fit {sd}"] = time.perf_counter() - t2
        # check points not used for fitting: midway along C and along the geodesics (always rk: the truth)
        t3 = time.perf_counter()
        frm = b.start_frames(s_mid, sd)
        fan_mid = Fan(tracer.trace(frm.face, frm.uv, frm.direction, np.full(len(s_mid), e)), s=s_mid, boundary=b)
        reg_mid = region_from_fan(fan_mid, e, 2 * M - 1)
        if bisector:
            reg_mid = _crease_blend(reg_mid, bisector["check"])
        chk = (reg_mid.points + displace(reg_mid, profile(reg_mid.s), decay)).reshape(-1, 3)
        if fit is not None:  # the break-aware fit is parameterised by (s, t) itself
            guess = np.column_stack([np.repeat(reg_mid.s, reg_mid.tt.shape[1]), reg_mid.tt.ravel()])
        else:
            guess = _interpolation_guess(surf, len(s_mid), M, b.closed)
        # only points that could fail the tolerance need the slow exact recheck
        dev_side = max_deviation(surf, chk, guess, recheck_above=0.5 * tolerance)
        if dev_side > tolerance and fit is None and not b.closed:
            # OCCT's grid interpolation (GeomAPI_PointsToBSplineSurface) can overshoot 1 mm in
            # an end span of a smooth, regular grid (seen beside C's ends on the bundled upper);
            # the not-a-knot interpolant at the grid's own (s, t) then fits it: take the better
            alt = fit_patch_breaks(grid, np.asarray(reg.s, dtype=float), np.asarray(reg.t, dtype=float),
                                   np.array([reg.s[0], reg.s[-1]], dtype=float))
            guess2 = np.column_stack([np.repeat(reg_mid.s, reg_mid.tt.shape[1]), reg_mid.tt.ravel()])
            dev_alt = max_deviation(alt, chk, guess2, recheck_above=0.5 * tolerance)
            if dev_alt < dev_side:
                surf, dev_side = alt, dev_alt
                fit_methods.append("not-a-knot (s, t)")
            else:
                fit_methods.append("interpolate")
        else:
            fit_methods.append("(s, t) breaks" if fit is not None else "interpolate")
        devs.append(dev_side)
        nchk += len(chk)
        timings[f"check {sd}"] = time.perf_counter() - t3
        out_fans.append(fan)
        surfs.append(surf)
    dev = max(devs)
    if dev > tolerance and not raise_on_fit:
        return None
    if dev > tolerance:
        raise GeometryError(f"the fitted patch deviates {dev:.3g} mm from the wrinkle at check points "
                            f"(tolerance {tolerance} mm): raise {samples_hint or 'the samples'}, or the "
                            f"tolerance")
    if pieces is not None:  # one C2 face per piece between the kinks (sewing C0 faces is fragile)
        surfs = [pc for sf in surfs for pc in pieces(sf)]
    patches = [BRepBuilderAPI_MakeFace(sf, 1e-7).Face() for sf in surfs]
    t4 = time.perf_counter()
    if patch_only and len(patches) == 1:
        out, removed = patches[0], 0
    elif patch_only:
        from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing

        sew = BRepBuilderAPI_Sewing(max(2.0 * tolerance, 1e-4))
        for pf in patches:
            sew.Add(pf)
        sew.Perform()
        out, removed = sew.SewedShape(), 0
    else:
        cuts = []
        for sd, fan in zip(sides, out_fans):
            cuts += geodesic_offset_curve(shell, b, e, sd, fan=fan).edges
            if not b.closed:
                for g in (fan[0], fan[-1]):
                    cuts.append(edge_through(g.at(np.linspace(0, e, 60))[0]))
        # a curve kept on the surface (not an edge): the region is found from points of C
        seeds = None if chain else b.sample(np.linspace(0.1, 0.9, 5) * b.length).point
        out, removed = splice(shell, chain, cuts, patches, tolerance, region_area=region_area, seed_points=seeds)
    timings["splice+sew"] = time.perf_counter() - t4
    fit = {"max_deviation": dev, "tolerance": tolerance, "check_points": int(nchk), "method": fit_methods,
           "poles": [[sf.NbUPoles(), sf.NbVPoles()] for sf in surfs]}
    return out, patches, out_fans, fit, removed


def _common_report(operator, parameters, b, setup, fans, fit, out, patches, removed, warnings, timings):
    """The report fields both operators share (DESIGN.md schema). ``boundary.edges`` are the
    input's edge indices; areas are those of the wrinkled shell (the component C is on), and
    ``bodies_kept`` counts the input's other faces written unchanged."""
    return {
        "operator": operator,
        "parameters": parameters,
        "boundary": {"length": b.length, "edges": setup.input_chain, "closed": b.closed,
                     **({"curve": setup.curve} if setup.curve is not None else {})},
        "geodesics": [{"s": float(si), "side": f.side, "points": g.points.tolist(), "arclength": g.arclength.tolist(),
                       "faces": [int(x) for x in g.faces], "stop": g.stop} for f in fans for si, g in zip(f.s, f)],
        "fit": fit,
        "area": {"before": _area(setup.shell.shape), "after": _area(out), "patch": sum(_area(pf) for pf in patches)},
        "faces_replaced": removed,
        "faces_kept_unchanged": setup.full.n_faces - setup.shell.n_faces,
        "fold_distance": min([f.fold_distance for f in fans if f.fold_distance is not None], default=None),
        "warnings": warnings,
        "timings": timings,
    }


def _result(out, patches, report, setup, patch_only) -> WrinkleResult:
    patch_shape = patches[0] if len(patches) == 1 else _compound(patches)
    shape = out if patch_only else setup.whole(out)
    return WrinkleResult(shape, patch_shape, report, setup.full.shape)


def parametric_wrinkle(shape, edges, amplitude, extent, count, *, side: str = "auto", decay: str = "linear",
                       phase: float = 0.0, tolerance: float = 0.01, samples_per_wave: int = 16,
                       samples_t: int | None = None, patch_only: bool = False, method: str = "rk",
                       curve_tolerance: float = 1.0, taper: float | None = None, amplitude_variation: float = 0.0,
                       spacing_variation: float = 0.0, seed: int = 0) -> WrinkleResult:
    """Wrinkles ``w = decay(t/e) a sin(2 pi n s / L + phase) N`` along C.

    Parameters
    ----------
    shape : CadQuery/build123d/OCP shape with the faces carrying C
    edges : C: edge indices (``wrinkle-cq inspect``) or edge objects of the shape; or a curve
        (an edge or wire not of the shape, a STEP/IGES/BREP file of curves,
        :class:`~wrinkle_cq.curves.Through` points, a :class:`~wrinkle_cq.curves.Section`),
        projected onto the shape and imprinted (:mod:`wrinkle_cq.imprint`)
    amplitude, extent : a and e in mm (> 0); count : n, wrinkles along C (integer on a loop)
    side : ``auto`` (into the surface from a free edge; both sides for a curve), ``left``,
        ``right``, or ``both`` (an interior curve: wrinkles on both sides, two patches sewn
        along C)
    decay : ``linear`` (the paper) or ``smooth`` (C2, meets the surface tangentially)
    tolerance : mm; the fitted patch must be within it at check points not used for fitting
    samples_per_wave : samples along C per wavelength L/n (>= 16 by default)
    patch_only : return the patch face alone instead of the spliced shell
    method : geodesics by ``rk`` (lockstep DOP853) or the paper's ``euler`` (baseline, for benchmarks)
    curve_tolerance : mm; a curve C farther than this from the shell is refused
    taper : mm, the length at each open end of C over which the wrinkles fade in
        (:func:`~wrinkle_cq.parametric.taper`: value, slope and curvature 0 at the end). None
        (default): one wavelength L/n at an end that lies inside the surface (a curve that
        stops short of the free boundary), half a wavelength at an end pulled back off the free
        boundary (:mod:`wrinkle_cq.imprint`), none at an end on the free boundary
    amplitude_variation, spacing_variation : per-wrinkle random variation of the amplitude
        (fraction, <= 0.9) and of the wavelength (fraction, <= 0.5), drawn with ``seed``
        (:class:`~wrinkle_cq.parametric.WaveProfile`); listed wrinkle by wrinkle in the report

    Returns
    -------
    WrinkleResult
    """
    t0 = time.perf_counter()
    timings: dict = {}
    warnings: list[str] = []
    setup = _setup(shape, edges, side, decay, tolerance, method, curve_tolerance, patch_only, extent)
    shell, b, chain, sides = setup.shell, setup.b, setup.chain, setup.sides
    a, e, n = check_parameters(amplitude, extent, count, b.closed)
    tapers = _tapers(setup, taper, b.length / n)
    wave_ = WaveProfile(b.length, n, a, b.closed, phase, tapers, check_number("amplitude_variation",
                        amplitude_variation), check_number("spacing_variation", spacing_variation),
                        check_number("seed", seed))
    # a loop given as a curve: the wave starts where the user's curve does, not at the chain's vertex
    s0 = setup.curve.get("start_offset", 0.0) if setup.curve else 0.0

    def profile(x):
        return wave_(np.asarray(x, dtype=float) - s0)
    wavelength = b.length / n
    samples_per_wave = check_count("samples_per_wave", samples_per_wave, 2)
    M = check_count("samples_t", samples_t, 2) if samples_t else max(11, int(np.ceil(e / 1.0)) + 1)
    if wavelength / samples_per_wave <= tolerance:
        raise ParameterError(f"count {n:g} gives a wavelength of {wavelength:.4g} mm: its {samples_per_wave} samples "
                             f"would be {wavelength / samples_per_wave:.3g} mm apart, below the tolerance {tolerance} "
                             "mm; use fewer wrinkles (or fewer samples_per_wave)")
    N = int(np.ceil(samples_per_wave * n)) + (0 if b.closed else 1)
    N = max(N, int(np.ceil(b.length / max(wavelength / samples_per_wave, 0.25))))
    out, patches, fans, fit, removed = _wrinkle(
        shell, b, chain, sides, e, profile, wave_.max_amplitude, decay=decay, tolerance=tolerance,
        N=N, M=M, patch_only=patch_only, method=method, timings=timings, warnings=warnings,
        samples_hint=f"samples_per_wave (now {samples_per_wave}, along C) or samples_t (now {M}, along the "
                     f"geodesics)")
    timings["total"] = time.perf_counter() - t0
    params = {"amplitude": a, "extent": e, "count": n, "side": side, "decay": decay, "phase": phase,
              "tolerance": tolerance, "samples": [N, M], "patch_only": patch_only, **wave_.report(s0)}
    report = _common_report("parametric", params, b, setup, fans, fit, out, patches, removed, warnings, timings)
    return _result(out, patches, report, setup, patch_only)


def _tapers(setup, taper, default: float) -> tuple[float, float]:
    """Taper lengths (mm) at C's two ends: ``taper`` at both ends of an open C, or (None) the
    ``default`` at each end that lies inside the surface (half of it at an end pulled back off
    the free boundary; capped at L/2), 0 elsewhere."""
    b = setup.b
    if taper is not None:
        lam = check_number("taper", taper)
        if b.closed and lam > 0:
            raise ParameterError("taper is for the ends of an open C; this C is a closed loop")
        return (0.0, 0.0) if b.closed else (lam, lam)
    inside = setup.open_ends_inside()
    pulled = setup.curve.get("pulled_back", (0.0, 0.0)) if setup.curve else (0.0, 0.0)
    # an end pulled back off the free boundary fades over half the default (it is nearly there)
    return tuple(min(default * (0.5 if p > 0 else 1.0), 0.5 * b.length) if k else 0.0 for k, p in zip(inside, pulled))


def _compound(shapes):
    return make_compound(shapes)


KSTARS = ("gauss-bonnet", "quadrature", "absolute")
SIGNS = ("alternate", "outward", "inward")


def _half_waves(s, L, closed, bounds, amps, signs):
    """Signed profile (mm) at arc lengths ``s``: on paving p (C from ``bounds[p]`` to
    ``bounds[p+1]``) the half-wave ``sign_p a_p sin(pi (s - S_p) / L_p)``."""
    s = np.mod(s, L) if closed else np.asarray(s, dtype=float)
    p = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(amps) - 1)
    x = (s - bounds[p]) / (bounds[p + 1] - bounds[p])
    return signs[p] * amps[p] * np.sin(np.pi * np.clip(x, 0.0, 1.0))


def energy_wrinkle(shape, edges, extent, strips: int = 30, beta: float | None = None, threshold: float | None = None,
                   *, side: str = "auto", sign: str = "alternate", solver: str = "dp", kstar: str = "gauss-bonnet",
                   decay: str = "linear", tolerance: float = 0.01, sub: int = 8, samples_t: int | None = None,
                   patch_only: bool = False, method: str = "rk", curve_tolerance: float = 1.0,
                   taper: float | None = None) -> WrinkleResult:
    """Surface-energy wrinkles (paper §4): how many wrinkles a flat, inelastic sheet forms over
    the region of extent ``extent`` (mm) beside C, and how tall.

    1. ``strips + 1`` geodesics of length e from equispaced points of C cut the region into
       strips; each gets ``K*`` (dimensionless), LG and LO (mm), see :mod:`wrinkle_cq.strips`.
    2. :func:`~wrinkle_cq.energy.pave` merges contiguous strips into pavings of least total
       ``F = beta K* (LG + LO)`` with ``K* >= threshold`` each.
    3. Each paving gets one half-wave ``a_p sin(pi s / L_G,p)`` along C whose arc length is
       ``L'_G = beta K* (L_G + L_O) + L_G`` (:func:`~wrinkle_cq.energy.sine_amplitude`), decaying
       along the geodesics as in :func:`parametric_wrinkle`; then the same rebuild and splice.

    Parameters
    ----------
    strips : number of strips (>= 1)
    beta : material coefficient (> 0): the relative area increase per unit K*
    threshold : least K* of a paving (>= 0; the material's stiffness: higher, fewer wrinkles)
    side : ``auto`` / ``left`` / ``right``, or ``both`` for an interior C: strip k is then the
        union of the strips on the two sides (K* summed, LO the mean of the two offsets)
    sign : ``alternate`` (neighbouring pavings bulge to opposite sides, 2 pavings = 1 wrinkle as
        the paper counts), ``outward`` (all along +N, the face normal: for a solid's shell,
        away from the mold, as leather cannot enter it) or ``inward`` (-N)
    kstar : which integral drives the paving: ``gauss-bonnet`` (default, |∬K dA| per strip by
        Gauss-Bonnet, the paper's method), ``quadrature`` (|∬K dA| by quadrature) or
        ``absolute`` (∬|K| dA by quadrature). Per strip |∬K| equals ∬|K| wherever K keeps its
        sign across the strip; Gauss-Bonnet needs only points and tangents on the strip's
        boundary, so it does not depend on the faces' parametrisations or second derivatives.
    sub : geodesics per strip (even; refine the polylines and the rebuild grid)
    decay, tolerance, patch_only, method, curve_tolerance : as in :func:`parametric_wrinkle`;
        ``edges`` too takes any curve
    taper : mm at each open end of C (as in :func:`parametric_wrinkle`); None (default): the
        first (last) paving's length at an end inside the surface, none on the free boundary

    Returns
    -------
    WrinkleResult ; with no feasible paving (the whole region's K* below ``threshold``) the
    region drapes without wrinkles: ``shape`` is the input shell, ``patch`` None, and the
    report says so (``wrinkles`` 0).
    """
    t0 = time.perf_counter()
    timings: dict = {}
    warnings: list[str] = []
    e = positive("extent", extent)
    if beta is None or threshold is None:
        raise ParameterError("beta (material coefficient) and threshold (least K* of a paving) are required")
    beta, threshold = positive("beta", beta), positive("threshold", threshold, allow_zero=True)
    strips = check_count("strips", strips, 1)
    if sign not in SIGNS:
        raise ParameterError(f"sign must be one of {', '.join(SIGNS)}, got {sign!r}")
    if kstar not in KSTARS:
        raise ParameterError(f"kstar must be one of {', '.join(KSTARS)}, got {kstar!r}")
    if int(sub) != sub or sub < 2 or sub % 2:
        raise ParameterError(f"sub must be an even integer >= 2, got {sub}")
    sub = int(sub)
    setup = _setup(shape, edges, side, decay, tolerance, method, curve_tolerance, patch_only, e)
    shell, b, chain, sides = setup.shell, setup.b, setup.chain, setup.sides
    M = check_count("samples_t", samples_t, 3) if samples_t else max(11, int(np.ceil(e / 1.0)) + 1)
    M += 1 - M % 2  # odd: the strips' quadrature halves the grid (Richardson)
    # one fan per side serves the strips and, when dense enough along C, the rebuild grid
    q = max(sub, 2 * int(np.ceil(b.length / strips / 2.0 / 2.0)))  # <= 2 mm along C
    N = strips * q + (0 if b.closed else 1)
    _check_memory(N, M, len(sides))
    s = b.equispaced(N)
    tracer = Tracer(shell, 1e-9, 5.0)
    fans, per_side = [], []
    for sd in sides:
        t1 = time.perf_counter()
        frames = b.start_frames(s, sd)
        fan = _checked_fan(_trace(shell, tracer, method, frames, e), s, sd, b, e, False, warnings, b.closed)
        timings[f"fan {sd}"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        per_side.append(strips_from_fan(fan, frames, strips, q, e, M))
        timings[f"strips {sd}"] = time.perf_counter() - t2
        fans.append(fan)
    st = per_side[0]
    if len(per_side) == 2:
        o = per_side[1]
        K, Kq, Ka = st.K + o.K, st.K_quadrature + o.K_quadrature, st.K_abs + o.K_abs
        LO, area = 0.5 * (st.LO + o.LO), st.area + o.area
    else:
        K, Kq, Ka, LO, area = st.K, st.K_quadrature, st.K_abs, st.LO, st.area
    LG = st.LG
    Kstar = {"gauss-bonnet": np.abs(K), "quadrature": np.abs(Kq), "absolute": Ka}[kstar]
    t3 = time.perf_counter()
    paving = pave(Kstar, LG, LO, beta, threshold, solver=solver)
    timings["pave"] = time.perf_counter() - t3
    pavings = []
    for p, (i, j) in enumerate(paving.segments):
        kp, lg, lo, ar = (float(np.sum(x[i:j + 1])) for x in (Kstar, LG, LO, area))
        stretched = beta * kp * (lg + lo) + lg
        sg = {"alternate": 1 if p % 2 == 0 else -1, "outward": 1, "inward": -1}[sign]
        pavings.append({"first": int(i), "last": int(j), "K": kp, "LG": lg, "LO": lo, "area": ar,
                        "stretched_length": stretched, "amplitude": sine_amplitude(lg, stretched), "sign": sg,
                        "area_increase_predicted": beta * kp * ar})
    if sign == "alternate" and b.closed and len(pavings) % 2 == 1 and len(pavings) > 1:
        warnings.append(f"{len(pavings)} pavings on a closed loop: the first and the last bulge to the same side")
    params = {"extent": e, "strips": strips, "beta": beta, "threshold": threshold, "side": side, "sign": sign,
              "solver": solver, "kstar": kstar, "decay": decay, "tolerance": tolerance, "sub": sub,
              "samples": [N, M], "patch_only": patch_only}
    energy = {
        "strips": [{"K": float(Kstar[k]), "K_gauss_bonnet": float(K[k]), "K_quadrature": float(Kq[k]),
                    "K_abs": float(Ka[k]), "LG": float(LG[k]), "LO": float(LO[k]), "area": float(area[k])}
                   for k in range(strips)],
        "pavings": pavings,
        "paving_cost": paving.cost,
        "wrinkles": (len(pavings) / 2.0 if sign == "alternate" else float(len(pavings))),
        "area_increase_predicted": float(sum(p["area_increase_predicted"] for p in pavings)),
    }
    if not pavings:
        timings["total"] = time.perf_counter() - t0
        warnings.append(f"no paving reaches the threshold {threshold:g} (total K* {float(Kstar.sum()):.4g}): "
                        "the region drapes without wrinkles; the shape is returned unchanged")
        report = _common_report("energy", params, b, setup, fans, None, shell.shape, [], 0, warnings, timings)
        report.update(energy)
        report["area"]["increase_measured"] = 0.0
        return WrinkleResult(setup.full.shape, None, report, setup.full.shape)
    bounds = np.array([st.s[pv["first"]] for pv in pavings] + [st.s[pavings[-1]["last"] + 1]])
    amps = np.array([pv["amplitude"] for pv in pavings])
    sgn = np.array([pv["sign"] for pv in pavings], dtype=float)
    tapers = _tapers(setup, taper, 0.0)
    if taper is None:  # an end inside the surface: fade over the paving there
        tapers = tuple(float(bounds[1] - bounds[0]) if k == 0 else float(bounds[-1] - bounds[-2]) if t else 0.0
                       for k, t in enumerate(setup.open_ends_inside()))
    params["taper"] = list(tapers)

    def profile(x):
        v = _half_waves(x, b.length, b.closed, bounds, amps, sgn)
        return v if b.closed else v * taper_window(np.asarray(x, dtype=float), b.length, tapers)
    # the half-waves meet with a kink where neighbouring pavings differ: the patch is C0 there
    # (knots of multiplicity 3 at the paving ends) and C2 elsewhere; refine the grid along C
    # (x2, up to x4) if the check points still miss the tolerance
    def fit_breaks(grid, reg):
        u = np.asarray(reg.s, dtype=float)
        if b.closed:
            grid, u = np.concatenate([grid, grid[:1]], axis=0), np.append(u, b.length)
        return fit_patch_breaks(grid, u, reg.t, bounds)

    res = None
    for level in range(3):
        Nr = strips * q * 2 ** level + (0 if b.closed else 1)
        res = _wrinkle(shell, b, chain, sides, e, profile,
                       float(amps.max()), decay=decay, tolerance=tolerance, N=Nr, M=M, patch_only=patch_only,
                       method=method, fans=fans if level == 0 else None, timings=timings, warnings=warnings,
                       raise_on_fit=level == 2, fit=fit_breaks, pieces=lambda sf: split_at_breaks(sf, bounds),
                       samples_hint=f"samples_t (now {M}, along the geodesics; along C the samples were doubled "
                                    f"twice already)")
        if res is not None:
            break
    params["samples"] = [Nr, M]
    out, patches, fans, fit, removed = res
    timings["total"] = time.perf_counter() - t0
    report = _common_report("energy", params, b, setup, fans, fit, out, patches, removed, warnings, timings)
    report.update(energy)
    if not patch_only:
        report["area"]["increase_measured"] = report["area"]["after"] - report["area"]["before"]
    return _result(out, patches, report, setup, patch_only)
