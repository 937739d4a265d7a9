"""Thresholds of object detection, the table plane, events and placements (perception/detect, objects, table, events, relations, analysis, backend)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class SceneConfig(BaseModel):
    """Thresholds of object detection, the table plane, events and placements (perception/detect, objects, table, events, relations, analysis, backend)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


__all__ = ["SceneConfig"]
