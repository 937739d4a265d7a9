"""Video I/O: decoding files and frame folders, random access, encoding, and bad input."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from longvil.errors import VideoError
from longvil.video.io import TappedVideo, open_video, resize_max_side, write_video
from tests.video.conftest import SAMPLE_VIDEO, requires_sample


def pattern(i: int, w: int = 96, h: int = 64) -> np.ndarray:
    """A frame whose content identifies its index (a moving bar over a gradient)."""
    yy, xx = np.mgrid[0:h, 0:w]
    f = np.stack([(xx * 2) % 256, (yy * 3) % 256, np.full_like(xx, 40)], axis=2).astype(np.uint8)
    x0 = (i * 5) % (w - 10)
    f[:, x0 : x0 + 10] = (250, 250, 250)
    return f


def test_write_then_read_roundtrip(tmp_path: Path) -> None:
    frames = [pattern(i) for i in range(40)]
    path = tmp_path / "out.mp4"
    write_video(path, frames, 25.0)
    with open_video(path) as v:
        assert (v.width, v.height, v.frame_count) == (96, 64, 40)
        assert v.fps == pytest.approx(25.0)
        got = list(v)
    assert len(got) == 40
    for a, b in zip(frames, got, strict=True):
        assert b.dtype == np.uint8 and b.shape == (64, 96, 3)
        assert np.abs(a.astype(int) - b.astype(int)).mean() < 4.0
    # the bar is where it should be: frames are in order, none dropped or repeated
    for i, b in enumerate(got):
        assert int(np.argmax(b[:, :, 2].mean(axis=0))) in range((i * 5) % 86, (i * 5) % 86 + 10)


def test_random_access_matches_sequential(blob_video: Path) -> None:
    with open_video(blob_video) as v:
        seq = list(v)
        for i in [100, 3, 154, 0, 77, 78, 140, 20]:
            assert np.array_equal(v.read(i), seq[i]), i
        picked = v.frames([50, 10, 50, 120])
    assert [np.array_equal(a, seq[i]) for a, i in zip(picked, [50, 10, 50, 120], strict=True)] == [
        True
    ] * 4


@requires_sample
def test_sample_metadata_and_random_access() -> None:
    with open_video(SAMPLE_VIDEO) as v:
        assert (v.width, v.height, v.frame_count, v.fps) == (960, 540, 312, 30.0)
        far = v.read(300)
        first = v.read(0)
        seq = list(v)
    assert len(seq) == 312
    assert np.array_equal(far, seq[300]) and np.array_equal(first, seq[0])


def test_iterating_twice_gives_the_same_frames(blob_video: Path) -> None:
    with open_video(blob_video) as v:
        a = [f.copy() for f in v]
        b = list(v)
    assert len(a) == len(b) == 155
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("index", [-1, 155, 10_000, 2.5])
def test_out_of_range_is_a_video_error(blob_video: Path, index: float) -> None:
    with open_video(blob_video) as v, pytest.raises(VideoError, match=r"out of range|integer"):
        v.read(index)  # type: ignore[arg-type]


def test_closed_reader_refuses(blob_video: Path) -> None:
    v = open_video(blob_video)
    v.close()
    with pytest.raises(VideoError, match="closed"):
        v.read(5)


def test_folder_of_numbered_frames(tmp_path: Path) -> None:
    folder = tmp_path / "frames"
    folder.mkdir()
    frames = [pattern(i) for i in range(12)]
    for i, f in enumerate(frames):
        name = f"{i}.png" if i % 2 else f"{i:04d}.png"  # numeric order, not string order
        cv2.imwrite(str(folder / name), cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    (folder / "notes.txt").write_text("not a frame")
    (folder / "thumb_3.png").write_bytes(b"ignored: not a bare number")
    with open_video(folder) as v:
        assert (v.frame_count, v.width, v.height, v.fps) == (12, 96, 64, 30.0)
        assert all(np.array_equal(a, b) for a, b in zip(frames, v, strict=True))
        assert np.array_equal(v.read(10), frames[10])
    assert open_video(folder, fps=12.5).fps == 12.5


def test_folder_errors(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(VideoError, match="no numbered frames"):
        open_video(empty)
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    cv2.imwrite(str(mixed / "0000.png"), np.zeros((10, 10, 3), np.uint8))
    cv2.imwrite(str(mixed / "0001.png"), np.zeros((12, 10, 3), np.uint8))
    with open_video(mixed) as v, pytest.raises(VideoError, match="first frame is 10x10"):
        v.read(1)
    dup = tmp_path / "dup"
    dup.mkdir()
    cv2.imwrite(str(dup / "1.png"), np.zeros((10, 10, 3), np.uint8))
    cv2.imwrite(str(dup / "0001.jpg"), np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(VideoError, match="numbered 1"):
        open_video(dup)


def _bad_inputs(tmp: Path) -> dict[str, tuple[Path, str]]:
    text = tmp / "notes.mp4"
    text.write_text("this is a text file, not a video\n" * 20)
    empty = tmp / "empty.mp4"
    empty.write_bytes(b"")
    truncated = tmp / "truncated.mp4"
    whole = tmp / "whole.mp4"
    write_video(whole, [pattern(i) for i in range(30)], 30.0)
    truncated.write_bytes(whole.read_bytes()[:600])
    image = tmp / "frame.jpg"
    cv2.imwrite(str(image), np.zeros((8, 8, 3), np.uint8))
    return {
        "missing": (tmp / "nope.mp4", "no such file"),
        "empty": (empty, "empty file"),
        "text": (text, "not a video"),
        "truncated": (truncated, "cannot be decoded|no decodable frame"),
        "image": (image, "single image"),
    }


@pytest.mark.parametrize("case", ["missing", "empty", "text", "truncated", "image"])
def test_bad_input_is_one_line_video_error(tmp_path: Path, case: str) -> None:
    path, reason = _bad_inputs(tmp_path)[case]
    with pytest.raises(VideoError, match=reason) as err:
        open_video(path)
    message = str(err.value)
    assert "\n" not in message and str(path) in message


def test_one_frame_video(one_frame_video: Path) -> None:
    with open_video(one_frame_video) as v:
        assert v.frame_count == 1
        assert len(list(v)) == 1
        assert v.read(0).shape == (90, 160, 3)


def test_write_pads_odd_sizes_and_accepts_grey(tmp_path: Path) -> None:
    path = tmp_path / "odd.mp4"
    write_video(path, [np.full((33, 51), 128, dtype=np.uint8)] * 3, 10.0)
    with open_video(path) as v:
        assert (v.width, v.height, v.frame_count) == (52, 34, 3)


def test_write_rejects_bad_frames(tmp_path: Path) -> None:
    with pytest.raises(VideoError, match="no frames"):
        write_video(tmp_path / "a.mp4", [], 30.0)
    with pytest.raises(VideoError, match="uint8"):
        write_video(tmp_path / "b.mp4", [np.zeros((8, 8, 3), dtype=np.float32)], 30.0)
    with pytest.raises(VideoError, match="is 10x8, frame 0 is 8x8"):
        write_video(
            tmp_path / "c.mp4",
            [np.zeros((8, 8, 3), np.uint8), np.zeros((8, 10, 3), np.uint8)],
            30.0,
        )
    assert not list(tmp_path.iterdir())  # no half-written file left behind


def test_avi_and_webm_are_read(tmp_path: Path) -> None:
    frames = [pattern(i) for i in range(20)]
    avi = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(avi), cv2.VideoWriter_fourcc(*"MJPG"), 20.0, (96, 64))
    for f in frames:
        writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    writer.release()
    import imageio_ffmpeg

    webm = tmp_path / "clip.webm"
    gen = imageio_ffmpeg.write_frames(
        str(webm),
        (96, 64),
        fps=20,
        codec="libvpx-vp9",
        macro_block_size=1,
        ffmpeg_log_level="error",
    )
    gen.send(None)
    for f in frames:
        gen.send(np.ascontiguousarray(f))
    gen.close()
    for path in (avi, webm):
        with open_video(path) as v:
            assert v.frame_count == 20, path
            assert v.fps == pytest.approx(20.0)
            assert len(list(v)) == 20


def test_tapped_video_sees_every_frame(blob_video: Path) -> None:
    seen: list[int] = []
    with open_video(blob_video) as v:
        tapped = TappedVideo(v, lambda i, f: seen.append(i))
        n = sum(1 for _ in tapped)
    assert n == 155 and seen == list(range(155))


def test_resize_max_side() -> None:
    f = np.zeros((540, 960, 3), np.uint8)
    assert resize_max_side(f, 480).shape == (270, 480, 3)
    assert resize_max_side(f, 2000) is f
    assert resize_max_side(f, None) is f
