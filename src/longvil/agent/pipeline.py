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

import logging
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Literal

from longvil.agent.frames import (
    KeyframeExtractor,
    KeyframeOrigin,
    Keyframes,
    condition_of,
    extract_with_hands,
    given_keyframes,
)
from longvil.agent.keyframe_files import pack_files, unpack_files
from longvil.agent.outputs import ImitationResult, write_outputs
from longvil.agent.records import (
    CorrectionRecord,
    PlanDocument,
    SpatialRecord,
    StepRecord,
    TemporalRecord,
    Trace,
)
from longvil.agent.roles import Label, ParsedStep
from longvil.agent.run_state import RunState
from longvil.agent.steps import CallBudget, segment_of, step_changes
from longvil.agent.tools import (
    REGISTRY,
    BackendContext,
    CodeFix,
    CodeItem,
    CodeResult,
    CodeVerifyResult,
    Evidence,
    KeyframeRequest,
    KeyframeSelection,
    PlanFlag,
    Registry,
    Scene,
    SpatialItem,
    SpatialResult,
    SpatialVerdict,
    TemporalItem,
    TemporalResult,
    TemporalVerdict,
    is_pick_place,
)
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
from longvil.program.check import IssueKind, check_blocks
from longvil.program.compile import compile_steps
from longvil.progress import progress_scope
from longvil.vlm.base import VLM
from longvil.vlm.cache import Cache

log = logging.getLogger(__name__)

KEYFRAME_NAMESPACE = "keyframes"
KEYFRAME_VERSION = 1


# --------------------------------------------------------------------------------------------
# The pipeline


