"""Shared fixtures.  Tests run from the repository root; ``../shared`` is the read-only project share."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

# Machines here are shared and noisy: property tests check properties, not generation speed.
settings.register_profile("longvil", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("longvil")

REPO = Path(__file__).resolve().parents[1]
FIXTURES = REPO / "tests" / "fixtures"
SHARED = REPO.parent / "shared"
SAMPLE_ID = "level2_6_blockmanipulation_5"
_SHARED_SAMPLE = SHARED / "longvilbench_sample" / "level2" / SAMPLE_ID
#: The real sample: from ../shared, else the copy bundled in the package for ``longvil demo``.
BUNDLED_SAMPLE_ROOT = REPO / "src" / "longvil" / "data" / "longvilbench_sample"
SAMPLE_DIR = (
    _SHARED_SAMPLE if _SHARED_SAMPLE.is_dir() else BUNDLED_SAMPLE_ROOT / "level2" / SAMPLE_ID
)
SAMPLE_JSON = SAMPLE_DIR / f"{SAMPLE_ID}.json"
SAMPLE_VIDEO = SAMPLE_DIR / f"{SAMPLE_ID}_clean.mp4"
#: The sample's ground-truth atomic actions (its ``action_sequences``), for tests that must not
#: read ../shared to know what a right answer is.
SAMPLE_ACTIONS = [
    "pick('green cuboid')",
    "place('blue hexagonalprism','front')",
    "pick('purple triangularprism')",
    "place('blue hexagonalprism','left')",
    "pick('red cylinder')",
    "place('blue hexagonalprism','top')",
]
RECORDED = SHARED / "longvilbench_sample" / "recorded_gpt4o"


def write_json(path: Path, obj: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=2), encoding="utf-8")
    return path


@pytest.fixture
def sample_task() -> dict[str, Any]:
    """The real LongVILBench sample (a copy lives in tests/fixtures for when ../shared is absent)."""
    path = SAMPLE_JSON if SAMPLE_JSON.is_file() else FIXTURES / f"{SAMPLE_ID}.json"
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


def requires_shared_video() -> pytest.MarkDecorator:
    return pytest.mark.skipif(not SAMPLE_VIDEO.is_file(), reason="../shared sample video absent")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the older slow-tier tests listed in ``tests/tiers.py`` (new tests mark themselves)."""
    from tests.tiers import SLOW_FILES, SLOW_TESTS

    for item in items:
        path = Path(str(item.path)).resolve().relative_to(REPO).as_posix()
        name = f"{path}::{item.originalname if isinstance(item, pytest.Function) else item.name}"
        if path in SLOW_FILES or name in SLOW_TESTS:
            item.add_marker(pytest.mark.slow)
