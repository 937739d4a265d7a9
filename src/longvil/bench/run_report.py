"""``report.html`` for one imitate run: what the method saw, decided, corrected and produced.

Built from the files of a run folder (any of them may be missing — a baseline writes no
``plan.json``, a failed run only ``trace.json``): the keyframe strip with frame numbers, the speed
plot, the plan with every verdict and correction, the diff against the ground truth when the task
is known, the program, every tool call, and the execution video when present.  Images and video are
inlined, so the page is one self-contained file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from longvil.bench import html as H
from longvil.bench.dataset import TaskSample
from longvil.domain import Action
from longvil.io_utils import atomic_write_text
from longvil.jsonio import read_json

REPORT_FILE = "report.html"

#: under the keyframe strip: what its labels mean
STRIP_LEGEND = (
    '<p class="legend">Each tile is labelled with its frame number. '
    "<b>Frame N +</b>: a frame added by keyframe completion (between two keyframes further "
    "apart than Δ, the hand-visible frames nearest to one and two thirds of the gap); the "
    "others are minima of the hand's smoothed speed.</p>"
)


def _load(path: Path) -> Any:
    try:
        return read_json(path)
    except (OSError, ValueError):  # not JSON, nested too deeply, NaN: shown as absent
        return None


def _sentence(step: Any) -> str:
    """A plan step (as dumped in plan.json) in the paper's words."""
    if not step:
        return "—"
    from longvil.domain import PlanStep

    try:
        return PlanStep.model_validate(step).description
    except ValueError:
        return str(step)


def _tag_status(status: str) -> str:
    kind = {"verified": "ok", "kept": "info", "corrected": "unclear", "rejected": "no"}.get(
        status, "info"
    )
    return H.tag(status, kind)


def _tag_label(label: str | None) -> str:
    if not label:
        return '<span class="muted">–</span>'
    kind = {"yes": "ok", "no": "no", "unclear": "unclear"}.get(label.lower(), "info")
    return H.tag(label, kind)


def plan_section(plan: dict[str, Any]) -> str:
    rows, classes = [], []
    for st in plan.get("steps", []):
        temporal = st.get("temporal") or {}
        spatial = st.get("spatial") or {}
        corr = st.get("correction") or {}
        seg = st.get("segment") or []
        spatial_txt = ""
        if spatial:
            ok = spatial.get("consistent")
            spatial_txt = (
                _tag_label("yes" if ok else "no" if ok is False else "unclear")
                + " "
                + H.esc(
                    spatial.get("sentence")
                    or f"{spatial.get('subject')} {spatial.get('relation')} {spatial.get('reference')}"
                )
            )
        rows.append(
            [
                str(st.get("number", "")),
                H.esc(_sentence(st.get("proposed"))),
                H.esc(", ".join(str(f) for f in seg[:2]) + (" …" if len(seg) > 2 else "")),
                _tag_label(temporal.get("label"))
                + " "
                + H.esc(temporal.get("explanation", ""))[:300],
                spatial_txt,
                H.esc("; ".join(corr.get("changes", []))) if corr else "",
                H.esc(_sentence(st.get("final"))),
                _tag_status(st.get("status", "kept")),
            ]
        )
        classes.append("bad" if st.get("status") in ("rejected", "corrected") else "")
    head = ["#", "proposed", "frames", "temporal", "spatial", "correction", "final", "status"]
    body = H.table(head, rows, classes, left_cols=2, raw=True)
    issues = plan.get("code_issues") or []
    if issues:
        body += "<p><b>Unresolved code issues:</b> " + H.esc("; ".join(issues)) + "</p>"
    return body


def _actions_of_result(result: dict[str, Any]) -> list[Action]:
    from longvil.program.compile import actions_of_text
    from longvil.program.dsl import join_blocks

    code = result.get("code")
    blocks = [code] if isinstance(code, str) else [b for b in (code or []) if isinstance(b, str)]
    located, _ = actions_of_text(join_blocks(blocks))
    return [la.action for la in located]


