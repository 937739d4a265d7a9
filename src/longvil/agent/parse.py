"""Reading model replies: JSON when the model gave it, the paper's sentences when it did not.

Every parser takes the reply text (and the JSON the backend extracted, if any) plus the object
list, and returns typed values.  Object mentions are normalised to the object list by
:func:`longvil.names.resolve_mention` (``"the green cuboid"``, ``"purple triangular prism"`` →
``purple triangularprism``; a unique colour/shape match such as ``"the green block"`` → ``green
cuboid``); a mention that matches nothing, or more than one object, is **rejected** — the step
carries the problem and never reaches a program.

Accepted sentence forms (case, articles, list markers and Markdown emphasis do not matter)::

    A hand picks up the green cuboid and then places it to the left of the red cylinder. (Frames 43,75) [reason]
    A hand opens the drawer. (Frame 9) [No spatial relationship reasoning is needed for drawer actions.]
    Pick up the banana and place it into the white bowl.
"""

from __future__ import annotations

import ast
import itertools
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from longvil.agent.roles import Label as Label
from longvil.agent.roles import ParsedStep as ParsedStep
from longvil.domain import (
    Action,
    ObjectKind,
    PlanStep,
    Relation,
    find_relation_phrase,
    object_kind,
    parse_relation,
)
from longvil.errors import ModelReplyError
from longvil.names import resolve_mention as resolve_mention
from longvil.names import unknown_object
from longvil.vlm.base import extract_json

# --------------------------------------------------------------------------------------------
# Plan steps


_LIST_MARKER_RE = re.compile(
    r"^\s*(?:[-*•>]+|\d+[.)]|step\s*\d+\s*[:.)-]|action\s*\d+\s*[:.)-])\s*", re.I
)
_FRAMES_RE = re.compile(r"\(\s*(?:key\s*)?frames?\s*:?\s*([0-9][0-9,\s\-–]*?)\s*\)", re.I)
_REASON_RE = re.compile(r"\[([^\[\]]*)\]\s*$")
_PICK_RE = re.compile(
    r"^(?:(?:a|the)\s+(?:human\s+|person'?s?\s+|left\s+|right\s+)?hand\s+|(?:the\s+)?(?:person|human|robot|user)\s+)?"
    r"(?:picks?|picked|picking)\s+up\s+(?P<obj>.+?)\s*,?\s+and\s+(?:then\s+)?"
    r"(?:places?|placed|placing|puts?|putting|sets?|setting|drops?|dropped|moves?|moved|stacks?|stacked|lays?)\s+"
    r"(?P<tail>.+)$",
    re.I,
)
_DRAWER_RE = re.compile(
    r"^(?:(?:a|the)\s+(?:human\s+|person'?s?\s+)?hand\s+|(?:the\s+)?(?:person|human|robot)\s+)?"
    r"(?P<verb>opens?|opened|opening|closes?|closed|closing|shuts?)\s+(?P<obj>.*?drawer)\b",
    re.I,
)
_FILLER_RE = re.compile(r"^(?:it|them|down|back|directly|carefully|gently|then)\b\s*", re.I)


def _clean_line(text: str) -> str:
    text = text.replace("**", "").replace("__", "").replace("`", "")
    text = _LIST_MARKER_RE.sub("", text.strip())
    return text.strip().strip("\"'“”").strip()


def _frames(text: str) -> list[int]:
    m = _FRAMES_RE.search(text)
    if not m:
        return []
    return [int(t) for t in re.findall(r"\d+", m.group(1))]


def _split_sentence(text: str) -> tuple[str, list[int], str]:
    """(action part, frames, reason) of a plan sentence."""
    text = _clean_line(text)
    reason = ""
    m = _REASON_RE.search(text)
    if m:
        reason = m.group(1).strip()
        text = text[: m.start()].rstrip()
    frames = _frames(text)
    head = _FRAMES_RE.split(text)[0] if frames else text
    head = head.strip().rstrip(".;:,").strip()
    return head, frames, reason


