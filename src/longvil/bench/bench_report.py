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
from longvil.bench.metrics import Evaluation, aggregate, evaluate, metric_columns
from longvil.bench.report import PAPER_LEVELS
from longvil.bench.runner import FAILURE_FILE, RUN_FILE
from longvil.io_utils import atomic_write_text
from longvil.jsonio import read_json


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


def _columns(evals: Sequence[Evaluation]) -> list[str]:
    """The metric columns of ``evals`` (one mode): the registered metrics, an optional one
    (execution success) where some method's samples have it."""
    if not evals:
        return []
    return metric_columns([s for ev in evals for s in ev.samples], evals[0].mode)


def level_condition_table(methods: Sequence[Method], mode: str) -> str:
    """Level × condition, one row per method and condition; each group has the registered
    metrics and an ``n`` column: the samples its means average (official mode leaves out what
    upstream drops)."""
    levels = _levels(methods)
    groups = [f"Level {lvl}" for lvl in levels] + ["Total"]
    metrics = _columns([m.strict if mode == "strict" else m.official for m in methods])
    columns = [*metrics, "n"]
    header = [
        [("Method", 1), ("Condition", 1)] + [(g, len(columns)) for g in groups],
        [("", 1), ("", 1)] + [(m, 1) for _ in groups for m in columns],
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
                agg = aggregate([s for s in subset if str(s.level) == lvl], ev.mode, metrics)
                row += [_fmt(agg[k], digits) for k in metrics] + [agg["n"]]
            agg = aggregate(subset, ev.mode, metrics)
            row += [_fmt(agg[k], digits) for k in metrics] + [agg["n"]]
            rows.append(row)
    return H.table(header, rows, left_cols=2)


#: why a sample is not in an average, by status
LEFT_OUT_REASONS = {
    "undefined_upstream": "the published evaluate.py raises or never ends on them, so upstream "
    "drops them",
    "missing": "no Result.json; official mode leaves them out as upstream does (strict scores "
    "them 0)",
    "no_video": "the benchmark has no video for them and there is no prediction",
}


def left_out_note(methods: Sequence[Method], mode: str) -> str:
    """How many samples each method's ``mode`` averages leave out, and why (with the first few
    samples and upstream's reason)."""
    parts = []
    for m in methods:
        ev = m.strict if mode == "strict" else m.official
        out = [s for s in ev.samples if not s.counted]
        no_video = ev.counts.get("no_video", 0)
        if not out and not no_video:
            continue
        by_status: dict[str, list[str]] = {}
        for s in out:
            by_status.setdefault(s.status, []).append(
                f"{s.id}_{s.condition}" + (f" ({s.detail[:120]})" if s.detail else "")
            )
        items = []
        for status, keys in sorted(by_status.items()):
            shown = "; ".join(keys[:3]) + (f"; … {len(keys) - 3} more" if len(keys) > 3 else "")
            why = LEFT_OUT_REASONS.get(status, status)
            items.append(
                f"<li><b>{len(keys)} {H.esc(status)}</b>: {H.esc(why)} — {H.esc(shown)}</li>"
            )
        if no_video:
            items.append(
                f"<li><b>{no_video} no_video</b>: {H.esc(LEFT_OUT_REASONS['no_video'])}</li>"
            )
        total = len(out) + no_video
        parts.append(
            f"<p>{H.esc(m.name)}: {total} sample(s) left out of these averages:</p>"
            f"<ul>{''.join(items)}</ul>"
        )
    if not parts:
        return f'<p class="muted">Every sample is in the {H.esc(mode)} averages.</p>'
    return '<div class="left-out">' + "".join(parts) + "</div>"


def class_table(methods: Sequence[Method]) -> str:
    classes = sorted({s.task_class for m in methods for s in m.strict.samples})
    metrics = _columns([m.strict for m in methods])
    header = [
        [("Method", 1)] + [(c, len(metrics)) for c in classes],
        [("", 1)] + [(k, 1) for _ in classes for k in metrics],
    ]
    rows = []
    for m in methods:
        row: list[object] = [m.name]
        for c in classes:
            agg = aggregate([s for s in m.strict.samples if s.task_class == c], "strict", metrics)
            row += [_fmt(agg[k]) for k in metrics]
        rows.append(row)
    return H.table(header, rows)


#: marker and line style per method, so that methods with equal scores stay told apart
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
_DASHES = ("-", "--", "-.", ":")


def horizon_points(m: Method, metric: str) -> tuple[list[int], list[float], list[int]]:
    """Horizons, the mean strict ``metric`` at each, and how many samples each mean holds."""
    by_h: dict[int, list[float]] = {}
    for s in m.strict.samples:
        by_h.setdefault(s.horizon, []).append(float(getattr(s, metric)))
    hs = sorted(by_h)
    return hs, [sum(by_h[h]) / len(by_h[h]) for h in hs], [len(by_h[h]) for h in hs]


def horizon_plot(methods: Sequence[Method]) -> bytes:
    """:func:`horizon_figure` as PNG bytes."""
    return H.figure_png(horizon_figure(methods))


def horizon_figure(methods: Sequence[Method]) -> Any:
    """EMA and SMS against task horizon: integer ticks at the horizons present, every method
    with its own marker and dash, dodged sideways a little so that coinciding lines both show,
    and a lone point drawn large with its value written beside it."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    horizons = sorted({s.horizon for m in methods for s in m.strict.samples})
    width = 0.08 * (len(methods) - 1)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, metric in zip(axes, ("EMA", "SMS"), strict=True):
        labelled: set[tuple[int, float]] = set()  # one value label per point, however many share it
        for k, m in enumerate(methods):
            hs, means, ns = horizon_points(m, metric)
            dodge = (k / max(len(methods) - 1, 1) - 0.5) * width if len(methods) > 1 else 0.0
            xs = [h + dodge for h in hs]
            lone = len(hs) == 1
            ax.plot(
                xs,
                means,
                marker=_MARKERS[k % len(_MARKERS)],
                linestyle=_DASHES[k % len(_DASHES)],
                markersize=9 if lone else 6,
                linewidth=2.2 - 0.3 * (k % 3),
                alpha=0.9,
                label=m.name + (f" (one horizon, n={ns[0]})" if lone else ""),
            )
            if lone and (hs[0], round(means[0], 2)) not in labelled:
                labelled.add((hs[0], round(means[0], 2)))
                below = means[0] > 0.85  # keep the label inside the axes, clear of the title
                ax.annotate(
                    f"{means[0]:.2f}",
                    (hs[0], means[0]),
                    xytext=(0, -16 if below else 9),
                    textcoords="offset points",
                    ha="center",
                    fontsize=9,
                )
        if horizons and len(horizons) <= 20:
            ax.set_xticks(horizons)
        else:
            ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
        if horizons:
            ax.set_xlim(horizons[0] - 0.6, horizons[-1] + 0.6)
        ax.set_xlabel("task horizon (atomic actions)")
        ax.set_title(f"{metric} (strict)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean score")
    axes[1].legend(loc="best", fontsize=8)
    return fig


def worst_samples(m: Method, out_dir: Path, n: int = 12) -> str:
    ranked = sorted(
        m.strict.samples, key=lambda s: (s.SMS or 0.0, s.EMA or 0.0, s.FSA or 0.0, s.id)
    )
    metrics = _columns([m.strict])
    rows, classes = [], []
    for s in ranked[:n]:
        key = f"{s.id}_{s.condition}"
        run_report = m.pred / key / "report.html"
        link = H.esc(key)
        if run_report.is_file():
            href = os.path.relpath(run_report, out_dir)
            link = f'<a href="{H.esc(href)}">{H.esc(key)}</a>'
        cells = [_fmt(s.scores.get(k), 3 if k == "SMS" else 2) for k in metrics]
        rows.append([link, s.level, s.horizon, *cells, H.esc(s.status), H.esc(s.detail[:200])])
        classes.append("bad" if s.status != "ok" or (s.SMS or 0) < 0.5 else "")
    return H.table(["sample", "level", "T", *metrics, "status", "detail"], rows, classes, raw=True)


def _latest(rec: dict[str, Any]) -> dict[str, Any]:
    """The record of the latest invocation: ``run.json`` itself, or the last of its
    ``invocations`` when it keeps one per ``bench run``."""
    runs = rec.get("invocations")
    if isinstance(runs, list) and runs and isinstance(runs[-1], dict):
        return runs[-1]
    return rec


def _get(d: Any, *keys: str) -> Any:
    for k in keys:
        d = d.get(k) if isinstance(d, dict) else None
    return d


def run_settings(rec: dict[str, Any]) -> list[tuple[str, str]]:
    """The settings of a run that matter when comparing rows: method, backend, model,
    ablation, code generation, versions, revision (empty values left out)."""
    latest = _latest(rec)
    found = latest.get("config")
    cfg: dict[str, Any] = found if isinstance(found, dict) else {}
    pipe = _get(cfg, "pipeline") or {}
    vlm = _get(pipe, "vlm") or {}
    backend = str(pipe.get("backend") or "")
    roles = pipe.get("roles") or {}
    if roles and isinstance(roles, dict):
        backend += " (" + ", ".join(f"{k}={v}" for k, v in sorted(roles.items())) + ")"
    model = vlm.get("model") or vlm.get("preset") or ""
    if model and vlm.get("base_url"):
        model = f"{model} at {vlm['base_url']}"
    codegen = pipe.get("codegen") or ""
    if codegen and pipe.get("code_verify"):
        codegen = f"{codegen}, code verify {pipe['code_verify']}"
    versions = latest.get("versions") or {}
    rows = [
        ("method", str(cfg.get("method") or "")),
        ("backend", backend),
        ("model", str(model)),
        (
            "ablation",
            str(pipe.get("ablation") or "") if cfg.get("method", "longvil") == "longvil" else "",
        ),
        ("codegen", str(codegen)),
        (
            "temperature",
            "" if pipe.get("temperature") in (None, 0, 0.0) else str(pipe["temperature"]),
        ),
        (
            "versions",
            ", ".join(f"{k} {v}" for k, v in versions.items())
            if isinstance(versions, dict)
            else "",
        ),
        ("revision", str(latest.get("git_revision") or "")),
        ("command", " ".join(str(c) for c in latest.get("command") or [])),
    ]
    summary = latest.get("summary")
    if isinstance(summary, dict):
        rows.append(
            (
                "outcome",
                f"{summary.get('done', 0)} run, {summary.get('skipped_as_finished', 0)} already "
                f"finished, {summary.get('failed', 0)} failed; {summary.get('calls', 0)} model "
                f"call(s), ${float(summary.get('cost_usd', 0.0)):.4f}, "
                f"{float(summary.get('seconds', 0.0)):.0f} s",
            )
        )
    runs = rec.get("invocations")
    if isinstance(runs, list) and len(runs) > 1:
        rows.append(("invocations", f"{len(runs)} (the latest shown; all in the JSON below)"))
    return [(k, v) for k, v in rows if v]


def run_record(pred: Path) -> str:
    """The run's settings as a short table, its whole ``run.json`` folded below, and its
    failed samples."""
    path = pred / RUN_FILE
    parts = []
    if path.is_file():
        try:
            rec = read_json(path)
        except (OSError, ValueError):  # JsonInputError is a ValueError: deep, NaN, not JSON
            rec = None
        if isinstance(rec, dict):
            parts.append(
                H.table(["setting", "value"], run_settings(rec), left_cols=2)
                + f"<details><summary>{H.esc(RUN_FILE)} in full</summary>"
                f"<pre>{H.esc(json.dumps(rec, indent=2))}</pre></details>"
            )
        else:
            parts.append('<p class="muted">run.json unreadable</p>')
    fails = sorted(pred.glob(f"*/{FAILURE_FILE}"))
    if fails:
        rows = []
        for f in fails:
            try:
                data = read_json(f)
                err = data.get("error", "") if isinstance(data, dict) else ""
            except (OSError, ValueError):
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
        rec = read_json(pred / RUN_FILE)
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
        left_out_note(methods, "strict"),
        "<h2>Official metrics by level and condition</h2>",
        level_condition_table(methods, "official"),
        left_out_note(methods, "official"),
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
