"""The LongVIL pipeline as plain, bounded code:  Π* = R_code(G_code(R_plan(G_plan(V)))).

1. **G_plan** — keyframes (hand-speed minima; with completion from preset B on), one GetPlan call.
2. **R_plan** (presets C, D) — per step, TemporalVerify on its frame span and SpatialVerify on the
   span's last frame (pick-and-place steps only); ``batched`` makes one call of each for all
   steps.  A step is flagged when the temporal check is not *yes*, the observed relation (or
   reference) differs, or its proposal was rejected (an object outside the list, no relation).
   **One** CorrectPlan call repairs all flagged steps; a correction that cannot be used falls back
   to the relation SpatialVerify observed, else the step stays (or, if it was rejected, is dropped).
3. **G_code** — GenerateCode: the deterministic compiler (default) or one model call for all steps.
4. **R_code** (preset D) — the static checker (always), the model's CodeVerify when configured, then
   **one** CorrectCode call for every failing block with its exact errors; a correction that still
   fails the static check, or one the budget does not allow, is replaced by the compiled block.

Without code reflection a block that names an object outside the list is blanked: an invented
object never reaches the program.  Every call is in the trace; the number of model calls never
exceeds :meth:`~longvil.config.PipelineConfig.call_budget` (2T + 4, or 5 with ``batched``;
docs/calls.md tabulates it).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from longvil.agent.budget import CallBudget
from longvil.agent.code_reflection import generate_and_check
from longvil.agent.frames import KeyframeExtractor, Keyframes, extract_with_hands
from longvil.agent.keyframe_stage import (
    KEYFRAME_NAMESPACE,
    KEYFRAME_VERSION,
    hand_keyframes,
    keyframe_source,
    select_keyframes,
)
from longvil.agent.outputs import ImitationResult, write_outputs
from longvil.agent.plan_reflection import reflect_plan
from longvil.agent.records import PlanDocument, StepRecord, Trace
from longvil.agent.run_context import RunContext
from longvil.agent.steps import segment_of, step_changes
from longvil.agent.tools import REGISTRY, Registry, Scene
from longvil.config import PipelineConfig
from longvil.domain import PlanStep
from longvil.errors import ConfigError, LongvilError, ModelReplyError
from longvil.harness.frames import (
    FrameSource,
    SharedFrames,
    check_objects,
    open_frames,
    video_fingerprint,
)
from longvil.harness.models import build_vlm, config_cache, open_vlm
from longvil.harness.outputs import write_run_files
from longvil.harness.pictures import KeptFrames, keyframe_sheet
from longvil.progress import progress_scope
from longvil.vlm.base import VLM
from longvil.vlm.cache import Cache


class Pipeline:
    """One configuration, run on any number of videos (also at once, from several threads).

    ``extractor`` replaces keyframe extraction (default: hand speed); ``vlms`` supplies ready
    VLMs by backend name (a :class:`~longvil.vlm.scripted.ScriptedVLM` for ``scripted``);
    ``cache`` is the request cache (default: ``$LONGVIL_CACHE_DIR`` when ``config.vlm.cache``).
    The pipeline keeps only what outlives a run; each run's roles, trace and budget live in its
    own :class:`~longvil.agent.run_context.RunContext`.
    """

    def __init__(
        self,
        config: PipelineConfig,
        registry: Registry | None = None,
        extractor: KeyframeExtractor | None = None,
        vlms: Mapping[str, VLM] | None = None,
        cache: Cache | None = None,
        progress: bool = False,
    ) -> None:
        self.config = config
        self.registry = registry or REGISTRY
        self.extractor = extractor or extract_with_hands
        self._extractor_given = extractor is not None
        self._given_vlms = dict(vlms or {})
        self._cache = cache
        self._vlms: dict[str, VLM] = {}
        self._vlm_lock = threading.Lock()
        self._cache_lock = threading.Lock()
        self.progress = progress

    # -- what outlives a run ------------------------------------------------------------------

    @property
    def cache(self) -> Cache | None:
        if not self.config.vlm.cache:
            return None
        with self._cache_lock:
            if self._cache is None:
                self._cache = config_cache(self.config)
            return self._cache

    def vlm(self, backend: str) -> VLM:
        with self._vlm_lock:
            if backend not in self._vlms:
                given = self._given_vlms.get(backend)
                raw = given or build_vlm(backend, self.config)
                cache = self.cache if getattr(raw, "remote", False) else None
                self._vlms[backend] = open_vlm(backend, self.config, cache, raw)
            return self._vlms[backend]

    def new_run(self, video: str | Path, objects: Sequence[str]) -> RunContext:
        """A fresh context for one run: no role, backend state, trace entry or budget of
        another run reaches it."""
        trace = Trace(video=str(video), objects=list(objects), config=self.config.describe())
        return RunContext(
            config=self.config,
            registry=self.registry,
            vlm=self.vlm,
            open_cache=lambda: self.cache,
            extractor=self.extractor,
            extractor_given=self._extractor_given,
            trace=trace,
            progress=self.progress,
        )

    def keyframe_source(self) -> str:
        """``backend`` when the planning backend's SelectKeyframes picks the keyframes, else
        ``hands`` (the hand-speed extractor); see :attr:`KeyframeConfig.source`."""
        return keyframe_source(self.new_run("", []))

    def check_backends(self) -> None:
        """Fail early (before any work) on an unknown backend or a role it does not provide."""
        wanted = ["GetPlan", "GenerateCode"]
        if self.config.preset.plan_reflection:
            wanted += ["TemporalVerify", "SpatialVerify", "CorrectPlan"]
        if self.config.preset.code_reflection:
            wanted += ["CorrectCode"] + (
                ["CodeVerify"] if self.config.reflection.code_verify == "vlm" else []
            )
        if self.config.keyframes.source == "backend":
            wanted.append("SelectKeyframes")
        for role in wanted:
            name = self.config.role_backend(role)
            if not self.registry.has(name, role):
                raise self.registry.why_missing(name, role)

    def keyframes(
        self,
        video: Path,
        frames: FrameSource,
        given: Sequence[int] | None = None,
        given_final: Sequence[int] | None = None,
        out_dir: Path | None = None,
    ) -> Keyframes:
        """The hand-speed keyframe selection: given, from the cache, or extracted (writing the
        extractor's pictures into ``out_dir``)."""
        return hand_keyframes(self.new_run(video, []), video, frames, given, given_final, out_dir)

    # -- run ----------------------------------------------------------------------------------

    def run(
        self,
        video: str | Path,
        objects: Sequence[str],
        keyframes: Sequence[int] | None = None,
        keyframes_final: Sequence[int] | None = None,
        frames: FrameSource | None = None,
        keyframe_dir: Path | None = None,
        context: RunContext | None = None,
    ) -> ImitationResult:
        """Imitate one video.  Raises :class:`~longvil.errors.LongvilError` on bad input or a
        failed backend; the trace (``context.trace``, where a context is given) records the
        failure too.  ``frames`` replaces opening the video; ``keyframe_dir`` receives the
        keyframe extractor's pictures when it runs."""
        ctx = context or self.new_run(video, objects)
        trace = ctx.trace
        started = time.monotonic()
        try:
            with progress_scope(self.progress):  # the vision backend's object tracking too
                return self._run(
                    ctx, Path(video), check_objects(objects), keyframes, keyframes_final,
                    frames, keyframe_dir,
                )  # fmt: skip
        except LongvilError as exc:
            trace.status, trace.error = "failed", str(exc)
            raise
        finally:
            trace.wall_s = round(time.monotonic() - started, 3)
            trace.summarize()

    def _run(
        self,
        ctx: RunContext,
        video: Path,
        objects: tuple[str, ...],
        given: Sequence[int] | None,
        given_final: Sequence[int] | None,
        frames_in: FrameSource | None,
        keyframe_dir: Path | None = None,
    ) -> ImitationResult:
        cfg = self.config
        preset = cfg.preset
        trace = ctx.trace
        self.check_backends()
        source: Any = frames_in if frames_in is not None else open_frames(video)
        frames = SharedFrames(source)
        if frames_in is None and video.exists():
            trace.video_sha256 = video_fingerprint(video)
        scene = Scene(frames, objects, str(video))
        kf, selection = select_keyframes(ctx, video, scene, given, given_final, keyframe_dir)
        used = kf.final if preset.keyframe_completion else kf.initial
        if selection is None or _reads_pixels(ctx):
            frames.prefetch(used)  # the roles will look at them: one forward pass
        plan_doc = PlanDocument(
            video=str(video),
            objects=list(objects),
            ablation=cfg.ablation.value,
            batched=cfg.reflection.batched,
            keyframes=kf,
            keyframes_used=list(used),
        )

        # G_plan ------------------------------------------------------------------------------
        get_plan = ctx.role("GetPlan")
        try:
            proposal = get_plan.get_plan(scene, used)
        except ModelReplyError as exc:
            trace.add("G_plan", "GetPlan", cfg.role_backend("GetPlan"), error=str(exc))
            raise
        n_steps = len(proposal.steps)
        budget = ctx.budget = CallBudget(cfg.call_budget(n_steps))
        budget.spend(proposal.evidence)
        trace.add(
            "G_plan",
            "GetPlan",
            cfg.role_backend("GetPlan"),
            proposal.evidence,
            steps=list(range(1, n_steps + 1)),
            verdict=f"{n_steps} steps",
        )
        records = [
            StepRecord(
                number=i,
                source=p.source,
                proposed=p.step,
                problems=list(p.problems),
                final=p.step,
                status="kept" if p.ok else "rejected",
            )
            for i, p in enumerate(proposal.steps, start=1)
        ]

        # R_plan ------------------------------------------------------------------------------
        if preset.plan_reflection and records:
            reflect_plan(ctx, scene, records, used)
        final_steps: list[PlanStep] = []
        for r in records:
            if r.final is None:
                r.status = "rejected"
            else:
                final_steps.append(r.final)
        plan_doc.steps = records
        plan_doc.final = final_steps
        plan_doc.action_sequences = [str(a) for s in final_steps for a in s.atomic()]

        # G_code / R_code --------------------------------------------------------------------
        blocks = generate_and_check(ctx, scene, final_steps, plan_doc)
        trace.budget.steps, trace.budget.max_calls = n_steps, budget.limit
        trace.budget.used, trace.budget.skipped = budget.used, budget.skipped
        result = {"action_sequences": [s.sentence() for s in final_steps], "code": blocks}
        added = [k for k in kf.added if k in used]
        pictures: FrameSource = frames
        if selection is not None and selection.images:
            pictures = KeptFrames(selection.images, frames)  # no second decode for the strip
        return ImitationResult(
            result,
            plan_doc,
            blocks,
            trace,
            keyframes_png=lambda: keyframe_sheet(pictures, used, added),
        )


def _reads_pixels(ctx: RunContext) -> bool:
    """Does a role of this run look at frames itself (a model does; the vision backend reads
    its own analysis)?"""
    roles = ["GetPlan"]
    if ctx.config.preset.plan_reflection:
        roles += ["TemporalVerify", "SpatialVerify", "CorrectPlan"]
    return any(ctx.paid(r) for r in roles)


# --------------------------------------------------------------------------------------------


def read_object_list(task_path: str | Path) -> list[str]:
    """Only ``object_list`` from a LongVILBench sample: nothing else of the file (its actions,
    positions, code — the ground truth) is returned, so nothing else can reach the pipeline."""
    from longvil.domain import check_object_names
    from longvil.jsonio import JsonInputError, read_json

    path = Path(task_path)
    try:
        data = read_json(path)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except JsonInputError as exc:
        raise ConfigError(f"{path}: {exc.reason}") from None
    objects = data.get("object_list") if isinstance(data, dict) else None
    if not isinstance(objects, list) or not all(isinstance(o, str) for o in objects) or not objects:
        raise ConfigError(f"{path}: field 'object_list' must be a non-empty list of names")
    try:
        return check_object_names([str(o) for o in objects])
    except ValueError as exc:
        raise ConfigError(f"{path}: field 'object_list': {exc}") from None


def imitate(
    video: str | Path,
    objects: Sequence[str],
    out_dir: str | Path,
    config: PipelineConfig | None = None,
    *,
    pipeline: Pipeline | None = None,
    keyframes: Sequence[int] | None = None,
    keyframes_final: Sequence[int] | None = None,
    progress: bool = False,
) -> ImitationResult:
    """Run the pipeline on one video and write its outputs.  On failure only ``trace.json`` is
    written (with the error) and the error is raised."""
    pipe = pipeline or Pipeline(config or PipelineConfig(), progress=progress)
    out = Path(out_dir)
    ctx = pipe.new_run(video, objects)
    try:
        res = pipe.run(
            video, objects, keyframes, keyframes_final, keyframe_dir=out / "keyframes", context=ctx
        )
    except LongvilError:
        write_run_files(out, trace=ctx.trace)
        raise
    kf_dir = out / "keyframes"
    extracted = {p.stem: p for p in sorted(kf_dir.glob("*"))} if kf_dir.is_dir() else {}
    res.keyframe_outputs = {**write_outputs(res, out), **extracted}
    return res


__all__ = [
    "KEYFRAME_NAMESPACE",
    "KEYFRAME_VERSION",
    "CallBudget",
    "ImitationResult",
    "Pipeline",
    "RunContext",
    "check_objects",
    "imitate",
    "read_object_list",
    "segment_of",
    "step_changes",
    "write_outputs",
]
