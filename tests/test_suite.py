"""The test suite's own rules (issue 27): CI runs the README's test line, the quick subset has a
real test of every test module, and the fork runner answers as a fresh ``python -m wrinkle_cq``."""

from __future__ import annotations

import ast
import subprocess
import sys

import cli_fork
import pytest
import tomllib
from conftest import ROOT, fixture_path

# the modules with no quick test, and why
NOT_QUICK = {
    "test_fuzz.py": "each test is a hypothesis run of 16 examples (6-9 s): the operators' quick tests are elsewhere"
}


def _readme_test_line() -> str:
    lines = [
        ln for ln in (ROOT / "README.md").read_text().splitlines() if ln.startswith('pip install -e ".[test]" && ')
    ]
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.quick
def test_ci_runs_the_readme_test_line_with_the_runner_the_test_extra_installs():
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert ci[-1] == _readme_test_line()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    extra = [
        req.split(">")[0].split("=")[0].split("[")[0].strip()
        for req in project["project"]["optional-dependencies"]["test"]
    ]
    assert "pytest-xdist" in extra and " -n " in _readme_test_line()
    markers = project["tool"]["pytest"]["ini_options"]["markers"]
    assert (
        any(m.startswith("quick:") for m in markers)
        and "--strict-markers" in project["tool"]["pytest"]["ini_options"]["addopts"]
    )


def _quick_marks(tree: ast.Module) -> int:
    """How many times a module says ``pytest.mark.quick`` (on a test, a parameter or the module)."""
    return ast.unparse(tree).count("pytest.mark.quick")


@pytest.mark.quick
def test_every_test_module_has_a_quick_test():
    missing = [f.name for f in sorted((ROOT / "tests").glob("test_*.py")) if not _quick_marks(ast.parse(f.read_text()))]
    assert missing == sorted(NOT_QUICK)


def test_the_fork_runner_answers_as_a_fresh_interpreter(tmp_path):
    """Exit code, standard output and error byte for byte against ``python -m wrinkle_cq``: a
    command that works, a refusal (exit 2, one line), a usage error, a file name that is not UTF-8."""
    cap = fixture_path("sphere_cap")
    odd = tmp_path / "caf\udce9.step"  # (bytes b"caf\xe9.step" as the OS gives them)
    odd.write_bytes(cap.read_bytes())
    for args in (
        ["inspect", cap],
        ["geodesic", cap, "--start", "50,0,0", "--direction", "0,1,0", "--length", "5", "--json"],
        [
            "parametric",
            cap,
            "-o",
            tmp_path / "o.step",
            "--edges",
            "1",
            "--amplitude",
            "1e300",
            "--extent",
            "5",
            "--count",
            "4",
        ],
        ["inspect"],
        ["inspect", odd],
    ):
        fresh = subprocess.run([sys.executable, "-m", "wrinkle_cq", *map(str, args)], capture_output=True, cwd=tmp_path)
        forked = cli_fork.run(*args, cwd=tmp_path)
        assert (forked.returncode, forked.stdout, forked.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr)
    assert fresh.returncode == 0 and b"1 faces" in fresh.stdout
