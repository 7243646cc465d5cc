"""What a CadQuery user writes: shapes read as CadQuery shapes, C picked without edge indices
(``freeBoundary``, ``chain``), results that carry their report, errors that name the parameter."""

from __future__ import annotations

import subprocess
import sys

import cadquery as cq
import pytest
from conftest import IGES_FIXTURES, fixture_path

import wrinkle_cq as wq
from wrinkle_cq.apps.selectors import chain_through

UPPER = fixture_path("shoe_upper")
TOP_LINE = {3, 6, 9, 11}  # as `wrinkle-cq inspect` lists the upper's top line
LASTING_MARGIN = {1, 4, 7, 10}


def _indices(wp, shape):
    shell = wq.Shell(shape)
    return [shell.edge_index(e) for e in wp.vals()]


@pytest.mark.parametrize(
    "reader, path", [(wq.read_step, UPPER), (wq.read_shape, UPPER), (wq.read_iges, IGES_FIXTURES / "loose_upper.igs")]
)
def test_readers_give_cadquery_shapes_that_a_workplane_takes(reader, path):
    shape = reader(path)
    assert isinstance(shape, cq.Shape)
    assert type(shape.wrapped).__name__.startswith("TopoDS_")
    wp = cq.Workplane().add(shape)
    assert len(wp.faces().vals()) == len(wq.faces_of(shape)) > 0
    assert len(wp.edges().vals()) == len(wq.edges_of(shape))
    assert wq.to_cq(shape) is shape


@pytest.mark.quick
def test_free_boundary_by_direction_index_and_point():
    upper = wq.read_step(UPPER)
    wp = cq.Workplane().add(upper)
    assert set(_indices(wp.freeBoundary(">Z"), upper)) == TOP_LINE
    assert set(_indices(wp.freeBoundary("<Z"), upper)) == LASTING_MARGIN
    assert set(_indices(wp.freeBoundary(">-Z"), upper)) == LASTING_MARGIN
    chains = wq.Shell(upper).chains()
    assert set(_indices(wp.freeBoundary(1), upper)) == set(chains[1].edges)
    assert set(_indices(wp.freeBoundary(), upper)) == TOP_LINE | LASTING_MARGIN
    mid = wq.Shell(upper).edge_info(6).midpoint  # a point on the top line, moved off it by 2 mm
    assert set(_indices(wp.freeBoundary(tuple(mid + [0.0, 0.0, 2.0])), upper)) == TOP_LINE


@pytest.mark.parametrize(
    "which, error, words",
    [
        (2, wq.IndexOutOfRangeError, "2 free chain(s): 0..1"),
        ("Z", wq.ParameterError, "a direction such as '>Z'"),
        (">W", wq.ParameterError, "X, Y or Z"),
        ((1.0, 2.0), wq.ParameterError, "a point"),
        (True, wq.ParameterError, "an index"),
    ],
)
def test_free_boundary_refuses_a_bad_choice_by_name(which, error, words):
    with pytest.raises(error) as ei:
        cq.Workplane().add(wq.read_step(UPPER)).freeBoundary(which)
    assert words in str(ei.value)


def test_free_boundary_of_a_closed_shape_and_of_a_raw_shape():
    last = wq.read_step(fixture_path("shoe_last"))  # closed: no free boundary
    with pytest.raises(wq.ShapeError, match="no free boundary"):
        cq.Workplane().add(last).freeBoundary()
    with pytest.raises(wq.ShapeError, match="raw OCP shape"):
        cq.Workplane().add(last.wrapped).freeBoundary()


@pytest.mark.quick
def test_chain_grows_an_edge_to_its_smooth_loop_or_free_chain():
    last = wq.read_step(fixture_path("shoe_last"))
    feather = cq.Workplane().add(last).edges(cq.selectors.NearestToPointSelector((150.0, 37.0, 4.0))).chain()
    assert set(_indices(feather, last)) == {0, 1}  # the feather line: the two edges of one smooth loop
    shell = wq.Shell(last)
    c = chain_through(shell, [0])
    assert c.closed and set(c.edges) == {0, 1}
    # an edge whose neighbours turn away by more than 5 degrees stays alone
    assert chain_through(shell, [3]).edges == (3,)
    upper = wq.read_step(UPPER)
    one = (
        cq.Workplane()
        .add(upper)
        .edges(cq.selectors.NearestToPointSelector(tuple(wq.Shell(upper).edge_info(9).midpoint)))
        .chain()
    )
    assert set(_indices(one, upper)) == TOP_LINE


def test_workplane_wrinkle_from_free_boundary_carries_its_report_and_equals_the_api():
    upper = wq.read_step(UPPER)
    wp = cq.Workplane().add(upper).freeBoundary(">Z").wrinkle(amplitude=2.0, extent=10.0, count=10)
    ref = wq.parametric_wrinkle(upper, sorted(TOP_LINE), 2.0, 10.0, 10)
    assert isinstance(wp.result, wq.WrinkleResult) and wp.report is wp.result.report
    assert wp.report["boundary"]["edges"] == ref.report["boundary"]["edges"]
    assert wp.report["fit"]["max_deviation"] == pytest.approx(ref.report["fit"]["max_deviation"], rel=1e-9)
    assert wp.val().Area() == pytest.approx(ref.shape.Area(), rel=1e-12)


def test_workplane_energy_carries_its_report():
    mold = wq.read_step(fixture_path("ellipsoid_mold"))
    wp = cq.Workplane().add(mold).freeBoundary().wrinkleEnergy(10.0, 6, beta=0.05, threshold=0.05)
    assert wp.report["operator"] == "energy" and len(wp.report["strips"]) == 6
    assert wp.val().isValid()


def test_a_fit_error_names_the_parameters_to_change(tmp_path):
    upper = wq.read_step(UPPER)
    with pytest.raises(wq.GeometryError) as ei:
        wq.parametric_wrinkle(upper, sorted(TOP_LINE), 2.0, 10.0, 10, tolerance=1e-4, samples_per_wave=4)
    msg = str(ei.value)  # the grid was refined to its bound first (operators.REFINEMENTS): 4x along C, 2x along t
    assert "refined up to" in msg and "21 along the geodesics" in msg and "raise the tolerance" in msg
    assert "lower the amplitude or count" in msg
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wrinkle_cq",
            "parametric",
            str(UPPER),
            "-o",
            str(tmp_path / "o.step"),
            "--edges",
            "3,6,9,11",
            "--amplitude",
            "2",
            "--extent",
            "10",
            "--count",
            "10",
            "--tolerance",
            "1e-4",
            "--samples-per-wave",
            "4",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and not list(tmp_path.iterdir())
    assert "raise --tolerance" in r.stderr and "lower --amplitude or --count" in r.stderr
