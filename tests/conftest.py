"""Shared paths and shapes for the tests (real OCCT geometry, no mocks)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "fixtures" / "step"
EXTERNAL = ROOT.parent / "shared" / "external"
FIXTURE_NAMES = ["sphere_cap", "cylinder", "torus", "ellipsoid_mold", "patchwork", "shoe_last", "shoe_upper"]


def fixture_path(name: str) -> Path:
    return FIXTURES / f"{name}.step"


@pytest.fixture(scope="session")
def fixture_shapes():
    """Every fixture STEP file, read once: {name: TopoDS_Shape}."""
    import wrinkle_cq as wq

    return {name: wq.read_step(fixture_path(name)) for name in FIXTURE_NAMES}
