"""Pictures of a keyframe result: the speed plot and the keyframe contact sheet, as PNG bytes.

Both are drawn with NumPy and OpenCV.  Matplotlib would draw the plot a little more prettily,
but importing it costs the command line about half a second — more than all the rest of its
work besides decoding and tracking — so the plot is drawn here directly: axes, ticks and grid,
raw and smoothed speed, the kept minima, keyframes and completion frames, a legend.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from longvil.video.keyframe_types import KeyframeResult

TILE_WIDTH = 320
_KEY_BGR = (60, 60, 200)  # red band: keyframe from the speed minima
_ADDED_BGR = (60, 150, 40)  # green band: added by completion
_END_BGR = (90, 90, 90)  # grey band: first / last frame

# speed plot colours (BGR)
_RAW = (150, 150, 150)
_SMOOTH = (180, 119, 31)  # matplotlib's C0 blue
_KEYLINE = (40, 39, 214)  # C3 red
_ADDLINE = (44, 160, 44)  # C2 green
_GRID = (232, 232, 232)
_MISSING = (243, 243, 243)
_INK = (40, 40, 40)
_FONT = cv2.FONT_HERSHEY_SIMPLEX

PLOT_WIDTH = 1100
_PANEL_H = 230
_LEFT, _RIGHT, _TOP, _BOTTOM = 64, 18, 30, 44
_HEADER = 56


def speed_plot_png(result: KeyframeResult, title: str = "") -> bytes:
    """Raw and smoothed speed per hand over frames; keyframes (solid red) and completion frames
    (dashed green) marked; grey bands where the hand was not detected."""
    labels = [k for k, v in result.speed_raw.items() if np.isfinite(v).any()]
    panels: list[str | None] = list(labels) or [None]
    img = np.full((_HEADER + _PANEL_H * len(panels), PLOT_WIDTH, 3), 255, dtype=np.uint8)
    head = f"{title}: " if title else ""
    _text(
        img,
        f"{head}{len(result.keyframes)} keyframes, {len(result.added)} added by completion "
        f"({result.params.completion}); tracker {result.tracks.tracker}",
        (10, 22),
        0.55,
    )
    _legend(img, _HEADER - 12, result.params.smoothing_sigma_s * result.fps, bool(result.added))
    for k, label in enumerate(panels):
        _speed_panel(img, result, label, _HEADER + k * _PANEL_H, last=k == len(panels) - 1)
    ok, png = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:  # pragma: no cover - OpenCV always encodes a uint8 BGR image
        raise RuntimeError("PNG encoding failed")
    return bytes(png.tobytes())


def _speed_panel(
    img: NDArray[Any], result: KeyframeResult, label: str | None, y0: int, last: bool
) -> None:
    n = max(result.frame_count, 2)
    x_lo, x_hi = _LEFT, PLOT_WIDTH - _RIGHT
    y_lo, y_hi = y0 + _TOP, y0 + _PANEL_H - _BOTTOM  # top and bottom pixel rows of the axes
    raw = result.speed_raw.get(label) if label is not None else None
    sm = result.speed_smooth.get(label) if label is not None else None
    finite = [a[np.isfinite(a)] for a in (raw, sm) if a is not None]
    top = max((float(a.max()) for a in finite if a.size), default=1.0)
    y_step = _nice_step(max(top, 1e-6), 5)
    y_max = y_step * math.ceil(max(top, 1e-6) * 1.05 / y_step)

    def px(frame: float) -> int:
        return round(x_lo + (frame + 0.5) / n * (x_hi - x_lo))

    def py(v: float) -> int:
        return round(y_hi - v / y_max * (y_hi - y_lo))

    hand = result.tracks.hands.get(label) if label is not None else None
    if hand is not None:
        for a, b in _runs(~hand.detected[: result.frame_count]):
            cv2.rectangle(img, (px(a - 0.5), y_lo), (px(b - 0.5), y_hi), _MISSING, -1)
    x_step = _nice_step(n, 12)
    for f in np.arange(0, n, x_step):
        cv2.line(img, (px(f), y_lo), (px(f), y_hi), _GRID, 1)
        label_text = f"{int(f)}"
        if result.fps > 0:
            label_text += f" ({f / result.fps:.1f}s)" if last else ""
        _text(img, label_text, (px(f) - 4 * len(label_text) // 2, y_hi + 16), 0.38)
    for v in np.arange(0, y_max + y_step / 2, y_step):
        cv2.line(img, (x_lo, py(v)), (x_hi, py(v)), _GRID, 1)
        t = f"{v:g}"
        _text(img, t, (x_lo - 8 - 8 * len(t), py(v) + 4), 0.38)
    for k in result.keyframes:
        cv2.line(img, (px(k), y_lo), (px(k), y_hi), _KEYLINE, 1, cv2.LINE_AA)
    for k in result.added:
        _dashed_vline(img, px(k), y_lo, y_hi, _ADDLINE)
    if raw is not None:
        _polyline(img, raw, px, py, _RAW, 1)
    if sm is not None and np.isfinite(sm).any():
        _polyline(img, sm, px, py, _SMOOTH, 2)
        for m in result.minima.get(label or "", []):
            cv2.circle(img, (px(m), py(float(sm[m]))), 4, _KEYLINE, -1, cv2.LINE_AA)
    cv2.rectangle(img, (x_lo, y_lo), (x_hi, y_hi), (120, 120, 120), 1)
    name = f"{label} hand" if label and label != "hand" else "hand"
    _text(
        img,
        f"{name} speed, px/frame" if label is not None else "no hand detected",
        (x_lo, y_lo - 9),
        0.45,
    )
    if last:
        _text(img, "frame", ((x_lo + x_hi) // 2 - 20, y_hi + 36), 0.45)


def _legend(img: NDArray[Any], y: int, sigma: float, added: bool) -> None:
    """One row of legend entries under the title, clear of the data."""
    items: list[tuple[str, tuple[int, int, int], str]] = [
        ("raw speed", _RAW, "line"),
        (f"smoothed (sigma {sigma:g} frames)", _SMOOTH, "thick"),
        ("minimum kept", _KEYLINE, "dot"),
        ("keyframe", _KEYLINE, "vline"),
        ("no hand detected", _MISSING, "box"),
    ]
    if added:
        items.append(("added by completion", _ADDLINE, "dash"))
    x = _LEFT
    for text, colour, kind in items:
        if kind in ("line", "thick"):
            cv2.line(
                img, (x, y - 4), (x + 26, y - 4), colour, 1 if kind == "line" else 2, cv2.LINE_AA
            )
        elif kind == "dot":
            cv2.circle(img, (x + 13, y - 4), 4, colour, -1, cv2.LINE_AA)
        elif kind == "vline":
            cv2.line(img, (x + 13, y - 11), (x + 13, y + 2), colour, 1, cv2.LINE_AA)
        elif kind == "box":
            cv2.rectangle(img, (x + 4, y - 11), (x + 22, y + 2), colour, -1)
            cv2.rectangle(img, (x + 4, y - 11), (x + 22, y + 2), (210, 210, 210), 1)
        else:
            _dashed_vline(img, x + 13, y - 11, y + 2, colour)
        _text(img, text, (x + 32, y), 0.4)
        x += 32 + cv2.getTextSize(text, _FONT, 0.4, 1)[0][0] + 22


def _polyline(
    img: NDArray[Any],
    values: NDArray[Any],
    px: Any,
    py: Any,
    colour: tuple[int, int, int],
    thickness: int,
) -> None:
    """A line through the finite values; NaNs break it."""
    ok = np.isfinite(values)
    for a, b in _runs(ok):
        pts = np.array([[px(i), py(float(values[i]))] for i in range(a, b)], dtype=np.int32)
        if len(pts) == 1:
            cv2.circle(img, tuple(int(c) for c in pts[0]), 1, colour, -1)
        else:
            cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, colour, thickness, cv2.LINE_AA)


def _dashed_vline(
    img: NDArray[Any], x: int, y_lo: int, y_hi: int, colour: tuple[int, int, int]
) -> None:
    for y in range(y_lo, y_hi, 8):
        cv2.line(img, (x, y), (x, min(y + 4, y_hi)), colour, 2)


def _nice_step(span: float, max_ticks: int) -> float:
    """A 1/2/2.5/5 x 10^k step giving at most ``max_ticks`` ticks over ``span``."""
    raw = span / max_ticks
    mag = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 2.5, 5, 10):
        if m * mag >= raw:
            return float(m * mag)
    return float(10 * mag)


def _text(img: NDArray[Any], text: str, org: Sequence[int], scale: float) -> None:
    cv2.putText(img, text, (int(org[0]), int(org[1])), _FONT, scale, _INK, 1, cv2.LINE_AA)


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
