"""The offline ``vision`` backend: GetPlan, TemporalVerify, SpatialVerify and CorrectPlan from
classical computer vision over the video — no network, no model.

All its roles share one :class:`~longvil.perception.analysis.SceneAnalysis` per run (the objects
and the hand tracked through the video, the manipulation events, their placements judged on the
table plane), computed on first use and kept in the backend's per-run
:class:`~longvil.agent.run_state.RunState` — nothing is cached between runs.  They look at it
differently, as the paper's roles do:

* **SelectKeyframes** (the optional role) gives the keyframes from the analysis' hand track — the
  moments the hand dwelt — so the video is decoded once and MediaPipe does not run
  (:mod:`longvil.perception.hand_keyframes`).

* **GetPlan** turns each manipulation event into a step — the object that moved, the reference
  nearest to where it came to rest (static objects and containers preferred), the relation — and
  gives the step the frames from its pick-up to the moment the hand had left it, bracketed by the
  keyframes around them.
* **TemporalVerify** asks, of the step's frames only, which objects' resting places changed: *yes*
  when the step's object moved and nothing else did, *no* (with the step that was seen instead)
  when it did not move.
* **SpatialVerify** measures, on the span's last frame, the relation of the picked object to the
  step's reference — inside it, on top of it, or the dominant table axis of the offset — with a
  margin.
* **CorrectPlan** takes the evidence: the step the temporal check saw, or a fresh judgement of the
  placement on the settled frame.

Every answer carries its evidence (frames, displacements, relation margins) into ``trace.json``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from longvil.agent.registry import REGISTRY
from longvil.agent.roles import (
    Evidence,
    KeyframeRequest,
    KeyframeSelection,
    Label,
    ParsedStep,
    PlanCorrection,
    PlanFlag,
    PlanProposal,
    Scene,
    SpatialItem,
    SpatialResult,
    SpatialVerdict,
    TemporalItem,
    TemporalResult,
    TemporalVerdict,
)
from longvil.agent.run_state import RunState
from longvil.domain import Op, PlanStep, Relation
from longvil.perception.analysis import PlannedEvent, SceneAnalysis, analyse
from longvil.perception.config import VisionConfig
from longvil.perception.events import DrawerAction, Move, moved_between
from longvil.perception.relations import relation_to
from longvil.perception.segment import Blob

# --------------------------------------------------------------------------------------------
# The shared analysis (one per run: in the backend's RunState)


def analysis_of(scene: Scene, state: RunState, config: VisionConfig | None = None) -> SceneAnalysis:
    """The scene's analysis: computed on first use in this run, then shared by the roles."""
    cfg = config if config is not None else VisionConfig()
    return state.memo(
        ("vision.analysis", scene),
        lambda: analyse(scene.video, scene.frames, scene.objects, config=cfg),
    )


class _VisionRole:
    """A vision role: reads the run's one analysis of the scene from ``state`` (the backend's
    :class:`~longvil.agent.run_state.RunState`; roles made without one share nothing)."""

    def __init__(self, state: RunState | None = None, config: VisionConfig | None = None) -> None:
        self.state = state if state is not None else RunState()
        self.config = config if config is not None else VisionConfig()

    def analysis(self, scene: Scene) -> SceneAnalysis:
        return analysis_of(scene, self.state, self.config)


def _bracket(keyframes: Sequence[int], start: int, end: int) -> list[int]:
    """The step's frames: its start and end, with the keyframes between them."""
    inside = [k for k in keyframes if start < k < end]
    return sorted({start, *inside, end})


# --------------------------------------------------------------------------------------------
# GetPlan


class VisionGetPlan(_VisionRole):
    """Steps from the tracked manipulation events."""

    def get_plan(self, scene: Scene, keyframes: Sequence[int]) -> PlanProposal:
        a = self.analysis(scene)
        ks = sorted(keyframes)
        steps: list[ParsedStep] = []
        for p in a.planned:
            frames = _bracket(ks, p.start, p.end)
            source = _source(p)
            if p.step is None:
                steps.append(ParsedStep(source, None, p.problems))
            else:
                steps.append(ParsedStep(source, p.step.model_copy(update={"frames": frames})))
        summary = (
            f"{len(a.planned)} manipulation event(s) from {len(a.tracking.frames)} analysed "
            f"frames in {a.seconds:.1f} s"
        )
        return PlanProposal(steps, Evidence(summary=summary, data=a.describe()))


def _source(p: PlannedEvent) -> str:
    e = p.event
    if isinstance(e, DrawerAction):
        return f"frames {e.start}-{e.end}: the drawer {'opens' if e.op == 'open' else 'closes'}"
    where = f"frames {e.grasp}-{p.end}: the {e.obj} moves"
    if p.judgement is not None and p.judgement.relation is not None:
        return f"{where} to {p.judgement.relation.prose} the {p.judgement.reference}"
    return where