def _relation_and_reference(tail: str, obj_text: str) -> tuple[Relation | None, str, str | None]:
    """(relation, reference mention, problem) of the text after "places"."""
    t = tail.strip().rstrip(".")
    while True:
        nt = _FILLER_RE.sub("", t, count=1)
        if nt == t:
            break
        t = nt
    obj_words = [w for w in re.split(r"\s+", obj_text.strip()) if w]
    if obj_words and t.lower().startswith(obj_text.strip().lower()):
        t = t[len(obj_text.strip()) :].strip()
    elif (
        t.lower().startswith("the ")
        and obj_words
        and t.lower()[4:].startswith(obj_words[-1].lower())
    ):
        t = t[4 + len(obj_words[-1]) :].strip()
    found = find_relation_phrase(t)
    if found is None or found[1] != 0:
        what = t.split(" the ")[0] if " the " in t else t
        return (
            None,
            "",
            f"no spatial relation in {what!r} (expected one of: {', '.join(r.prose for r in Relation)})",
        )
    rel, _, end = found
    ref = t[end:].strip()
    m = re.match(r"^(?:the\s+)?(?:top|inside)\s+of\s+", ref, re.I)
    if m and rel in (Relation.TOP, Relation.INTO):
        ref = ref[m.end() :]
    if re.match(
        r"^and\s+(?:to\s+the\s+|in\s+|on\s+)?(?:left|right|front|behind|back|top)", ref, re.I
    ):
        return None, "", f"compound relation {t!r}: only one dominant relation is allowed"
    return rel, ref.strip().rstrip(".,;"), None


def parse_action_sentence(text: str, object_list: Sequence[str]) -> ParsedStep | None:
    """One plan sentence → :class:`ParsedStep`; ``None`` when the text is not an action sentence."""
    head, frames, reason = _split_sentence(text)
    m = _PICK_RE.match(head)
    if m:
        obj_text = m.group("obj").strip()
        rel, ref_text, problem = _relation_and_reference(m.group("tail"), obj_text)
        problems = [problem] if problem else []
        obj = resolve_mention(obj_text, object_list)
        if obj is None:
            problems.append(unknown_object(obj_text, object_list))
        ref = resolve_mention(ref_text, object_list) if ref_text else None
        if rel is not None and ref is None:
            problems.append(unknown_object(ref_text or "(nothing)", object_list))
        if obj is not None and ref is not None and obj == ref:
            problems.append(f"{obj!r} is placed relative to itself")
        mentions = {k: v for k, v in ((obj_text, obj), (ref_text, ref)) if v is not None and k}
        if problems or obj is None or ref is None or rel is None:
            return ParsedStep(text.strip(), None, tuple(problems), mentions)
        return ParsedStep(
            text.strip(), PlanStep.pick_place(obj, ref, rel, frames, reason), (), mentions
        )
    m = _DRAWER_RE.match(head)
    if m:
        verb = m.group("verb").lower()
        action = Action.open() if verb.startswith("open") else Action.close()
        drawer_text = m.group("obj")
        drawers = [o for o in object_list if object_kind(o) is ObjectKind.DRAWER]
        if not drawers:
            return ParsedStep(
                text.strip(),
                None,
                (f"there is no drawer in the object list ({', '.join(object_list)})",),
            )
        return ParsedStep(
            text.strip(), PlanStep.single(action, frames, reason), (), {drawer_text: drawers[0]}
        )
    return None


def candidate_lines(text: str) -> list[str]:
    """Lines of a reply that may hold one action each (blank lines and headings dropped)."""
    out = []
    for raw in text.replace("\\n", "\n").splitlines():
        line = raw.strip()
        if not line or line.startswith("#") or line.startswith("```"):
            continue
        out.append(line)
    return out


_ACTION_START_RE = re.compile(
    r"(?:\b(?:a|the)\s+(?:human\s+|person'?s?\s+)?hand\s+(?:picks?|opens?|closes?)\b"
    r"|(?<!hand )\bpick(?:s|ed)?\s+up\b|(?<!hand )\b(?:open|close)s?\s+the\s+(?:\w+\s+)?drawer)",
    re.I,
)


