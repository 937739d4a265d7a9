"""Why a run planned nothing, in a few words for stderr (the whole story is in ``trace.json``).

A run that ends with zero steps is almost always the user's to fix: the object list names
things the model did not mention, or things the vision backend cannot find in the picture.
Exit 0 with an empty program and nothing said would hide that (issue J item 18).
"""

from __future__ import annotations

from typing import Any

from longvil.agent.records import PlanDocument, Trace

#: How many reasons are printed; the rest are counted.
MAX_REASONS = 4


def _entry_reasons(entry: dict[str, Any]) -> list[str]:
    evidence = entry.get("evidence") or {}
    notes = evidence.get("notes") if isinstance(evidence, dict) else None
    out = [str(n) for n in notes or [] if isinstance(n, str)]
    if entry.get("error"):
        out.append(str(entry["error"]))
    return out


def empty_plan_warning(plan: PlanDocument, trace: Trace) -> str | None:
    """One line when ``plan`` has no final step, with the reasons the run recorded; else None."""
    if plan.final:
        return None
    reasons: list[str] = []
    for step in plan.steps:
        reasons += [f"step {step.number}: {p}" for p in step.problems]
    for entry in trace.model_dump(mode="json").get("entries", []):
        if entry.get("role") == "GetPlan":
            reasons += _entry_reasons(entry)
    reasons = list(dict.fromkeys(reasons))  # once each, in order
    head = f"no step was planned from the video for the objects {', '.join(plan.objects)}"
    if not reasons:
        return f"{head} (see trace.json)"
    shown = "; ".join(reasons[:MAX_REASONS])
    more = f"; {len(reasons) - MAX_REASONS} more" if len(reasons) > MAX_REASONS else ""
    return f"{head}: {shown}{more} (trace.json has the details)"
