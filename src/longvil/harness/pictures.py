"""Pictures a run leaves beside its JSON: the keyframes the planner saw, as one contact sheet."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from longvil.harness.frames import FrameSource


class KeptFrames:
    """Frames a backend kept from its own pass over the video (small copies, by frame number),
    read before ``fallback`` — so a picture of them needs no second decode of the video."""

    def __init__(self, kept: Mapping[int, npt.NDArray[np.uint8]], fallback: FrameSource) -> None:
        self._kept = kept
        self._fallback = fallback

    @property
    def fps(self) -> float:
        return float(self._fallback.fps)

    @property
    def frame_count(self) -> int:
        return int(self._fallback.frame_count)

    def read(self, index: int) -> npt.NDArray[np.uint8]:
        kept = self._kept.get(int(index))
        return kept if kept is not None else self._fallback.read(int(index))


def keyframe_sheet(
    frames: FrameSource,
    keyframes: Sequence[int],
    added: Sequence[int] = (),
    columns: int = 4,
    thumb_width: int = 320,
) -> bytes:
    """A PNG grid of ``keyframes``, each labelled with its frame number (``+`` marks a frame that
    keyframe completion added)."""
    extra = set(added)
    items = [
        (f"Frame {k}" + (" +" if k in extra else ""), np.asarray(frames.read(int(k)), np.uint8))
        for k in keyframes
    ]
    return tile_sheet(items, columns, thumb_width)


def tile_sheet(
    items: Sequence[tuple[str, npt.NDArray[np.uint8]]], columns: int = 4, thumb_width: int = 360
) -> bytes:
    """A PNG grid of labelled RGB images (in order, ``columns`` per row)."""
    import cv2

    tiles = []
    for label, rgb in items:
        h, w = rgb.shape[:2]
        tile = cv2.resize(
            np.ascontiguousarray(rgb),
            (thumb_width, max(1, round(h * thumb_width / max(w, 1)))),
            interpolation=cv2.INTER_AREA,
        )
        for color, thick in (((0, 0, 0), 4), ((255, 255, 255), 1)):
            cv2.putText(
                tile, label, (8, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, color, thick, cv2.LINE_AA
            )
        tiles.append(tile)
    if not tiles:
        tiles = [np.full((180, thumb_width, 3), 255, np.uint8)]
    th = max(t.shape[0] for t in tiles)
    tiles = [np.pad(t, ((0, th - t.shape[0]), (0, 0), (0, 0)), constant_values=255) for t in tiles]
    cols = max(1, min(columns, len(tiles)))
    while len(tiles) % cols:
        tiles.append(np.full_like(tiles[0], 255))
    rows = [np.concatenate(tiles[i : i + cols], axis=1) for i in range(0, len(tiles), cols)]
    sheet = np.concatenate(rows, axis=0)
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(sheet[:, :, ::-1]))
    if not ok:  # pragma: no cover
        raise RuntimeError("could not encode the sheet")
    return bytes(buf.tobytes())