def _trim_segment(seg: str) -> str:
    """Drop list/quote debris around a sentence cut out of a line (``"['A hand ... .', "``)."""
    seg = seg.strip()
    while seg:
        last = seg[-1]
        if last in ",'\"“” \t" or (last == "]" and seg.count("[") < seg.count("]")):
            seg = seg[:-1]
        else:
            break
    return seg.strip()


def find_action_sentences(text: str) -> list[str]:
    """The action sentences of a free-text reply, in order: every ``A hand picks up …`` /
    ``A hand opens the drawer …`` / ``Pick up …`` sentence, several per line if need be."""
    sentences: list[str] = []
    for line in candidate_lines(text):
        starts = [m.start() for m in _ACTION_START_RE.finditer(line)]
        if not starts:
            continue
        for a, b in zip(starts, [*starts[1:], len(line)], strict=True):
            seg = _trim_segment(line[a:b])
            if "?" in re.split(r"[(\[]", seg, maxsplit=1)[0]:
                continue  # a question about an action ("Did a hand pick up ...?") is not one
            head = _split_sentence(seg)[0]
            if _PICK_RE.match(head) or _DRAWER_RE.match(head):
                sentences.append(seg)
    return sentences


def _field(item: Mapping[str, Any], *names: str) -> Any:
    for n in names:
        if n in item and item[n] not in (None, ""):
            return item[n]
    return None


def _as_frames(value: Any) -> list[int]:
    if value is None:
        return []
    if isinstance(value, (int, float)):
        return [int(value)]
    if isinstance(value, str):
        return [int(t) for t in re.findall(r"\d+", value)]
    if isinstance(value, Iterable):
        out = []
        for v in value:
            try:
                out.append(int(v))
            except (TypeError, ValueError):
                continue
        return out
    return []


def parse_action_item(item: Any, object_list: Sequence[str]) -> ParsedStep:
    """One JSON action (``{"type","object","relation","reference","frames","reason"}`` or
    ``{"sentence": ...}``) → :class:`ParsedStep`."""
    if isinstance(item, str):
        parsed = parse_action_sentence(item, object_list)
        if parsed is None:
            return ParsedStep(item, None, (f"not an action: {item[:120]!r}",))
        return parsed
    if not isinstance(item, Mapping):
        return ParsedStep(str(item), None, ("an action must be a JSON object or a sentence",))
    source = str(dict(item))
    kind = (
        str(_field(item, "type", "action", "op", "kind") or "")
        .lower()
        .replace("-", "_")
        .replace(" ", "_")
    )
    frames = _as_frames(_field(item, "frames", "frame", "keyframes"))
    reason = str(_field(item, "reason", "explanation", "justification", "evidence") or "")
    sentence = _field(item, "sentence", "description", "text")
    if kind in ("open", "open_drawer", "close", "close_drawer"):
        drawers = [o for o in object_list if object_kind(o) is ObjectKind.DRAWER]
        if not drawers:
            return ParsedStep(
                source, None, (f"there is no drawer in the object list ({', '.join(object_list)})",)
            )
        action = Action.open() if kind.startswith("open") else Action.close()
        return ParsedStep(source, PlanStep.single(action, frames, reason))
    obj_text = _field(item, "object", "obj", "picked", "picked_object", "manipulated_object")
    if obj_text is None and isinstance(sentence, str):
        parsed = parse_action_sentence(sentence, object_list)
        if parsed is None:
            return ParsedStep(source, None, (f"not an action: {sentence[:120]!r}",))
        if parsed.step is not None and (frames or reason):
            step = parsed.step.model_copy(
                update={
                    "frames": frames or parsed.step.frames,
                    "explanation": reason or parsed.step.explanation,
                }
            )
            return ParsedStep(source, step, parsed.problems, parsed.mentions)
        return parsed
    ref_text = _field(item, "reference", "ref", "reference_object", "target")
    rel_text = _field(item, "relation", "rel", "preposition", "spatial_relation")
    problems: list[str] = []
    obj = resolve_mention(str(obj_text), object_list) if obj_text is not None else None
    if obj is None:
        problems.append(unknown_object(str(obj_text or "(nothing)"), object_list))
    ref = resolve_mention(str(ref_text), object_list) if ref_text is not None else None
    if ref is None:
        problems.append(unknown_object(str(ref_text or "(nothing)"), object_list))
    rel: Relation | None = None
    try:
        rel = parse_relation(str(rel_text)) if rel_text is not None else None
    except ValueError:
        rel = None
    if rel is None:
        problems.append(
            f"unknown relation {rel_text!r} (expected one of: {', '.join(r.value for r in Relation)})"
        )
    if obj is not None and ref is not None and obj == ref:
        problems.append(f"{obj!r} is placed relative to itself")
    mentions = {str(k): v for k, v in ((obj_text, obj), (ref_text, ref)) if v is not None and k}
    if problems or obj is None or ref is None or rel is None:
        return ParsedStep(source, None, tuple(problems), mentions)
    return ParsedStep(source, PlanStep.pick_place(obj, ref, rel, frames, reason), (), mentions)


