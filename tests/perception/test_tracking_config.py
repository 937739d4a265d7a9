"""The tracker's thresholds live in :class:`TrackingConfig`, and the tracker reads them from there:
a threshold changed through :class:`VisionConfig` changes what it does, and no tuned number is
written inline in ``perception/tracking/`` (a new one fails this suite)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from longvil.perception.analysis import analyse
from longvil.perception.config import TrackingConfig, VisionConfig
from longvil.perception.tracking import Group, label_map
from longvil.video.io import open_video
from tests.conftest import FIXTURES, REPO
from tests.perception.literals import inline_numbers

TRACKING = REPO / "src" / "longvil" / "perception" / "tracking"
MODULES = sorted(TRACKING.glob("*.py"))
#: named numerics of the package that are no thresholds: a division guard and OpenCV's
#: 8-connectivity (footprints.py), the 256 values of an 8-bit channel (colour_groups.py)
GUARDS = frozenset({"EPS", "CONNECTIVITY", "LEVELS"})


def test_the_tracking_package_is_where_the_tracker_lives() -> None:
    assert {p.name for p in MODULES} >= {
        "records.py",
        "drawer.py",
        "arrivals.py",
        "tracker.py",
        "__init__.py",
    }
    assert not (TRACKING.parent / "tracking.py").exists()


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_no_tuned_number_is_inline(path: Path) -> None:
    """Every number in the tracker's code is arithmetic (0, 1, 2, ½, 8-bit range, OpenCV's hue
    circle), an index or a named guard; thresholds are TrackingConfig fields."""
    found = inline_numbers(path, GUARDS)
    assert not found, "numbers to move into TrackingConfig:\n" + "\n".join(map(str, found))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_modules_and_classes_stay_small(path: Path) -> None:
    source = path.read_text(encoding="utf-8")
    assert len(source.splitlines()) <= 400, f"{path.name} is over 400 lines"
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ClassDef):
            size = (node.end_lineno or node.lineno) - node.lineno + 1
            assert size <= 400, f"{path.name}: class {node.name} is {size} lines"


def test_every_field_says_what_it_decides() -> None:
    for name, f in TrackingConfig.model_fields.items():
        assert f.description and len(f.description) >= 20, name
        assert f.default is not None, name


def test_label_map_reads_its_weights_from_the_config() -> None:
    """A pixel admitted by two colour groups goes to the nearer in hue unless brightness weighs
    more: ``label_value_weight`` decides."""
    near_hue_far_value = Group("a", [], 10.0, 20.0, 10.0, 0.0, 255.0, 60.0)
    far_hue_near_value = Group("b", [], 22.0, 20.0, 10.0, 0.0, 255.0, 200.0)
    hsv = np.zeros((1, 1, 3), dtype=np.uint8)
    hsv[0, 0] = (12, 200, 200)
    groups = [near_hue_far_value, far_hue_near_value]
    assert label_map(hsv, groups, TrackingConfig())[0, 0] == 1
    assert label_map(hsv, groups, TrackingConfig(label_value_weight=0.01))[0, 0] == 0


@pytest.mark.slow
def test_a_threshold_set_through_vision_config_changes_the_tracking() -> None:
    """The drawer's tray travels ~39 pixels when the hand opens it (drawer_hidden_by_the_arm:
    an ``open()`` with the defaults, test_perception_rules); asked to travel five drawer heights
    before it counts, the tracker sees no open, and the banana is no longer put into the
    drawer."""
    video = FIXTURES / "synthetic" / "drawer_hidden_by_the_arm_clean.mp4"
    objects = ("chili", "drawer", "carrot", "white bowl", "tomato", "banana", "eggplant")
    config = VisionConfig.model_validate({"tracking": {"tray_travel_fraction": 5.0}})
    with open_video(video) as r:
        a = analyse(str(video), r, objects, progress=False, config=config)
    assert a.tracking.config.tray_travel_fraction == 5.0
    assert a.tracking.drawer_events == []
    steps = [str(x) for p in a.planned if p.step for x in p.step.atomic()]
    assert "open()" not in steps and "place('drawer','into')" not in steps


def test_a_tracking_threshold_is_set_from_a_file_and_checked(tmp_path: Path) -> None:
    """``--vision-config FILE.json`` reaches the tracker's fields; a value out of range is one
    clear error naming the field."""
    from longvil.errors import ConfigError
    from longvil.perception.config import load_vision_config

    f = tmp_path / "v.json"
    f.write_text('{"tracking": {"min_carry_s": 0.5}}')
    cfg = load_vision_config(f)
    assert cfg.tracking.min_carry_s == 0.5
    assert cfg.tracking.confirm_s == TrackingConfig().confirm_s
    f.write_text('{"tracking": {"confirm_s": -1}}')
    with pytest.raises(ConfigError, match=r"tracking\.confirm_s"):
        load_vision_config(f)