def diff_section(task: TaskSample, result: dict[str, Any] | None) -> str:
    from longvil.bench.metrics import (
        PredictionUnreadable,
        prediction_blocks,
        reference_of,
        score_strict_blocks,
    )

    ref = reference_of(task)
    if result is None:
        return '<p class="muted">no Result.json</p>'
    try:
        blocks = prediction_blocks(result)
    except PredictionUnreadable as exc:
        return f"<p>{H.esc(exc)}</p>"
    out = score_strict_blocks(task, blocks, ref)
    pred = _actions_of_result(result)
    n = max(len(ref.actions), len(pred))
    rows, classes = [], []
    diverged = False
    for i in range(n):
        g = str(ref.actions[i]) if i < len(ref.actions) else ""
        p = str(pred[i]) if i < len(pred) else ""
        same = g == p and not diverged
        if not same:
            diverged = True
        rows.append([str(i + 1), g, p, "✓" if g == p else "✗"])
        classes.append("good" if same else "bad")
    legend = (
        '<p class="legend"><span class="swatch good"></span> same action as the ground truth, '
        "in the common prefix that SMS counts · "
        '<span class="swatch bad"></span> from the first difference on: SMS stops counting '
        "there, so a row after it is shaded red even when its action matches (✓) · ✓ / ✗: "
        "this row's actions are equal / differ</p>"
    )
    summary = (
        f"<p>Strict: EMA <b>{out.EMA:.0f}</b>, FSA <b>{out.FSA:.0f}</b>, SMS <b>{out.SMS:.3f}</b> "
        f"({H.esc(out.status)}){' — ' + H.esc(out.detail) if out.detail else ''}</p>"
    )
    table = H.table(["#", "ground truth", "prediction", ""], rows, classes, left_cols=3)
    return summary + table + legend


def outcome_section(steps: list[dict[str, Any]]) -> str:
    """A baseline's steps (``trace.json``'s ``steps``): what each became, and why."""
    rows, classes = [], []
    for st in steps:
        status = str(st.get("status", ""))
        rows.append(
            [
                str(st.get("number", "")),
                ",".join(str(f) for f in st.get("frames", [])),
                H.esc(st.get("sentence", "")),
                _tag_status(status),
                H.esc("; ".join(st.get("problems", []))),
            ]
        )
        classes.append("bad" if status == "rejected" else "")
    return H.table(["#", "frames", "step", "status", "problems"], rows, classes, raw=True)


def trace_section(trace: dict[str, Any]) -> str:
    rows = []
    for e in trace.get("entries", []):
        tokens = (
            f"{e.get('prompt_tokens', 0)}+{e.get('completion_tokens', 0)}"
            if e.get("request_hash")
            else ""
        )
        rows.append(
            [
                str(e.get("seq", "")),
                e.get("stage", ""),
                e.get("role", ""),
                e.get("backend", ""),
                ",".join(str(s) for s in e.get("steps") or ([e["step"]] if e.get("step") else [])),
                e.get("verdict") or "",
                "; ".join(e.get("changed", []))[:160],
                f"{e.get('latency_s', 0.0):.2f}",
                tokens,
                "yes" if e.get("cached") else "",
                (
                    e.get("summary")
                    or e.get("error")
                    or (json.dumps(e["parsed"]) if e.get("parsed") else "")
                )[:200],
            ]
        )
    head = [
        "#",
        "stage",
        "role",
        "backend",
        "steps",
        "verdict",
        "changed",
        "s",
        "tokens",
        "cached",
        "summary",
    ]
    u = trace.get("usage", {})
    top = (
        f"<p>{u.get('calls', 0)} model call(s), {u.get('cached_calls', 0)} from cache, "
        f"cost ${u.get('cost_usd', 0.0):.4f}; wall {trace.get('wall_s', 0.0):.1f} s; status "
        f"{H.esc(trace.get('status', '?'))}{': ' + H.esc(trace['error']) if trace.get('error') else ''}</p>"
    )
    return top + H.table(head, rows, left_cols=0)


def _goal_line(execution: dict[str, Any]) -> str:
    """Whether the executed program reached the task's goal: the execution success (ES) the
    benchmark scores (``execution.json``'s ``goal``, written with a ground truth)."""
    goal = execution.get("goal")
    if not isinstance(goal, dict):
        return ""
    reached = goal.get("reached")
    why = goal.get("differences") or ([goal["reason"]] if goal.get("reason") else [])
    detail = f" — {H.esc('; '.join(str(d) for d in why))}" if why else ""
    es = "–" if reached is None else f"{float(execution.get('ok') is True and reached is True):.0f}"
    return (
        f"<p>the task's goal reached: <b>{H.esc(reached)}</b> "
        f"(execution success ES <b>{es}</b>){detail}</p>"
    )


