"""Pictures a baseline run leaves beside its JSON: the frames the model was shown, as one sheet
(:func:`longvil.agent.pictures.tile_sheet`, shared with the pipeline's keyframe sheet)."""

from __future__ import annotations

from longvil.agent.pictures import tile_sheet

__all__ = ["tile_sheet"]
