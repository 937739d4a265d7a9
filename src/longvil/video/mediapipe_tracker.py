"""MediaPipe Hands as a :class:`~longvil.video.hands.HandTracker`.

MediaPipe 0.10.21's wheel carries the hand models, so this works offline.  The tracker runs the
``mp.solutions.hands`` graph in video mode (landmarks of one frame seed the next), up to two hands,
detection and tracking confidence 0.2 — the upstream LongVIL settings.  A hand's position is the
mean of its 21 landmarks in pixels of the original frame, its depth the mean landmark ``z``
(MediaPipe's relative depth, in units of the image width), and its track is keyed by MediaPipe's
handedness label, exactly as upstream keys its ``Left``/``Right`` tracks.

Speed.  MediaPipe's graph runs the palm *detector* on every frame in which it tracks fewer hands
than ``max_num_hands`` — in a one-handed demonstration, on every frame, where it costs more than
the landmark model itself.  ``detect_every=k`` (default 3) lets the detector look for *new* hands
on every k-th frame only, while hands already found are tracked on every frame as before.  It
is the same graph with one more gate in front of the detector; a hand that enters the view is
picked up at most k-1 frames later.  ``detect_every=1`` is the stock ``mp.solutions.hands.Hands``.
On the LongVILBench sample 1, 2 and 3 give the same keyframes (see ``benchmarks/keyframes_speed.py``).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import logging
import math
import os
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray

from longvil.errors import ConfigError, VideoError
from longvil.video.hand_tracks import HandTrack, HandTracks, frames_with_any_hand
from longvil.video.io import VideoReader, resize_max_side
from longvil.video.native_log import quiet_native_stderr

log = logging.getLogger(__name__)

HANDEDNESS = ("Left", "Right")
_GRAPH = "modules/hand_landmark/hand_landmark_tracking_cpu.binarypb"
_GATED_STREAM = "DISALLOW:prev_has_enough_hands"


class MediaPipeTracker:
    """Hands found by MediaPipe, one track per handedness label."""

    name = "mediapipe"

    def __init__(
        self,
        *,
        max_num_hands: int = 2,
        model_complexity: int = 1,
        min_detection_confidence: float = 0.2,
        min_tracking_confidence: float = 0.2,
        detect_every: int = 3,
        max_side: int | None = None,
    ) -> None:
        if max_num_hands < 1:
            raise ConfigError(f"max_num_hands must be at least 1, not {max_num_hands}")
        if model_complexity not in (0, 1):
            raise ConfigError(f"model_complexity must be 0 or 1, not {model_complexity}")
        for what, v in (
            ("min_detection_confidence", min_detection_confidence),
            ("min_tracking_confidence", min_tracking_confidence),
        ):
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"{what} must lie in [0, 1], not {v}")
        if detect_every < 1:
            raise ConfigError(f"detect_every must be at least 1, not {detect_every}")
        if max_side is not None and max_side < 32:
            raise ConfigError(f"max_side must be at least 32 pixels, not {max_side}")
        self.max_num_hands = int(max_num_hands)
        self.model_complexity = int(model_complexity)
        self.min_detection_confidence = float(min_detection_confidence)
        self.min_tracking_confidence = float(min_tracking_confidence)
        self.detect_every = int(detect_every)
        self.max_side = max_side

    def options(self) -> dict[str, Any]:
        return {
            "max_num_hands": self.max_num_hands,
            "model_complexity": self.model_complexity,
            "min_detection_confidence": self.min_detection_confidence,
            "min_tracking_confidence": self.min_tracking_confidence,
            "detect_every": self.detect_every,
            "max_side": self.max_side,
        }

    def track(self, video: VideoReader, progress: bool = False) -> HandTracks:
        from longvil.progress import progress_bar

        quiet = not log.isEnabledFor(logging.DEBUG)
        labels = list(HANDEDNESS)
        rows: list[dict[str, tuple[float, float, float, float]]] = []
        details = self.options()
        with quiet_native_stderr(quiet) as stderr:
            engine = _HandsEngine(self)
            details["graph"] = engine.kind
            try:
                bar = progress_bar(
                    video,
                    total=video.frame_count,
                    desc="tracking hands (mediapipe)",
                    unit="frame",
                    enabled=progress,
                    file=stderr,
                    mininterval=0.5,
                    dynamic_ncols=True,
                )
                for i, frame in enumerate(bar):
                    h, w = frame.shape[:2]
                    small = resize_max_side(
                        frame, self.max_side, fast=True
                    )  # MediaPipe resamples bilinearly anyway
                    if i == 0:
                        details["tracked_size"] = [int(small.shape[1]), int(small.shape[0])]
                    found = engine.process(small, i)
                    row: dict[str, tuple[float, float, float, float]] = {}
                    for label, x, y, z, score in found:
                        if label not in labels:
                            labels.append(label)
                        # Two hands with one label in a frame: keep the surer one.
                        if label not in row or score > row[label][3]:
                            row[label] = (x * w, y * h, z, score)
                    rows.append(row)
                bar.close()
            finally:
                engine.close()
        if "unexpected" in details["graph"]:
            log.warning("%s: %s", video.path, details["graph"])
        n = len(rows)
        if n == 0:
            raise VideoError(f"{video.path}: no frame could be decoded")
        hands: dict[str, HandTrack] = {}
        for label in labels:
            arr = np.full((n, 4), math.nan)
            for i, row in enumerate(rows):
                if label in row:
                    arr[i] = row[label]
            hands[label] = HandTrack(
                label,
                positions=arr[:, :2].copy(),
                depth=arr[:, 2].copy(),
                confidence=arr[:, 3].copy(),
            )
        return HandTracks(
            tracker=self.name,
            fps=video.fps,
            frame_count=n,
            width=video.width,
            height=video.height,
            hands=hands,
            frames_with_hand=frames_with_any_hand(hands, n),
            details=details,
        )


_LAZY_MODULES = (
    "mediapipe.python.solutions.drawing_utils",
    "mediapipe.python.solutions.drawing_styles",
)


class _LazyDrawingFinder(importlib.abc.MetaPathFinder):
    """Loads MediaPipe's drawing helpers lazily: ``import mediapipe`` imports them, and they
    import matplotlib's pyplot — 0.4 s of a command's start-up for modules it never calls.
    They load for real on first use."""

    def find_spec(
        self, name: str, path: Any, target: Any = None
    ) -> importlib.machinery.ModuleSpec | None:
        if name not in _LAZY_MODULES:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None:
            return None
        spec.loader = importlib.util.LazyLoader(spec.loader)
        return spec


def import_mediapipe() -> Any:
    """``import mediapipe``, without paying for its drawing helpers up front."""
    if "mediapipe" in sys.modules:
        return sys.modules["mediapipe"]
    finder = _LazyDrawingFinder()
    sys.meta_path.insert(0, finder)
    try:
        import mediapipe
    finally:
        sys.meta_path.remove(finder)
    return mediapipe


class _HandsEngine:
    """One MediaPipe Hands graph; ``process`` returns ``(label, x, y, z, score)`` per hand,
    ``x, y`` normalised to ``[0, 1]`` of the image given."""

    def __init__(self, cfg: MediaPipeTracker) -> None:
        try:
            mp = import_mediapipe()
        except ImportError as exc:
            raise ConfigError(
                f"the MediaPipe hand tracker needs mediapipe ({exc}); install longvil[video]"
            ) from None

        self._every = cfg.detect_every
        self._gated = False
        self.kind = "mp.solutions.hands"
        if cfg.detect_every > 1:
            solution = _gated_solution(mp, cfg)
            if solution is not None:
                self._solution: Any = solution
                self._gated = True
                self.kind = (
                    f"mp.solutions.hands graph, palm detection every {cfg.detect_every} frames"
                )
                return
            self.kind = "mp.solutions.hands (the graph's layout was unexpected: palms detected on every frame)"
        self._solution = mp.solutions.hands.Hands(
            static_image_mode=False,
            max_num_hands=cfg.max_num_hands,
            model_complexity=cfg.model_complexity,
            min_detection_confidence=cfg.min_detection_confidence,
            min_tracking_confidence=cfg.min_tracking_confidence,
        )

    def process(
        self, rgb: NDArray[Any], index: int
    ) -> list[tuple[str, float, float, float, float]]:
        image = np.ascontiguousarray(rgb)
        if self._gated:
            res = self._solution.process({"image": image, "detect_now": index % self._every == 0})
        else:
            res = self._solution.process(image)
        out: list[tuple[str, float, float, float, float]] = []
        for lms, handed in zip(
            res.multi_hand_landmarks or [], res.multi_handedness or [], strict=False
        ):
            pts = lms.landmark
            k = len(pts)
            x = sum(p.x for p in pts) / k
            y = sum(p.y for p in pts) / k
            z = sum(p.z for p in pts) / k
            c = handed.classification[0]
            out.append((str(c.label), float(x), float(y), float(z), float(c.score)))
        return out

    def close(self) -> None:
        self._solution.close()


def _gated_solution(mp: Any, cfg: MediaPipeTracker) -> Any | None:
    """The stock hand-tracking graph with a second gate in front of the palm detector, opened
    by a per-frame ``detect_now`` input; None when the graph is not laid out as expected."""
    import mediapipe.python.solutions.hands  # noqa: F401  (registers the calculators' options)
    from mediapipe.framework import calculator_pb2
    from mediapipe.python.solution_base import SolutionBase

    path = os.path.join(os.path.dirname(mp.__file__), _GRAPH)
    graph = calculator_pb2.CalculatorGraphConfig()
    with open(path, "rb") as f:
        graph.ParseFromString(f.read())
    gates = [
        n
        for n in graph.node
        if n.calculator == "GateCalculator" and _GATED_STREAM in n.input_stream
    ]
    if len(gates) != 1 or len(gates[0].output_stream) != 1:
        return None
    gate = gates[0]
    detector_input = gate.output_stream[0]
    gate.output_stream[0] = detector_input + "_ungated"
    extra = graph.node.add()
    extra.calculator = "GateCalculator"
    extra.input_stream.extend([detector_input + "_ungated", "ALLOW:detect_now"])
    extra.output_stream.append(detector_input)
    graph.input_stream.append("DETECT_NOW:detect_now")
    return SolutionBase(
        graph_config=graph,
        side_inputs={
            "model_complexity": cfg.model_complexity,
            "num_hands": cfg.max_num_hands,
            "use_prev_landmarks": True,
        },
        calculator_params={
            "palmdetectioncpu__TensorsToDetectionsCalculator.min_score_thresh": cfg.min_detection_confidence,
            "handlandmarkcpu__ThresholdingCalculator.threshold": cfg.min_tracking_confidence,
        },
        outputs=["multi_hand_landmarks", "multi_handedness"],
    )
