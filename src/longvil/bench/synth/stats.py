"""The distribution of a synthetic benchmark: tasks per level and class, relations, lengths."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

from longvil.bench.synth.sampler import CLASSES, SynthTask
from longvil.domain import Op, Relation


def distribution(tasks: Sequence[SynthTask]) -> dict[str, Any]:
    """Counts a reader (and a test) can check against the paper's mix."""
    levels = sorted({t.level for t in tasks})
    per = {
        str(level): {
            c: sum(1 for t in tasks if t.level == level and t.task_class == c) for c in CLASSES
        }
        for level in levels
    }
    lengths = {str(level): [t.horizon for t in tasks if t.level == level] for level in levels}
    rel: Counter[str] = Counter()
    ops: Counter[str] = Counter()
    for t in tasks:
        for a in t.actions:
            ops[a.op.value] += 1
            if a.op is Op.PLACE and a.rel is not None:
                rel[a.rel.value] += 1
    n_actions = sum(t.horizon for t in tasks)
    return {
        "tasks": len(tasks),
        "actions": n_actions,
        "mean_actions": round(n_actions / len(tasks), 3) if tasks else 0.0,
        "per_level_class": per,
        "length_range": {k: [min(v), max(v)] for k, v in lengths.items() if v},
        "relations": {r.value: rel.get(r.value, 0) for r in Relation},
        "operations": {o.value: ops.get(o.value, 0) for o in Op},
        "drawer_tasks": sum(1 for t in tasks if "drawer" in t.object_list),
    }


def distribution_table(tasks: Sequence[SynthTask]) -> str:
    """The printed table: tasks per level × class, action counts, relation histogram."""
    d = distribution(tasks)
    short = {"blockmanipulation": "block", "tabletopcleanup": "cleanup", "vegetablesorting": "veg"}
    head = f"{'level':<7}" + "".join(f"{short[c]:>9}" for c in CLASSES) + f"{'total':>8}  actions"
    lines = [head, "-" * len(head)]
    for level, row in d["per_level_class"].items():
        total = sum(row.values())
        lo, hi = d["length_range"].get(level, [0, 0])
        lengths = [t.horizon for t in tasks if str(t.level) == level]
        mean = sum(lengths) / len(lengths) if lengths else 0.0
        lines.append(
            f"{level:<7}"
            + "".join(f"{row[c]:>9}" for c in CLASSES)
            + f"{total:>8}  {lo}–{hi}, mean {mean:.1f}"
        )
    col_tot = {c: sum(r[c] for r in d["per_level_class"].values()) for c in CLASSES}
    lines.append(
        f"{'all':<7}"
        + "".join(f"{col_tot[c]:>9}" for c in CLASSES)
        + f"{d['tasks']:>8}  {d['actions']} actions, mean {d['mean_actions']:.2f}"
    )
    rel_total = max(1, sum(d["relations"].values()))
    lines.append("")
    lines.append("relations (place actions):")
    for r, n in d["relations"].items():
        bar = "#" * round(40 * n / rel_total)
        lines.append(f"  {r:<7}{n:>6}  {bar}")
    ops = d["operations"]
    lines.append(
        f"operations: pick {ops['pick']}, place {ops['place']}, open {ops['open']}, "
        f"close {ops['close']}; tasks with the drawer: {d['drawer_tasks']}"
    )
    return "\n".join(lines) + "\n"
