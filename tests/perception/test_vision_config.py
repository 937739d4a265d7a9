"""VisionConfig: read from a file, validated, carried by the pipeline configuration."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from longvil.config import PipelineConfig
from longvil.errors import ConfigError
from longvil.perception.config import VisionConfig, load_vision_config


def test_default_config_round_trips_through_the_pipeline_config() -> None:
    cfg = PipelineConfig()
    assert cfg.vision == VisionConfig()
    again = PipelineConfig.model_validate_json(cfg.model_dump_json())
    assert again.vision == cfg.vision


def test_an_empty_file_gives_the_defaults(tmp_path: Path) -> None:
    f = tmp_path / "v.json"
    f.write_text("{}")
    assert load_vision_config(f) == VisionConfig()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[1, 2]", "must be a JSON object"),
        ("{not json", "not a valid JSON file"),
        (json.dumps({"no_such_group": {}}), "no_such_group"),
    ],
)
def test_bad_files_get_one_clear_error(tmp_path: Path, text: str, needle: str) -> None:
    f = tmp_path / "v.json"
    f.write_text(text)
    with pytest.raises(ConfigError, match=needle) as info:
        load_vision_config(f)
    assert str(f) in str(info.value)


def test_a_missing_file_names_itself(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_vision_config(tmp_path / "absent.json")