# --------------------------------------------------------------------------------------------
# TemporalVerify


def _inside_share(p: PlannedEvent, lo: int, hi: int) -> float:
    """How much of event ``p`` (grasp to settled) lies within frames ``lo``..``hi``."""
    length = max(1, p.end - p.start)
    return max(0, min(hi, p.end) - max(lo, p.start)) / length


def _span_events(a: SceneAnalysis, lo: int, hi: int) -> list[PlannedEvent]:
    """Events that overlap frames ``lo``..``hi``, the most overlapping first."""

    def overlap(p: PlannedEvent) -> int:
        return min(hi, p.end) - max(lo, p.start)

    hits = [p for p in a.planned if overlap(p) >= 0]
    return sorted(hits, key=overlap, reverse=True)


class VisionTemporalVerify(_VisionRole):
    """Did the step's object move within the step's frames, and nothing else?"""

    def verify(self, scene: Scene, items: Sequence[TemporalItem]) -> TemporalResult:
        a = self.analysis(scene)
        verdicts: dict[int, TemporalVerdict] = {}
        data: dict[str, Any] = {}
        for item in items:
            v, d = self._one(a, item)
            verdicts[item.number] = v
            data[str(item.number)] = d
        labels = ", ".join(f"{n}: {v.label.value}" for n, v in sorted(verdicts.items()))
        return TemporalResult(verdicts, Evidence(summary=labels, data=data))

    def _one(self, a: SceneAnalysis, item: TemporalItem) -> tuple[TemporalVerdict, dict[str, Any]]:
        tr = a.tracking
        frames = sorted(item.frames) or [0]
        slack = 2 * max(1, tr.frames[1] - tr.frames[0]) if len(tr.frames) > 1 else 2
        lo, hi = frames[0] - slack, frames[-1] + slack
        acts = item.step.atomic()
        data: dict[str, Any] = {"frames": [lo, hi]}
        if acts[0].op in (Op.OPEN, Op.CLOSE):
            ops = [e.op for e in tr.drawer_events if e.end >= lo and e.start <= hi]
            data["drawer_events"] = ops
            want = acts[0].op.value
            if want in ops:
                return TemporalVerdict(
                    item.number, Label.YES, f"the drawer's tray {want}s in frames {lo}-{hi}"
                ), data
            observed = self._observed(a, lo, hi)
            text = f"no drawer {want} in frames {lo}-{hi}" + (f" (seen: {ops})" if ops else "")
            return TemporalVerdict(item.number, Label.NO, text, observed=observed), data
        obj = str(acts[0].obj)
        moved = moved_between(tr, lo, hi)
        data["moved_px"] = {k: (None if math.isnan(v) else round(v, 1)) for k, v in moved.items()}
        # another object moved *within* the span when most of its own move lies inside it (moves
        # of neighbouring steps may overlap the span's ends: the hand lets go of one object while
        # it already reaches for the next)
        others = sorted(
            {
                p.event.obj
                for p in a.planned
                if isinstance(p.event, Move)
                and p.event.obj != obj
                and _inside_share(p, frames[0], frames[-1]) > 0.5
            }
        )
        data["others_moved"] = others
        if obj in moved:
            if not others:
                rel = self._relation(a, item)
                return TemporalVerdict(
                    item.number,
                    Label.YES,
                    f"the {obj} left its place in frames {lo}-{hi} and nothing else moved",
                    relation=rel,
                ), data
            return TemporalVerdict(
                item.number,
                Label.UNCLEAR,
                f"the {obj} moved in frames {lo}-{hi}, and so did: {', '.join(others)}",
            ), data
        observed = self._observed(a, lo, hi)
        seen = f"; what moved: {', '.join(others)}" if others else "; nothing moved"
        return TemporalVerdict(
            item.number,
            Label.NO,
            f"the {obj} did not leave its place in frames {lo}-{hi}{seen}",
            observed=observed,
        ), data

    @staticmethod
    def _observed(a: SceneAnalysis, lo: int, hi: int) -> PlanStep | None:
        for p in _span_events(a, lo, hi):
            if p.step is not None:
                return p.step
        return None

    @staticmethod
    def _relation(a: SceneAnalysis, item: TemporalItem) -> Relation | None:
        for p in _span_events(a, min(item.frames), max(item.frames)):
            if isinstance(p.event, Move) and p.step is not None:
                return p.step.atomic()[-1].rel
        return None


# --------------------------------------------------------------------------------------------
# SpatialVerify


