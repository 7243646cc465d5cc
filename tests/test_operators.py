"""One declaration per operator (wrinkle_cq.apps.operators): an operator declared here, in the
test, appears on the command line, in the job files and on the CadQuery Workplane, with its
parameters read from its signature and its range from wrinkle_cq.validation.RANGES."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from wrinkle_cq.apps.operators import OPERATORS, SHAPE, Flag, Operator

FIXTURE = Path(__file__).resolve().parent.parent / "fixtures" / "step" / "patchwork.step"


@dataclass
class Lifted:
    topods_shape: object
    report: dict
    topods_patch: object = None


def lift(shape, faces=None, *, amplitude: float = 1.0, keep_all: bool = False, note: str | None = None):
    """The toy operator: the given faces (all by default; all anyway with ``keep_all``) moved
    ``amplitude`` mm along +Z, as one compound; ``note``: a file whose first line goes into the report."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.gp import gp_Trsf, gp_Vec
    from OCP.TopoDS import TopoDS_Compound

    from wrinkle_cq.geometry.topology import as_topods, faces_of

    all_faces = faces_of(as_topods(shape))
    picked = all_faces if faces is None or keep_all else [all_faces[i] for i in faces]
    comp = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(comp)
    for f in picked:
        builder.Add(comp, f)
    t = gp_Trsf()
    t.SetTranslation(gp_Vec(0.0, 0.0, float(amplitude)))
    moved = BRepBuilderAPI_Transform(comp, t, True).Shape()
    rep = {"operator": "lift", "faces": len(picked), "amplitude": float(amplitude)}
    if note is not None:
        rep["note"] = Path(note).read_text().splitlines()[0]
    return Lifted(moved, rep)


def _declaration() -> Operator:
    import cadquery as cq

    return Operator(
        "lift",
        lift,
        "the toy operator: faces moved up",
        "faces",
        SHAPE,
        ("faces", "amplitude", "keep_all", "note"),
        report=lambda r: r.report,
        summary=lambda r: {"faces": r.report["faces"]},
        line=lambda r, out: f"lift: {r.report['faces']} face(s) up {r.report['amplitude']:g} mm -> {out}",
        kinds={"faces": "faces", "note": "file"},
        cli=(
            "<input>",
            "<faces>",
            "<body>",
            "<output:STEP file>",
            Flag("amplitude", "how far up, mm"),
            Flag("keep_all", "move every face"),
            Flag("note", "a note file", "FILE"),
            "<report>",
            "<force>",
        ),
        method="lift",
        method_args=("amplitude",),
        shows=lambda r: [cq.Shape.cast(r.topods_shape)],
        attach=lambda r: {"lifted": r},
    )


@pytest.fixture
def toy(monkeypatch):
    op = _declaration()
    monkeypatch.setitem(OPERATORS, "lift", op)
    yield op
    import cadquery as cq

    if getattr(cq.Workplane, "lift", None) is not None:
        delattr(cq.Workplane, "lift")


