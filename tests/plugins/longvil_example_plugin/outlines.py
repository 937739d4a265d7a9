"""An outline provider (``longvil.outline_providers``): a factory ``() -> ObjectOutlines``.  It
outlines, on each frame, the bounding box of the saturated pixels as one object."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from longvil.agent.frames import FrameSource
from longvil.baselines.outlines import Outline


class BoxOutlines:
    name = "example-outlines"
    description = "one box around the saturated pixels (an example plug-in)"

    def outline(
        self, frames: FrameSource, indices: Sequence[int], objects: Sequence[str]
    ) -> dict[int, list[Outline]]:
        out: dict[int, list[Outline]] = {}
        for k in indices:
            rgb = frames.read(int(k)).astype(np.int16)
            saturation = rgb.max(axis=2) - rgb.min(axis=2)
            ys, xs = np.nonzero(saturation > 60)
            if len(xs) == 0:
                out[int(k)] = []
                continue
            x0, x1, y0, y1 = int(xs.min()), int(xs.max()), int(ys.min()), int(ys.max())
            box = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.int32)
            centre = ((x0 + x1) / 2, (y0 + y1) / 2)
            out[int(k)] = [Outline(1, box, centre, float((x1 - x0) * (y1 - y0)))]
        return out
