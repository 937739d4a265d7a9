"""The speed plot and the contact sheet."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from longvil.video.io import open_video
from longvil.video.keyframes import (
    KeyframeParams,
    extract_keyframes,
    keyframes_from_tracks,
    write_keyframe_outputs,
)
from longvil.video.plots import PLOT_WIDTH, contact_sheet_png, speed_plot_png
from tests.video.synthetic import blob_motion, standard_motion
from tests.video.test_keyframes import tracks_of


def decode(png: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    return img


def test_one_panel_per_tracked_hand() -> None:
    m = standard_motion()
    other = blob_motion([(0, 0), (50, 50)], [40], [60, len(m.positions) - 99])
    res = keyframes_from_tracks(tracks_of(Left=m.positions, Right=other.positions))
    two = decode(speed_plot_png(res, "two hands"))
    none = keyframes_from_tracks(tracks_of(Left=np.full((30, 2), np.nan)))
    empty = decode(speed_plot_png(none))
    assert two.shape[1] == empty.shape[1] == PLOT_WIDTH
    assert two.shape[0] > empty.shape[0]  # two panels against one ("no hand detected")
    # the smoothed curve (blue) is drawn in the two-hand plot only
    blue = lambda img: (np.abs(img.astype(int) - (180, 119, 31)).sum(axis=2) < 30).sum()  # noqa: E731
    assert blue(two) > 500 and blue(empty) < 200


def test_contact_sheet_reads_frames_it_was_not_given(blob_video: Path, tmp_path: Path) -> None:
    with open_video(blob_video) as v:
        res = extract_keyframes(v, "skin", KeyframeParams(delta_frames=30), keep_thumbnails=False)
        assert res.thumbnails == {} and res.added
        paths = write_keyframe_outputs(res, v, tmp_path)
        sheet = cv2.imread(str(paths["contact_sheet"]))
        assert sheet is not None
        rows = -(-len(res.final) // 4)
        assert sheet.shape == (34 + rows * (180 + 26), 4 * 320, 3)
        # tiles hold the frames, not blank space: the first tile looks like frame 0
        tile = sheet[34 + 26 : 34 + 26 + 180, 0:320, ::-1]
        ref = cv2.resize(v.read(0), (320, 180), interpolation=cv2.INTER_AREA)
        assert np.abs(tile.astype(int) - ref.astype(int)).mean() < 6
        # a green caption band for each frame completion added
        bands = [sheet[34 + r * 206 + 5, c * 320 + 300] for r in range(rows) for c in range(4)]
        green = sum(1 for b in bands if tuple(int(x) for x in b) == (60, 150, 40))
        assert green == len(res.added)


def test_thumbnails_from_the_tracking_pass_are_used(blob_video: Path) -> None:
    with open_video(blob_video) as v:
        res = extract_keyframes(v, "skin", KeyframeParams(completion="none"))
    assert sorted(res.thumbnails) == res.final
    assert all(t.shape == (180, 320, 3) for t in res.thumbnails.values())
    png = contact_sheet_png(res, res.thumbnails, "x")
    assert decode(png).shape[1] == 4 * 320