def _json_list(data: Any, *keys: str) -> list[Any] | None:
    if isinstance(data, list):
        return data
    if isinstance(data, Mapping):
        for k in keys:
            v = data.get(k)
            if isinstance(v, list):
                return v
    return None


_PLAN_KEYS = ("actions", "steps", "plan", "action_sequences", "action_list")


def parse_plan(
    text: str, data: Any, object_list: Sequence[str], role: str = "GetPlan"
) -> list[ParsedStep]:
    """A plan reply → its steps (rejected ones included, with their problems).

    JSON first (``{"actions": [...]}`` or a list); otherwise the action sentences of the text.
    Raises :class:`ModelReplyError` when the reply holds no action at all.
    """
    if data is None:
        data = extract_json(text)
    items = _json_list(data, *_PLAN_KEYS)
    if items is not None and all(isinstance(it, (Mapping, str)) for it in items):
        return [parse_action_item(it, object_list) for it in items]
    sentences = find_action_sentences(text)
    if not sentences:
        if re.search(r"\bno (?:actions?|manipulation)\b", text, re.I) and len(text) < 400:
            return []
        raise ModelReplyError(
            role, "the reply holds no JSON plan and no action sentence", text[:500]
        )
    out = []
    for s in sentences:
        parsed = parse_action_sentence(s, object_list)
        if parsed is not None:
            out.append(parsed)
    return out


# --------------------------------------------------------------------------------------------
# Verification replies


@dataclass(frozen=True)
class TemporalReply:
    label: Label
    explanation: str
    relation: Relation | None = None
    observed: ParsedStep | None = None
    problems: tuple[str, ...] = ()


@dataclass(frozen=True)
class SpatialReply:
    relation: Relation | None
    subject: str | None
    reference: str | None
    sentence: str
    problems: tuple[str, ...] = ()


_ANSWER_RE = re.compile(r"(?:query\s+)?answer\s*[:：]\s*[*_\s]*(yes|no|unclear)\b", re.I)
_LEADING_RE = re.compile(r"^\W*(yes|no|unclear)\b", re.I)
_SUGGEST_RE = re.compile(
    r"(?:most\s+likely|correct|actual|observed)\s+(?:spatial\s+)?relation(?:ship)?\s*(?:is|would\s+be|:)\s*[*\"'“`\s]*",
    re.I,
)


def _label(value: Any) -> Label | None:
    if isinstance(value, bool):
        return Label.YES if value else Label.NO
    if not isinstance(value, str):
        return None
    v = value.strip().lower().strip(".!*")
    if v in ("yes", "true", "consistent", "correct", "valid"):
        return Label.YES
    if v in ("no", "false", "inconsistent", "incorrect", "invalid"):
        return Label.NO
    if v in ("unclear", "uncertain", "unknown", "ambiguous"):
        return Label.UNCLEAR
    return None


