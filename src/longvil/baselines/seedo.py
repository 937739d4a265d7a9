"""SeeDo ("VLM See, Robot Do", Wang et al. 2024), re-implemented under LongVIL's harness.

1. **Keyframes**: speed minima of one hand (:mod:`longvil.baselines.seedo_keyframes`), frame 0
   first.
2. **Visual prompt**: every keyframe with its objects' outlines and IDs drawn on
   (:mod:`longvil.baselines.outlines`; the original's GroundingDINO + SAM + SAM2 overlay is
   replaced by a provider — by default colour segmentation — and the variant is named in
   ``trace.json`` and ``run.json``).
3. **A chain of single-image calls**: the object list on frame 0; then, walking the keyframes
   from the second one, for the pair (i, i+1): is the hand manipulating an object on frame i
   (if not, move on by one keyframe); which object is picked (frame i); which object is the
   reference (frame i+1; the container in a storage task); which of the six relations (frame
   i+1).  About 1 + 4N calls for N pick-and-place steps (plus one per skipped keyframe).
4. **Output**: one sentence per step, ``A hand picks up X and then places it <relation> Y.``,
   compiled to the robot language.  A step whose object or reference is not in the object list
   is rejected (recorded in ``trace.json``): an invented object never reaches the program.

Options (``--method-option KEY=VALUE``): see :class:`SeeDoOptions`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from longvil.baselines.options import read_options
from longvil.baselines.outlines import ObjectOutlines, draw_outlines, get_outlines
from longvil.baselines.pictures import tile_sheet
from longvil.baselines.prompting import render_turns
from longvil.baselines.records import CallEntry, StepOutcome
from longvil.baselines.seedo_keyframes import SeeDoKeyframes, seedo_keyframes
from longvil.baselines.seedo_replies import (
    drop_reply,
    is_manipulating,
    labelled_value,
    object_list_reply,
)
from longvil.baselines.session import Session, SessionMethod
from longvil.config import PipelineConfig
from longvil.domain import PlanStep
from longvil.errors import ConfigError
from longvil.names import resolve_mention
from longvil.vlm.base import VLM, ImagePart

log = logging.getLogger(__name__)

HANDS_NAMESPACE = "seedo-hands"
HANDS_VERSION = 1


class SeeDoOptions(BaseModel):
    """SeeDo's options; the defaults are the original's (``hand`` excepted, see below)."""

    model_config = ConfigDict(extra="forbid")

    #: which hand's speed is followed: most-visible (default), vote (the original's three-way
    #: vote), right, left
    hand: Literal["most-visible", "vote", "right", "left"] = "most-visible"
    sigma_frames: float = Field(5.0, ge=0)
    min_gap_frames: int = Field(15, ge=0)
    #: the visual prompt: colour (default), none, or a registered provider
    outlines: str = "colour"
    #: names in the prompts: the benchmark's object list (given) or the model's own (detected)
    objects: Literal["given", "detected"] = "given"
    temperature: float = Field(0.0, ge=0, le=2)
    max_tokens: int = Field(400, ge=16)
    image_side: int = Field(768, ge=64, le=4096)


def _names_text(names: Sequence[str]) -> str:
    return "[" + ", ".join(f"'{n}'" for n in names) + "]"


class SeeDoMethod(SessionMethod):
    name = "seedo"
    options: SeeDoOptions

    def __init__(
        self,
        config: PipelineConfig,
        *,
        vlm: VLM | None = None,
        outlines: ObjectOutlines | None = None,
    ) -> None:
        self.config = config
        self.options = read_options(SeeDoOptions, self.name, config.method_options)
        self.outlines = outlines or get_outlines(self.options.outlines)
        self._vlm = vlm

    def describe(self) -> dict[str, Any]:
        o = self.options
        return {
            "summary": "SeeDo (Wang et al. 2024), re-implemented; single-image call chain",
            "visual_prompt": f"{self.outlines.name}: {self.outlines.description}",
            "keyframes": (
                f"speed minima of one hand ({o.hand}), sigma {o.sigma_frames:g} frames, "
                f"min gap {o.min_gap_frames} frames, frame 0 prepended; tracker --hands {self.config.keyframes.hands}"
            ),
            "object_names": o.objects,
            "sampling": {"temperature": o.temperature, "max_tokens": o.max_tokens},
            "options": o.model_dump(mode="json"),
        }

    # -- the run ------------------------------------------------------------------------------

    def _run(self, s: Session) -> tuple[list[PlanStep], list[StepOutcome]]:
        o = self.options
        tracks = _hand_tracks(s)
        kf = seedo_keyframes(tracks, o.hand, o.sigma_frames, o.min_gap_frames)
        keyframes = kf.keyframes
        s.trace.frames_sent = list(keyframes)
        s.frames.prefetch(keyframes)
        outlines = self.outlines.outline(s.frames, keyframes, s.objects)
        overlaid = {k: draw_outlines(s.frames.read(k), outlines.get(k, [])) for k in keyframes}
        s.files["keyframes.json"] = {
            **kf.to_json(),
            "outlines": {
                str(k): [{"id": ol.object_id, "centroid": [round(c, 1) for c in ol.centroid]}
                         for ol in outlines.get(k, [])]
                for k in keyframes
            },
        }  # fmt: skip
        s.pictures["keyframes.png"] = tile_sheet([(f"Frame {k}", overlaid[k]) for k in keyframes])
        plot = _speed_plot(tracks, kf, o.sigma_frames, s.video.name)
        if plot is not None:
            s.pictures["speed_plot.png"] = plot
        s.trace.notes.extend(kf.notes)

        def image(k: int) -> ImagePart:
            return s.image(overlaid[k], o.image_side)

        def ask(
            role: str, prompt: str, frame: int, step: int | None, **fields: Any
        ) -> tuple[str, CallEntry]:
            reply, entry = s.ask(
                role,
                render_turns(prompt, **fields),
                [image(frame)],
                temperature=o.temperature,
                max_tokens=o.max_tokens,
                step=step,
                frames=[frame],
            )
            return reply.text, entry

        # 1. the object list, on frame 0
        text, entry = ask("seedo.objects", "seedo_objects.md", keyframes[0], None)
        count, detected = object_list_reply(text)
        entry.parsed = {"number": count, "objects": detected}
        names = list(s.objects) if o.objects == "given" else (detected or list(s.objects))
        if o.objects == "detected" and not detected:
            s.trace.notes.append("the object-list answer named no object; the given list is used")
        names_text = _names_text(names)

        # 2. the chain over keyframe pairs
        steps: list[PlanStep] = []
        outcomes: list[StepOutcome] = []
        i, attempt = 1, 0
        bar = _progress(s, len(keyframes) - 1)
        while i < len(keyframes):
            left = s.calls_left()
            if left is not None and left < 1:
                s.trace.notes.append(f"--max-calls reached at keyframe {keyframes[i]}; stopped")
                break
            attempt += 1
            pick_frame = keyframes[i]
            text, entry = ask("seedo.relevance", "seedo_relevance.md", pick_frame, attempt)
            relevant = is_manipulating(text)
            entry.parsed = {"manipulating": relevant}
            if not relevant:
                outcomes.append(StepOutcome(number=attempt, frames=[pick_frame], status="skipped",
                                            problems=["the hand is not manipulating an object"]))  # fmt: skip
                i += 1
                bar.update(1)
                continue
            text, entry = ask(
                "seedo.pick", "seedo_pick.md", pick_frame, attempt, objects=names_text
            )
            picked_text = labelled_value(text, "Object Picked") or ""
            entry.parsed = {"object": picked_text}
            i += 1
            bar.update(1)
            if i >= len(keyframes):
                outcomes.append(StepOutcome(number=attempt, frames=[pick_frame], status="skipped",
                                            problems=["no keyframe left for the drop"]))  # fmt: skip
                break
            drop_frame = keyframes[i]
            picked = picked_text or "the picked object"
            text, entry = ask("seedo.reference", "seedo_reference.md", drop_frame, attempt,
                              objects=names_text, picked=picked)  # fmt: skip
            reference_text = labelled_value(text, "Reference Object") or ""
            entry.parsed = {"reference": reference_text}
            text, entry = ask("seedo.relation", "seedo_relation.md", drop_frame, attempt,
                       objects=names_text, picked=picked,
                       reference=reference_text or "the reference object")  # fmt: skip
            outcome, step = self._step(s, entry, attempt, [pick_frame, drop_frame],
                                       picked_text, reference_text, text)  # fmt: skip
            outcomes.append(outcome)
            if step is not None:
                steps.append(step)
            i += 1
            bar.update(1)
        bar.close()
        return steps, outcomes

    def _step(
        self,
        s: Session,
        entry: CallEntry,
        number: int,
        frames: list[int],
        picked_text: str,
        reference_text: str,
        relation_text: str,
    ) -> tuple[StepOutcome, PlanStep | None]:
        """The step of one pick/drop pair: the relation answer's names win (the prompt lets the
        model correct the picked object), the earlier answers fill in what it leaves out."""
        drop = drop_reply(relation_text, s.objects)
        obj = drop.obj or (resolve_mention(picked_text, s.objects) if picked_text else None)
        ref = drop.reference or (
            resolve_mention(reference_text, s.objects) if reference_text else None
        )
        problems: list[str] = []
        if obj is None:
            problems.append(
                f"picked object {drop.obj_text or picked_text or '(none)'!r} is not in the object list"
            )
        if ref is None:
            problems.append(
                f"reference {drop.reference_text or reference_text or '(none)'!r} is not in the object list"
            )
        if drop.relation is None:
            problems.append(f"no relation in the answer {relation_text.strip()[:120]!r}")
        if obj is not None and obj == ref:
            problems.append(f"{obj!r} is placed relative to itself")
        entry.parsed = {
            "object": drop.obj_text,
            "relation": drop.relation.value if drop.relation else None,
            "reference": drop.reference_text,
            "resolved": {"object": obj, "reference": ref},
        }
        if problems or obj is None or ref is None or drop.relation is None:
            return StepOutcome(number=number, frames=frames, status="rejected",
                               problems=problems), None  # fmt: skip
        step = PlanStep.pick_place(obj, ref, drop.relation, frames)
        return StepOutcome(number=number, frames=frames, sentence=step.sentence()), step


def _hand_tracks(s: Session) -> Any:
    """The video's hand tracks with ``--hands`` (cached by video hash and tracker)."""
    try:
        from longvil.video.hands import HandTracks, get_tracker
    except ImportError as exc:  # pragma: no cover - part of the [video] extra
        raise ConfigError(f"SeeDo's keyframes need hand tracking ({exc})") from None
    frames = s.frames  # opens the video (and fingerprints it)
    key = f"{s.trace.video_sha256}:{s.config.keyframes.hands}:v{HANDS_VERSION}"
    cache = s.cache
    if cache is not None and s.trace.video_sha256:
        hit = cache.get(HANDS_NAMESPACE, key)
        if isinstance(hit, dict):
            try:
                return HandTracks.from_json(hit)
            except (KeyError, TypeError, ValueError):
                pass
    tracker = get_tracker(s.config.keyframes.hands)
    inner: Any = getattr(frames, "_inner", frames)
    tracks = tracker.track(inner, progress=s.progress)
    if cache is not None and s.trace.video_sha256:
        cache.put(HANDS_NAMESPACE, key, tracks.to_json())
    return tracks


