"""Reading, writing and indexing shapes."""

from __future__ import annotations

import re

import cadquery as cq
import numpy as np
import pytest
from conftest import external
from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
from OCP.TopExp import TopExp
from OCP.TopTools import TopTools_IndexedMapOfShape

import wrinkle_cq as wq


def _bbox(shape):
    b = Bnd_Box()
    b.SetGap(0.0)
    BRepBndLib.Add_s(wq.as_topods(shape), b, False)
    return np.array(b.Get())


@pytest.fixture()
def box_step(tmp_path):
    path = tmp_path / "box.step"
    wq.write_step(cq.Workplane().box(10, 20, 30), path)
    return path


@pytest.mark.quick
def test_step_round_trip_and_mm(box_step):
    shape = wq.read_step(box_step)
    assert len(wq.faces_of(shape)) == 6 and len(wq.edges_of(shape)) == 12
    assert np.allclose(_bbox(shape), [-5, -10, -15, 5, 10, 15], atol=1e-6)


def test_length_unit_of_the_file_is_honoured(box_step, tmp_path):
    text = box_step.read_text()
    metre = re.sub(
        r"LENGTH_UNIT\(\) NAMED_UNIT\(\*\) SI_UNIT\(\.MILLI\.,\.METRE\.\)",
        "LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.)",
        text,
    )
    assert metre != text
    path = tmp_path / "box_m.step"
    path.write_text(metre)
    cq.importers.importStep(str(box_step))  # changes OCCT's global unit; we must not care
    shape = wq.read_step(path)
    assert np.allclose(_bbox(shape), [-5000, -10000, -15000, 5000, 10000, 15000], atol=1e-3)
    wq.write_step(cq.Workplane().box(10, 20, 30), tmp_path / "inch.step", unit="INCH")
    assert np.allclose(_bbox(wq.read_step(tmp_path / "inch.step")), [-5, -10, -15, 5, 10, 15], atol=1e-5)


def test_brep_and_iges(tmp_path):
    box = cq.Workplane().box(1, 2, 3).val()
    wq.write_brep(box, tmp_path / "b.brep")
    assert len(wq.faces_of(wq.read_shape(tmp_path / "b.brep"))) == 6
    imp = wq.read_shape(external("impeller.igs"), sew_tolerance=0)  # (as in the file: loose faces)
    assert len(wq.faces_of(imp)) == 277


def test_indices_are_mapshapes_order_and_stable(box_step):
    a, b = wq.read_step(box_step).wrapped, wq.read_step(box_step).wrapped
    for kind, getter in ((TopAbs_FACE, wq.faces_of), (TopAbs_EDGE, wq.edges_of)):
        m = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(a, kind, m)
        items = getter(a)
        assert len(items) == m.Extent()
        assert all(items[i].IsSame(m.FindKey(i + 1)) for i in range(len(items)))
        # same geometry at the same index in a second read
        for x, y in zip(getter(a), getter(b)):
            assert np.allclose(_bbox(x), _bbox(y))


def test_accepts_cadquery_build123d_style_and_raw_shapes():
    wp = cq.Workplane().box(1, 1, 1)
    raw = wp.val().wrapped

    class Wrapped:  # build123d shapes expose .wrapped like CadQuery's
        wrapped = raw

    for s in (wp, wp.val(), raw, Wrapped()):
        assert len(wq.faces_of(s)) == 6
    with pytest.raises(wq.ShapeError):
        wq.as_topods(42)


@pytest.mark.quick
@pytest.mark.parametrize(
    "content,message",
    [
        (None, "no such file"),
        (b"", "empty"),
        (b"hello, this is not CAD\n", "not a readable STEP"),
        (np.random.default_rng(0).bytes(4000), "unknown file format"),  # (the same bytes in every process: xdist's
    ],
    ids=["missing", "empty", "text", "random"],
)  # workers must collect the same tests)
def test_bad_files_give_one_clear_error(tmp_path, content, message):
    path = tmp_path / "bad.step" if content is not None and content[:1] == b"h" else tmp_path / "bad.xyz"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(wq.InputFileError, match=message):
        wq.read_shape(path)


@pytest.mark.quick
def test_unknown_format_is_one_message(tmp_path):
    """A model and a curve file of no known format are refused by one check, spelt one way: the
    formats each accepts, listed as for any message (``formats.titles``)."""
    from wrinkle_cq.io.shapes import read_curve

    path = tmp_path / "bad.xyz"
    path.write_bytes(np.random.default_rng(1).bytes(4000))
    with pytest.raises(
        wq.InputFileError, match=r"bad\.xyz: unknown file format \(expected STEP, IGES, BREP or Rhino \.3dm\)$"
    ):
        wq.read_model(path)
    with pytest.raises(wq.InputFileError, match=r"bad\.xyz: unknown file format \(expected STEP, IGES or BREP\)$"):
        read_curve(path)


def test_truncated_step(box_step, tmp_path):
    data = box_step.read_bytes()
    path = tmp_path / "trunc.step"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(wq.InputFileError, match="truncated"):
        wq.read_step(path)


def test_write_is_atomic(tmp_path, box_step):
    before = box_step.read_bytes()
    with pytest.raises(wq.WrinkleError):
        wq.write_step(cq.Workplane(), box_step)  # nothing to write: the old file must survive
    assert box_step.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["box.step"]  # no temporary left behind
    with pytest.raises(wq.OutputFileError, match="does not exist"):
        wq.write_step(cq.Workplane().box(1, 1, 1), tmp_path / "missing" / "x.step")


@pytest.mark.parametrize("kind", ["step", "iges", "brep", "3dm"])
def test_every_format_in_the_table_writes_what_it_reads(kind, tmp_path):
    """io.formats.FORMATS (one entry per format module): each format's writer makes a file that
    its own sniff recognises by content (under a neutral suffix too), that read_raw reads back
    through the table with the same faces and area (1e-6 relative), and whose suffixes are
    outputs a shape may be written as."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    from wrinkle_cq.io.formats import FORMATS, OUTPUT_SUFFIXES, read_raw, sniff

    def area(s):  # adaptive to 1e-10 (OCCT's fixed rule is off by ~4e-3 on a sphere's NURBS form)
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(s, props, 1e-10)
        return props.Mass()

    fmt = FORMATS[kind]
    shape = cq.Workplane().sphere(5.0).val().wrapped
    path = fmt.write(shape, tmp_path / f"s{fmt.suffixes[0]}")
    neutral = tmp_path / "s.data"
    neutral.write_bytes(path.read_bytes())
    assert sniff(path) == sniff(neutral) == kind
    back, got = read_raw(neutral)
    assert got == kind
    assert len(wq.faces_of(back)) == len(wq.faces_of(shape))
    assert abs(area(back) - area(shape)) <= 1e-6 * area(shape)
    assert set(fmt.suffixes) <= set(OUTPUT_SUFFIXES["shape"])
    assert fmt.curves == (set(fmt.suffixes) <= set(OUTPUT_SUFFIXES["curve"]))
