"""Progress of long commands: a bar on a terminal, periodic one-line reports everywhere else.

Every long loop of the package (tracking hands and objects, plan reflection, rendering, a
benchmark run, executing a program on the arm) reports through :func:`progress_bar`.  On a
terminal that is a tqdm bar.  When stderr is a file or a pipe (a CI log, ``make demo > log``)
a bar's carriage returns turn into one unreadable line, so the same bar writes whole lines
instead: one every ``LONGVIL_PROGRESS_INTERVAL`` seconds (default 10) while it runs — even when
the loop is stuck in one long step — and one when it ends.  A loop done within the first
interval writes nothing (a quick command, or one failing on bad input at once, keeps its
stderr to its one line)::

    longvil: tracking hands (skin): 412/1203 frame (34%), 0:21 elapsed, ~0:40 left

:func:`progress_scope` lets a caller that asked for progress (``Pipeline(progress=True)``) turn
it on for the loops deep inside it that take no ``progress`` argument of their own.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import sys
import threading
from collections.abc import Iterable, Iterator
from typing import IO, Any

from tqdm import tqdm

__all__ = [
    "INTERVAL_ENV",
    "LineProgress",
    "current_progress",
    "progress_bar",
    "progress_interval",
    "progress_scope",
]

#: environment variable: seconds between two progress lines when not on a terminal
INTERVAL_ENV = "LONGVIL_PROGRESS_INTERVAL"
DEFAULT_INTERVAL_S = 10.0

_PROGRESS: contextvars.ContextVar[bool | None] = contextvars.ContextVar(
    "longvil_progress", default=None
)


def progress_interval() -> float:
    """Seconds between two progress lines off a terminal (``LONGVIL_PROGRESS_INTERVAL``)."""
    text = os.environ.get(INTERVAL_ENV, "")
    try:
        value = float(text) if text.strip() else DEFAULT_INTERVAL_S
    except ValueError:
        return DEFAULT_INTERVAL_S
    return value if 0 < value < float("inf") else DEFAULT_INTERVAL_S


@contextlib.contextmanager
def progress_scope(enabled: bool) -> Iterator[None]:
    """Within the block, loops that were not told otherwise show progress iff ``enabled``."""
    token = _PROGRESS.set(enabled)
    try:
        yield
    finally:
        _PROGRESS.reset(token)


def current_progress() -> bool:
    """Whether a loop not told otherwise shows progress: the innermost :func:`progress_scope`,
    else whether stderr is a terminal."""
    scoped = _PROGRESS.get()
    return _isatty(sys.stderr) if scoped is None else scoped


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _clock(seconds: float | None) -> str:
    if seconds is None or seconds != seconds or seconds == float("inf"):
        return "?"
    s = round(seconds)
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class LineProgress(tqdm):  # type: ignore[misc]
    """A tqdm bar that writes whole lines, at most one per interval, plus a heartbeat line when
    nothing moved for an interval (a long step must not look like a hang)."""

    last_print_n: float

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        interval = progress_interval()
        kwargs["mininterval"] = interval
        kwargs["maxinterval"] = max(interval, float(kwargs.get("maxinterval", interval)))
        kwargs.pop("dynamic_ncols", None)
        kwargs.setdefault("delay", interval)  # the first line after one interval, not at once
        self._heartbeat_stop = threading.Event()
        self._heartbeat: threading.Thread | None = None
        self._last_line_t = 0.0
        self._shown = False  # whether any line was written (a quick loop writes none)
        super().__init__(*args, **kwargs)
        if not self.disable:
            self._heartbeat = threading.Thread(
                target=self._beat, args=(interval,), name="longvil-progress", daemon=True
            )
            self._heartbeat.start()

    def _beat(self, interval: float) -> None:
        while not self._heartbeat_stop.wait(interval):
            if self.disable:
                return
            if self._time() - self._last_line_t >= interval * 0.99:
                with self._lock:
                    self.display()

    def set_postfix(self, ordered_dict: Any = None, refresh: bool = True, **kwargs: Any) -> None:
        """As tqdm's, but shown with the next line, not as a line of its own."""
        super().set_postfix(ordered_dict, refresh=False, **kwargs)

    def set_description(self, desc: str | None = None, refresh: bool = True) -> None:
        super().set_description(desc, refresh=False)

    def line(self) -> str:
        d = self.format_dict
        n, total, unit = d["n"], d["total"], d["unit"] or "it"
        desc = d["prefix"] or "working"
        elapsed = float(d["elapsed"])
        text = f"longvil: {desc}: "
        if total:
            text += f"{n:g}/{total:g} {unit} ({100.0 * n / total:.0f}%)"
        else:
            text += f"{n:g} {unit}"
        text += f", {_clock(elapsed)} elapsed"
        if total and 0 < n < total and elapsed > 0:
            text += f", ~{_clock((total - n) * elapsed / n)} left"
        if d.get("postfix"):
            text += f" ({d['postfix']})"
        return text

    def display(self, msg: str | None = None, pos: int | None = None) -> bool:
        if msg == "":  # tqdm clearing a leave=False bar: a line log keeps its lines
            return False
        self._last_line_t = self._time()
        self._shown = True
        try:
            self.fp.write((self.line() if msg is None else msg.strip()) + "\n")
            self.fp.flush()
        except (ValueError, OSError):  # the stream was closed under us
            pass
        return True

    def close(self) -> None:
        self._heartbeat_stop.set()
        if self.disable:
            return
        if self._shown and self.n != self.last_print_n:
            with self._lock:
                self.display()
        self.leave = False  # the last line is written; tqdm's close must not clear or repeat it
        self.last_print_n = self.n
        super().close()
        if self._heartbeat is not None and self._heartbeat is not threading.current_thread():
            self._heartbeat.join(timeout=1.0)


def progress_bar(
    iterable: Iterable[Any] | None = None,
    *,
    desc: str,
    unit: str = "it",
    total: float | None = None,
    enabled: bool = True,
    file: IO[str] | None = None,
    **kwargs: Any,
) -> Any:
    """A progress bar on ``file`` (stderr): tqdm's on a terminal, :class:`LineProgress`
    otherwise; ``enabled=False`` shows nothing.  Other keyword arguments go to tqdm."""
    stream = sys.stderr if file is None else file
    cls = tqdm if _isatty(stream) else LineProgress
    return cls(
        iterable, desc=desc, unit=unit, total=total, disable=not enabled, file=stream, **kwargs
    )
