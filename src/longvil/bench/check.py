"""``longvil bench check ROOT``: is this LongVILBench complete, decodable and scorable?

Counts tasks per level and class and videos per condition against the published figures (150
tasks, 50 per level, 300 videos: one clean and one complex per task; 2,332 annotated actions over
the 300 videos), opens every video (frame count, fps, duration; a truncated or undecodable file is
named), validates every annotation (its fields, its level against its number of atomic actions,
object names in the catalog) and replays every ground truth in the strict world.

*Problems* make the check fail (exit 1).  *Notes* do not: a ground truth the strict world cannot
replay, or whose ``code`` and ``action_sequences`` disagree, is a property of the published data
that the strict metrics handle (its FSA is scored as documented in docs/metrics); the note says
which samples those are and why.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from pydantic import BaseModel, Field

from longvil.bench.dataset import CONDITIONS, TaskSample, find_task_files, load_task
from longvil.bench.hub import read_record
from longvil.bench.metrics import reference_of
from longvil.domain import CATALOG, canonical_name
from longvil.errors import DatasetError, ProgramError
from longvil.program.compile import parse_atomic_action

#: The published LongVILBench (paper, section "LongVILBench").
PUBLISHED_TASKS_PER_LEVEL = 50
PUBLISHED_ACTIONS_PER_CONDITION = 1166  # 2,332 annotated actions over 300 videos
PUBLISHED_CLASSES = ("blockmanipulation", "tabletopcleanup", "vegetablesorting")
#: atomic actions per level (level 1: 1–4, level 2: 5–8, level 3: 9–18)
LEVEL_ACTIONS: dict[int, tuple[int, int]] = {1: (1, 4), 2: (5, 8), 3: (9, 18)}
#: decoded frames may fall short of the container's count by this much before it is truncation
FRAME_SLACK = 1


class VideoFacts(BaseModel):
    task: str
    condition: str
    path: str
    ok: bool
    frames: int | None = None  # decoded
    container_frames: int | None = None
    fps: float | None = None
    duration_s: float | None = None
    width: int | None = None
    height: int | None = None
    problem: str | None = None


class Finding(BaseModel):
    task: str | None
    path: str
    kind: str
    message: str


class Counts(BaseModel):
    tasks: int
    by_level: dict[str, int]
    by_class: dict[str, int]
    videos: int
    by_condition: dict[str, int]
    actions_per_condition: int
    objects: list[str]


class CheckReport(BaseModel):
    """What ``bench check --json`` writes."""

    root: str
    ok: bool
    counts: Counts
    expected: Counts | None
    videos: list[VideoFacts]
    problems: list[Finding] = Field(default_factory=list)
    notes: list[Finding] = Field(default_factory=list)


# --------------------------------------------------------------------------------------------
# videos


def probe_video(path: Path, task: str, condition: str) -> VideoFacts:
    """Open ``path`` and decode every frame (a decode-only pass); name what is wrong."""
    try:
        import cv2

        from longvil.video.io import open_video
    except ImportError:
        return VideoFacts(
            task=task,
            condition=condition,
            path=str(path),
            ok=False,
            problem="cannot open videos without OpenCV: pip install 'longvil[video]'",
        )
    from longvil.errors import VideoError

    facts = VideoFacts(task=task, condition=condition, path=str(path), ok=False)
    if not path.is_file():
        facts.problem = "missing (the annotation names it, the folder lacks it)"
        return facts
    try:
        with open_video(path) as video:
            facts.container_frames = video.frame_count
            facts.fps = video.fps
            facts.width, facts.height = video.width, video.height
    except VideoError as exc:
        facts.problem = f"undecodable: {exc}".replace(f"{path}: ", "")
        return facts
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    decoded = 0
    try:
        while cap.grab():
            decoded += 1
    finally:
        cap.release()
    facts.frames = decoded
    facts.duration_s = round(decoded / facts.fps, 3) if facts.fps else None
    if decoded + FRAME_SLACK < facts.container_frames:
        facts.problem = (
            f"truncated: {decoded} of the {facts.container_frames} frames its container "
            "announces can be decoded"
        )
        return facts
    facts.ok = True
    return facts


# --------------------------------------------------------------------------------------------
# annotations


def _annotation_findings(task: TaskSample, path: Path) -> tuple[list[Finding], list[Finding]]:
    problems: list[Finding] = []
    notes: list[Finding] = []

    def bad(kind: str, message: str) -> None:
        problems.append(Finding(task=task.id, path=str(path), kind=kind, message=message))

    def note(kind: str, message: str) -> None:
        notes.append(Finding(task=task.id, path=str(path), kind=kind, message=message))

    if path.stem != task.id:
        bad("id", f"the file is named {path.name} but its id is {task.id!r}")
    folder_level = path.parent.parent.name
    if re.fullmatch(r"level\d+", folder_level) and folder_level != f"level{task.level}":
        bad("level", f"a level-{task.level} task in the folder {folder_level}/")
    if not task.action_sequences:
        bad("action_sequences", "no atomic actions")
    n = len(task.action_sequences)
    lo, hi = LEVEL_ACTIONS.get(task.level, (1, 10**9))
    if task.level not in LEVEL_ACTIONS:
        bad("level", f"level {task.level} is none of 1, 2, 3")
    elif n and not lo <= n <= hi:
        bad("level", f"level {task.level} has {lo}–{hi} atomic actions, this task has {n}")
    if task.task_horizon is not None and n and task.task_horizon != n:
        note("task_horizon", f"task_horizon is {task.task_horizon}, action_sequences has {n}")
    if task.task_class not in PUBLISHED_CLASSES:
        note("class", f"class {task.task_class!r} is none of {', '.join(PUBLISHED_CLASSES)}")
    unknown = [o for o in task.object_list if canonical_name(o) not in CATALOG]
    if unknown:
        bad("object_list", f"not in the object catalog: {', '.join(map(repr, unknown))}")
    if not task.positions:
        bad("positions", "no object positions (FSA cannot be scored)")
    listed = {canonical_name(o) for o in task.object_list}
    for i, text in enumerate(task.action_sequences, 1):
        try:
            action = parse_atomic_action(text)
        except ProgramError as exc:
            bad("action_sequences", f"action {i} {text!r}: {exc.reason}")
            continue
        if action.obj is not None and canonical_name(action.obj) not in listed:
            bad("action_sequences", f"action {i} {text!r} names {action.obj!r}, not in object_list")
    ref = reference_of(task)
    if ref.error is not None:
        note("replay", f"the strict world cannot replay the ground truth: {ref.error}")
    elif task.code and task.action_sequences:
        try:
            listed_actions = [parse_atomic_action(t) for t in task.action_sequences]
        except ProgramError:
            listed_actions = None
        if listed_actions is not None and listed_actions != ref.actions:
            k = next(
                (
                    i
                    for i, (a, b) in enumerate(zip(listed_actions, ref.actions, strict=False))
                    if a != b
                ),
                min(len(listed_actions), len(ref.actions)),
            )
            note(
                "code",
                f"code and action_sequences disagree from atomic action {k + 1} "
                "(the strict metrics score against the code)",
            )
    return problems, notes


# --------------------------------------------------------------------------------------------
# the whole check


def expected_counts(levels: Sequence[int], conditions: Sequence[str], videos: bool) -> Counts:
    n = PUBLISHED_TASKS_PER_LEVEL
    return Counts(
        tasks=n * len(levels),
        by_level={str(lvl): n for lvl in levels},
        by_class={},
        videos=n * len(levels) * len(conditions) if videos else 0,
        by_condition={c: (n * len(levels) if videos else 0) for c in conditions},
        actions_per_condition=PUBLISHED_ACTIONS_PER_CONDITION if len(levels) == 3 else 0,
        objects=[],
    )


def _compare(counts: Counts, expected: Counts, root: str) -> list[Finding]:
    out: list[Finding] = []

    def short(what: str, got: int, want: int) -> None:
        if got != want:
            out.append(
                Finding(
                    task=None,
                    path=root,
                    kind="counts",
                    message=f"{what}: {got}, the published benchmark has {want}",
                )
            )

    short("tasks", counts.tasks, expected.tasks)
    for lvl, want in expected.by_level.items():
        short(f"level {lvl} tasks", counts.by_level.get(lvl, 0), want)
    short("videos", counts.videos, expected.videos)
    for cond, want in expected.by_condition.items():
        short(f"{cond} videos", counts.by_condition.get(cond, 0), want)
    if expected.actions_per_condition:
        short(
            "atomic actions per condition",
            counts.actions_per_condition,
            expected.actions_per_condition,
        )
    return out


def check_benchmark(
    root: Path,
    published: bool = True,
    on_video: Callable[[int, int], None] | None = None,
    jobs: int = 1,
) -> CheckReport:
    """Check every task and video under ``root``.

    ``published``: compare the counts with the published benchmark.  Where ``root`` was made by
    ``bench download --levels/--condition/--annotations-only`` (its ``.longvil-download.json``
    says so), the counts are held against that part and only the videos it fetched are opened.
    ``jobs`` videos are decoded at a time.
    """
    files = find_task_files(root)
    if not files:
        raise DatasetError(root, "no task files (expected ROOT/level*/<id>/<id>.json)")
    problems: list[Finding] = []
    notes: list[Finding] = []
    tasks: list[tuple[TaskSample, Path]] = []
    for f in files:
        try:
            task = load_task(f)
        except DatasetError as exc:
            problems.append(Finding(task=f.stem, path=str(f), kind="annotation", message=str(exc)))
            continue
        tasks.append((task, f))
        p, n = _annotation_findings(task, f)
        problems += p
        notes += n
    ids = Counter(t.id for t, _ in tasks)
    for tid, k in sorted(ids.items()):
        if k > 1:
            problems.append(
                Finding(
                    task=tid, path=str(root), kind="id", message=f"{k} task files share this id"
                )
            )
    record = read_record(root)
    # a download of part of the benchmark: only the videos it fetched are looked for
    probed = (
        () if record and record.annotations_only else record.conditions if record else CONDITIONS
    )
    named = [
        (task, cond, (f.parent / str(getattr(task, cond))).resolve())
        for task, f in tasks
        for cond in probed
        if getattr(task, cond) is not None
    ]
    videos: list[VideoFacts] = []
    # OpenCV decodes outside the GIL: threads are enough to keep several cores busy
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        probes = pool.map(lambda n: probe_video(n[2], n[0].id, n[1]), named)
        for i, facts in enumerate(probes):
            videos.append(facts)
            if on_video is not None:
                on_video(i + 1, len(named))
    for v in videos:
        if not v.ok:
            problems.append(
                Finding(task=v.task, path=v.path, kind="video", message=v.problem or "unusable")
            )
    present = [v for v in videos if v.frames is not None]
    counts = Counts(
        tasks=len(tasks),
        by_level={str(k): v for k, v in sorted(Counter(t.level for t, _ in tasks).items())},
        by_class=dict(sorted(Counter(t.task_class for t, _ in tasks).items())),
        videos=len(present),
        by_condition={c: sum(v.condition == c for v in present) for c in CONDITIONS},
        actions_per_condition=sum(len(t.action_sequences) for t, _ in tasks),
        objects=sorted({canonical_name(o) for t, _ in tasks for o in t.object_list}),
    )
    expected = None
    if published:
        if record is not None:
            expected = expected_counts(
                record.levels, record.conditions, videos=not record.annotations_only
            )
        else:
            expected = expected_counts((1, 2, 3), CONDITIONS, videos=True)
        problems += _compare(counts, expected, str(root))
    return CheckReport(
        root=str(root),
        ok=not problems,
        counts=counts,
        expected=expected,
        videos=videos,
        problems=problems,
        notes=notes,
    )


def render_check(report: CheckReport) -> str:
    """The figures as a terminal table, then every problem and note."""
    exp = report.expected
    rows: list[tuple[str, str, str]] = [
        ("tasks", str(report.counts.tasks), _e(exp.tasks if exp else None))
    ]
    levels = sorted(set(report.counts.by_level) | set(exp.by_level if exp else {}), key=int)
    for lvl in levels:
        rows.append(
            (
                f"  level {lvl}",
                str(report.counts.by_level.get(lvl, 0)),
                _e(exp.by_level.get(lvl) if exp else None),
            )
        )
    for cls, n in report.counts.by_class.items():
        rows.append((f"  {cls}", str(n), ""))
    rows.append(("videos", str(report.counts.videos), _e(exp.videos if exp else None)))
    for cond, n in report.counts.by_condition.items():
        rows.append((f"  {cond}", str(n), _e(exp.by_condition.get(cond) if exp else None)))
    rows.append(
        (
            "atomic actions (per condition)",
            str(report.counts.actions_per_condition),
            _e(exp.actions_per_condition if exp and exp.actions_per_condition else None),
        )
    )
    rows.append(("objects", str(len(report.counts.objects)), ""))
    w = max(len(r[0]) for r in rows)
    head = f"{'':<{w}}  {'found':>6}  {'published':>9}" if exp else f"{'':<{w}}  {'found':>6}"
    lines = [f"LongVILBench check of {report.root}", head]
    for name, got, want in rows:
        lines.append(
            f"{name:<{w}}  {got:>6}  {want:>9}".rstrip() if exp else f"{name:<{w}}  {got:>6}"
        )
    ok_videos = [v for v in report.videos if v.ok]
    if ok_videos:
        frames = [v.frames or 0 for v in ok_videos]
        durations = [v.duration_s or 0.0 for v in ok_videos]
        fps = sorted({round(v.fps or 0.0, 2) for v in ok_videos})
        lines.append(
            f"decoded videos: {len(ok_videos)}, {min(frames)}–{max(frames)} frames, "
            f"{min(durations):.1f}–{max(durations):.1f} s, fps {', '.join(f'{f:g}' for f in fps)}"
        )
    for p in report.problems:
        lines.append(f"problem: {p.task + ': ' if p.task else ''}{p.kind}: {p.message} ({p.path})")
    for note in report.notes:
        who = f"{note.task}: " if note.task else ""
        lines.append(f"note: {who}{note.kind}: {note.message}")
    verdict = "ok" if report.ok else f"{len(report.problems)} problem(s)"
    lines.append(f"{verdict}; {len(report.notes)} note(s)")
    return "\n".join(lines) + "\n"


def _e(value: int | None) -> str:
    return "" if value is None else str(value)
