"""The surface-energy wrinkle operator end to end (paper §4) on the fixtures."""

from __future__ import annotations

import json

import cadquery as cq
import cli_fork
import numpy as np
import pytest
from conftest import fixture_path
from OCP.BRepCheck import BRepCheck_Analyzer

import wrinkle_cq as wq
from wrinkle_cq.wrinkle.energy import half_wave_length
from wrinkle_cq.wrinkle.splice import _free_length

RIM = [2, 5, 8, 11]  # ellipsoid_mold: the free rim loop z = 0


@pytest.fixture(scope="module")
def mold_result():
    src = wq.read_step(fixture_path("ellipsoid_mold"))
    return src, wq.energy_wrinkle(src, RIM, 15.0, 30, beta=0.05, threshold=0.1)


def test_ellipsoid_end_to_end(mold_result):
    src, r = mold_result
    rep = r.report
    assert BRepCheck_Analyzer(r.shape.wrapped).IsValid()
    # sewn: the only free boundary is the (now wrinkled, longer) rim; it grows by 9 % (the inward
    # half-waves, up to 7.7 mm deep, take up their material against the first-order loss -2Hw)
    grown = _free_length(wq.Shell(r.shape)) - _free_length(wq.Shell(src))
    assert 0 < grown < 0.12 * rep["boundary"]["length"]
    assert rep["fit"]["max_deviation"] <= rep["fit"]["tolerance"] == 0.01
    # the pavings partition the strips, each meets the threshold, signs alternate
    segs = [(p["first"], p["last"]) for p in rep["pavings"]]
    assert segs[0][0] == 0 and segs[-1][1] == 29 and all(b[0] == a[1] + 1 for a, b in zip(segs, segs[1:]))
    assert all(p["K"] >= 0.1 - 1e-12 for p in rep["pavings"])
    assert [p["sign"] for p in rep["pavings"]] == [(-1) ** i for i in range(len(segs))]
    assert rep["wrinkles"] == len(segs) / 2
    for p in rep["pavings"]:  # the paper's half-wave's arc length is L'_G
        assert half_wave_length(p["LG"], p["amplitude_paper"]) == pytest.approx(
            0.05 * p["K"] * (p["LG"] + p["LO"]) + p["LG"], rel=1e-10
        )
    # Gauss-Bonnet and quadrature agree on every strip
    for s in rep["strips"]:
        assert s["K_gauss_bonnet"] == pytest.approx(s["K_quadrature"], rel=1e-4)
    # measured extra material against its target beta K* A (41.1 mm2; the paper's amplitudes: 38.7)
    meas, pred = rep["area"]["increase_measured"], rep["area_increase_predicted"]
    assert meas > 0 and abs(meas / pred - 1) < 0.02


def test_the_displacement_never_exceeds_the_largest_amplitude(mold_result):
    src, r = mold_result
    amax = max(p["amplitude"] for p in r.report["pavings"])
    pts = np.array([v.toTuple() for v in r.patch.Vertices()] + [f.Center().toTuple() for f in r.patch.Faces()])
    shell = wq.Shell(src)
    d = np.min([shell.surface(f).project(pts).distance for f in range(shell.n_faces)], axis=0)
    assert np.max(d) <= amax + 0.01


@pytest.mark.quick
def test_raising_the_threshold_never_adds_pavings(mold_result):
    _, r = mold_result
    st = r.report["strips"]
    K, LG, LO = (np.array([s[k] for s in st]) for k in ("K", "LG", "LO"))
    counts = [len(wq.pave(K, LG, LO, 0.05, thr).segments) for thr in np.linspace(0.0, K.sum(), 40)]
    assert all(b <= a for a, b in zip(counts, counts[1:])) and counts[0] == 30 and counts[-1] == 1


@pytest.mark.quick
def test_no_feasible_paving_drapes_without_wrinkles(tmp_path):
    from wrinkle_cq.apps.preview import plot_energy

    src = wq.read_step(fixture_path("ellipsoid_mold"))
    r = wq.energy_wrinkle(src, RIM, 15.0, 10, beta=0.05, threshold=100.0)
    assert r.patch is None and r.report["wrinkles"] == 0 and r.report["pavings"] == []
    assert r.report["area_increase_measured"] == 0.0 and r.report["unreachable"] == r.report["sign_flipped"] == []
    plot_energy(r.report, tmp_path / "k.png")  # the strips, no paving panel to fill
    assert (tmp_path / "k.png").read_bytes()[:4] == b"\x89PNG"
    assert "drapes without wrinkles" in r.report["warnings"][-1]
    assert r.report["area"]["after"] == pytest.approx(r.report["area"]["before"], rel=1e-12)


