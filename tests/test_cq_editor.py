"""The examples re-render any number of times in one CQ-editor session (issue 14): CQ-editor's
run loop replayed in plain Python (tests/cq_editor_replay.py), three runs each (two of the
paper's energy examples, the slowest: the second run is the one that used to fail), with its
default settings ("Reload imported modules": the second run used to fail with numpy's
"cannot load module more than once per process") and with "Reload CQ" on (the Workplane
methods used to be gone on the second run)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import ROOT

CASES = [
    ("wrinkle_shoe_upper.py", False, 3),
    ("wrinkle_shoe_upper.py", True, 3),
    ("energy_paper_examples.py", False, 2),
]
# (examples/rhino_upper.py uses the same Workplane methods; it runs once in test_wrinkle.py)


@pytest.mark.slow
@pytest.mark.parametrize("script,reload_cq,runs", CASES, ids=[f"{s}{'-reload-cq' if r else ''}" for s, r, _ in CASES])
def test_examples_rerun_in_one_cq_editor_session(script, reload_cq, runs):
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tests" / "cq_editor_replay.py"),
            str(ROOT / "examples" / script),
            "--runs",
            str(runs),
            *(["--reload-cq"] if reload_cq else []),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    assert r.stdout.count(" ok: ") == runs


@pytest.mark.quick
def test_registration_follows_cadquery_imports_and_reloads():
    """Importing wrinkle_cq loads no CadQuery; the methods appear when it is imported, and again
    on a reloaded cadquery."""
    code = (
        "import sys, importlib; import wrinkle_cq; assert 'cadquery' not in sys.modules;"
        "import cadquery as cq; assert hasattr(cq.Workplane, 'wrinkle');"
        "importlib.reload(cq.cq); importlib.reload(cq); import cadquery as cq2;"
        "assert hasattr(cq2.Workplane, 'wrinkle') and hasattr(cq2.Workplane, 'wrinkleEnergy'); print('ok')"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "ok" in r.stdout, r.stderr
