"""Pictures a baseline run leaves beside its JSON: the frames the model was shown, as one sheet
(:func:`longvil.harness.pictures.tile_sheet`, shared with the pipeline's keyframe sheet)."""

from __future__ import annotations

from longvil.harness.pictures import tile_sheet

__all__ = ["tile_sheet"]