def _zmin_faces(path, face=None):
    """The lowest z (mm) of a STEP file's shape (or of its face ``face``), and its face count."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    from wrinkle_cq.geometry.topology import as_topods, faces_of
    from wrinkle_cq.io.shapes import read_step

    shape = as_topods(read_step(path))
    box = Bnd_Box()
    BRepBndLib.Add_s(shape if face is None else faces_of(shape)[face], box, False)
    return box.CornerMin().Z(), len(faces_of(shape))


@pytest.mark.quick
def test_toy_operator_params_from_its_signature(toy):
    p = toy.params
    assert list(p) == ["faces", "amplitude", "keep_all", "note"]
    assert p["note"].kind == "file" and toy.files({"note": "n.txt"}) == [("n.txt", "note")]
    assert (p["amplitude"].default, p["amplitude"].required, p["amplitude"].kind) == (1.0, False, "number")
    assert p["keep_all"].kind == "flag" and p["faces"].kind == "faces"
    assert toy.problem("amplitude", 0) == "must be a number > 0 and <= 10000 mm, got 0"  # validation.RANGES
    assert toy.problem("keep_all", 1) == "must be true or false, got 1"
    assert toy.problem("amplitude", 2.5) is None


def test_toy_operator_on_the_command_line(toy, tmp_path):
    from wrinkle_cq.apps.cli import build_parser

    out = tmp_path / "lifted.step"
    (tmp_path / "n.txt").write_text("first line\nsecond\n")
    args = build_parser().parse_args(
        [
            "lift",
            str(FIXTURE),
            "-o",
            str(out),
            "--faces",
            "0",
            "--amplitude",
            "2.5",
            "--report",
            str(tmp_path / "r.json"),
            "--note",
            str(tmp_path / "n.txt"),
        ]
    )
    assert args.amplitude == 2.5 and args.faces == [0] and args.keep_all is False
    assert args.func(args) == 0
    z0, n0 = _zmin_faces(FIXTURE, 0)
    z1, n1 = _zmin_faces(out)
    assert n1 == 1 and n0 > 1 and z1 == pytest.approx(z0 + 2.5, abs=1e-6)
    import json

    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["faces"] == 1 and rep["output"] == str(out) and rep["note"] == "first line"
    from wrinkle_cq.errors import OutputFileError

    args = build_parser().parse_args(
        ["lift", str(FIXTURE), "-o", str(tmp_path / "n.txt"), "--note", str(tmp_path / "n.txt")]
    )
    with pytest.raises(OutputFileError):  # the file a parameter names is an input: never written over
        args.func(args)
    assert (tmp_path / "n.txt").read_text() == "first line\nsecond\n"
    with pytest.raises(SystemExit) as exc:  # the range of RANGES["amplitude"], exit 2
        build_parser().parse_args(["lift", str(FIXTURE), "-o", str(out), "--amplitude", "-1"])
    assert exc.value.code == 2


def test_toy_operator_in_a_job_file(toy, tmp_path):
    from wrinkle_cq.apps.execute import run_job
    from wrinkle_cq.apps.jobs import JobFileError, load_jobs

    (tmp_path / "job.toml").write_text(
        f'input = "{FIXTURE}"\noperator = "lift"\noutput = "out/"\n'
        f'parameters = {{ amplitude = 4.0, keep_all = true, note = "notes/n.txt" }}\n'
    )
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "n.txt").write_text("from the job\n")
    (job,) = load_jobs(tmp_path / "job.toml")
    assert job.output.name == "patchwork_lift.step"
    r = run_job(job)
    assert r.status == "done", r.error
    assert r.summary == {"faces": _zmin_faces(FIXTURE)[1]}
    assert job.parameters["note"] == str(tmp_path / "notes" / "n.txt")  # (relative to the job file)
    assert _zmin_faces(job.output)[0] == pytest.approx(_zmin_faces(FIXTURE)[0] + 4.0, abs=1e-6)
    (tmp_path / "bad.toml").write_text(
        f'input = "{FIXTURE}"\noperator = "lift"\noutput = "o.step"\nparameters = {{ amplitude = 0 }}\n'
    )
    with pytest.raises(JobFileError, match=r"parameters.amplitude.*must be a number > 0"):
        load_jobs(tmp_path / "bad.toml")
    (tmp_path / "bad2.toml").write_text(
        f'input = "{FIXTURE}"\noperator = "lift"\noutput = "o.step"\nparameters = {{ count = 3 }}\n'
    )
    with pytest.raises(
        JobFileError,
        match=r"not a parameter of the lift operator \(known: faces, amplitude, keep_all, "
        r"note\)",
    ):
        load_jobs(tmp_path / "bad2.toml")
    (tmp_path / "bad3.toml").write_text(
        f'input = "{FIXTURE}"\noperator = "lift"\noutput = "o.step"\nparameters = {{ note = "missing.txt" }}\n'
    )
    with pytest.raises(JobFileError, match=r"parameters.note.*missing.txt: no such file"):
        load_jobs(tmp_path / "bad3.toml")


@pytest.mark.quick
def test_toy_operator_on_the_workplane(toy):
    import cadquery as cq

    from wrinkle_cq.apps.plugin import register
    from wrinkle_cq.io.shapes import read_step

    register(cq)
    shape = read_step(FIXTURE)  # (a CadQuery shape)
    wp = cq.Workplane().add(shape).lift(3.0)  # (the whole shape on the stack: all its faces)
    assert wp.lifted.report == {"operator": "lift", "faces": len(shape.Faces()), "amplitude": 3.0}
    assert wp.val().BoundingBox().zmax == pytest.approx(shape.BoundingBox().zmax + 3.0, abs=1e-6)
    assert wp.val().BoundingBox().zmin == pytest.approx(shape.BoundingBox().zmin + 3.0, abs=1e-6)
    assert cq.Workplane.lift.__module__ == "wrinkle_cq.apps.plugin"  # (ours: a re-registration replaces it)


def test_declared_parameters_equal_the_imported_signatures():
    """Every operator's fields, read from its source without importing it (so building the
    command line loads no numba), have the defaults and choices of the imported function."""
    import inspect

    from wrinkle_cq.apps.operators import defaults_of, literal, load

    for op in OPERATORS.values():
        real = inspect.signature(load(op.function)).parameters
        assert defaults_of(op.function, op.fields) == {n: real[n].default for n in op.fields}, op.name
        for name, ref in op.choices.items():
            assert literal(ref) == load(ref), (op.name, name)