def _suggested_relation(text: str) -> Relation | None:
    for m in _SUGGEST_RE.finditer(text):
        found = find_relation_phrase(text[m.end() : m.end() + 40])
        if found is not None and found[1] <= 2:
            return found[0]
    return None


def _relation_value(value: Any) -> Relation | None:
    if not isinstance(value, str) or not value.strip():
        return None
    try:
        return parse_relation(value)
    except ValueError:
        found = find_relation_phrase(value)
        return found[0] if found is not None and found[1] == 0 else None


def parse_temporal(text: str, data: Any, object_list: Sequence[str]) -> TemporalReply:
    """A TemporalVerify reply → label (Yes/No/Unclear), explanation, suggested relation, and the
    action the verifier says it saw.  A reply with no label is ``Unclear`` with a problem noted."""
    if (
        isinstance(data, Mapping)
        and _label(_field(data, "answer", "label", "verdict", "consistent")) is not None
    ):
        label = _label(_field(data, "answer", "label", "verdict", "consistent"))
        assert label is not None
        observed_item = _field(data, "observed_action", "observed", "action")
        observed = (
            parse_action_item(observed_item, object_list) if observed_item is not None else None
        )
        rel = _relation_value(_field(data, "relation", "suggested_relation", "correct_relation"))
        if rel is None and observed is not None and observed.step is not None:
            rel = observed.step.atomic()[-1].rel
        return TemporalReply(label, str(_field(data, "explanation", "reason") or ""), rel, observed)
    m = _ANSWER_RE.search(text) or _LEADING_RE.search(text)
    problems: tuple[str, ...] = ()
    if m is None:
        label = Label.UNCLEAR
        problems = ("the reply gives no Yes/No/Unclear answer",)
        explanation = text.strip()[:500]
    else:
        label = Label(m.group(1).lower())
        explanation = text[m.end() :].strip()
        explanation = re.sub(r"^explanation\s*[:：]\s*", "", explanation, flags=re.I).strip()[:1000]
    sentences = find_action_sentences(text)
    observed = None
    for s in sentences:
        p = parse_action_sentence(s, object_list)
        if p is not None:
            observed = p
            break
    rel = _suggested_relation(text)
    if (
        rel is None
        and label is not Label.YES
        and observed is not None
        and observed.step is not None
    ):
        rel = observed.step.atomic()[-1].rel
    return TemporalReply(label, explanation or text.strip()[:500], rel, observed, problems)


_SPATIAL_RE = re.compile(
    r"^(?:the\s+)?(?P<subj>.+?)\s+(?:is|are|was|sits|rests|lies|stands)\s+(?:now\s+|placed\s+|located\s+|positioned\s+|directly\s+|clearly\s+)*(?P<rest>.+)$",
    re.I,
)


def parse_spatial_sentence(sentence: str, object_list: Sequence[str]) -> SpatialReply:
    line = _clean_line(sentence).rstrip(".")
    m = _SPATIAL_RE.match(line)
    if m is None:
        return SpatialReply(
            None, None, None, sentence, (f"not a spatial statement: {sentence[:120]!r}",)
        )
    found = find_relation_phrase(m.group("rest"))
    if found is None or found[1] != 0:
        return SpatialReply(
            None, None, None, sentence, (f"no spatial relation in {sentence[:120]!r}",)
        )
    rel, _, end = found
    ref_text = m.group("rest")[end:].strip()
    ref_text = re.sub(r"^(?:the\s+)?(?:top|inside)\s+of\s+", "", ref_text, flags=re.I)
    ref_text = re.split(r"[,;(]|\s+and\s+|\s+which\s+|\s+because\s+", ref_text)[0].strip()
    subj = resolve_mention(m.group("subj"), object_list)
    ref = resolve_mention(ref_text, object_list)
    problems = []
    if subj is None:
        problems.append(unknown_object(m.group("subj"), object_list))
    if ref is None:
        problems.append(unknown_object(ref_text, object_list))
    return SpatialReply(rel, subj, ref, sentence.strip(), tuple(problems))


