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
from tests.perception.literals import numeric_literals

TRACKING = REPO / "src" / "longvil" / "perception" / "tracking"
MODULES = sorted(TRACKING.glob("*.py"))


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
    """Every number in the tracker's code is arithmetic (0, 1, 2, ½, −1, 8-bit range), an index,
    or a line marked ``# literal: <why>``; thresholds are TrackingConfig fields."""
    assert numeric_literals(path) == [], f"{path.name}: move these numbers to TrackingConfig"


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


def test_the_literal_scan_sees_an_inline_threshold(tmp_path: Path) -> None:
    """The scan the tests above rely on: a tuned number is found, arithmetic, indices and a
    marked line are not."""
    f = tmp_path / "m.py"
    f.write_text(
        "def f(x, xs):\n"
        "    y = x * 0.5 + xs[-3] + xs[2] - 1\n"
        "    z = 2 ** 8  # literal: a byte\n"
        "    return y > 0.37 or z < -4 or xs[-200:]\n"
    )
    found = numeric_literals(f)
    assert (4, 0.37) in found and (4, -4) in found and (4, -200) in found
    assert all(line != 3 for line, _ in found)  # the marked line
    assert all(v not in (3, -3, 0.5, 2, 1) for _, v in found)  # index and arithmetic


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