class Pipeline:
    """One configuration, run on any number of videos.

    ``extractor`` replaces keyframe extraction (default: hand speed); ``vlms`` supplies ready
    VLMs by backend name (a :class:`~longvil.vlm.scripted.ScriptedVLM` for ``scripted``);
    ``cache`` is the request cache (default: ``$LONGVIL_CACHE_DIR`` when ``config.cache``).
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
        # the roles and each backend's state, fresh for every run (see _start_run)
        self._roles: dict[tuple[str, str], Any] = {}
        self._states: dict[str, RunState] = {}
        self._keyframe_hit = False
        self.progress = progress

    # -- construction -------------------------------------------------------------------------

    @property
    def cache(self) -> Cache | None:
        if not self.config.cache:
            return None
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

    def role(self, role: str, backend: str | None = None) -> Any:
        name = backend or self.config.role_backend(role)
        key = (role, name)
        if key not in self._roles:
            state = self._states.setdefault(name, RunState())
            ctx = BackendContext(name, self.config, self.vlm, state)
            self._roles[key] = self.registry.create(name, role, ctx)
        return self._roles[key]

    def _start_run(self) -> None:
        """Roles are made anew for every run, each backend with a fresh :class:`RunState`: what
        a backend learned about one video never reaches the next."""
        self._roles = {}
        self._states = {}

    def keyframe_source(self) -> str:
        """``backend`` when the planning backend's SelectKeyframes picks the keyframes, else
        ``hands`` (the hand-speed extractor); see :attr:`PipelineConfig.keyframes_from`."""
        wanted = self.config.keyframes_from
        if wanted == "hands":
            return "hands"
        name = self.config.role_backend("SelectKeyframes")
        if wanted == "backend":
            return "backend"
        # auto: an extractor handed to the pipeline is asked for explicitly
        if not self._extractor_given and self.registry.has(name, "SelectKeyframes"):
            return "backend"
        return "hands"

    def check_backends(self) -> None:
        """Fail early (before any work) on an unknown backend or a role it does not provide."""
        wanted = ["GetPlan", "GenerateCode"]
        if self.config.preset.plan_reflection:
            wanted += ["TemporalVerify", "SpatialVerify", "CorrectPlan"]
        if self.config.preset.code_reflection:
            wanted += ["CorrectCode"] + (["CodeVerify"] if self.config.code_verify == "vlm" else [])
        if self.config.keyframes_from == "backend":
            wanted.append("SelectKeyframes")
        for role in wanted:
            name = self.config.role_backend(role)
            if not self.registry.has(name):
                valid = ", ".join(self.registry.providers(role))
                raise ConfigError(f"unknown backend {name!r} (valid for {role}: {valid})")
            if not self.registry.has(name, role):
                raise ConfigError(
                    f"backend {name!r} does not provide {role} (it provides: {', '.join(self.registry.roles_of(name))})"
                )

    # -- keyframes ----------------------------------------------------------------------------

    def select_keyframes(
        self,
        video: Path,
        scene: Scene,
        given: Sequence[int] | None,
        given_final: Sequence[int] | None,
        out_dir: Path | None,
        trace: Trace,
    ) -> tuple[Keyframes, KeyframeSelection | None]:
        """The run's keyframes — given, from the planning backend's SelectKeyframes (its own
        pass over the video), or from hand speed (:meth:`keyframes`) — and where they came
        from, in ``trace.keyframes``.  The backend's answer is returned too (its kept frames
        draw the run's keyframe strip)."""
        if given is None and self.keyframe_source() == "backend":
            backend = self.config.role_backend("SelectKeyframes")
            request = KeyframeRequest(
                completion=True,
                condition=self.config.condition or condition_of(video),
                delta_frames=self.config.delta_frames,
            )
            sel = self.role("SelectKeyframes", backend).select_keyframes(scene, request)
            if out_dir is not None and sel.write_files is not None:
                sel.write_files(out_dir)
            kf = sel.keyframes
            trace.keyframes = KeyframeOrigin(
                source="backend", by=kf.source, initial=len(kf.initial), final=len(kf.final)
            )
            trace.add(
                "G_plan",
                "SelectKeyframes",
                backend,
                sel.evidence,
                verdict=f"{len(kf.initial)} keyframes, {len(kf.added)} added by completion",
            )
            return kf, sel
        kf = self.keyframes(video, scene.frames, given, given_final, out_dir)
        source: Literal["given", "hands"] = "given" if given is not None else "hands"
        trace.keyframes = KeyframeOrigin(
            source=source,
            by=kf.source,
            initial=len(kf.initial),
            final=len(kf.final),
            cached=self._keyframe_hit,
        )
        return kf, None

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
        self._keyframe_hit = False
        if given is not None:
            kf = given_keyframes(given, frames.fps, frames.frame_count, "given")
            if given_final is not None:
                fin = given_keyframes(given_final, frames.fps, frames.frame_count)
                kf = kf.model_copy(
                    update={
                        "final": fin.final,
                        "added": sorted(set(fin.final) - set(kf.initial)),
                        "completion": "given",
                    }
                )
            return kf
        condition = self.config.condition or condition_of(video)
        params = {
            "completion": True,
            "condition": condition,
            "delta_frames": self.config.delta_frames,
            "hands": self.config.hands,
            "version": KEYFRAME_VERSION,
        }
        cache = self.cache
        key = ""
        if cache is not None:
            key = (
                video_fingerprint(video)
                + ":"
                + ",".join(f"{k}={v}" for k, v in sorted(params.items()))
            )
            hit = cache.get(KEYFRAME_NAMESPACE, key)
            if isinstance(hit, dict) and isinstance(hit.get("keyframes"), dict):
                try:
                    cached = Keyframes.model_validate(hit["keyframes"])
                except ValueError:
                    cached = None
                # the extractor's files too, so a cached run writes what an uncached one does
                if cached is not None and (
                    out_dir is None or unpack_files(hit.get("files"), out_dir)
                ):
                    self._keyframe_hit = True
                    return cached
        kf = self.extractor(
            video,
            True,
            condition,
            self.config.delta_frames,
            self.config.hands,
            out_dir,
            self.progress,
        )
        if cache is not None:
            files = pack_files(out_dir)
            cache.put(
                KEYFRAME_NAMESPACE, key, {"keyframes": kf.model_dump(mode="json"), "files": files}
            )
        return kf

    # -- run ----------------------------------------------------------------------------------

    def run(
        self,
        video: str | Path,
        objects: Sequence[str],
        keyframes: Sequence[int] | None = None,
        keyframes_final: Sequence[int] | None = None,
        frames: FrameSource | None = None,
        keyframe_dir: Path | None = None,
    ) -> ImitationResult:
        """Imitate one video.  Raises :class:`~longvil.errors.LongvilError` on bad input or a failed
        backend; :func:`imitate` writes the trace even then.  ``frames`` replaces opening the
        video; ``keyframe_dir`` receives the keyframe extractor's pictures when it runs."""
        trace = Trace(video=str(video), objects=list(objects), config=self.config.describe())
        self._trace = trace
        started = time.monotonic()
        try:
            with progress_scope(self.progress):  # the vision backend's object tracking too
                return self._run(
                    Path(video),
                    check_objects(objects),
                    keyframes,
                    keyframes_final,
                    frames,
                    trace,
                    keyframe_dir,
                )
        except LongvilError as exc:
            trace.status, trace.error = "failed", str(exc)
            raise
        finally:
            trace.wall_s = round(time.monotonic() - started, 3)
            trace.summarize()

    @property
    def last_trace(self) -> Trace | None:
        return getattr(self, "_trace", None)

    def _run(
        self,
        video: Path,
        objects: tuple[str, ...],
        given: Sequence[int] | None,
        given_final: Sequence[int] | None,
        frames_in: FrameSource | None,
        trace: Trace,
        keyframe_dir: Path | None = None,
    ) -> ImitationResult:
        cfg = self.config
        preset = cfg.preset
        self.check_backends()
        self._start_run()
        source: Any = frames_in if frames_in is not None else open_frames(video)
        frames = SharedFrames(source)
        if frames_in is None and video.exists():
            trace.video_sha256 = video_fingerprint(video)
        scene = Scene(frames, objects, str(video))
        kf, selection = self.select_keyframes(video, scene, given, given_final, keyframe_dir, trace)
        used = kf.final if preset.keyframe_completion else kf.initial
        if selection is None or self._reads_pixels():
            frames.prefetch(used)  # the roles will look at them: one forward pass
        plan_doc = PlanDocument(
            video=str(video),
            objects=list(objects),
            ablation=cfg.ablation.value,
            batched=cfg.batched,
            keyframes=kf,
            keyframes_used=list(used),
        )

        # G_plan ------------------------------------------------------------------------------
        get_plan = self.role("GetPlan")
        try:
            proposal = get_plan.get_plan(scene, used)
        except ModelReplyError as exc:
            trace.add("G_plan", "GetPlan", cfg.role_backend("GetPlan"), error=str(exc))
            raise
        n_steps = len(proposal.steps)
        budget = CallBudget(cfg.call_budget(n_steps))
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
            self._reflect_plan(scene, records, used, budget, trace)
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
        blocks = self._code(scene, final_steps, budget, trace, plan_doc)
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

    def _reads_pixels(self) -> bool:
        """Does a role of this run look at frames itself (a model does; the vision backend reads
        its own analysis)?"""
        roles = ["GetPlan"]
        if self.config.preset.plan_reflection:
            roles += ["TemporalVerify", "SpatialVerify", "CorrectPlan"]
        return any(self._paid(r) for r in roles)

    # -- R_plan -------------------------------------------------------------------------------

    def _reflect_plan(
        self,
        scene: Scene,
        records: list[StepRecord],
        keyframes: Sequence[int],
        budget: CallBudget,
        trace: Trace,
    ) -> None:
        cfg = self.config
        count = scene.frames.frame_count
        t_items: list[TemporalItem] = []
        s_items: list[SpatialItem] = []
        for i, r in enumerate(records):
            if r.proposed is None:
                continue
            spans = [rec.proposed.frames if rec.proposed is not None else [] for rec in records]
            before = next((spans[j][-1] for j in range(i - 1, -1, -1) if spans[j]), None)
            after = next((spans[j][0] for j in range(i + 1, len(records)) if spans[j]), None)
            seg = segment_of(r.proposed, keyframes, count, cfg.segment_frames, before, after)
            r.segment = seg
            if not seg:
                continue
            t_items.append(TemporalItem(r.number, r.proposed, seg))
            if is_pick_place(r.proposed):
                s_items.append(SpatialItem(r.number, r.proposed, seg[-1]))

        temporal, spatial = self._verify(scene, t_items, s_items, budget, trace)

        flags: list[PlanFlag] = []
        for r in records:
            reasons: list[str] = []
            tv = temporal.get(r.number)
            sv = spatial.get(r.number)
            if r.proposed is None:
                reasons += r.problems or ["the proposal was rejected"]
            if tv is not None:
                r.temporal = TemporalRecord(
                    label=tv.label.value,
                    explanation=tv.explanation,
                    relation=tv.relation.value if tv.relation else None,
                    observed=tv.observed.description if tv.observed else None,
                    problems=list(tv.problems),
                )
                if tv.label is not Label.YES:
                    reasons.append(f"temporal check: {tv.label.value}")
            if sv is not None and r.proposed is not None:
                consistent = _spatially_consistent(r.proposed, sv)
                r.spatial = SpatialRecord(
                    frame=r.segment[-1] if r.segment else None,
                    relation=sv.relation.value if sv.relation else None,
                    subject=sv.subject,
                    reference=sv.reference,
                    consistent=consistent,
                    sentence=sv.explanation,
                    problems=list(sv.problems),
                )
                if not consistent:
                    reasons.append(_spatial_reason(r.proposed, sv))
            r.flagged = reasons
            if reasons:
                flags.append(
                    PlanFlag(r.number, r.proposed, r.source, r.segment, tv, sv, tuple(r.problems))
                )
            elif r.proposed is not None and tv is not None:
                r.status = "verified"
        if not flags:
            return
        plan = [r.proposed for r in records]
        corrections: dict[int, ParsedStep] = {}
        backend = cfg.role_backend("CorrectPlan")
        if budget.allows() or not self._paid("CorrectPlan"):
            try:
                result = self.role("CorrectPlan").correct(scene, plan, flags)
                budget.spend(result.evidence)
                corrections = result.corrections
                evidence = result.evidence
            except ModelReplyError as exc:  # the model's fault: fall back, as for a bad answer
                budget.used += int(self._paid("CorrectPlan"))
                evidence = Evidence(summary=f"no usable answer: {exc}")
        else:
            budget.skipped.append("CorrectPlan")
            evidence = Evidence(summary="skipped: the call budget is spent")
        changed_all: list[str] = []
        for flag in flags:
            r = records[flag.number - 1]
            corr = corrections.get(flag.number)
            new, rec = _apply_correction(r, flag, corr)
            r.correction = rec
            if new is not None and r.proposed is not None and not new.frames:
                new = new.model_copy(update={"frames": r.proposed.frames})
            changes = step_changes(r.proposed, new)
            rec.changes = changes
            r.final = new
            r.status = (
                "corrected"
                if changes and new is not None
                else ("rejected" if new is None else "kept")
            )
            changed_all += [f"step {flag.number}: {c}" for c in changes]
        trace.add(
            "R_plan",
            "CorrectPlan",
            backend,
            evidence,
            steps=[f.number for f in flags],
            verdict=f"{len([c for c in changed_all])} change(s)",
            changed=changed_all,
        )

    def _verify(
        self,
        scene: Scene,
        t_items: list[TemporalItem],
        s_items: list[SpatialItem],
        budget: CallBudget,
        trace: Trace,
    ) -> tuple[dict[int, TemporalVerdict], dict[int, SpatialVerdict]]:
        cfg = self.config
        tv_role, sv_role = self.role("TemporalVerify"), self.role("SpatialVerify")
        tv_backend, sv_backend = (
            cfg.role_backend("TemporalVerify"),
            cfg.role_backend("SpatialVerify"),
        )
        if cfg.batched:
            t_groups = [t_items] if t_items else []
            s_groups = [s_items] if s_items else []
        else:
            t_groups = [[it] for it in t_items]
            s_groups = [[it] for it in s_items]
        jobs: list[tuple[str, list[Any]]] = [("T", g) for g in t_groups] + [
            ("S", g) for g in s_groups
        ]
        paid = {"T": self._paid("TemporalVerify"), "S": self._paid("SpatialVerify")}
        allowed: list[tuple[str, list[Any]]] = []
        dropped: list[tuple[str, list[Any]]] = []
        room = budget.left()
        for job in jobs:
            if paid[job[0]]:
                if room <= 0:
                    dropped.append(job)
                    continue
                room -= 1
            allowed.append(job)
        for kind, g in dropped:
            budget.skipped.append(
                f"{'TemporalVerify' if kind == 'T' else 'SpatialVerify'} step(s) {[i.number for i in g]}"
            )

        def run(job: tuple[str, list[Any]]) -> TemporalResult | SpatialResult | Exception:
            kind, group = job
            try:
                if kind == "T":
                    return tv_role.verify(scene, group)  # type: ignore[no-any-return]
                return sv_role.verify(scene, group)  # type: ignore[no-any-return]
            except ModelReplyError as exc:
                return exc

        from longvil.progress import progress_bar

        with ThreadPoolExecutor(
            max_workers=max(1, min(cfg.concurrency, len(allowed) or 1))
        ) as pool:
            results = list(
                progress_bar(
                    pool.map(run, allowed),
                    total=len(allowed),
                    desc="plan reflection",
                    unit="call",
                    enabled=self.progress,
                    leave=False,
                )
            )
        temporal: dict[int, TemporalVerdict] = {}
        spatial: dict[int, SpatialVerdict] = {}
        for (kind, group), res in zip(allowed, results, strict=True):
            numbers = [it.number for it in group]
            if isinstance(res, Exception):
                budget.used += int(paid[kind])  # the call was made; its answer was unusable
                if kind == "T":
                    for n in numbers:
                        temporal[n] = TemporalVerdict(
                            n, Label.UNCLEAR, str(res), problems=(str(res),)
                        )
                else:
                    for n in numbers:
                        spatial[n] = SpatialVerdict(n, None, None, None, "", (str(res),))
                trace.add(
                    "R_plan",
                    "TemporalVerify" if kind == "T" else "SpatialVerify",
                    tv_backend if kind == "T" else sv_backend,
                    steps=numbers,
                    error=str(res),
                )
                continue
            budget.spend(res.evidence)
            if isinstance(res, TemporalResult):
                temporal.update(res.verdicts)
                verdict = ", ".join(f"{n}:{v.label.value}" for n, v in sorted(res.verdicts.items()))
                trace.add("R_plan", "TemporalVerify", tv_backend, res.evidence, numbers, verdict)
            else:
                spatial.update(res.verdicts)
                items = {it.number: it for it in group}
                verdict = ", ".join(
                    f"{n}:{v.relation.value if v.relation else '?'}"
                    f"{'' if _spatially_consistent(items[n].step, v) else ' (differs)'}"
                    for n, v in sorted(res.verdicts.items())
                    if n in items
                )
                trace.add("R_plan", "SpatialVerify", sv_backend, res.evidence, numbers, verdict)
        return temporal, spatial

    # -- G_code and R_code --------------------------------------------------------------------

    def _code(
        self,
        scene: Scene,
        steps: list[PlanStep],
        budget: CallBudget,
        trace: Trace,
        plan_doc: PlanDocument,
    ) -> list[str]:
        cfg = self.config
        if not steps:
            return []
        numbers = list(range(1, len(steps) + 1))
        gen_backend = cfg.role_backend("GenerateCode")
        gen: CodeResult
        if self._paid("GenerateCode", gen_backend) and not budget.allows():
            budget.skipped.append("GenerateCode")
            gen_backend = "compiler"
        try:
            gen = self.role("GenerateCode", gen_backend).generate(scene, steps)
        except ModelReplyError as exc:
            budget.used += int(self._paid("GenerateCode", gen_backend))
            trace.add("G_code", "GenerateCode", gen_backend, steps=numbers, error=str(exc))
            gen_backend = "compiler"
            gen = self.role("GenerateCode", gen_backend).generate(scene, steps)
        budget.spend(gen.evidence)
        blocks = [gen.blocks.get(n, "") for n in numbers]
        trace.add(
            "G_code",
            "GenerateCode",
            gen_backend,
            gen.evidence,
            numbers,
            f"{len(gen.blocks)} block(s)",
        )

        conformance = cfg.code_verify == "static" or not cfg.preset.code_reflection
        expected = [s.atomic() for s in steps]
        report = check_blocks(blocks, scene.objects, expected if conformance else None)
        issues = {b.index + 1: [str(i) for i in b.issues] for b in report.blocks if b.issues}
        trace.add(
            "R_code",
            "CodeVerify",
            "static",
            Evidence(
                summary=report.summary(), data={"issues": {str(k): v for k, v in issues.items()}}
            ),
            numbers,
            "ok" if report.ok else f"{len(issues)} failing block(s)",
        )

        if not cfg.preset.code_reflection:
            for b in report.blocks:
                if any(i.kind is IssueKind.OBJECT for i in b.issues):
                    blocks[b.index] = ""
                    trace.add(
                        "R_code",
                        "CodeVerify",
                        "static",
                        Evidence(summary="blanked: names an object outside the list"),
                        [b.index + 1],
                        "blanked",
                        [f"block {b.index + 1}: blanked (unknown object)"],
                    )
            plan_doc.code_issues = report.summary().split("; ") if not report.ok else []
            return blocks

        failing: dict[int, list[str]] = {n: list(v) for n, v in issues.items()}
        if cfg.code_verify == "vlm":
            ok_numbers = [n for n in numbers if n not in failing]
            if ok_numbers and (budget.left() >= 2 or not self._paid("CodeVerify")):
                items = [CodeItem(n, steps[n - 1], blocks[n - 1]) for n in ok_numbers]
                try:
                    res = self.role("CodeVerify").verify(scene, items)
                except ModelReplyError as exc:
                    budget.used += int(self._paid("CodeVerify"))
                    res = CodeVerifyResult({}, Evidence(summary=f"no usable answer: {exc}"))
                budget.spend(res.evidence)
                wrong = [n for n, j in res.verdicts.items() if j.ok is False]
                for n in wrong:
                    failing[n] = [
                        f"block {n}: {res.verdicts[n].reason or 'the reviewer found it wrong'}"
                    ]
                trace.add(
                    "R_code",
                    "CodeVerify",
                    cfg.role_backend("CodeVerify"),
                    res.evidence,
                    ok_numbers,
                    "ok" if not wrong else f"wrong: {wrong}",
                )
            elif ok_numbers:
                # no room for the model's review and a correction: the exact static
                # conformance check stands in for it
                budget.skipped.append("CodeVerify")
                conformance = True
                strict = check_blocks(blocks, scene.objects, expected)
                for b in strict.blocks:
                    if b.issues and (b.index + 1) not in failing:
                        failing[b.index + 1] = [str(i) for i in b.issues]
                trace.add(
                    "R_code",
                    "CodeVerify",
                    "static",
                    Evidence(
                        summary="the model's review is skipped (call budget); " + strict.summary()
                    ),
                    ok_numbers,
                    "ok" if strict.ok else f"{len(strict.failing())} failing block(s)",
                )
        if failing:
            blocks = self._correct_code(scene, steps, blocks, failing, budget, trace, conformance)
        final = check_blocks(blocks, scene.objects, expected if conformance else None)
        plan_doc.code_issues = [str(i) for i in final.issues]
        return blocks

    def _correct_code(
        self,
        scene: Scene,
        steps: list[PlanStep],
        blocks: list[str],
        failing: dict[int, list[str]],
        budget: CallBudget,
        trace: Trace,
        conformance: bool,
    ) -> list[str]:
        cfg = self.config
        blocks = list(blocks)
        fixes = [
            CodeFix(n, steps[n - 1], blocks[n - 1], tuple(failing[n])) for n in sorted(failing)
        ]
        backend = cfg.role_backend("CorrectCode")
        if self._paid("CorrectCode", backend) and not budget.allows():
            budget.skipped.append("CorrectCode")
            backend = "compiler"
        try:
            res = self.role("CorrectCode", backend).correct(scene, fixes)
        except ModelReplyError as exc:  # the compiler below stands in for every block
            budget.used += int(self._paid("CorrectCode", backend))
            res = CodeResult({}, Evidence(summary=f"no usable answer: {exc}"))
        budget.spend(res.evidence)
        candidate = list(blocks)
        for n, code in res.blocks.items():
            candidate[n - 1] = code
        expected = [s.atomic() for s in steps]
        check = check_blocks(candidate, scene.objects, expected if conformance else None)
        still = {b.index + 1 for b in check.blocks if b.issues} & set(failing)
        changed = []
        for f in fixes:
            if f.number in res.blocks and f.number not in still and res.blocks[f.number] != f.block:
                changed.append(f"block {f.number}: corrected ({'; '.join(f.errors)[:200]})")
        trace.add(
            "R_code",
            "CorrectCode",
            backend,
            res.evidence,
            [f.number for f in fixes],
            "fixed" if not still else f"still failing: {sorted(still)}",
            changed,
        )
        blocks = [candidate[i] if (i + 1) not in still else blocks[i] for i in range(len(blocks))]
        if still:
            compiled = compile_steps([steps[n - 1].atomic() for n in sorted(still)])
            for n, code in zip(sorted(still), compiled, strict=True):
                blocks[n - 1] = code
            trace.add(
                "R_code",
                "CorrectCode",
                "compiler",
                Evidence(
                    summary="the correction did not pass the static check; compiled from the plan"
                ),
                sorted(still),
                "recompiled",
                [f"block {n}: recompiled from the plan" for n in sorted(still)],
            )
        return blocks

    def _paid(self, role: str, backend: str | None = None) -> bool:
        """Does this role's implementation call a model (and so count against the budget)?"""
        return bool(getattr(self.role(role, backend), "calls_model", False))


