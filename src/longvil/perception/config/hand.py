"""Thresholds of the hand / occluder model, skin colour, colour constancy (perception/hand*, segment, colour)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class HandConfig(BaseModel):
    """Thresholds of the hand / occluder model, skin colour, colour constancy (perception/hand*, segment, colour)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


__all__ = ["HandConfig"]