def test_shoe_last_feather_line_both_sides():
    """The feather line is an interior crease (sole / sides): strips on both sides, one
    displacement direction on C (the normals' bisector), sewn back without a tear."""
    src = wq.read_step(fixture_path("shoe_last"))
    r = wq.energy_wrinkle(src, [0, 1], 15.0, 30, beta=0.05, threshold=0.05, side="both")
    rep = r.report
    assert BRepCheck_Analyzer(r.shape.wrapped).IsValid()
    assert _free_length(wq.Shell(r.shape)) == pytest.approx(0.0, abs=1e-6)  # the last stays closed
    assert rep["fit"]["max_deviation"] <= 0.01
    assert len(rep["pavings"]) >= 2 and rep["wrinkles"] == len(rep["pavings"]) / 2
    assert abs(rep["area"]["after"] - rep["area"]["before"]) < 0.02 * rep["area"]["before"]
    with pytest.raises(wq.ParameterError, match="tear"):
        wq.energy_wrinkle(src, [0, 1], 15.0, 30, beta=0.05, threshold=0.05, side="left")


def test_workplane_method_matches_the_function(mold_result):
    src, r = mold_result
    shape = wq.to_cq(src)
    rim = [cq.Edge(wq.edges_of(shape)[i]) for i in RIM]
    wp = cq.Workplane().add(shape).newObject(rim).wrinkleEnergy(15.0, 30, beta=0.05, threshold=0.1)
    assert wp.val().Area() == pytest.approx(r.shape.Area(), rel=1e-9)


def _cli(*args):
    return cli_fork.run(*args, text=True)  # python -m wrinkle_cq ARGS, forked warm


def test_cli_energy(tmp_path):
    out, rep, plot = tmp_path / "w.step", tmp_path / "r.json", tmp_path / "k.png"
    p = _cli(
        "energy",
        fixture_path("ellipsoid_mold"),
        "-o",
        out,
        "--edges",
        "2,5,8,11",
        "--extent",
        15,
        "--strips",
        12,
        "--beta",
        0.05,
        "--threshold",
        0.2,
        "--report",
        rep,
        "--plot",
        plot,
    )
    assert p.returncode == 0, p.stderr
    data = json.loads(rep.read_text())
    assert {"strips", "pavings", "wrinkles", "area_increase_predicted"} <= set(data)
    assert set(data["strips"][0]) >= {"K", "K_quadrature", "LG", "LO"}
    assert set(data["pavings"][0]) >= {
        "first",
        "last",
        "K",
        "LG",
        "LO",
        "amplitude",
        "sign",
        "amplitude_paper",
        "area",
        "area_increase_predicted",
        "area_increase_measured",
    }
    assert data["parameters"]["amplitude_model"] == "material"
    assert (
        f"target {data['area_increase_predicted']:.1f} mm2, measured {data['area_increase_measured']:.1f} mm2"
        in p.stdout
    )
    assert plot.read_bytes()[:4] == b"\x89PNG"
    assert BRepCheck_Analyzer(wq.read_step(out).wrapped).IsValid()


def test_cli_energy_paper_amplitude_model(tmp_path):
    """``--amplitude-model paper``: the paper's boundary-length amplitudes, reported as such."""
    out, rep = tmp_path / "w.step", tmp_path / "r.json"
    p = _cli(
        "energy",
        fixture_path("ellipsoid_mold"),
        "-o",
        out,
        "--edges",
        "2,5,8,11",
        "--extent",
        15,
        "--strips",
        12,
        "--beta",
        0.05,
        "--threshold",
        0.2,
        "--amplitude-model",
        "paper",
        "--report",
        rep,
    )
    assert p.returncode == 0, p.stderr
    data = json.loads(rep.read_text())
    assert data["parameters"]["amplitude_model"] == "paper" and "paper amplitudes" in p.stdout
    assert all(x["amplitude"] == x["amplitude_paper"] for x in data["pavings"])
    bad = _cli(
        "energy",
        fixture_path("ellipsoid_mold"),
        "-o",
        out,
        "--edges",
        "2,5,8,11",
        "--extent",
        15,
        "--beta",
        0.05,
        "--threshold",
        0.2,
        "--amplitude-model",
        "exact",
        "--force",
    )
    assert bad.returncode == 2 and "amplitude-model" in bad.stderr


@pytest.mark.parametrize(
    "flag,value,msg",
    [
        ("--strips", "0", "strips"),
        ("--strips", "2.5", "strips"),
        ("--beta", "0", "beta"),
        ("--beta", "nan", "beta"),
        ("--threshold", "-1", "threshold"),
        ("--threshold", "inf", "threshold"),
        ("--extent", "0", "extent"),
        ("--extent", "nan", "extent"),
    ],
)
def test_cli_energy_bad_parameters_exit_2(tmp_path, flag, value, msg):
    args = {"--extent": "15", "--strips": "12", "--beta": "0.05", "--threshold": "0.1"}
    args[flag] = value
    out = tmp_path / "w.step"
    p = _cli(
        "energy",
        fixture_path("ellipsoid_mold"),
        "-o",
        out,
        "--edges",
        "2,5,8,11",
        *[x for kv in args.items() for x in kv],
    )
    assert p.returncode == 2 and msg in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and not out.exists()
