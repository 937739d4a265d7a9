"""One pass over a video: the tracking, the manipulation events, and each event's placement judged
in the benchmark's terms — computed once per video and shared by the vision backend's roles.

The analysis reads only the frames and the object list.  Frames are analysed at about
:attr:`AnalysisConfig.fps` frames per second, downscaled to :attr:`AnalysisConfig.max_side_px`
pixels on the long side (tracking needs silhouettes, not detail).  Every judgement is made against the symbolic state
the judgements before it left (:class:`~longvil.perception.relations.World`): a block with
something on it is no reference for *left of*, a block inside the box is not a support.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from longvil.domain import Action, PlanStep, Relation
from longvil.errors import VideoError
from longvil.perception.config import VisionConfig
from longvil.perception.config.scene import SCENE_DEFAULTS, SceneConfig
from longvil.perception.events import DrawerAction, Event, Move, manipulation_events
from longvil.perception.relations import Judgement, World, judge
from longvil.perception.segment import downscale
from longvil.perception.tracking import Tracking, track
from longvil.progress import current_progress

#: long side (pixels) of the kept thumbnails with the default configuration
#: (:attr:`AnalysisConfig.thumbnail_max_side_px`)
THUMBNAIL_MAX_SIDE = SCENE_DEFAULTS.analysis.thumbnail_max_side_px


@dataclass
class PlannedEvent:
    """One event and what it means for the plan."""

    event: Event
    judgement: Judgement | None
    step: PlanStep | None
    problems: tuple[str, ...]
    world_before: World

    @property
    def start(self) -> int:
        return self.event.start

    @property
    def end(self) -> int:
        """The frame its result is best seen: the object settled, the hand gone."""
        if isinstance(self.event, Move):
            return max(self.event.settle, self.event.place)
        return self.event.end

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"event": self.event.describe()}
        if self.judgement is not None:
            out["placement"] = self.judgement.describe()
        if self.step is not None:
            out["step"] = [str(a) for a in self.step.atomic()]
        if self.problems:
            out["problems"] = list(self.problems)
        return out


@dataclass
class SceneAnalysis:
    tracking: Tracking
    planned: list[PlannedEvent]
    seconds: float
    notes: list[str] = field(default_factory=list)
    #: small copies of analysed frames (by video frame, up to
    #: :attr:`AnalysisConfig.thumbnail_budget_mb`), for
    #: pictures of the run without a second decode
    thumbnails: dict[int, npt.NDArray[np.uint8]] = field(default_factory=dict, repr=False)

    def world_at(self, frame: int) -> World:
        """The symbolic state the plan implies just before ``frame`` (supports only)."""
        world = World.start(list(self.tracking.objects))
        for p in self.planned:
            if p.end < frame and p.step is not None:
                world = _after(p.world_before, p)
        return world

    def describe(self) -> dict[str, Any]:
        return {
            "seconds": round(self.seconds, 2),
            "tracking": self.tracking.describe(),
            "events": [p.describe() for p in self.planned],
            **({"notes": list(self.notes)} if self.notes else {}),
        }


def _after(before: World, p: PlannedEvent) -> World:
    world = World(dict(before.supports))
    if p.step is not None and isinstance(p.event, Move):
        acts = p.step.atomic()
        rel, ref = acts[-1].rel, acts[-1].obj
        if rel is not None and ref is not None:
            world.place(p.event.obj, rel, ref)
    return world


def _frames_of(
    video: str, frames: Any, stride: int, max_side: int
) -> Iterator[tuple[int, npt.NDArray[np.uint8]]]:
    """Every ``stride``-th frame, downscaled: decoded in order from the file when there is one
    (much faster than seeking; the frames between are skipped undecoded-to-RGB), else read one
    by one from ``frames``."""
    path = Path(video) if video else None
    if path is not None and path.exists():
        from longvil.video.io import open_video

        with open_video(path) as reader:
            yield from reader.every(stride, lambda im: downscale(im, max_side))
        return
    for i in range(0, int(frames.frame_count), stride):
        yield i, downscale(frames.read(i), max_side)


def _kept(
    it: Iterator[tuple[int, npt.NDArray[np.uint8]]], store: Any
) -> Iterator[tuple[int, npt.NDArray[np.uint8]]]:
    """The frames of ``it``, each also handed to ``store(index, frame)``."""
    for i, rgb in it:
        store(i, rgb)
        yield i, rgb


def _with_progress(
    it: Iterator[tuple[int, npt.NDArray[np.uint8]]], total: int, show: bool
) -> Iterator[tuple[int, npt.NDArray[np.uint8]]]:
    if not show:
        yield from it
        return
    from longvil.progress import progress_bar

    with progress_bar(total=total, desc="tracking objects", unit="frame", leave=False) as bar:
        last = 0
        for i, rgb in it:
            yield i, rgb
            bar.update(i - last)
            last = i


def _uncovered(
    e: Move,
    events: list[Event],
    world: World,
    fps: float,
    window_s: float = SCENE_DEFAULTS.analysis.uncover_window_s,
) -> bool:
    """Is this "move" of an object that has something on top (in the plan so far) the base
    being covered and uncovered — the one on top taken off just as the base reappeared?"""
    tops = [o for o, s in world.supports.items() if s == ("on", e.obj)]
    if not tops:
        return False
    window = window_s * fps
    return any(
        isinstance(ev, Move)
        and ev.obj in tops
        and ev.grasp >= e.grasp
        and abs(ev.grasp - e.place) <= window
        for ev in events
    )


def plan_events(
    tr: Tracking,
    events: list[Event],
    notes: list[str] | None = None,
    config: SceneConfig = SCENE_DEFAULTS,
) -> list[PlannedEvent]:
    """Judge each event's placement against the state the earlier ones left (what is ignored,
    and why, goes to ``notes``)."""
    world = World.start(list(tr.objects))
    out: list[PlannedEvent] = []
    for e in events:
        before = World(dict(world.supports))
        if isinstance(e, DrawerAction):
            action = Action.open() if e.op == "open" else Action.close()
            drawer = PlanStep.single(action, [e.start, e.end], f"the drawer's tray {e.op}s")
            out.append(PlannedEvent(e, None, drawer, (), before))
            continue
        if _uncovered(e, events, world, tr.fps, config.analysis.uncover_window_s):
            # nothing is picked up from under another object: what "moved" was its visible
            # part, as the one put on it covered it and was taken off again
            if notes is not None:
                notes.append(
                    f"frames {e.grasp}-{e.place}: the {e.obj} seemed to move with something on "
                    "top of it: covered, not moved (ignored)"
                )
            continue
        world.supports[e.obj] = ("held", None)
        judgement: Judgement | None = None
        problems: tuple[str, ...] = ()
        step: PlanStep | None = None
        frames = [e.grasp, max(e.settle, e.place)]
        if e.dst is not None:
            judgement = judge(tr, world, e.obj, e.dst.blob, e.place, config.relations)
            if judgement.relation is not None and judgement.reference is not None:
                step = PlanStep.pick_place(
                    e.obj,
                    judgement.reference,
                    judgement.relation,
                    frames,
                    f"the {e.obj} moved and came to rest {judgement.relation.prose} the "
                    f"{judgement.reference} (margin {judgement.margin:.2f})",
                )
            else:
                problems = (f"the {e.obj} came to rest where no reference object is in view",)
        elif e.hidden_in is not None:
            hidden = Relation(e.hidden_relation)
            step = PlanStep.pick_place(
                e.obj,
                e.hidden_in,
                hidden,
                frames,
                f"the {e.obj} vanished where the hand let go of it, "
                f"{'over' if hidden is Relation.INTO else 'behind'} the {e.hidden_in}",
            )
        else:
            problems = (f"the {e.obj} was picked up and never seen at rest again",)
        if step is not None:
            acts = step.atomic()
            rel, ref = acts[-1].rel, acts[-1].obj
            if rel is not None and ref is not None:
                world.place(e.obj, rel, ref)
        else:
            world.supports[e.obj] = ("table", None)
        out.append(PlannedEvent(e, judgement, step, problems, before))
    return out


def merge_repeats(
    planned: list[PlannedEvent], notes: list[str] | None = None
) -> list[PlannedEvent]:
    """Two moves in a row of one object, nothing else happening between them, that come to the
    same step (the same reference, the same relation) are one: the demonstrator set the object
    down, or stopped with it, and adjusted it — the second move changes nothing a plan says, and
    no task does one action twice in a row (``longvil synth`` rejects such a no-op).  The
    merged move runs from the first grasp to the second's settling, with the second's place."""
    out: list[PlannedEvent] = []
    for p in planned:
        prev = out[-1] if out else None
        if (
            prev is not None
            and isinstance(prev.event, Move)
            and isinstance(p.event, Move)
            and prev.event.obj == p.event.obj
            and prev.step is not None
            and p.step is not None
            and prev.step.atomic() == p.step.atomic()
        ):
            a, b = prev.event, p.event
            merged = replace(
                b,
                grasp=a.grasp,
                lift=a.lift,
                src=a.src,
                notes=[*a.notes, *b.notes, f"one move with the one of frames {a.grasp}-{a.place}"],
            )
            step = p.step.model_copy(update={"frames": [a.grasp, max(b.settle, b.place)]})
            out[-1] = PlannedEvent(merged, p.judgement, step, p.problems, prev.world_before)
            if notes is not None:
                notes.append(
                    f"frames {a.grasp}-{b.settle}: the {a.obj} was moved twice in a row to the "
                    "same place: one move"
                )
            continue
        out.append(p)
    return out


def analyse(
    video: str,
    frames: Any,
    objects: tuple[str, ...],
    progress: bool | None = None,
    config: VisionConfig | None = None,
) -> SceneAnalysis:
    """Track ``objects`` through the video and judge every manipulation (``config``: the
    thresholds; the defaults where ``None``)."""
    t0 = time.perf_counter()
    vision = config if config is not None else VisionConfig()
    scene = vision.scene
    fps = float(frames.fps)
    count = int(frames.frame_count)
    if count <= 0 or not fps > 0:
        raise VideoError(f"{video or 'video'}: no frames to analyse")
    stride = max(1, round(fps / scene.analysis.fps))
    first = frames.read(0)
    scale = min(1.0, scene.analysis.max_side_px / max(first.shape[0], first.shape[1]))
    show = current_progress() if progress is None else progress
    from longvil.video.keyframes import ThumbnailStore

    store = ThumbnailStore(scene.analysis.thumbnail_max_side_px, scene.analysis.thumbnail_budget_mb)
    from longvil.video.read_ahead import read_ahead

    # decoding, downscaling and the thumbnails run on a worker thread, ahead of the tracker
    frames_in = read_ahead(
        _kept(_frames_of(video, frames, stride, scene.analysis.max_side_px), store)
    )
    it = _with_progress(frames_in, count, show)
    tr = track(it, list(objects), fps, count, stride, scale, vision.tracking, scene, vision.hand)
    notes = list(tr.notes)
    planned = merge_repeats(
        plan_events(tr, manipulation_events(tr, scene.events), notes, scene), notes
    )
    return SceneAnalysis(tr, planned, time.perf_counter() - t0, notes, store.frames)
