"""The seven roles over a vision-language model: prompts from the package files, JSON schemas,
replies read by :mod:`longvil.agent.parse` (their VLM comes from :mod:`longvil.harness.models`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from longvil.agent import parse
from longvil.agent.prompting import render
from longvil.agent.registry import (
    REGISTRY,
    BackendContext,
    Registry,
    RoleFactory,
    set_vlm_roles,
)
from longvil.agent.roles import (
    CallInfo,
    CodeFix,
    CodeItem,
    CodeJudgement,
    CodeResult,
    CodeVerifyResult,
    Evidence,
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
from longvil.domain import PlanStep, Relation
from longvil.harness.models import build_vlm as build_vlm
from longvil.harness.models import config_cache as config_cache
from longvil.harness.models import open_vlm as open_vlm
from longvil.vlm.base import ImagePart, Message, Part, TextPart, VLMReply, VLMRequest


def _schema_action() -> dict[str, Any]:
    return {
        "type": "object",
        "properties": {
            "type": {"type": "string", "enum": ["pick_place", "open_drawer", "close_drawer"]},
            "object": {"type": "string"},
            "relation": {"type": "string", "enum": [r.value for r in Relation]},
            "reference": {"type": "string"},
            "frames": {"type": "array", "items": {"type": "integer"}},
            "reason": {"type": "string"},
        },
        "required": ["type"],
    }


def _schema_list(key: str, item: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "object",
        "properties": {key: {"type": "array", "items": item}},
        "required": [key],
    }


SCHEMAS: dict[str, dict[str, Any]] = {
    "GetPlan": _schema_list("actions", _schema_action()),
    "TemporalVerify": _schema_list(
        "verdicts",
        {
            "type": "object",
            "properties": {
                "step": {"type": "integer"},
                "answer": {"type": "string", "enum": ["yes", "no", "unclear"]},
                "explanation": {"type": "string"},
                "relation": {"type": ["string", "null"]},
                "observed_action": {"type": ["object", "null"]},
            },
            "required": ["step", "answer"],
        },
    ),
    "SpatialVerify": _schema_list(
        "relations",
        {
            "type": "object",
            "properties": {
                "step": {"type": "integer"},
                "object": {"type": "string"},
                "reference": {"type": "string"},
                "relation": {"type": "string", "enum": [r.value for r in Relation]},
                "sentence": {"type": "string"},
            },
            "required": ["step", "relation"],
        },
    ),
    "CorrectPlan": _schema_list(
        "steps",
        {
            **_schema_action(),
            "properties": {"step": {"type": "integer"}, **_schema_action()["properties"]},
        },
    ),
    "GenerateCode": _schema_list(
        "blocks",
        {
            "type": "object",
            "properties": {"block": {"type": "integer"}, "code": {"type": "string"}},
            "required": ["block", "code"],
        },
    ),
    "CodeVerify": _schema_list(
        "verdicts",
        {
            "type": "object",
            "properties": {
                "block": {"type": "integer"},
                "correct": {"type": "boolean"},
                "reason": {"type": "string"},
            },
            "required": ["block", "correct"],
        },
    ),
    "CorrectCode": _schema_list(
        "blocks",
        {
            "type": "object",
            "properties": {"block": {"type": "integer"}, "code": {"type": "string"}},
            "required": ["block", "code"],
        },
    ),
}


class _VLMRole:
    """Common machinery: build a request from a prompt and images, call, record the call."""

    role = "chat"
    #: counts against the call budget (implementations that call a paid model set this)
    calls_model = True

    def __init__(self, ctx: BackendContext) -> None:
        self.vlm = ctx.vlm()
        self.config = ctx.config

    def _images(self, scene: Scene, frames: Sequence[int]) -> list[ImagePart]:
        out = []
        for f in frames:
            rgb = scene.frames.read(int(f))
            out.append(
                ImagePart.from_array(
                    rgb,
                    self.config.frames.max_side,
                    f"Frame {int(f)}",
                    self.config.frames.jpeg_quality,
                )
            )
        return out

    def _call(
        self,
        scene: Scene,
        user: str,
        images: Sequence[ImagePart],
        steps: Sequence[int] = (),
        **fields: Any,
    ) -> tuple[VLMReply, CallInfo]:
        prompt = render(self.role, scene.objects, **fields)
        parts: list[Part] = [TextPart(prompt.user)]
        if user:
            parts.append(TextPart(user))
        parts.extend(images)
        request = VLMRequest(
            messages=(Message.system(prompt.system), Message("user", tuple(parts))),
            role=self.role,
            json_schema=SCHEMAS.get(self.role),
            temperature=self.config.vlm.temperature,
            max_tokens=self.config.vlm.max_tokens,
            force_cache=self.config.vlm.force_cache,
            tags={"steps": ",".join(str(s) for s in steps)} if steps else {},
        )
        reply = self.vlm.complete(request)
        # the sampling the call was made with, in its trace entry (what a rerun must match)
        return reply, CallInfo.of(reply, request, self.vlm.endpoint, sampling=True)


class VLMGetPlan(_VLMRole):
    role = "GetPlan"

    def get_plan(self, scene: Scene, keyframes: Sequence[int]) -> PlanProposal:
        frames = sorted({int(k) for k in keyframes})
        reply, call = self._call(scene, "", self._images(scene, frames))
        steps = parse.parse_plan(reply.text, reply.json, scene.objects, self.role)
        rejected = [s for s in steps if not s.ok]
        summary = f"{len(steps)} step(s) proposed" + (
            f", {len(rejected)} rejected" if rejected else ""
        )
        return PlanProposal(
            steps,
            Evidence(
                summary=summary,
                data={"keyframes": frames, "format": "json" if reply.json is not None else "text"},
                calls=[call],
            ),
        )


def _claim(number: int, step: PlanStep, frames: Sequence[int]) -> str:
    label = "Frame" if len(frames) == 1 else "Frames"
    return f"Step {number} ({label} {', '.join(str(f) for f in frames)}): {step.description}"


class VLMTemporalVerify(_VLMRole):
    role = "TemporalVerify"

    def verify(self, scene: Scene, items: Sequence[TemporalItem]) -> TemporalResult:
        frames = sorted({f for it in items for f in it.frames})
        claims = "\n".join(_claim(it.number, it.step, it.frames) for it in items)
        numbers = [it.number for it in items]
        reply, call = self._call(scene, "", self._images(scene, frames), numbers, claims=claims)
        if len(items) == 1 and not _is_list_reply(reply.json, "verdicts"):
            parsed = {numbers[0]: parse.parse_temporal(reply.text, reply.json, scene.objects)}
        else:
            parsed = parse.parse_temporal_batch(reply.text, reply.json, scene.objects, numbers)
        verdicts: dict[int, TemporalVerdict] = {}
        for it in items:
            p = parsed.get(it.number)
            if p is None:
                verdicts[it.number] = TemporalVerdict(
                    it.number,
                    Label.UNCLEAR,
                    "the reply says nothing about this step",
                    problems=("no verdict for this step in the reply",),
                )
                continue
            observed = p.observed.step if p.observed is not None and p.observed.ok else None
            verdicts[it.number] = TemporalVerdict(
                it.number, p.label, p.explanation, p.relation, observed, p.problems
            )
        summary = ", ".join(f"step {n}: {v.label.value}" for n, v in sorted(verdicts.items()))
        return TemporalResult(
            verdicts, Evidence(summary=summary, data={"frames": frames}, calls=[call])
        )


def _is_list_reply(data: Any, key: str) -> bool:
    return isinstance(data, Mapping) and isinstance(data.get(key), list)


class VLMSpatialVerify(_VLMRole):
    role = "SpatialVerify"

    def verify(self, scene: Scene, items: Sequence[SpatialItem]) -> SpatialResult:
        frames = sorted({it.frame for it in items})
        questions = "\n".join(
            f"Step {it.number} (Frame {it.frame}): where is the {it.obj} relative to the {it.reference}?"
            for it in items
        )
        numbers = [it.number for it in items]
        reply, call = self._call(
            scene, "", self._images(scene, frames), numbers, questions=questions
        )
        pairs = {it.number: (it.obj, it.reference) for it in items}
        if len(items) == 1 and not _is_list_reply(reply.json, "relations"):
            parsed = {numbers[0]: parse.parse_spatial(reply.text, reply.json, scene.objects)}
        else:
            parsed = parse.parse_spatial_batch(
                reply.text, reply.json, scene.objects, numbers, pairs
            )
        verdicts: dict[int, SpatialVerdict] = {}
        for it in items:
            p = parsed.get(it.number)
            if p is None:
                verdicts[it.number] = SpatialVerdict(
                    it.number, None, None, None, "", ("no relation for this step in the reply",)
                )
                continue
            subject = p.subject or (it.obj if p.relation is not None and not p.problems else None)
            reference = p.reference or (
                it.reference if p.relation is not None and not p.problems else None
            )
            verdicts[it.number] = SpatialVerdict(
                it.number, p.relation, subject, reference, p.sentence, p.problems
            )
        summary = ", ".join(
            f"step {n}: {v.relation.value if v.relation else '?'}"
            for n, v in sorted(verdicts.items())
        )
        return SpatialResult(
            verdicts, Evidence(summary=summary, data={"frames": frames}, calls=[call])
        )


class VLMCorrectPlan(_VLMRole):
    role = "CorrectPlan"

    def correct(
        self, scene: Scene, plan: Sequence[PlanStep | None], flags: Sequence[PlanFlag]
    ) -> PlanCorrection:
        lines = []
        for i, s in enumerate(plan, start=1):
            lines.append(f"Step {i}: {s.sentence() if s is not None else '(rejected)'}")
        frames = sorted({f.frames[-1] for f in flags if f.frames})
        numbers = [f.number for f in flags]
        reply, call = self._call(
            scene,
            "",
            self._images(scene, frames),
            numbers,
            plan="\n".join(lines),
            flags="\n\n".join(f.describe() for f in flags),
        )
        corrections = _parse_corrections(reply.text, reply.json, scene.objects, numbers, len(plan))
        summary = (
            f"corrections for step(s) {', '.join(str(n) for n in sorted(corrections)) or 'none'}"
        )
        return PlanCorrection(
            corrections, Evidence(summary=summary, data={"frames": frames}, calls=[call])
        )


def _parse_corrections(
    text: str, data: Any, objects: Sequence[str], numbers: Sequence[int], plan_len: int
) -> dict[int, ParsedStep]:
    items = (
        data.get("steps") if isinstance(data, Mapping) else data if isinstance(data, list) else None
    )
    if isinstance(items, list):
        out: dict[int, ParsedStep] = {}
        numbered = all(isinstance(it, Mapping) and isinstance(it.get("step"), int) for it in items)
        if numbered:
            for it in items:
                n = int(it["step"])
                if n in numbers:
                    out[n] = parse.parse_action_item(it, objects)
            return out
        if len(items) == len(numbers):
            return {
                n: parse.parse_action_item(it, objects)
                for n, it in zip(numbers, items, strict=True)
            }
        if len(items) == plan_len:
            return {n: parse.parse_action_item(items[n - 1], objects) for n in numbers}
        return {}
    sentences = parse.find_action_sentences(text)
    steps = [
        p for p in (parse.parse_action_sentence(s, objects) for s in sentences) if p is not None
    ]
    if len(steps) == len(numbers):
        return dict(zip(numbers, steps, strict=True))
    if len(steps) == plan_len:
        return {n: steps[n - 1] for n in numbers}
    return {}


def _actions_text(steps: Sequence[tuple[int, PlanStep]]) -> str:
    return "\n".join(f"{n}. {s.description}" for n, s in steps)


def _blocks_from_reply(
    text: str, data: Any, numbers: Sequence[int], steps: Sequence[PlanStep]
) -> dict[int, str]:
    """Map a code reply to step numbers: numbered JSON, else blocks in order, else one program
    cut into blocks at each place()/open()/close()."""
    numbered = parse.numbered_code_blocks(text, data)
    if numbered:
        return {n: b for n, b in numbered.items() if n in numbers}
    blocks = parse.extract_code_blocks(text, data)
    if len(blocks) == len(numbers):
        return dict(zip(numbers, blocks, strict=True))
    pieces = parse.split_program("\n".join(blocks))
    if len(pieces) == len(numbers):
        return dict(zip(numbers, pieces, strict=True))
    return dict(zip(numbers, blocks, strict=False))


class VLMGenerateCode(_VLMRole):
    role = "GenerateCode"

    def generate(self, scene: Scene, steps: Sequence[PlanStep]) -> CodeResult:
        numbered = list(enumerate(steps, start=1))
        numbers = [n for n, _ in numbered]
        reply, call = self._call(scene, "", [], numbers, actions=_actions_text(numbered))
        blocks = _blocks_from_reply(reply.text, reply.json, numbers, steps)
        return CodeResult(
            blocks,
            Evidence(summary=f"{len(blocks)} block(s) for {len(steps)} step(s)", calls=[call]),
        )


class VLMCodeVerify(_VLMRole):
    role = "CodeVerify"

    def verify(self, scene: Scene, items: Sequence[CodeItem]) -> CodeVerifyResult:
        pairs = "\n\n".join(
            f"Block {it.number} — action: {it.step.description}\n<begin_code>\n{it.block}\n<end_code>"
            for it in items
        )
        reply, call = self._call(scene, "", [], [it.number for it in items], pairs=pairs)
        data = reply.json
        if isinstance(data, Mapping) and isinstance(data.get("verdicts"), list):
            # map by the block numbers the reply gives (they are the plan's step numbers)
            raw = [v for v in data["verdicts"] if isinstance(v, Mapping)]
            by_number = {int(v["block"]): v for v in raw if isinstance(v.get("block"), int)}
            if by_number and set(by_number) <= {it.number for it in items}:
                data = {"verdicts": [by_number.get(it.number, {}) for it in items]}
        verdicts = parse.parse_code_verdicts(reply.text, data, len(items))
        out = {
            it.number: CodeJudgement(it.number, v.ok, v.reason)
            for it, v in zip(items, verdicts, strict=True)
        }
        summary = ", ".join(
            f"block {n}: {'ok' if j.ok else 'wrong' if j.ok is False else '?'}"
            for n, j in sorted(out.items())
        )
        return CodeVerifyResult(out, Evidence(summary=summary, calls=[call]))


class VLMCorrectCode(_VLMRole):
    role = "CorrectCode"

    def correct(self, scene: Scene, fixes: Sequence[CodeFix]) -> CodeResult:
        items = "\n\n".join(
            f"Block {f.number} — action: {f.step.description}\n"
            f"<begin_code>\n{f.block}\n<end_code>\nErrors:\n"
            + "\n".join(f"- {e}" for e in f.errors)
            for f in fixes
        )
        numbers = [f.number for f in fixes]
        reply, call = self._call(scene, "", [], numbers, items=items)
        blocks = _blocks_from_reply(reply.text, reply.json, numbers, [f.step for f in fixes])
        return CodeResult(
            blocks, Evidence(summary=f"{len(blocks)} corrected block(s)", calls=[call])
        )


VLM_ROLE_CLASSES: dict[str, type[_VLMRole]] = {
    "GetPlan": VLMGetPlan,
    "TemporalVerify": VLMTemporalVerify,
    "SpatialVerify": VLMSpatialVerify,
    "CorrectPlan": VLMCorrectPlan,
    "GenerateCode": VLMGenerateCode,
    "CodeVerify": VLMCodeVerify,
    "CorrectCode": VLMCorrectCode,
}


def _vlm_factory(cls: type[_VLMRole]) -> RoleFactory:
    return lambda ctx: cls(ctx)


def register_vlm_backend(name: str, registry: Registry | None = None) -> None:
    """Register all seven VLM roles under ``name`` (the backend's VLM comes from the context)."""
    reg = registry or REGISTRY
    reg.register_backend(name, {role: _vlm_factory(cls) for role, cls in VLM_ROLE_CLASSES.items()})


set_vlm_roles(register_vlm_backend)  # a plug-in VLM provider's name is a backend on first use