def _blob_near(a: SceneAnalysis, obj: str, frame: int, since: int) -> tuple[Blob, int] | None:
    """Where ``obj`` rests at ``frame`` — or, if it is still being put down, where it first rests
    within a second after it — and the frame to measure it on: its put-down, if that was after
    ``since`` (the step's first frame), so that a reference the next step moves is measured
    where it stood then, and a drawer closed over the object afterwards is still open."""
    tr = a.tracking
    if obj not in tr.tracks:
        return None
    # the analysis saw it put down within the step: measure there (the place may be seen only
    # later, or never — under the hand, or in a drawer that closed over it).  The last put-down
    # in the span is the step's: an earlier one on the span's first frame is the step before
    # it, ending where this one begins
    last: Move | None = None
    for p in a.planned:
        e = p.event
        if (
            isinstance(e, Move)
            and e.obj == obj
            and e.dst is not None
            and since <= e.place <= frame
            and (last is None or e.place > last.place)
        ):
            last = e
    if last is not None and last.dst is not None:
        return last.dst.blob, last.place
    r = tr.rest_at(obj, frame)
    if r is not None:
        return r.blob, min(frame, max(since, r.start))
    soon = frame + round(tr.fps)
    for r in tr.tracks[obj].rests:
        if frame <= r.start <= soon:
            return r.blob, r.start
    return None


def _vanished(a: SceneAnalysis, obj: str, frame: int) -> tuple[str, Relation] | None:
    """Where ``obj`` vanished around ``frame``, if it did: the object it went into — or behind,
    as the analysis saw it go (an object let go just behind the box's top edge is hidden by the
    box, not in it)."""
    for p in a.planned:
        e = p.event
        if (
            isinstance(e, Move)
            and e.obj == obj
            and e.dst is None
            and e.hidden_in is not None
            and abs(p.end - frame) <= 2 * a.tracking.fps
        ):
            return e.hidden_in, Relation(e.hidden_relation)
    return None


class VisionSpatialVerify(_VisionRole):
    """The relation of the picked object to the step's reference on the span's last frame."""

    def verify(self, scene: Scene, items: Sequence[SpatialItem]) -> SpatialResult:
        a = self.analysis(scene)
        verdicts: dict[int, SpatialVerdict] = {}
        data: dict[str, Any] = {}
        for item in items:
            v, d = self._one(a, item)
            verdicts[item.number] = v
            data[str(item.number)] = d
        summary = ", ".join(
            f"{n}: {v.relation.value if v.relation else 'none'}"
            for n, v in sorted(verdicts.items())
        )
        return SpatialResult(verdicts, Evidence(summary=summary, data=data))

    def _one(self, a: SceneAnalysis, item: SpatialItem) -> tuple[SpatialVerdict, dict[str, Any]]:
        obj, ref = item.obj, item.reference
        since = min(item.step.frames) if item.step.frames else item.frame
        seen = _blob_near(a, obj, item.frame, since)
        if seen is None:
            hidden = _vanished(a, obj, item.frame)
            if hidden is not None:
                inside, how = hidden
                text = f"the {obj} vanished {how.prose} the {inside}"
                rel = how if inside == ref else None
                problems = () if rel else (f"it went {how.prose} the {inside}, not near the {ref}",)
                key = "vanished_into" if how is Relation.INTO else "vanished_behind"
                return SpatialVerdict(
                    item.number, rel, obj, ref if rel else inside, text, problems
                ), {key: inside}
            return SpatialVerdict(
                item.number,
                None,
                obj,
                ref,
                problems=(f"the {obj} is not seen at rest around frame {item.frame}",),
            ), {"frame": item.frame}
        blob, frame = seen
        # the object is in the hand: what the plan had it standing on before does not count (a
        # block it was put on earlier has nothing on top of it now, and can take it again)
        world = a.world_at(frame)
        world.supports[obj] = ("held", None)
        j = relation_to(a.tracking, world, obj, blob, frame, ref, self.config.scene.relations)
        data = {"frame": frame, **j.describe()}
        if j.relation is None:
            problems = (str(j.details.get("problem", f"no relation to the {ref}")),)
            return SpatialVerdict(item.number, None, obj, ref, problems=problems), data
        text = f"the {obj} is {j.relation.prose} the {ref} (margin {j.margin:.2f}, frame {frame})"
        problems = (
            ()
            if j.margin >= self.config.scene.verify.min_margin
            else (f"uncertain: margin {j.margin:.2f}",)
        )
        verdict = SpatialVerdict(item.number, j.relation, obj, ref, text, problems, j.margin)
        return verdict, data


# --------------------------------------------------------------------------------------------
# CorrectPlan


