"""The hand's motion: stops (where it stood still long enough) and the drawer pull."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st

from longvil.perception import hand

FPS = 30.0
STEP = 2  # analysed every second video frame
LONG_SIDE = 480  # stop radius 12 px


def _frames(n: int) -> list[int]:
    return [STEP * i for i in range(n)]


def _path(
    *legs: tuple[tuple[float, float], tuple[float, float], int],
) -> npt.NDArray[np.float64]:
    """Straight legs (start, end, analysed frames), end to end."""
    out = [np.linspace(a, b, n, endpoint=False) for a, b, n in legs]
    return np.asarray(np.concatenate(out), dtype=np.float64)


def test_a_hand_standing_still_for_a_second_is_one_stop() -> None:
    tips = _path(
        ((0, 0), (200, 100), 20), ((200, 100), (202, 101), 16), ((202, 101), (400, 50), 20)
    )
    stops = hand.stops(tips, _frames(len(tips)), FPS, LONG_SIDE, 0.8)
    assert len(stops) == 1
    i, j = stops[0]
    assert 18 <= i <= 21 and 34 <= j <= 37
    assert (j - i) * STEP / FPS >= 0.8


def test_a_slow_pass_or_a_short_pause_is_no_stop() -> None:
    moving = _path(((0, 0), (400, 200), 60))  # 7.5 px per analysed frame
    assert hand.stops(moving, _frames(60), FPS, LONG_SIDE, 0.8) == []
    pause = _path(((0, 0), (200, 100), 20), ((200, 100), (200, 100), 8), ((200, 100), (0, 0), 20))
    assert hand.stops(pause, _frames(len(pause)), FPS, LONG_SIDE, 0.8) == []


def test_an_unseen_hand_breaks_a_stop() -> None:
    tips = np.full((25, 2), 100.0)
    assert hand.stops(tips, _frames(25), FPS, LONG_SIDE, 0.8) == [(0, 24)]  # 1.6 s
    tips[12] = np.nan  # not seen for one analysed frame: two stops of 0.73 s, neither long
    assert hand.stops(tips, _frames(25), FPS, LONG_SIDE, 0.8) == []
    assert hand.stops(tips, _frames(25), FPS, LONG_SIDE, 0.7) == [(0, 11), (13, 24)]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-30, 30, allow_nan=False), st.floats(-30, 30, allow_nan=False)).map(
            lambda d: (d[0], d[1])
        ),
        min_size=5,
        max_size=120,
    ),
    st.floats(0.1, 2.0),
)
def test_stops_are_ordered_disjoint_long_and_tight(
    steps: list[tuple[float, float]], min_s: float
) -> None:
    tips = np.cumsum(np.array(steps, dtype=np.float64), axis=0)
    frames = _frames(len(tips))
    out = hand.stops(tips, frames, FPS, LONG_SIDE, min_s)
    radius = hand.STOP_RADIUS * LONG_SIDE
    last = -1
    for i, j in out:
        assert last < i <= j
        last = j
        assert (frames[j] - frames[i]) / FPS >= min_s
        w = tips[i : j + 1]
        assert float(np.max(np.hypot(*(w - w.mean(axis=0)).T))) <= radius + 1e-9


def _pull_tips(dy: float) -> tuple[npt.NDArray[np.float64], list[int]]:
    """The hand stops at the handle (x 120, y 70), pulls by ``dy`` and stops again, then goes
    to (300, 200); returns the tips and their dwell indices."""
    tips = _path(
        ((300, 20), (120, 70), 15),
        ((120, 70), (120, 70), 8),
        ((120, 70), (120, 70 + dy), 8),
        ((120, 70 + dy), (120, 70 + dy), 8),
        ((120, 70 + dy), (300, 200), 15),
    )
    return tips, hand.dwells(tips, _frames(len(tips)), FPS)


def test_the_pull_of_the_tray_is_two_stops_over_the_drawer_its_travel_apart() -> None:
    tips, dw = _pull_tips(40.0)
    frames = _frames(len(tips))
    pull = hand.tray_pull(tips, frames, dw, (90.0, 180.0), "open", 39.0, 0, frames[-1])
    assert pull is not None
    a, b = pull
    assert frames[15] <= a < frames[23] <= b < frames[40]
    # the same motion is no close (wrong way), and no open of a tray that travels 80 px
    assert hand.tray_pull(tips, frames, dw, (90.0, 180.0), "close", 39.0, 0, frames[-1]) is None
    assert hand.tray_pull(tips, frames, dw, (90.0, 180.0), "open", 80.0, 0, frames[-1]) is None
    # nor a pull beside the drawer, or outside the frames asked about
    assert hand.tray_pull(tips, frames, dw, (200.0, 300.0), "open", 39.0, 0, frames[-1]) is None
    assert hand.tray_pull(tips, frames, dw, (90.0, 180.0), "open", 39.0, frames[40], 999) is None


def test_a_push_is_a_close() -> None:
    tips, dw = _pull_tips(-38.0)
    frames = _frames(len(tips))
    assert hand.tray_pull(tips, frames, dw, (90.0, 180.0), "close", 39.0, 0, frames[-1])
    assert not math.isnan(tips[0, 0])