# --------------------------------------------------------------------------------------------


def _spatially_consistent(step: PlanStep, sv: SpatialVerdict) -> bool:
    acts = step.atomic()
    if sv.relation is None:
        return False
    if sv.relation != acts[-1].rel:
        return False
    if sv.reference is not None and sv.subject is not None:
        pair = (sv.subject, sv.reference)
        if pair not in ((acts[0].obj, acts[-1].obj), (acts[-1].obj, acts[0].obj)):
            return False
        if pair == (acts[-1].obj, acts[0].obj):
            return False  # the relation was stated the other way round
    elif sv.reference is not None and sv.reference != acts[-1].obj:
        return False
    return True


def _spatial_reason(step: PlanStep, sv: SpatialVerdict) -> str:
    acts = step.atomic()
    if sv.relation is None:
        return "spatial check: no relation observed" + (
            f" ({'; '.join(sv.problems)})" if sv.problems else ""
        )
    said = (
        f"the {sv.subject or acts[0].obj} is {sv.relation.prose} the {sv.reference or acts[-1].obj}"
    )
    return f"spatial check: {said}, the plan says {acts[-1].rel.prose if acts[-1].rel else '?'} the {acts[-1].obj}"


def _apply_correction(
    r: StepRecord, flag: PlanFlag, corr: ParsedStep | None
) -> tuple[PlanStep | None, CorrectionRecord]:
    if corr is not None and corr.ok:
        return corr.step, CorrectionRecord(by="CorrectPlan")
    note = ""
    if corr is not None:
        note = "CorrectPlan's answer was rejected: " + "; ".join(corr.problems)
    elif flag.number:
        note = "CorrectPlan gave no answer for this step"
    sv, step = flag.spatial, r.proposed
    if step is not None and is_pick_place(step) and sv is not None and sv.relation is not None:
        acts = step.atomic()
        subject = sv.subject or acts[0].obj
        reference = sv.reference or acts[-1].obj
        if subject == acts[0].obj and reference is not None and reference != subject:
            fixed = PlanStep.pick_place(
                str(acts[0].obj), reference, sv.relation, step.frames, step.explanation
            )
            return fixed, CorrectionRecord(
                by="SpatialVerify", note=note + "; used the observed relation"
            )
    tv = flag.temporal
    if tv is not None and tv.observed is not None:
        obs = tv.observed.model_copy(
            update={"frames": step.frames if step is not None else tv.observed.frames}
        )
        return obs, CorrectionRecord(by="TemporalVerify", note=note + "; used the observed action")
    if step is None:
        return None, CorrectionRecord(by="none", note=note + "; the rejected step is dropped")
    return step, CorrectionRecord(by="none", note=note + "; the step is kept")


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


