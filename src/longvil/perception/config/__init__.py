"""Every threshold of the offline vision backend, in one validated, documented model.

:class:`VisionConfig` gathers one sub-model per concern (:mod:`.tracking`, :mod:`.hand`,
:mod:`.scene`); each field has its unit in its name or doc and says the measurement it was set
from (docs/vision.md lists them all).  It reaches the vision roles through
:attr:`longvil.config.PipelineConfig.vision`, is written to ``run.json`` with the rest of the
configuration, and is set from the command line with ``--vision-config FILE.json`` (a JSON object
with any subset of the fields, nested as here; every other field keeps its default).

This module imports nothing heavy (pydantic only), so the configuration can be read and validated
without OpenCV.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from longvil.errors import ConfigError
from longvil.perception.config.hand import HandConfig
from longvil.perception.config.scene import SceneConfig
from longvil.perception.config.tracking import TrackingConfig


class VisionConfig(BaseModel):
    """The vision backend's thresholds (defaults: the values every regression test was run with)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    tracking: TrackingConfig = Field(default_factory=TrackingConfig)
    hand: HandConfig = Field(default_factory=HandConfig)
    scene: SceneConfig = Field(default_factory=SceneConfig)


def load_vision_config(path: Path) -> VisionConfig:
    """A :class:`VisionConfig` from a JSON file (any subset of the fields); one clear
    :class:`~longvil.errors.ConfigError` naming the file and the field otherwise."""
    from longvil.jsonio import JsonInputError, read_json

    try:
        data = read_json(path)
    except OSError as exc:
        raise ConfigError(
            f"{path}: cannot read the vision configuration ({exc.strerror})"
        ) from None
    except JsonInputError as exc:
        raise ConfigError(f"{path}: not a valid JSON file ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the vision configuration must be a JSON object")
    try:
        return VisionConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err["loc"]) or "(top level)"
        raise ConfigError(f"{path}: {where}: {err['msg']}") from None


__all__ = ["HandConfig", "SceneConfig", "TrackingConfig", "VisionConfig", "load_vision_config"]
