"""``longvil report``: one self-contained HTML page for one or more benchmark runs.

Paper-style tables (level × condition, one row per method), EMA and SMS against task horizon as a
plot, the by-class breakdown, the worst samples linked to their run reports, and each run's record.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from longvil.bench import html as H
from longvil.bench.dataset import BenchSample
from longvil.bench.metrics import METRICS, Evaluation, aggregate, evaluate
from longvil.bench.report import PAPER_LEVELS
from longvil.bench.runner import FAILURE_FILE, RUN_FILE
from longvil.io_utils import atomic_write_text


@dataclass
class Method:
    name: str
    pred: Path
    strict: Evaluation
    official: Evaluation


def _fmt(v: Any, digits: int = 4) -> str:
    return "–" if v is None else f"{float(v):.{digits}f}"


def _levels(methods: Sequence[Method]) -> list[str]:
    present = {str(s.level) for m in methods for s in m.strict.samples}
    return list(PAPER_LEVELS) + sorted(present - set(PAPER_LEVELS), key=int)


def level_condition_table(methods: Sequence[Method], mode: str) -> str:
    levels = _levels(methods)
    groups = [f"Level {lvl}" for lvl in levels] + ["Total"]
    header = [
        [("Method", 1), ("Condition", 1)] + [(g, len(METRICS)) for g in groups],
        [("", 1), ("", 1)] + [(m, 1) for _ in groups for m in METRICS],
    ]
    digits = 3 if mode == "official" else 4
    rows: list[list[object]] = []
    for m in methods:
        ev = m.strict if mode == "strict" else m.official
        conds = sorted({s.condition for s in ev.samples})
        for cond in [*conds, "all"] if len(conds) > 1 else conds:
            subset = [s for s in ev.samples if cond in ("all", s.condition)]
            row: list[object] = [m.name, cond]
            for lvl in levels:
                agg = aggregate([s for s in subset if str(s.level) == lvl], ev.mode)
                row += [_fmt(agg[k], digits) for k in METRICS]
            agg = aggregate(subset, ev.mode)
            row += [_fmt(agg[k], digits) for k in METRICS]
            rows.append(row)
    return H.table(header, rows, left_cols=2)


def class_table(methods: Sequence[Method]) -> str:
    classes = sorted({s.task_class for m in methods for s in m.strict.samples})
    header = [
        [("Method", 1)] + [(c, len(METRICS)) for c in classes],
        [("", 1)] + [(k, 1) for _ in classes for k in METRICS],
    ]
    rows = []
    for m in methods:
        row: list[object] = [m.name]
        for c in classes:
            agg = aggregate([s for s in m.strict.samples if s.task_class == c], "strict")
            row += [_fmt(agg[k]) for k in METRICS]
        rows.append(row)
    return H.table(header, rows)


def horizon_plot(methods: Sequence[Method]) -> bytes:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, metric in zip(axes, ("EMA", "SMS"), strict=True):
        for m in methods:
            by_h: dict[int, list[float]] = {}
            for s in m.strict.samples:
                by_h.setdefault(s.horizon, []).append(float(getattr(s, metric)))
            hs = sorted(by_h)
            ax.plot(hs, [sum(by_h[h]) / len(by_h[h]) for h in hs], marker="o", label=m.name)
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
        ax.set_xlabel("task horizon (atomic actions)")
        ax.set_title(f"{metric} (strict)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean score")
    axes[1].legend(loc="lower left", fontsize=8)
    return H.figure_png(fig)


def worst_samples(m: Method, out_dir: Path, n: int = 12) -> str:
    ranked = sorted(
        m.strict.samples, key=lambda s: (s.SMS or 0.0, s.EMA or 0.0, s.FSA or 0.0, s.id)
    )
    rows, classes = [], []
    for s in ranked[:n]:
        key = f"{s.id}_{s.condition}"
        run_report = m.pred / key / "report.html"
        link = H.esc(key)
        if run_report.is_file():
            href = os.path.relpath(run_report, out_dir)
            link = f'<a href="{H.esc(href)}">{H.esc(key)}</a>'
        rows.append(
            [
                link,
                s.level,
                s.horizon,
                _fmt(s.EMA, 2),
                _fmt(s.FSA, 2),
                _fmt(s.SMS, 3),
                H.esc(s.status),
                H.esc(s.detail[:200]),
            ]
        )
        classes.append("bad" if s.status != "ok" or (s.SMS or 0) < 0.5 else "")
    return H.table(
        ["sample", "level", "T", "EMA", "FSA", "SMS", "status", "detail"], rows, classes, raw=True
    )


def run_record(pred: Path) -> str:
    path = pred / RUN_FILE
    parts = []
    if path.is_file():
        try:
            rec = json.loads(path.read_text(encoding="utf-8"))
            parts.append(f"<pre>{H.esc(json.dumps(rec, indent=2)[:4000])}</pre>")
        except (OSError, json.JSONDecodeError):
            parts.append('<p class="muted">run.json unreadable</p>')
    fails = sorted(pred.glob(f"*/{FAILURE_FILE}"))
    if fails:
        rows = []
        for f in fails:
            try:
                err = json.loads(f.read_text(encoding="utf-8")).get("error", "")
            except (OSError, json.JSONDecodeError):
                err = "unreadable failure record"
            rows.append([f.parent.name, err])
        parts.append(
            f"<p>{len(fails)} failed sample(s):</p>"
            + H.table(["sample", "error"], rows, left_cols=2)
        )
    return "\n".join(parts) or '<p class="muted">no run record</p>'


def run_method_name(pred: Path) -> str | None:
    """The method a ``bench run`` folder holds (``config.method`` of its ``run.json``), or
    ``None`` when the record is missing, unreadable or names none."""
    try:
        rec = json.loads((pred / RUN_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    config = rec.get("config") if isinstance(rec, dict) else None
    method = config.get("method") if isinstance(config, dict) else None
    return method if isinstance(method, str) and method.strip() else None


def default_run_names(preds: Sequence[Path]) -> list[str]:
    """Row names for prediction folders: each run's method (``longvil``, ``seedo``, ``gpt4v``)
    from its ``run.json``, else the folder name; a method that several folders share is told
    apart by the folder (``seedo (pred_a)``)."""
    methods = [run_method_name(Path(p)) for p in preds]
    names = [m or Path(p).name for m, p in zip(methods, preds, strict=True)]
    out = []
    for m, p, n in zip(methods, preds, names, strict=True):
        if m is not None and names.count(n) > 1:
            out.append(f"{m} ({Path(p).name if m != Path(p).name else p})")
        else:
            out.append(n)
    return out


def build_methods(
    samples: Sequence[BenchSample], preds: Sequence[tuple[str, Path]]
) -> list[Method]:
    return [
        Method(
            name,
            pred,
            evaluate(samples, pred, "strict", name),
            evaluate(samples, pred, "official", name),
        )
        for name, pred in preds
    ]


def render_benchmark_report(methods: Sequence[Method], data_root: Path, out: Path) -> str:
    out_dir = out.resolve().parent
    body = [
        f"<p>Benchmark <code>{H.esc(data_root)}</code>; {len(methods)} method(s). Strict metrics parse and interpret "
        "programs (every sample counts); official metrics reproduce the published evaluate.py "
        "(samples it drops are left out, as upstream does).</p>",
        "<h2>Strict metrics by level and condition</h2>",
        level_condition_table(methods, "strict"),
        "<h2>Official metrics by level and condition</h2>",
        level_condition_table(methods, "official"),
        "<h2>Scores against task horizon</h2>",
        H.img(horizon_plot(methods), "EMA and SMS against task horizon"),
        "<h2>By task class (strict)</h2>",
        class_table(methods),
    ]
    for m in methods:
        counts = ", ".join(f"{n} {k}" for k, n in sorted(m.strict.counts.items()))
        body += [
            f"<h2>{H.esc(m.name)}: worst samples</h2>",
            f'<p class="muted">{H.esc(m.pred)} — {H.esc(counts)}</p>',
            worst_samples(m, out_dir),
            f"<h3>{H.esc(m.name)}: run record</h3>",
            run_record(m.pred),
        ]
    return H.page(
        "LongVILBench report", "\n".join(body), subtitle=", ".join(m.name for m in methods)
    )


def write_benchmark_report(
    samples: Sequence[BenchSample], preds: Sequence[tuple[str, Path]], data_root: Path, out: Path
) -> list[Method]:
    methods = build_methods(samples, preds)
    atomic_write_text(out, render_benchmark_report(methods, data_root, out))
    return methods