class VisionCorrectPlan(_VisionRole):
    """Replace a doubtful step by what the evidence shows."""

    def correct(
        self, scene: Scene, plan: Sequence[PlanStep | None], flags: Sequence[PlanFlag]
    ) -> PlanCorrection:
        a = self.analysis(scene)
        out: dict[int, ParsedStep] = {}
        data: dict[str, Any] = {}
        for flag in flags:
            new, why = self._one(a, flag)
            data[str(flag.number)] = why
            if new is not None:
                out[flag.number] = ParsedStep(why, new)
        summary = f"{len(out)} of {len(flags)} flagged step(s) corrected"
        return PlanCorrection(out, Evidence(summary=summary, data=data))

    def _one(self, a: SceneAnalysis, flag: PlanFlag) -> tuple[PlanStep | None, str]:
        t, s = flag.temporal, flag.spatial
        if t is not None and t.label is Label.NO and t.observed is not None:
            frames = flag.step.frames if flag.step is not None else list(flag.frames)
            return (
                t.observed.model_copy(update={"frames": frames}),
                f"the temporal check saw another action: {t.observed.description}",
            )
        step = flag.step
        if step is None:
            return self._rejected(a, flag)
        acts = step.atomic()
        if len(acts) != 2 or s is None:
            return None, "no evidence for a different step: kept"
        if s.relation is None or s.problems or s.relation is acts[-1].rel:
            return None, "the spatial check gives no clear other relation: kept"
        if s.reference != acts[-1].obj or s.subject != acts[0].obj:
            return None, "the spatial check answered for another pair: kept"
        planned = a.planned[flag.number - 1] if 0 < flag.number <= len(a.planned) else None
        own = planned.judgement if planned is not None else None
        if (
            planned is not None
            and own is not None
            and s.margin is not None
            and _source(planned) == flag.source
            and own.reference == s.reference
            and s.margin <= own.margin
        ):
            return None, (
                f"the spatial check (margin {s.margin:.2f}) is less clear than the plan's own "
                f"measurement at the put-down (margin {own.margin:.2f}): kept"
            )
        new = PlanStep.pick_place(
            str(acts[0].obj),
            str(acts[-1].obj),
            s.relation,
            step.frames,
            f"measured on the settled frame: {s.explanation}",
        )
        return new, f"the spatial check measured: {s.explanation}"

    @staticmethod
    def _rejected(a: SceneAnalysis, flag: PlanFlag) -> tuple[PlanStep | None, str]:
        """A step GetPlan could not complete: an object picked up and never seen at rest again.
        If the drawer was open when it vanished and the next thing the drawer did was to close
        (before the object was seen anywhere), it went into the drawer."""
        planned = a.planned[flag.number - 1] if 0 < flag.number <= len(a.planned) else None
        if planned is None or _source(planned) != flag.source:
            return None, "not a step of this analysis: no evidence"
        e = planned.event
        tr = a.tracking
        if not isinstance(e, Move) or e.dst is not None or tr.drawer is None:
            return None, "no evidence where it went"
        if not tr.drawer_open_at(e.lift):
            return None, f"the {e.obj} vanished while the drawer was shut: no evidence where"
        later = [d for d in tr.drawer_events if d.start >= e.lift]
        if not later or later[0].op != "close":
            return None, f"the drawer did not close after the {e.obj} vanished"
        close = later[0]
        step = PlanStep.pick_place(
            e.obj,
            tr.drawer,
            Relation.INTO,
            [e.grasp, close.start],
            f"the {e.obj} vanished at frame {e.lift} while the drawer was open, and the drawer "
            f"closed at frame {close.start}",
        )
        return step, step.explanation


class VisionSelectKeyframes(_VisionRole):
    """Keyframes from the analysis' own hand track (its dwells), completed by the paper's rule:
    the video is decoded once, for the analysis, and MediaPipe never runs."""

    def select_keyframes(self, scene: Scene, request: KeyframeRequest) -> KeyframeSelection:
        from longvil.perception.hand_keyframes import hand_track_keyframes

        return hand_track_keyframes(self.analysis(scene), scene, request, self.config.hand)


def _register() -> None:
    def factory(cls: type[_VisionRole]) -> Any:
        return lambda ctx: cls(ctx.state, ctx.config.vision)

    REGISTRY.register_backend(
        "vision",
        {
            "GetPlan": factory(VisionGetPlan),
            "TemporalVerify": factory(VisionTemporalVerify),
            "SpatialVerify": factory(VisionSpatialVerify),
            "CorrectPlan": factory(VisionCorrectPlan),
            "SelectKeyframes": factory(VisionSelectKeyframes),
        },
    )


_register()

__all__ = [
    "VisionCorrectPlan",
    "VisionGetPlan",
    "VisionSelectKeyframes",
    "VisionSpatialVerify",
    "VisionTemporalVerify",
    "analysis_of",
]
