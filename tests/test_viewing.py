"""Results show where CadQuery users look (issue 26): a WrinkleResult and a flat Pattern are
cadquery.Assemblies of named, coloured parts, which CQ-editor's show_object (its display path,
replayed in tests/cq_editor_replay.py) and ocp_vscode's own conversion (its tessellation, no
viewer) both show as those parts; the parts are measured against the report."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, fixture_path, kill_background_compilers

import wrinkle_cq as wq
from wrinkle_cq.geometry.shell import surface_area
from wrinkle_cq.geometry.topology import edges_of, faces_of


@pytest.fixture(scope="module")
def cap_result():
    return wq.parametric_wrinkle(wq.read_step(fixture_path("sphere_cap")), [1], 2.0, 20.0, 10)


@pytest.fixture(scope="module")
def mold_result():
    return wq.energy_wrinkle(
        wq.read_step(fixture_path("ellipsoid_mold")), [2, 5, 8, 11], 15.0, 30, beta=0.05, threshold=0.1
    )


def _length(shape) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    return sum((lambda p: (BRepGProp.LinearProperties_s(e, p), p.Mass())[1])(GProp_GProps()) for e in edges_of(shape))


@pytest.mark.parametrize("which", ["cap_result", "mold_result"])
def test_a_result_is_an_assembly_of_its_parts_measured_against_the_report(which, request):
    import cadquery as cq

    r = request.getfixturevalue(which)
    assert isinstance(r, cq.Assembly) and isinstance(r, wq.WrinkleResult)
    assert [c.name for c in r.children] == ["untouched", "patch", "C"]
    parts = {c.name: c.obj.wrapped for c in r.children}
    # the faces split between the untouched and the patch, the patch on the patch's surfaces
    assert len(faces_of(parts["untouched"])) + len(faces_of(parts["patch"])) == len(faces_of(r.topods_shape))
    assert len(faces_of(parts["patch"])) == len(faces_of(r.topods_patch))
    area = r.report["area"]
    assert surface_area(parts["patch"]) == pytest.approx(area["patch"], rel=1e-6)
    assert surface_area(parts["untouched"]) + surface_area(parts["patch"]) == pytest.approx(area["after"], rel=1e-9)
    assert _length(parts["C"]) == pytest.approx(r.report["boundary"]["length"], rel=1e-5)  # (GProp: 1e-6)
    # the colours: the patch stands out from the untouched faces
    colours = {c.name: c.color.toTuple()[:3] for c in r.children}
    assert np.linalg.norm(np.subtract(colours["patch"], colours["untouched"])) > 0.3


def test_repr_and_str_give_the_rounded_figures(cap_result, mold_result):
    r = cap_result.report
    text = repr(cap_result)
    assert text.startswith("WrinkleResult(parametric: ") and "\n" not in text and len(text) < 300
    assert f"{r['boundary']['length']:.1f} mm" in text and f"{r['fit']['max_deviation']:.4f} mm" in text
    assert f"{r['area']['before']:.1f} -> {r['area']['after']:.1f} mm²" in text
    m = mold_result.report
    lines = str(mold_result).splitlines()
    assert lines[0] == "energy wrinkle"
    assert any(
        f"{m['area_increase_predicted']:.1f} mm² more predicted, {m['area']['increase_measured']:.1f} mm² "
        "measured" in ln
        for ln in lines
    )
    assert any(f"{len(m['pavings'])} pavings" in ln for ln in lines)
    assert "[" not in str(mold_result)  # no raw lists


@pytest.mark.quick
def test_a_pattern_shows_as_its_flat_piece(cap_result):
    import cadquery as cq

    p = wq.flatten(cap_result, cut="auto")
    assert isinstance(p, cq.Assembly) and [c.name for c in p.children] == ["piece", "outline", "reference"]
    piece = p.children[0].obj
    assert piece.isValid() and piece.Area() == pytest.approx(p.report["area"]["flat"], rel=1e-9)
    bb = piece.BoundingBox()
    assert abs(bb.zmin) < 1e-9 and abs(bb.zmax) < 1e-9  # in the xy plane
    assert len(p.children[1].obj.Edges()) == sum(len(loop) for loop in p.outline)
    assert repr(p).startswith("Pattern(1 loop; flat ") and "\n" not in repr(p)
    q = pickle.loads(pickle.dumps(p))  # pickles as the plain pattern, an assembly again when loaded
    assert isinstance(q, cq.Assembly) and [c.name for c in q.children] == ["piece", "outline", "reference"]


@pytest.mark.slow
def test_cq_editor_shows_the_named_parts_run_after_run(tmp_path):
    """CQ-editor's own display path (make_AIS / to_compound, replayed): before issue 26 a
    WrinkleResult was refused there ("Invalid type"), and shown nothing. A result, its
    pattern and a forme (the bundled cylinder's)."""
    script = tmp_path / "show_results.py"
    script.write_text(
        "import wrinkle_cq as wq\n"
        f"cap = wq.read_step({str(fixture_path('sphere_cap'))!r})\n"
        "r = wq.parametric_wrinkle(cap, [1], 2.0, 20.0, 10)\n"
        "show_object(r, name='parametric')\n"
        "show_object(wq.flatten(r, cut='auto'), name='pattern')\n"
        f"cyl = wq.read_step({str(fixture_path('cylinder'))!r})\n"
        "show_object(wq.forme(cyl, centre=((0, 0, 0), (1, 0, 0))), name='forme')\n"
    )
    for reload_cq in (False, True):
        out = subprocess.run(
            [
                sys.executable,
                str(ROOT / "tests" / "cq_editor_replay.py"),
                str(script),
                "--runs",
                "2",
                *(["--reload-cq"] if reload_cq else []),
            ],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        assert out.returncode == 0, out.stdout + out.stderr[-3000:]
        assert out.stdout.count("  parametric: untouched=1 faces/") == 2, out.stdout
        assert out.stdout.count(", patch=1 faces/") == 2 and out.stdout.count(", C=0 faces/1 edges") == 2
        assert out.stdout.count("  pattern: piece=1 faces/") == 2 and out.stdout.count("reference=0 faces/") == 2
        assert out.stdout.count("  forme: inside=0 faces/") == 2 and out.stdout.count(", mean=0 faces/") == 2


def _ocp_vscode_parts(obj):
    """ocp_vscode's own tessellation of ``obj`` (the Viewer's ``_tessellate``, which ``show``
    runs before sending; no viewer): ``{path: (kind, colour, triangles, edge points)}`` of the
    shapes it would draw."""
    pytest.importorskip("ocp_vscode", reason="ocp_vscode is not installed (pip install ocp_vscode)")
    from ocp_vscode.show import viewer

    instances, shapes, _config, count, _mapping, _materials = viewer._tessellate(obj)
    assert count > 0, "show() would draw nothing"
    out = {}

    def walk(node):
        for part in node.get("parts", []):
            if "parts" in part:
                walk(part)
                continue
            shape = part["shape"]
            shape = instances[shape["ref"]] if "ref" in shape else shape
            out[part["id"]] = (
                part["type"],
                part["color"],
                len(np.asarray(shape.get("triangles", ()))) // 3,
                len(np.asarray(shape.get("edges", ()))) // 6,
            )

    walk(shapes)
    return out


def test_ocp_vscode_tessellates_the_named_parts(cap_result, mold_result):
    for r, top in ((cap_result, "parametric wrinkle"), (mold_result, "energy wrinkle")):
        parts = _ocp_vscode_parts(r)
        names = {k.rstrip("/").split("/")[-2] for k in parts}
        assert names == {"untouched", "patch", "C"}, parts
        for path, (kind, colour, tri, segments) in parts.items():  # noqa: B007
            assert path.startswith(f"/{top}/")
            assert (tri > 0) if kind == "shapes" else (segments > 0), (path, kind, tri, segments)
        colours = {k.split("/")[2]: v[1] for k, v in parts.items()}
        assert colours == {"untouched": "#c7c7c2", "patch": "#ed7321", "C": "#1f59d9"}  # Viewable's colours
    pattern = _ocp_vscode_parts(wq.flatten(cap_result, cut="auto"))
    assert {k.split("/")[2] for k in pattern} == {"piece", "outline", "reference"}
    fm = _ocp_vscode_parts(wq.forme(wq.read_step(fixture_path("cylinder")), centre=((0, 0, 0), (1, 0, 0))))
    assert {k.split("/")[2] for k in fm} == {"inside", "outside", "mean", "centre"}


def test_a_jupyter_cell_shows_a_result_and_a_pattern(cap_result):
    """IPython's own display formatter (what a notebook cell's last line goes through): the
    assembly's 3D view (CadQuery's vtk.js) besides the one-line text."""
    pytest.importorskip("IPython", reason="IPython is not installed")
    from IPython.core.interactiveshell import InteractiveShell

    formatter = InteractiveShell.instance().display_formatter
    for obj in (cap_result, wq.flatten(cap_result, cut="auto")):
        shown, _meta = formatter.format(obj)
        assert shown["text/plain"] == repr(obj)
        assert len(shown.get("application/javascript", "")) > 1000


def test_a_result_made_before_cadquery_is_loaded_becomes_an_assembly_when_a_viewer_looks():
    """The command line never loads CadQuery; a result made so turns into an assembly the first
    time an assembly's name is looked up on it (as ocp_vscode's duck typing does)."""
    code = (
        "import sys, wrinkle_cq as wq\n"
        f"m = wq.read_model({str(fixture_path('sphere_cap'))!r})\n"
        "r = wq.parametric_wrinkle(m.shape, [1], 2.0, 20.0, 10)\n"
        "assert 'cadquery' not in sys.modules\n"
        "names = [c.name for c in r.children]\n"
        "import cadquery as cq\n"
        "assert isinstance(r, cq.Assembly), type(r).__mro__\n"
        "print(names)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip() == "['untouched', 'patch', 'C']"


def test_the_background_compiler_is_reaped_in_a_long_running_host(tmp_path):
    """A host that stays up (CQ-editor) once kept the finished compiler <defunct> until it
    exited. Here the host starts the compiler (its own numba cache: a real compile), the
    compiler is killed, and the host, still running, must not hold a zombie."""
    code = (
        "import os, signal, time\n"
        "from wrinkle_cq.geodesics import compiled\n"
        "assert compiled.compile_in_background()\n"
        "pid = int(open(compiled._lock_path()).read().split()[0])\n"
        "os.killpg(pid, signal.SIGKILL)\n"
        "state = 'running'\n"
        "for _ in range(400):\n"
        "    try:\n"
        "        state = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()[0]\n"
        "    except OSError:\n"
        "        state = 'reaped'\n"
        "        break\n"
        "    time.sleep(0.05)\n"
        "print(state)\n"
    )
    if not os.path.isdir("/proc"):
        pytest.skip("needs /proc to see a zombie")
    env = {k: v for k, v in os.environ.items() if k != "WRINKLE_CQ_COMPILE"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env)
    try:
        assert out.returncode == 0, out.stderr[-3000:]
        assert out.stdout.strip() == "reaped", out.stdout  # "Z": a zombie
    finally:
        kill_background_compilers(tmp_path)
