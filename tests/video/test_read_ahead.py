"""Decoding ahead on a worker thread: same frames in the same order as reading in place; errors
reach the consumer; a consumer that stops early stops (and closes) the producer; ``every`` skips
frames without changing the ones it keeps."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from longvil.errors import VideoError
from longvil.perception.segment import downscale
from longvil.video.io import open_video
from longvil.video.read_ahead import read_ahead


def test_every_keeps_exactly_the_stride_frames(blob_video: Path) -> None:
    with open_video(blob_video) as r:
        every = list(enumerate(r))
    with open_video(blob_video) as r:
        got = list(r.every(3))
    assert [i for i, _ in got] == list(range(0, len(every), 3))
    assert all(np.array_equal(f, every[i][1]) for i, f in got)
    # shrinking before the RGB conversion gives the shrunk RGB frame, bit for bit
    with open_video(blob_video) as r:
        small = list(r.every(2, lambda im: downscale(im, 200)))
    assert small and all(np.array_equal(f, downscale(every[i][1], 200)) for i, f in small)


def test_read_ahead_frames_are_the_frames_read_in_place(blob_video: Path) -> None:
    with open_video(blob_video) as r:
        direct = list(r.every(2))
    with open_video(blob_video) as r:
        ahead = list(read_ahead(r.every(2), depth=3))
    assert [i for i, _ in ahead] == [i for i, _ in direct]
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(ahead, direct, strict=True))


def test_a_producer_error_reaches_the_consumer_in_order() -> None:
    def frames() -> Iterator[int]:
        yield 1
        yield 2
        raise VideoError("x.mp4: frame 3 cannot be decoded")

    got: list[int] = []
    with pytest.raises(VideoError, match="frame 3"):
        for x in read_ahead(frames(), depth=1):
            got.append(x)
    assert got == [1, 2]


def test_stopping_early_stops_and_closes_the_producer() -> None:
    closed = threading.Event()
    produced: list[int] = []

    def frames() -> Iterator[int]:
        try:
            for i in range(10_000):
                produced.append(i)
                yield i
        finally:
            closed.set()

    before = threading.active_count()
    for x in read_ahead(frames(), depth=2):
        if x == 3:
            break
    assert closed.wait(2.0)
    assert len(produced) < 10  # at most depth ahead of the consumer, not the whole video
    time.sleep(0.05)
    assert threading.active_count() <= before
