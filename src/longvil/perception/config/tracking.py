"""Thresholds of the object tracker (perception/tracking*)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class TrackingConfig(BaseModel):
    """Thresholds of the object tracker (perception/tracking*)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


__all__ = ["TrackingConfig"]
