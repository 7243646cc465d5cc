"""Issue 23: the energy operator's wrinkles take up the material they promise.

Truth: on a sphere zone and a torus band (rotationally symmetric about C's axis, so a paving's
displaced area depends only on its length along C, its amplitude and sign) the area of the
displaced surface ``P + w N`` is integrated in closed-form coordinates by converged Gauss
quadrature, independently of the operator's grid, spline and OCCT measurement. On the bundled
fixtures the increase OCCT measures on the output per paving is held against its target.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import fixture_path

import wrinkle_cq as wq
from wrinkle_cq.wrinkle.energy import sine_amplitude

BETA = 0.05


def _gauss(n: int, lo: float, hi: float):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (hi - lo) * x + 0.5 * (hi + lo), 0.5 * (hi - lo) * w


def _outward(shape, point, radial) -> float:
    """+1 when the face's normal at ``point`` (mm) is ``radial``, -1 when it is opposite."""
    sh = wq.Shell(shape)
    pr = sh.surface(0).project(np.array([point], dtype=float))
    n = sh.surface(0).sample(pr.uv[:, 0], pr.uv[:, 1]).normal[0]
    return float(np.sign(np.dot(n, radial)))


def _wave(LG, a, e, s, t):
    """The operator's linear-decay half-wave (mm) and its derivatives along s and t."""
    S, T = np.meshgrid(s, t, indexing="ij")
    g, dg = np.sin(np.pi * S / LG), np.pi / LG * np.cos(np.pi * S / LG)
    d, dd = 1.0 - np.abs(T) / e, -np.sign(T) / e
    return a * g * d, a * dg * d, a * g * dd


def _sphere_increase(R, LG, a, e, n, nodes=400):
    """Exact area increase (mm²) of the zone [0, LG] x [0, e] (arc lengths along the equator
    and up the meridians) of a sphere of radius R displaced by ``n w`` along its outward
    normal: ``r = rho n(lat, lon)``, ``dA = rho sqrt(rho² cos² lat + rho_lat² cos² lat + rho_lon²)``."""
    s, ws = _gauss(nodes, 0.0, LG)
    t, wt = _gauss(nodes, 0.0, e)
    w, ws_, wt_ = _wave(LG, a, e, s, t)
    lat = t[None, :] / R
    rho, r_lat, r_lon = R + n * w, n * wt_ * R, n * ws_ * R
    dA = rho * np.sqrt(rho**2 * np.cos(lat) ** 2 + r_lat**2 * np.cos(lat) ** 2 + r_lon**2)
    base = R**2 * np.cos(lat)
    return float(np.einsum("i,j,ij->", ws, wt, dA - base)) / R**2  # d lat d lon = ds dt / R²


def _torus_increase(R, r, LG, a, e, n, nodes=400):
    """Exact area increase (mm²) of the band [0, LG] x [-e, e] (arc lengths along the outer
    equator and along the meridian circles) of the torus of radii R, r displaced by ``n w``
    along its outward normal: a torus of minor radius ``rho = r + n w``,
    ``|X_phi x X_v|² = (R + rho cos v)² (rho² + rho_v²) + rho² rho_phi²``."""
    s, ws = _gauss(nodes, 0.0, LG)
    out = 0.0
    for lo, hi in ((-e, 0.0), (0.0, e)):  # the decay's kink on C: each side on its own
        t, wt = _gauss(nodes, lo, hi)
        w, ws_, wt_ = _wave(LG, a, e, s, t)
        v = t[None, :] / r
        rho, r_v, r_phi = r + n * w, n * wt_ * r, n * ws_ * (R + r)
        dA = np.sqrt((R + rho * np.cos(v)) ** 2 * (rho**2 + r_v**2) + rho**2 * r_phi**2)
        base = (R + r * np.cos(v)) * r
        out += float(np.einsum("i,j,ij->", ws, wt, dA - base)) / (r * (R + r))  # dv dphi = dt ds / (r (R + r))
    return out


def test_the_quadrature_is_converged():
    """The truth's own checks: doubling the nodes changes nothing, a zero amplitude gives zero,
    and at a small amplitude the exact increase is the issue's second-order formula
    ``integral of (-2 H w + K w² + |grad w|² / 2) dA`` (sphere, outward normal: H = -1/R, K = 1/R²)
    up to its third-order remainder."""
    for f in (
        lambda k: _sphere_increase(50.0, 26.0, 3.0, 15.0, -1, k),
        lambda k: _torus_increase(60.0, 20.0, 40.0, 3.0, 15.0, 1, k),
    ):
        assert f(200) == pytest.approx(f(400), rel=1e-9)
    assert _sphere_increase(50.0, 26.0, 0.0, 15.0, 1) == pytest.approx(0.0, abs=1e-12)
    R, LG, e = 50.0, 26.0, 15.0
    s, ws = _gauss(200, 0.0, LG)
    t, wt = _gauss(200, 0.0, e)
    for n, a in ((1, 0.05), (-1, 0.05)):
        w, w_s, w_t = _wave(LG, n * a, e, s, t)
        c = np.cos(t[None, :] / R)  # arc length along the parallel at latitude t/R: c ds
        second = (2 * w / R + w**2 / R**2 + 0.5 * ((w_s / c) ** 2 + w_t**2)) * c
        assert _sphere_increase(R, LG, a, e, n) == pytest.approx(float(np.einsum("i,j,ij->", ws, wt, second)), rel=2e-3)