def _speed_plot(tracks: Any, kf: SeeDoKeyframes, sigma_frames: float, title: str) -> bytes | None:
    """The followed hand's raw and smoothed speed with the keyframes (LongVIL's plot style)."""
    if kf.hand is None or not kf.speed_smooth.size:
        return None
    from longvil.video.hands import HandTracks
    from longvil.video.keyframes import KeyframeParams, KeyframeResult
    from longvil.video.plots import speed_plot_png

    hand = tracks.hands[kf.hand]
    one = HandTracks(
        tracks.tracker, tracks.fps, tracks.frame_count, tracks.width, tracks.height,
        {kf.hand: hand}, hand.detected_frames(), dict(tracks.details),
    )  # fmt: skip
    fps = float(tracks.fps) or 30.0
    result = KeyframeResult(
        fps=fps,
        frame_count=int(tracks.frame_count),
        keyframes=list(kf.keyframes),
        added=[],
        final=list(kf.keyframes),
        frames_with_hand=hand.detected_frames(),
        tracks=one,
        speed_raw={kf.hand: kf.speed_raw},
        speed_smooth={kf.hand: kf.speed_smooth},
        minima={kf.hand: [k for k in kf.keyframes if k != 0]},
        params=KeyframeParams(smoothing_sigma_s=sigma_frames / fps, completion="none"),
    )
    return speed_plot_png(result, title=f"SeeDo keyframes: {title}")


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(s: Session, total: int) -> Any:
    if not s.progress:
        return _NoBar()
    import sys

    from tqdm import tqdm

    return tqdm(total=total, desc="seedo", unit="keyframe", file=sys.stderr, leave=False)


__all__ = ["SeeDoMethod", "SeeDoOptions"]
