"""Shared paths and shapes for the tests (real OCCT geometry, no mocks)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# the tests exercise the compiled kernels themselves: on a fresh machine they are compiled in the
# test process (and in the commands the tests start) instead of in the background while the
# numpy tracer stands in (tests/test_geodesic_compiled.py checks that first-run path)
os.environ.setdefault("WRINKLE_CQ_COMPILE", "wait")

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "fixtures" / "step"
EXTERNAL = ROOT.parent / "shared" / "external"
FIXTURE_NAMES = [
    "sphere_cap",
    "cylinder",
    "torus",
    "ellipsoid_mold",
    "patchwork",
    "shoe_last",
    "shoe_upper",
    "lofted_last",
    "two_bodies",
]
IGES_FIXTURES = ROOT / "fixtures" / "iges"


def external(name: str) -> Path:
    """A third-party file of ../shared/external (SOURCES.md there), or skip the test: a clone of
    the repository alone has no ../shared."""
    path = EXTERNAL / name
    if not path.exists():
        pytest.skip(f"{path} is absent (third-party test data beside the repository, not in it)")
    return path


def fixture_path(name: str) -> Path:
    return FIXTURES / f"{name}.step"


def pytest_collection_modifyitems(config, items):
    """The modules with ``slow`` tests first, each module's slow tests first in it (a stable sort;
    a module's tests stay together, so its module-scoped fixtures are made once): pytest-xdist
    hands tests out in this order, so the long ones start while the other worker still has short
    ones to take, and the run does not end waiting on one long test that started last."""
    module = {}
    for item in items:
        module.setdefault(getattr(item, "module", None), len(module))  # (a non-Python item has none)
    slow = {getattr(item, "module", None) for item in items if item.get_closest_marker("slow")}

    def key(it):
        mod = getattr(it, "module", None)
        return (mod not in slow, module[mod], it.get_closest_marker("slow") is None)

    items.sort(key=key)


@pytest.fixture(scope="session")
def fixture_shapes():
    """Every fixture STEP file, read once: {name: TopoDS_Shape}."""
    import wrinkle_cq as wq

    return {name: wq.read_step(fixture_path(name)).wrapped for name in FIXTURE_NAMES}


# hypothesis: a short default run for CI, `pytest --hypothesis-profile=long` for 1,000 examples
try:
    from hypothesis import HealthCheck, settings

    settings.register_profile(
        "default",
        max_examples=16,
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    settings.register_profile(
        "long",
        max_examples=1000,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    settings.load_profile("default")
except ImportError:  # the test extra is not installed
    pass


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels():
    """Compile the numba kernels (or load them from numba's cache) once, before any test: the
    tests that start worker processes or the CLI under a timer then load them from the cache
    instead of compiling them (about 30 s on a fresh clone)."""
    from wrinkle_cq.apps.batch import _warm_up

    _warm_up()


def kill_background_compilers(folder: Path) -> None:
    """Stop every background kernel compiler whose lock file lies under ``folder`` (a test's own
    ``NUMBA_CACHE_DIR``): its process group, by the pid in the lock."""
    import signal

    for lock in Path(folder).rglob(".wrinkle_cq-compiling"):
        try:
            os.killpg(int(lock.read_text().split()[0]), signal.SIGKILL)
        except (OSError, ValueError):
            pass