def _truth_case(name):
    if name == "sphere":  # the cap's equator rim (R 50), wrinkled up the meridians
        src = wq.read_step(fixture_path("sphere_cap"))
        n = _outward(src, (50.0 * np.cos(0.1), 0.0, 50.0 * np.sin(0.1)), np.array([np.cos(0.1), 0, np.sin(0.1)]))
        return src, [1], {}, lambda LG, a: _sphere_increase(50.0, LG, a, 15.0, n)
    src = wq.read_step(fixture_path("torus"))  # the outer equator (R 60, r 20), both sides
    n = _outward(src, (80.0, 0.0, 0.0), np.array([1.0, 0, 0]))
    return (
        src,
        wq.Section((80.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
        {},
        lambda LG, a: _torus_increase(60.0, 20.0, LG, a, 15.0, n),
    )


@pytest.mark.parametrize("model", ["material", "paper"])
@pytest.mark.parametrize("name", ["sphere", "torus"])
def test_displaced_area_against_the_closed_form(name, model):
    """Per paving, the exact area increase of the displaced surface at the amplitude the operator
    chose, against OCCT's measurement on the output (both models) and against the target
    ``beta K* A`` (material model: within 0.2 %, measured 1e-5; the paper's rule misses it, by the first-order
    term ``-2 H w``: its outward half-waves take up more, its inward ones less or negative)."""
    src, edges, kw, truth = _truth_case(name)
    r = wq.energy_wrinkle(src, edges, 15.0, 12, beta=BETA, threshold=0.1, amplitude_model=model, **kw)
    rep = r.report
    assert rep["parameters"]["amplitude_model"] == model and len(rep["pavings"]) == 12
    assert rep["sign_flipped"] == [] and rep["unreachable"] == []
    for p in rep["pavings"]:
        exact = truth(p["LG"], p["sign"] * p["amplitude"])
        assert p["area_increase_measured"] == pytest.approx(exact, rel=2e-3, abs=0.01)
        if model == "material":
            assert exact == pytest.approx(p["area_increase_predicted"], rel=2e-3)
        else:  # the paper's boundary-length amplitude, and what it really takes up
            assert p["amplitude"] == p["amplitude_paper"]
            assert (exact > p["area_increase_predicted"]) == (p["sign"] > 0)
    if model == "paper":
        ratio = rep["area_increase_measured"] / rep["area_increase_predicted"]
        assert not 0.98 < ratio < 1.02


# ----------------------------------------------------------------------------- fixtures

FIXTURES = {  # C, extent, strips, threshold, options: few strips, to stay fast
    "ellipsoid_mold": ([2, 5, 8, 11], 15.0, 12, 0.2, {}),
    "shoe_last": ([0, 1], 15.0, 12, 0.1, {"side": "both"}),
    "lofted_last": ([2], 15.0, 12, 0.1, {}),
}


@pytest.mark.parametrize("sign", ["alternate", "outward"])
@pytest.mark.parametrize("name", sorted(FIXTURES))
def test_measured_extra_material_meets_its_target_per_paving(name, sign):
    """Done-when: on every fixture, with the default sign and with outward, the increase OCCT
    measures on each paving's output faces is within 2 % of its target ``beta K* A`` wherever the
    target is reachable, and in total; a paving whose side could not take it up is named."""
    edges, e, strips, thr, kw = FIXTURES[name]
    src = wq.read_step(fixture_path(name))
    rep = wq.energy_wrinkle(src, edges, e, strips, beta=BETA, threshold=thr, sign=sign, **kw).report
    pv = rep["pavings"]
    assert len(pv) >= 2
    for k, p in enumerate(pv):
        assert set(p) >= {
            "K",
            "area",
            "area_increase_predicted",
            "amplitude_paper",
            "amplitude",
            "area_increase_measured",
            "reachable",
            "sign_flipped",
        }
        assert p["area_increase_predicted"] == pytest.approx(BETA * p["K"] * p["area"], rel=1e-12)
        if k in rep["unreachable"]:
            assert not p["reachable"]
        else:
            assert p["area_increase_measured"] / p["area_increase_predicted"] == pytest.approx(1.0, abs=0.02)
    if not rep["unreachable"]:
        assert rep["area_increase_measured"] / rep["area_increase_predicted"] == pytest.approx(1.0, abs=0.02)
    named = [w for w in rep["warnings"] if "cannot take up" in w]
    if rep["unreachable"] or rep["sign_flipped"]:
        assert len(named) == 1 and all(str(k) in named[0] for k in rep["unreachable"] + rep["sign_flipped"])
    else:
        assert not named
    if sign == "outward":
        assert rep["sign_flipped"] == [] and all(p["sign"] == 1 for p in pv)
    if name == "shoe_last" and sign == "alternate":  # its convex crease: every inward paving flips
        assert rep["sign_flipped"] == [k for k in range(len(pv)) if k % 2 == 1]
        assert all(p["sign"] == 1 for p in pv) and rep["unreachable"] == []


def test_the_paper_model_reproduces_the_papers_amplitudes():
    """``amplitude_model="paper"`` is main's rule unchanged: each amplitude is exactly the half-wave
    whose arc length is ``L'_G = beta K* (L_G + L_O) + L_G``, signs alternate, and the mold's
    output takes up the 38.7 mm² measured before the material-exact model (README)."""
    src = wq.read_step(fixture_path("ellipsoid_mold"))
    rep = wq.energy_wrinkle(src, [2, 5, 8, 11], 15.0, 30, beta=BETA, threshold=0.1, amplitude_model="paper").report
    for k, p in enumerate(rep["pavings"]):
        assert (
            p["amplitude"]
            == p["amplitude_paper"]
            == sine_amplitude(p["LG"], BETA * p["K"] * (p["LG"] + p["LO"]) + p["LG"])
        )
        assert p["sign"] == (-1) ** k
    assert rep["area"]["increase_measured"] == pytest.approx(38.7, abs=0.05)
    assert rep["area_increase_predicted"] == pytest.approx(41.1, abs=0.05)
    # the material-exact model keeps the paving (the DP optimum) and its targets untouched
    mat = wq.energy_wrinkle(src, [2, 5, 8, 11], 15.0, 30, beta=BETA, threshold=0.1).report
    keep = ("first", "last", "K", "LG", "LO", "area", "area_increase_predicted", "amplitude_paper")
    assert [{k: p[k] for k in keep} for p in mat["pavings"]] == [{k: p[k] for k in keep} for p in rep["pavings"]]
    assert mat["paving_cost"] == rep["paving_cost"]


def test_pavings_out_of_reach_are_named():
    """``sign="inward"`` on the shoe last's convex crease: no inward amplitude below the limit
    (the smallest radius of curvature) takes up the material, so every paving is listed as out of
    reach, keeps the amplitude that comes closest (short of its target) and one warning names them."""
    src = wq.read_step(fixture_path("shoe_last"))
    rep = wq.energy_wrinkle(src, [0, 1], 15.0, 12, beta=BETA, threshold=0.1, side="both", sign="inward").report
    pv = rep["pavings"]
    assert rep["unreachable"] == list(range(len(pv))) and rep["sign_flipped"] == []
    assert all(not p["reachable"] and p["sign"] == -1 for p in pv)
    assert all(p["area_increase_measured"] < 0.98 * p["area_increase_predicted"] for p in pv)
    assert all(0 <= p["amplitude"] <= p["amplitude_limit"] for p in pv)
    named = [w for w in rep["warnings"] if "cannot take up" in w]
    assert len(named) == 1 and "closest" in named[0] and all(str(k) in named[0] for k in range(len(pv)))


@pytest.mark.quick
def test_a_bad_amplitude_model_is_refused():
    src = wq.read_step(fixture_path("ellipsoid_mold"))
    with pytest.raises(wq.ParameterError, match="amplitude_model must be one of material, paper"):
        wq.energy_wrinkle(src, [2, 5, 8, 11], 15.0, 6, beta=BETA, threshold=0.1, amplitude_model="exact")


@pytest.mark.quick
def test_a_job_file_takes_the_amplitude_model(tmp_path):
    """The job key ``amplitude_model`` is checked with the job file and reaches the operator."""
    from wrinkle_cq.apps.execute import run_job
    from wrinkle_cq.apps.jobs import load_jobs

    job = tmp_path / "j.toml"
    job.write_text(
        f'input = "{fixture_path("ellipsoid_mold")}"\noperator = "energy"\nedges = [2, 5, 8, 11]\n'
        f'output = "{tmp_path / "o.step"}"\nreport = "{tmp_path / "r.json"}"\n'
        'parameters = { extent = 15.0, strips = 12, beta = 0.05, threshold = 0.2, amplitude_model = "paper" }\n'
    )
    (j,) = load_jobs(job)
    res = run_job(j)
    assert res.status == "done", res.error
    rep = json.loads((tmp_path / "r.json").read_text())
    assert (res.summary["material_target"], res.summary["material_measured"]) == (
        rep["area_increase_predicted"],
        rep["area_increase_measured"],
    )
    assert rep["parameters"]["amplitude_model"] == "paper"
    assert all(x["amplitude"] == x["amplitude_paper"] for x in rep["pavings"])