def render_run_report(
    run_dir: Path,
    task: TaskSample | None = None,
    title: str | None = None,
    location: Path | None = None,
) -> str:
    """The page for the run in ``run_dir``; ``location`` is the folder it names (default
    ``run_dir``; ``bench run`` renders in a staging folder and names the published one)."""
    run_dir = Path(run_dir)
    result = _load(run_dir / "Result.json")
    plan = _load(run_dir / "plan.json")
    trace = _load(run_dir / "trace.json")
    execution = _load(run_dir / "execution.json")
    body: list[str] = []
    cfg = (trace or {}).get("config", {})
    meta = [
        f"video <code>{H.esc((trace or {}).get('video') or (plan or {}).get('video', ''))}</code>",
        f"objects: {H.esc(', '.join((trace or {}).get('objects') or (plan or {}).get('objects', [])))}",
    ]
    if cfg:
        method = str(cfg.get("method", "longvil"))
        ablation = (
            f", ablation {H.esc(cfg.get('ablation', (plan or {}).get('ablation', '?')))}"
            if method == "longvil"
            else ""
        )
        meta.append(f"method {H.esc(method)}, backend {H.esc(cfg.get('backend', '?'))}{ablation}")
        variant = (trace or {}).get("variant") or {}
        for key in ("summary", "visual_prompt", "frames", "keyframes"):
            if variant.get(key):
                meta.append(f"{H.esc(key.replace('_', ' '))}: {H.esc(variant[key])}")
    body.append("<p>" + " · ".join(meta) + "</p>")
    if result and result.get("action_sequences"):
        body.append(
            "<h2>Result</h2><ol>"
            + "".join(f"<li>{H.esc(s)}</li>" for s in result["action_sequences"])
            + "</ol>"
        )
    pictures = [
        (
            run_dir / "keyframes.png",
            "Keyframes the planner saw",
            "keyframe strip with frame numbers",
        ),
        (run_dir / "frames.png", "Frames the model saw", "frames sent to the model"),
        (run_dir / "keyframes" / "speed_plot.png", "Hand speed and keyframes", "speed plot"),
        (run_dir / "speed_plot.png", "Hand speed and keyframes", "speed plot"),
    ]
    for path, heading, alt in pictures:
        if path.is_file():
            body.append(f"<h2>{H.esc(heading)}</h2>{H.img_file(path, alt)}")
            if path.name == "keyframes.png":
                body.append(STRIP_LEGEND)
    if plan:
        body.append("<h2>Plan, verdicts and corrections</h2>" + plan_section(plan))
    elif trace and trace.get("steps"):
        body.append("<h2>Steps</h2>" + outcome_section(trace["steps"]))
    if task is not None:
        body.append("<h2>Against the ground truth</h2>" + diff_section(task, result))
    program = run_dir / "program.py"
    if program.is_file():
        body.append(f"<h2>Program</h2><pre>{H.esc(program.read_text(encoding='utf-8'))}</pre>")
    video = run_dir / "execution.mp4"
    if video.is_file() or execution:
        body.append("<h2>Execution on a simulated arm</h2>")
        if execution:
            body.append(
                f"<p>ok: <b>{H.esc(execution.get('ok'))}</b>, matches the symbolic world: "
                f"<b>{H.esc(execution.get('matches_symbolic'))}</b></p>"
            )
            body.append(_goal_line(execution))
            errs = execution.get("errors") or []
            if errs:
                body.append(
                    "<ul>"
                    + "".join(
                        f"<li>{H.esc(e if isinstance(e, str) else json.dumps(e))}</li>"
                        for e in errs
                    )
                    + "</ul>"
                )
        if video.is_file():
            body.append(H.video_file(video))
    if trace:
        body.append("<h2>Tool calls</h2>" + trace_section(trace))
    failure = _load(run_dir / "failure.json")
    if failure:
        body.append(f"<h2>Failure</h2><pre>{H.esc(failure.get('error', ''))}</pre>")
    name = title or (task.id if task is not None else (location or run_dir).name)
    return H.page(f"longvil run: {name}", "\n".join(body), subtitle=str(location or run_dir))


def write_run_report(
    run_dir: Path,
    task: TaskSample | None = None,
    title: str | None = None,
    location: Path | None = None,
) -> Path:
    out = Path(run_dir) / REPORT_FILE
    atomic_write_text(out, render_run_report(run_dir, task, title, location))
    return out
