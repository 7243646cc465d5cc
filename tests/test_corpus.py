"""The corpus sweep (issue 12): every fixture file and the third-party files of ../shared/external
through every layer. Every face evaluates as OCCT does; ``inspect`` works; on each free chain
(and on a few interior edges, both sides) a geodesic offset and a small parametric wrinkle either
succeed (a valid shell, the fit within its tolerance) or are refused with a geometric reason.
Never an internal error, never "disconnected", never "degenerate" on a face that is not."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import EXTERNAL, FIXTURE_NAMES, IGES_FIXTURES, fixture_path
from OCP.BRepCheck import BRepCheck_Analyzer

import wrinkle_cq as wq
from wrinkle_cq.geometry.sewing import model_size
from wrinkle_cq.io.inspection import describe
from wrinkle_cq.io.shapes import read_model

FILES = [fixture_path(n) for n in FIXTURE_NAMES] + sorted(IGES_FIXTURES.glob("*.igs"))
EXTERNAL_FILES = ["impeller.igs", "goteborg.iges", "Ventilator.stp"]
# what a refusal may say: the geometry's own limits (DESIGN.md: a clear, geometric reason)
GEOMETRIC = (
    "fold",
    "free boundary",
    "radius of curvature",
    "turns by",
    "crease",
    "tear",
    "leaves the shell",
    "cut",
    "cross right at C",
    "runs out of the surface",
    "no surface on the",
    "did not sew",
    "offset",
    "sharp",
    "deviates",
    "is not valid",
)
MAX_CHAINS = 4  # per file: the longest free chains
MAX_INTERIOR = 2  # per file: interior edges wrinkled on both sides


def _paths(quick=()):
    """The corpus as parameters; the files named in ``quick`` are in the quick subset too."""
    out = [pytest.param(p, id=p.name, marks=[pytest.mark.quick] if p.name in quick else []) for p in FILES]
    for name in EXTERNAL_FILES:
        out.append(
            pytest.param(
                EXTERNAL / name,
                id=name,
                marks=pytest.mark.skipif(
                    not (EXTERNAL / name).exists(),
                    reason=f"{EXTERNAL / name} absent (third-party data beside the repo)",
                ),
            )
        )
    return out


_MODELS: dict = {}
pytestmark = pytest.mark.xdist_group("corpus")  # one worker reads each file once (the impeller takes 11 s to sew)


def _model(path):
    if path not in _MODELS:  # (the impeller takes 11 s to sew: read each file once)
        _MODELS[path] = read_model(path)
    return _MODELS[path]


def _refusal_is_geometric(exc: Exception) -> None:
    msg = str(exc)
    assert isinstance(exc, wq.WrinkleError), f"internal error: {type(exc).__name__}: {msg}"
    assert "disconnected" not in msg and "degenerate" not in msg, msg
    assert isinstance(exc, wq.GeometryError) and any(k in msg for k in GEOMETRIC), msg
    assert "\n" not in msg and "<= 0 mm" not in msg, msg


def _small_wrinkle(shell, edges, length, size, side):
    e = float(np.clip(0.02 * size, 0.5, 0.25 * length))
    a = 0.15 * e
    n = max(2, int(round(length / (6 * e))))
    return wq.parametric_wrinkle(shell, edges, a, e, n, side=side)


@pytest.mark.slow
@pytest.mark.parametrize("path", _paths(quick=("sphere_cap.step",)))
def test_corpus_sweep(path):
    model = _model(path)
    shape = model.shape
    shell = wq.Shell(shape)
    assert shell.n_faces > 0
    # every face (a spread of at most 60 on big files) evaluates as BRepAdaptor_Surface does
    rng = np.random.default_rng(0)
    step = max(1, shell.n_faces // 60)
    for fi in range(0, shell.n_faces, step):
        fs = shell.surface(fi)
        u0, u1, v0, v1 = fs.uv_bounds
        u, v = rng.uniform(u0, u1, 12), rng.uniform(v0, v1, 12)
        D, R = fs.derivatives(u, v, 2), fs.reference_derivatives(u, v, 2)
        for i, j in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)):
            scale = max(1.0, float(np.abs(R[i, j]).max()))
            assert np.abs(D[i, j] - R[i, j]).max() <= 1e-9 * scale, (path.name, fi, fs.kind, (i, j))
        smp = fs.sample(u, v)  # no "degenerate over a whole neighbourhood" on a face that is not
        assert np.all(np.isfinite(smp.normal)) and np.all(np.isfinite(smp.K))
    info = describe(shell, sewing=model.sewing)
    assert len(info["faces"]) == shell.n_faces and len(info["edges"]) == shell.n_edges
    assert sum(len(s["faces"]) for s in info["shells"]) == shell.n_faces
    size = model_size(shape)
    chains = sorted(shell.chains(), key=lambda c: -sum(shell.edge_info(e).length for e in c.edges))[:MAX_CHAINS]
    interior = [
        e
        for e in range(shell.n_edges)
        if len(shell.edge_faces[e]) == 2 and not shell.is_seam(e) and shell.edge_info(e).length > 0.05 * size
    ][:MAX_INTERIOR]
    cases = [(list(c.edges), "auto") for c in chains] + [([e], "both") for e in interior]
    done = refused = 0
    reasons = []
    for edges, side in cases:
        length = sum(shell.edge_info(e).length for e in edges)
        if side == "auto":
            try:
                oc = wq.geodesic_offset_curve(shell, edges, float(np.clip(0.02 * size, 0.5, 0.25 * length)))
                assert oc.max_deviation <= 0.01, (path.name, edges, oc.max_deviation)
            except wq.WrinkleError as exc:
                _refusal_is_geometric(exc)
        try:
            r = _small_wrinkle(shell, edges, length, size, side)
        except Exception as exc:  # noqa: BLE001 - the sweep tells a refusal from a crash
            _refusal_is_geometric(exc)
            refused += 1
            reasons.append(f"{edges} {side}: {str(exc)[:90]}")
            continue
        assert r.report["fit"]["max_deviation"] <= r.report["fit"]["tolerance"], (path.name, edges)
        assert BRepCheck_Analyzer(r.shape.wrapped).IsValid() or not BRepCheck_Analyzer(shape).IsValid(), (
            path.name,
            edges,
        )
        done += 1
    assert done + refused == len(cases)
    print(f"\n{path.name}: {done} wrinkled, {refused} refused" + "".join(f"\n  {r}" for r in reasons))


@pytest.mark.parametrize("path", _paths())
def test_corpus_sections(path):
    """A plane section through the middle of each model (normal along its longest side), as C:
    resolved, imprinted or kept on the surface, and wrinkled on both sides: a valid result or a
    geometric refusal (issue 15: every layer on real files)."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    model = _model(path)
    box = Bnd_Box()
    BRepBndLib.Add_s(model.shape, box)
    lo, hi = np.array(box.Get()[:3]), np.array(box.Get()[3:])
    axis = np.zeros(3)
    axis[int(np.argmax(hi - lo))] = 1.0
    size = float(np.linalg.norm(hi - lo))
    e = float(np.clip(0.02 * size, 0.5, 10.0))
    section = wq.Section(tuple(0.5 * (lo + hi) + 1e-3 * size), tuple(axis))
    shell = wq.Shell(model.shape)
    if shell.n_faces > 100:  # the impeller: the curve layer only (packing 277 faces for the tracer takes 30 s;
        # its wrinkles are swept above along its edges)
        from wrinkle_cq.wrinkle.imprint import boundary_on

        try:
            out, b, cur = boundary_on(shell, section, 1.0, e)
        except Exception as exc:  # noqa: BLE001 - classified below
            _refusal_is_geometric(exc)
            return
        pts = b.sample(np.linspace(0.0, b.length, 50)).point
        from wrinkle_cq.geometry.nearest import nearest_on_shell

        assert float(np.max(nearest_on_shell(out, pts, within=1.0)[3])) < 1e-4  # C lies on the shell
        return
    try:
        res = wq.parametric_wrinkle(model.shape, section, 0.15 * e, e, 6)
    except wq.ShapeError as exc:  # the plane misses the shell (a hollow middle)
        assert "does not cut the shell" in str(exc)
        return
    except Exception as exc:  # noqa: BLE001 - classified below
        _refusal_is_geometric(exc)
        return
    assert res.report["fit"]["max_deviation"] <= res.report["fit"]["tolerance"]
    assert BRepCheck_Analyzer(res.topods_shape).IsValid() or res.report["boundary"]["curve"]["imprinted"] is not None
