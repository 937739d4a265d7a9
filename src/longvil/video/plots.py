"""Pictures of a keyframe result: the speed plot and the keyframe contact sheet, as PNG bytes.

The speed plot draws with matplotlib's object API on the Agg canvas (no pyplot, no display, no
global state); the contact sheet is composed with NumPy and OpenCV, which is cheap enough to
leave the command's cost to decoding and tracking.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from longvil.video.keyframes import KeyframeResult

TILE_WIDTH = 320
_KEY_BGR = (60, 60, 200)  # red band: keyframe from the speed minima
_ADDED_BGR = (60, 150, 40)  # green band: added by completion
_END_BGR = (90, 90, 90)  # grey band: first / last frame


def speed_plot_png(result: KeyframeResult, title: str = "") -> bytes:
    """Raw and smoothed speed per hand over frames; keyframes (solid red) and completion frames
    (dashed green) marked; grey where the hand was not detected."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    labels = [k for k, v in result.speed_raw.items() if np.isfinite(v).any()] or list(
        result.speed_raw
    )[:1]
    rows = max(1, len(labels))
    fig = Figure(figsize=(11, 1.3 + 2.4 * rows), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    n = result.frame_count
    fps = result.fps
    sigma = result.params.smoothing_sigma_s * fps
    plotted: list[str | None] = list(labels) or [None]
    for ax, label in zip(axes, plotted, strict=False):
        if label is not None:
            raw = result.speed_raw[label]
            sm = result.speed_smooth[label]
            x = np.arange(len(raw))
            hand = result.tracks.hands.get(label)
            if hand is not None:
                for a, b in _runs(~hand.detected[:n]):
                    ax.axvspan(a - 0.5, b - 0.5, color="0.92", lw=0)
            ax.plot(x, raw, color="0.55", lw=0.8, label="raw speed")
            if np.isfinite(sm).any():
                ax.plot(x, sm, color="C0", lw=1.8, label=f"smoothed (σ = {sigma:g} frames)")
                mins = result.minima.get(label, [])
                ax.plot(mins, sm[mins], "o", color="C3", ms=5, label="minima kept")
            ax.set_ylabel(f"{label}\npx / frame")
        else:
            ax.text(0.5, 0.5, "no hand detected", ha="center", va="center", transform=ax.transAxes)
            ax.set_yticks([])
        for k in result.keyframes:
            ax.axvline(k, color="C3", lw=1.0, alpha=0.75)
        for k in result.added:
            ax.axvline(k, color="C2", lw=1.3, ls="--")
        ax.set_xlim(-0.5, max(n - 0.5, 0.5))
        ax.grid(alpha=0.25)
    axes[0].plot([], [], color="C3", lw=1.0, label="keyframe")
    if result.added:
        axes[0].plot([], [], color="C2", lw=1.3, ls="--", label="added by completion")
    axes[0].legend(loc="upper right", fontsize=8, ncols=3, framealpha=0.85)
    axes[-1].set_xlabel("frame")
    if fps > 0:
        top = axes[0].secondary_xaxis("top", functions=(lambda f: f / fps, lambda s: s * fps))
        top.set_xlabel("seconds")
    head = f"{title} — " if title else ""
    fig.suptitle(
        f"{head}{len(result.keyframes)} keyframes, {len(result.added)} added by completion "
        f"({result.params.completion}); tracker {result.tracks.tracker}",
        fontsize=10,
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def contact_sheet_png(
    result: KeyframeResult, images: Mapping[int, NDArray[Any]], title: str = "", columns: int = 4
) -> bytes:
    """The final keyframes as a grid of RGB frames, each captioned with its frame number and
    time; completion frames get a green caption and a ``+``."""
    frames = result.final
    aspect = result.tracks.height / result.tracks.width if result.tracks.width else 9 / 16
    tile_w = TILE_WIDTH
    tile_h = max(1, round(tile_w * aspect))
    band = 26
    cols = max(1, min(columns, len(frames)))
    rows = max(1, math.ceil(len(frames) / cols))
    head = 34
    sheet = np.full((head + rows * (tile_h + band), cols * tile_w, 3), 255, dtype=np.uint8)
    added = set(result.added)
    last = result.frame_count - 1
    for n, idx in enumerate(frames):
        r, c = divmod(n, cols)
        y0 = head + r * (tile_h + band)
        x0 = c * tile_w
        img = images.get(idx)
        if img is not None:
            tile = cv2.resize(
                np.ascontiguousarray(img), (tile_w, tile_h), interpolation=cv2.INTER_AREA
            )
            sheet[y0 + band : y0 + band + tile_h, x0 : x0 + tile_w] = tile[:, :, ::-1]  # RGB -> BGR
        if idx in added:
            colour, text = _ADDED_BGR, f"+ frame {idx}  (completion)"
        elif idx in (0, last) and idx not in _all_minima(result):
            colour, text = _END_BGR, f"frame {idx}  ({'first' if idx == 0 else 'last'})"
        else:
            colour, text = _KEY_BGR, f"frame {idx}"
        if result.fps > 0:
            text += f"  {idx / result.fps:.2f} s"
        cv2.rectangle(sheet, (x0, y0), (x0 + tile_w - 1, y0 + band - 1), colour, -1)
        cv2.putText(
            sheet,
            text,
            (x0 + 6, y0 + 18),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
        cv2.rectangle(
            sheet, (x0, y0), (x0 + tile_w - 1, y0 + band + tile_h - 1), (255, 255, 255), 1
        )
    caption = (
        f"{title}  {len(result.keyframes)} keyframes + {len(result.added)} completion, "
        f"{result.frame_count} frames at {result.fps:g} fps, hand on {len(result.frames_with_hand)}"
    )
    cv2.putText(
        sheet,
        caption.strip(),
        (8, 23),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.55,
        (30, 30, 30),
        1,
        cv2.LINE_AA,
    )
    ok, png = cv2.imencode(".png", sheet, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:  # pragma: no cover - OpenCV always encodes a uint8 BGR image
        raise RuntimeError("PNG encoding failed")
    return bytes(png.tobytes())


def _all_minima(result: KeyframeResult) -> set[int]:
    return {i for v in result.minima.values() for i in v}


def _runs(mask: NDArray[Any]) -> list[tuple[int, int]]:
    """``[start, end)`` of each run of True in ``mask``."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]