def parse_spatial(text: str, data: Any, object_list: Sequence[str]) -> SpatialReply:
    """A SpatialVerify reply → the observed relation of the manipulated object to the reference."""
    if isinstance(data, Mapping) and _field(data, "relation", "spatial_relation") is not None:
        return _spatial_item(data, object_list)
    lines = [ln for ln in candidate_lines(text) if find_relation_phrase(ln) is not None]
    for ln in lines:
        reply = parse_spatial_sentence(ln, object_list)
        if reply.relation is not None:
            return reply
    return SpatialReply(
        None, None, None, text.strip()[:300], ("the reply states no spatial relation",)
    )


def _spatial_item(item: Mapping[str, Any], object_list: Sequence[str]) -> SpatialReply:
    rel = _relation_value(_field(item, "relation", "spatial_relation"))
    subj_text = _field(item, "object", "subject", "manipulated_object")
    ref_text = _field(item, "reference", "reference_object", "ref")
    subj = resolve_mention(str(subj_text), object_list) if subj_text is not None else None
    ref = resolve_mention(str(ref_text), object_list) if ref_text is not None else None
    problems = []
    if rel is None:
        problems.append(f"unknown relation {_field(item, 'relation', 'spatial_relation')!r}")
    if subj_text is not None and subj is None:
        problems.append(unknown_object(str(subj_text), object_list))
    if ref_text is not None and ref is None:
        problems.append(unknown_object(str(ref_text), object_list))
    sentence = str(_field(item, "sentence", "explanation") or "")
    return SpatialReply(rel, subj, ref, sentence, tuple(problems))


def _step_number(item: Mapping[str, Any]) -> int | None:
    v = _field(item, "step", "index", "action", "id")
    try:
        return int(v) if v is not None and not isinstance(v, bool) else None
    except (TypeError, ValueError):
        return None


def _by_step(items: list[Any], steps: Sequence[int]) -> dict[int, Any]:
    """Map JSON items to the (1-based) step numbers asked about: by their ``step`` field, else by order."""
    out: dict[int, Any] = {}
    numbered = [it for it in items if isinstance(it, Mapping) and _step_number(it) in steps]
    if numbered and len(numbered) == len(items):
        for it in numbered:
            out[_step_number(it) or 0] = it
        return out
    for n, it in zip(steps, items, strict=False):
        out[n] = it
    return out


_SEGMENT_RE = re.compile(r"^\W*(?:step|action)\s*(\d+)\b", re.I | re.M)


def _text_segments(text: str, steps: Sequence[int]) -> dict[int, str]:
    """Split a batched free-text reply into per-step segments (``Step 2: ...`` headers, else
    ``Video Summary:`` / ``Query Answer:`` blocks in order)."""
    marks = [
        (int(m.group(1)), m.start()) for m in _SEGMENT_RE.finditer(text) if int(m.group(1)) in steps
    ]
    if marks:
        out: dict[int, str] = {}
        for (n, a), (_, b) in zip(marks, [*marks[1:], (0, len(text))], strict=True):
            out.setdefault(n, text[a:b])
        return out
    starts = [m.start() for m in re.finditer(r"(?im)^\W*video summary\s*:", text)]
    if len(starts) < 2:
        answers = list(_ANSWER_RE.finditer(text))
        if len(answers) >= 2:
            cuts = [0] + [a.end() for a in answers[:-1]]
            segs = [text[a:b] for a, b in zip(cuts, [*cuts[1:], len(text)], strict=True)]
            return dict(zip(steps, segs, strict=False))
        return {steps[0]: text} if steps else {}
    bounds = [*starts, len(text)]
    segs = [text[a:b] for a, b in itertools.pairwise(bounds)]
    return dict(zip(steps, segs, strict=False))


