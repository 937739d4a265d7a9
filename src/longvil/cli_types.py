"""Validators for the command line's numeric options (argparse ``type=`` callables).

Every int and float option goes through one of these, so a bad value is refused while the
command line is parsed, before any work: one line naming the option's rule and the value, exit 2.
Each has an upper bound as well as a lower one — a frame rate of 0 divides by zero, but a frame
size of 100000x100000 allocates tens of gigabytes and ``--jobs 100000`` forks until the machine
gives up.

Integers are read from at most :data:`MAX_DIGITS` characters, so a 100,000-digit value gets this
module's message rather than the interpreter's (which suggests ``sys.set_int_max_str_digits()``).
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable

#: Longer than any sane option value; longer strings are refused before ``int()`` sees them.
MAX_DIGITS = 20

#: Parallel processes (``bench run``, ``synth``, ``demo``): each holds a model or a renderer.
MAX_JOBS = 64
#: Frame sizes of rendered videos (``synth``, ``execute``): up to 4K UHD.
MIN_SIDE, MAX_WIDTH, MAX_HEIGHT = 16, 3840, 2160
#: Frame rates of rendered or read videos.
MIN_FPS, MAX_FPS = 1.0, 240.0
#: The largest frame number ``--keyframes`` accepts (over 90 hours at 30 fps).
MAX_FRAME = 10_000_000


def _show(text: str) -> str:
    return repr(text if len(text) <= 24 else text[:20] + "...")


def _int(text: str) -> int | None:
    t = text.strip()
    if len(t) > MAX_DIGITS or not re.fullmatch(r"[+-]?\d+", t):
        return None
    return int(t)


def int_in(lo: int, hi: int) -> Callable[[str], int]:
    """A whole number in ``[lo, hi]``."""

    def parse(text: str) -> int:
        v = _int(text)
        if v is None or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(
                f"expected a whole number from {lo} to {hi}, not {_show(text)}"
            )
        return v

    parse.__name__ = f"int_in_{lo}_{hi}"
    return parse


def float_in(lo: float, hi: float, *, open_low: bool = False) -> Callable[[str], float]:
    """A finite number in ``[lo, hi]`` (``(lo, hi]`` with ``open_low``); NaN and inf refused."""
    low = "above" if open_low else "from"

    def parse(text: str) -> float:
        try:
            v = float(text) if len(text) <= 64 else math.nan
        except ValueError:
            v = math.nan
        ok = math.isfinite(v) and (v > lo if open_low else v >= lo) and v <= hi
        if not ok:
            raise argparse.ArgumentTypeError(
                f"expected a number {low} {lo:g} to {hi:g}, not {_show(text)}"
            )
        return v

    parse.__name__ = f"float_in_{lo:g}_{hi:g}"
    return parse


def frame_size(text: str) -> tuple[int, int]:
    """``WxH``, each side from :data:`MIN_SIDE` up to 3840x2160."""
    m = re.fullmatch(r"\s*(\d{1,6})\s*[xX]\s*(\d{1,6})\s*", text)
    if m is None:
        raise argparse.ArgumentTypeError(f"size must look like 640x360, not {_show(text)}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (MIN_SIDE <= w <= MAX_WIDTH and MIN_SIDE <= h <= MAX_HEIGHT):
        raise argparse.ArgumentTypeError(
            f"size must be from {MIN_SIDE}x{MIN_SIDE} to {MAX_WIDTH}x{MAX_HEIGHT}, not {_show(text)}"
        )
    return w, h


def keyframes_arg(text: str) -> str:
    """``--keyframes``: a list of frame numbers (checked here) or the path of a keyframes file.

    Something that looks like a list of numbers is never taken for a file name: ``-5,3`` is a
    list with a negative frame, not a missing file.
    """
    parts = [t.strip() for t in text.split(",")]
    if not all(re.fullmatch(r"[+-]?\d+", t) for t in parts):
        return text  # a file; read (and reported on) by the pipeline
    bad = [t for t in parts if (v := _int(t)) is None or not 0 <= v <= MAX_FRAME]
    if bad:
        raise argparse.ArgumentTypeError(
            f"frame numbers must be whole numbers from 0 to {MAX_FRAME}, not {_show(bad[0])}"
        )
    return text


# The options' rules, named once (cli.py uses these names).
positive_int = int_in(1, 10**9)
jobs = int_in(1, MAX_JOBS)
fps = float_in(MIN_FPS, MAX_FPS)
seed = int_in(0, 2**32 - 1)
timeout_s = float_in(0.0, 3600.0, open_low=True)
backoff_s = float_in(0.0, 600.0)
temperature = float_in(0.0, 2.0)
delta_s = float_in(0.0, 3600.0, open_low=True)


def price(text: str) -> tuple[float, float]:
    """``--price IN,OUT``: USD per million input and output tokens."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(
            f"price must look like IN,OUT (USD per million tokens), not {text[:40]!r}"
        )
    usd = float_in(0.0, 10_000.0)
    return usd(parts[0]), usd(parts[1])


def levels(text: str) -> list[int]:
    """``--levels``: a comma-separated list of the benchmark's levels 1, 2, 3."""
    parts = [t for t in text.split(",") if t.strip()]
    values = [_int(t) for t in parts]
    if not values or any(v is None for v in values):
        raise argparse.ArgumentTypeError(f"levels must look like 1,2,3, not {_show(text)}")
    out = [v for v in values if v is not None]
    unknown = [v for v in out if not 1 <= v <= 3]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown level {unknown[0]} (levels are 1, 2, 3)")
    return out
