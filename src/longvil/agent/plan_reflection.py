"""R_plan (presets C, D): per step, TemporalVerify on its frame span and SpatialVerify on the
span's last frame (pick-and-place steps only); ``batched`` makes one call of each for all steps.
A step is flagged when the temporal check is not *yes*, the observed relation (or reference)
differs, or its proposal was rejected (an object outside the list, no relation).  **One**
CorrectPlan call repairs all flagged steps; a correction that cannot be used falls back to the
relation SpatialVerify observed, else the step stays (or, if it was rejected, is dropped).
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from longvil.agent.parse import Label, ParsedStep
from longvil.agent.records import CorrectionRecord, SpatialRecord, StepRecord, TemporalRecord
from longvil.agent.run_context import RunContext
from longvil.agent.steps import segment_of, step_changes
from longvil.agent.tools import (
    Evidence,
    PlanFlag,
    Scene,
    SpatialItem,
    SpatialResult,
    SpatialVerdict,
    TemporalItem,
    TemporalResult,
    TemporalVerdict,
    is_pick_place,
)
from longvil.domain import PlanStep
from longvil.errors import ModelReplyError


def reflect_plan(
    ctx: RunContext, scene: Scene, records: list[StepRecord], keyframes: Sequence[int]
) -> None:
    """R_plan: verify every step, then one CorrectPlan call for the flagged ones (in place)."""
    cfg = ctx.config
    count = scene.frames.frame_count
    t_items: list[TemporalItem] = []
    s_items: list[SpatialItem] = []
    for i, r in enumerate(records):
        if r.proposed is None:
            continue
        spans = [rec.proposed.frames if rec.proposed is not None else [] for rec in records]
        before = next((spans[j][-1] for j in range(i - 1, -1, -1) if spans[j]), None)
        after = next((spans[j][0] for j in range(i + 1, len(records)) if spans[j]), None)
        seg = segment_of(r.proposed, keyframes, count, cfg.keyframes.segment_frames, before, after)
        r.segment = seg
        if not seg:
            continue
        t_items.append(TemporalItem(r.number, r.proposed, seg))
        if is_pick_place(r.proposed):
            s_items.append(SpatialItem(r.number, r.proposed, seg[-1]))

    temporal, spatial = _verify(ctx, scene, t_items, s_items)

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
    role = ctx.role("CorrectPlan")
    result = ctx.budget.call(
        "CorrectPlan", ctx.paid("CorrectPlan"), lambda: role.correct(scene, plan, flags)
    )
    if result is None:
        evidence = Evidence(summary="skipped: the call budget is spent")
    elif isinstance(result, ModelReplyError):  # the model's fault: fall back, as for a bad answer
        evidence = Evidence(summary=f"no usable answer: {result}")
    else:
        corrections = result.corrections
        evidence = result.evidence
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
            "corrected" if changes and new is not None else ("rejected" if new is None else "kept")
        )
        changed_all += [f"step {flag.number}: {c}" for c in changes]
    ctx.trace.add(
        "R_plan",
        "CorrectPlan",
        backend,
        evidence,
        steps=[f.number for f in flags],
        verdict=f"{len([c for c in changed_all])} change(s)",
        changed=changed_all,
    )


def _verify(
    ctx: RunContext, scene: Scene, t_items: list[TemporalItem], s_items: list[SpatialItem]
) -> tuple[dict[int, TemporalVerdict], dict[int, SpatialVerdict]]:
    """TemporalVerify and SpatialVerify, per step (or batched), ``concurrency`` at a time; the
    calls the budget has no room for are skipped (taken before any runs)."""
    cfg = ctx.config
    budget = ctx.budget
    tv_role, sv_role = ctx.role("TemporalVerify"), ctx.role("SpatialVerify")
    tv_backend, sv_backend = (
        cfg.role_backend("TemporalVerify"),
        cfg.role_backend("SpatialVerify"),
    )
    if cfg.reflection.batched:
        t_groups = [t_items] if t_items else []
        s_groups = [s_items] if s_items else []
    else:
        t_groups = [[it] for it in t_items]
        s_groups = [[it] for it in s_items]
    jobs: list[tuple[str, list[Any]]] = [("T", g) for g in t_groups] + [("S", g) for g in s_groups]
    paid = {"T": ctx.paid("TemporalVerify"), "S": ctx.paid("SpatialVerify")}
    name = {"T": "TemporalVerify", "S": "SpatialVerify"}
    allowed = [
        (kind, g)
        for kind, g in jobs
        if budget.take(f"{name[kind]} step(s) {[i.number for i in g]}", paid[kind])
    ]

    def run(job: tuple[str, list[Any]]) -> TemporalResult | SpatialResult | ModelReplyError:
        kind, group = job
        try:
            if kind == "T":
                return tv_role.verify(scene, group)  # type: ignore[no-any-return]
            return sv_role.verify(scene, group)  # type: ignore[no-any-return]
        except ModelReplyError as exc:
            return exc

    from longvil.progress import progress_bar

    with ThreadPoolExecutor(
        max_workers=max(1, min(cfg.budget.concurrency, len(allowed) or 1))
    ) as pool:
        results = list(
            progress_bar(
                pool.map(run, allowed),
                total=len(allowed),
                desc="plan reflection",
                unit="call",
                enabled=ctx.progress,
                leave=False,
            )
        )
    temporal: dict[int, TemporalVerdict] = {}
    spatial: dict[int, SpatialVerdict] = {}
    for (kind, group), res in zip(allowed, results, strict=True):
        numbers = [it.number for it in group]
        budget.settle(paid[kind], res)  # an unusable answer counts: the call was made
        if isinstance(res, ModelReplyError):
            if kind == "T":
                for n in numbers:
                    temporal[n] = TemporalVerdict(n, Label.UNCLEAR, str(res), problems=(str(res),))
            else:
                for n in numbers:
                    spatial[n] = SpatialVerdict(n, None, None, None, "", (str(res),))
            ctx.trace.add(
                "R_plan",
                "TemporalVerify" if kind == "T" else "SpatialVerify",
                tv_backend if kind == "T" else sv_backend,
                steps=numbers,
                error=str(res),
            )
            continue
        if isinstance(res, TemporalResult):
            temporal.update(res.verdicts)
            verdict = ", ".join(f"{n}:{v.label.value}" for n, v in sorted(res.verdicts.items()))
            ctx.trace.add("R_plan", "TemporalVerify", tv_backend, res.evidence, numbers, verdict)
        else:
            spatial.update(res.verdicts)
            items = {it.number: it for it in group}
            verdict = ", ".join(
                f"{n}:{v.relation.value if v.relation else '?'}"
                f"{'' if _spatially_consistent(items[n].step, v) else ' (differs)'}"
                for n, v in sorted(res.verdicts.items())
                if n in items
            )
            ctx.trace.add("R_plan", "SpatialVerify", sv_backend, res.evidence, numbers, verdict)
    return temporal, spatial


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