def parse_temporal_batch(
    text: str, data: Any, object_list: Sequence[str], steps: Sequence[int]
) -> dict[int, TemporalReply]:
    """A batched TemporalVerify reply → verdict per asked step (1-based); missing steps are left out."""
    items = _json_list(data, "verdicts", "results", "steps", "answers")
    if items is not None:
        return {n: parse_temporal("", it, object_list) for n, it in _by_step(items, steps).items()}
    return {
        n: parse_temporal(seg, None, object_list) for n, seg in _text_segments(text, steps).items()
    }


def parse_spatial_batch(
    text: str,
    data: Any,
    object_list: Sequence[str],
    steps: Sequence[int],
    pairs: Mapping[int, tuple[str, str]] | None = None,
) -> dict[int, SpatialReply]:
    """A batched SpatialVerify reply → observed relation per step.  Text replies are one sentence
    per step; a sentence is matched to the step whose (object, reference) it names, else by order."""
    items = _json_list(data, "relations", "results", "steps", "answers")
    if items is not None:
        return {
            n: _spatial_item(it, object_list)
            if isinstance(it, Mapping)
            else parse_spatial(str(it), None, object_list)
            for n, it in _by_step(items, steps).items()
        }
    segs = _text_segments(text, steps)
    if len(segs) > 1:
        return {n: parse_spatial(seg, None, object_list) for n, seg in segs.items()}
    replies = [
        r
        for r in (parse_spatial_sentence(ln, object_list) for ln in candidate_lines(text))
        if r.relation is not None
    ]
    out: dict[int, SpatialReply] = {}
    rest = list(replies)
    if pairs:
        for n in steps:
            want = pairs.get(n)
            for r in rest:
                if want is not None and (r.subject, r.reference) == want:
                    out[n] = r
                    rest.remove(r)
                    break
    for n in steps:
        if n not in out and rest:
            out[n] = rest.pop(0)
    return out


# --------------------------------------------------------------------------------------------
# Code replies

_BEGIN_END_RE = re.compile(r"<begin_code>\s*\n?(.*?)\n?\s*<end_code>", re.S | re.I)
_CODE_FENCE_RE = re.compile(r"```[ \t]*(?:python|py)?[ \t]*\n(.*?)```", re.S | re.I)


def _strip_markers(code: str) -> str:
    code = re.sub(r"</?(?:begin|end)_code>", "", code, flags=re.I)
    lines = [ln.strip() for ln in code.replace("\r\n", "\n").split("\n")]
    return "\n".join(ln for ln in lines if ln)


def _literal_list(text: str) -> list[str] | None:
    """A Python/JSON list literal of strings in the text (read with ``ast.literal_eval``, which
    evaluates literals only — nothing is executed)."""
    start = text.find("[")
    while start != -1:
        depth, i, quote = 0, start, ""
        while i < len(text):
            c = text[i]
            if quote:
                if c == "\\":
                    i += 1
                elif c == quote:
                    quote = ""
            elif c in "\"'":
                quote = c
            elif c == "[":
                depth += 1
            elif c == "]":
                depth -= 1
                if depth == 0:
                    break
            i += 1
        if depth == 0 and i < len(text):
            try:
                value = ast.literal_eval(text[start : i + 1])
            except (ValueError, SyntaxError, MemoryError, RecursionError):
                value = None
            if isinstance(value, list) and value and all(isinstance(v, str) for v in value):
                return [str(v) for v in value]
        start = text.find("[", start + 1)
    return None