class ImitateSample:
    """A picklable ``bench run`` sample function: runs the pipeline on one benchmark sample's
    video with **only** its ``object_list`` and returns ``(model calls not served by the cache,
    cost in USD)``.  ``extractor`` (a module-level function, to stay picklable) replaces keyframe
    extraction."""

    def __init__(self, config: PipelineConfig, extractor: KeyframeExtractor | None = None) -> None:
        self.config = config
        self.extractor = extractor

    def __call__(self, sample: Any, out_dir: Path) -> tuple[int, float]:
        video = getattr(sample, "video", None)
        if video is None:
            raise ConfigError(f"{getattr(sample, 'key', sample)}: the sample has no video")
        objects = list(sample.task.object_list)
        pipe = Pipeline(self.config, extractor=self.extractor)
        res = imitate(video, objects, out_dir, pipeline=pipe)
        u = res.trace.usage
        return u.calls - u.cached_calls, u.cost_usd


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
    try:
        res = pipe.run(video, objects, keyframes, keyframes_final, keyframe_dir=out / "keyframes")
    except LongvilError:
        trace = pipe.last_trace
        if trace is not None:
            write_run_files(out, trace=trace)
        raise
    kf_dir = out / "keyframes"
    extracted = {p.stem: p for p in sorted(kf_dir.glob("*"))} if kf_dir.is_dir() else {}
    res.keyframe_outputs = {**write_outputs(res, out), **extracted}
    return res


__all__ = [
    "CallBudget",
    "ImitateSample",
    "ImitationResult",
    "Pipeline",
    "check_objects",
    "imitate",
    "read_object_list",
    "segment_of",
    "step_changes",
    "write_outputs",
]