def extract_code_blocks(text: str, data: Any = None) -> list[str]:
    """Code blocks of a reply: JSON (``{"blocks": [...]}``, ``{"code": [...]}``), a list literal of
    strings, ``<begin_code>…<end_code>`` segments, fenced code, or the whole text."""
    if data is None:
        data = extract_json(text)
    items = _json_list(data, "blocks", "code", "programs", "corrections")
    if items is not None:
        out = []
        for it in items:
            if isinstance(it, str):
                out.append(_strip_markers(it))
            elif isinstance(it, Mapping) and isinstance(
                _field(it, "code", "block", "program"), str
            ):
                out.append(_strip_markers(str(_field(it, "code", "block", "program"))))
        if out:
            return out
    if isinstance(data, Mapping) and isinstance(_field(data, "code", "program"), str):
        return [_strip_markers(str(_field(data, "code", "program")))]
    segs = _BEGIN_END_RE.findall(text)
    if segs:
        return [_strip_markers(s) for s in segs]
    lit = _literal_list(text)
    if lit is not None:
        return [_strip_markers(s) for s in lit]
    fenced = _CODE_FENCE_RE.findall(text)
    if fenced:
        return [_strip_markers(s) for s in fenced]
    body = _strip_markers(text)
    return [body] if body else []


def numbered_code_blocks(text: str, data: Any = None) -> dict[int, str]:
    """Code blocks keyed by the (1-based) block number a JSON reply gives them; ``{}`` if none."""
    if data is None:
        data = extract_json(text)
    items = _json_list(data, "blocks", "code", "corrections")
    out: dict[int, str] = {}
    for it in items or []:
        if isinstance(it, Mapping):
            n = _field(it, "block", "step", "index")
            code = _field(it, "code", "program")
            if isinstance(code, str) and n is not None and not isinstance(n, bool):
                try:
                    out[int(n)] = _strip_markers(code)
                except (TypeError, ValueError):
                    continue
    return out


def split_program(text: str) -> list[str]:
    """Cut one program into blocks after each ``place()``, ``open()`` or ``close()`` line."""
    blocks: list[list[str]] = [[]]
    for ln in _strip_markers(text).split("\n"):
        blocks[-1].append(ln)
        if re.fullmatch(r"(?:place|open|close)\(\s*\)\s*;?", ln.strip()):
            blocks.append([])
    if not blocks[-1]:
        blocks.pop()
    return ["\n".join(b) for b in blocks]


@dataclass(frozen=True)
class CodeVerdict:
    ok: bool | None  # None: the reply said nothing about this block
    reason: str


_CHECK_RE = re.compile(r"(✅|❌|\bcorrect\b|\bincorrect\b|\berror\b)", re.I)


def parse_code_verdicts(text: str, data: Any, n_blocks: int) -> list[CodeVerdict]:
    """A CodeVerify reply → one verdict per block (``{"verdicts": [{"block", "correct", "reason"}]}``,
    or the upstream ``[Code Analysis]: ✅ / ❌ reason`` lines in order)."""
    items = _json_list(data, "verdicts", "results", "blocks")
    out = [CodeVerdict(None, "") for _ in range(n_blocks)]
    if items is not None:
        mapped = _by_step(items, list(range(1, n_blocks + 1)))
        for n, it in mapped.items():
            if isinstance(it, Mapping):
                label = _label(_field(it, "correct", "ok", "answer", "verdict", "label"))
                ok = None if label is None else label is Label.YES
                out[n - 1] = CodeVerdict(ok, str(_field(it, "reason", "explanation") or ""))
        return out
    analyses = [
        ln
        for ln in candidate_lines(text)
        if "code analysis" in ln.lower() or ln.lstrip("-* ").startswith(("✅", "❌"))
    ]
    if not analyses:
        analyses = [
            ln
            for ln in candidate_lines(text)
            if re.match(r"^\W*(?:block|code)\s*\d+\s*[:.-]", ln, re.I)
        ]
    for i, ln in enumerate(analyses[:n_blocks]):
        body = re.sub(r"^.*?code analysis\]?\s*[:：]\s*", "", ln, flags=re.I)
        if "❌" in body or re.search(r"\b(?:no|incorrect|wrong|error|mismatch)\b", body, re.I):
            ok = False
        elif "✅" in body or re.search(r"\b(?:yes|correct|correctly)\b", body, re.I):
            ok = True
        else:
            ok = None
        out[i] = CodeVerdict(ok, body.replace("❌", "").replace("✅", "").strip())
    return out
