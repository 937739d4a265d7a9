"""The Python API: the command line's jobs as functions (``import longvil``; see docs/api.md).

Every function imports what it needs when called, so ``import longvil`` stays cheap and works
without the optional extras (video, simulation).  Paths may be given as ``str`` or
:class:`~pathlib.Path`.  Errors are :class:`longvil.errors.LongvilError` (bad input: the message
names the file and the reason), never a traceback from deep inside.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from longvil.video_formats import DEMONSTRATION, EXECUTION

if TYPE_CHECKING:
    from longvil.agent.records import PlanDocument, Trace
    from longvil.bench.dataset import BenchSample, TaskSample
    from longvil.bench.metrics import Evaluation, Mode
    from longvil.bench.synth.generate import SynthResult
    from longvil.config import PipelineConfig
    from longvil.sim.execute import Execution

__all__ = [
    "Imitation",
    "evaluate",
    "execute",
    "imitate",
    "load_benchmark",
    "report",
    "sample_benchmark",
    "synthesize",
]


@dataclass(frozen=True)
class Imitation:
    """A finished :func:`imitate` run and the folder it wrote."""

    out: Path
    #: ``Result.json``: the plan in the paper's words and one code block per step
    result: dict[str, list[str]]
    #: LongVIL's plan with its verdicts and its trace; ``None`` for a baseline method
    plan: PlanDocument | None
    trace: Trace | None

    @property
    def action_sequences(self) -> list[str]:
        return list(self.result["action_sequences"])

    @property
    def program(self) -> str:
        """The robot program, code blocks joined (as ``program.py`` holds it, less comments)."""
        return "\n".join(b for b in self.result["code"] if b)

    @property
    def report(self) -> Path:
        """``report.html``: keyframes, plan with verdicts, program, tool calls."""
        return self.out / "report.html"


def sample_benchmark() -> Path:
    """The root of the real LongVILBench sample shipped with the package (one level-2 task;
    its clean video only)."""
    from longvil.demo import real_sample_root

    return real_sample_root()


def imitate(
    video: str | Path,
    objects: Sequence[str] | str | None = None,
    out: str | Path = "longvil_out",
    *,
    task: str | Path | None = None,
    backend: str = "vision",
    ablation: str = "D",
    model: str | None = None,
    base_url: str | None = None,
    config: PipelineConfig | None = None,
    progress: bool = False,
) -> Imitation:
    """Turn a demonstration video into a robot program (LongVIL), as ``longvil imitate``.

    ``objects`` names the objects in the scene (a list, or one comma-separated string as
    ``--objects`` takes it); or give ``task`` (a LongVILBench sample JSON):
    its ``object_list`` is used, and the report then also shows the diff against its ground
    truth.  ``backend`` is ``vision`` (offline, no model), ``openai`` (any OpenAI-compatible
    server: ``model``, ``base_url``; the key comes from the environment), ``replay`` or
    ``scripted``; ``config`` (a :class:`~longvil.config.PipelineConfig`) replaces all of these,
    and its ``method`` picks any registered method (a baseline: ``plan`` and ``trace`` are
    ``None``).

    Writes ``Result.json``, ``plan.json``, ``program.py``, ``trace.json``, ``keyframes/`` and
    ``report.html`` into ``out``, published whole (a failed run leaves ``failure.json`` and the
    trace, and raises).
    """
    from longvil.agent.pipeline import read_object_list
    from longvil.config import Ablation, PipelineConfig, ReflectionConfig, VLMOptions
    from longvil.domain import check_object_names
    from longvil.errors import ConfigError
    from longvil.harness.report import write_report
    from longvil.jsonio import read_json
    from longvil.methods import get_method
    from longvil.run_folder import staged_run

    if objects is None:
        if task is None:
            raise ConfigError("imitate needs the objects in the scene, or a task sample")
        objects = read_object_list(Path(task))
    if isinstance(objects, str):  # "red cube, blue bowl", as --objects takes them
        objects = [t.strip() for t in objects.split(",") if t.strip()]
    try:  # the same names the command line's --objects accepts
        objects = check_object_names([str(o) for o in objects])
    except ValueError as exc:
        raise ConfigError(f"objects: {exc}") from None
    if config is None:
        config = PipelineConfig(
            backend=backend,
            reflection=ReflectionConfig(ablation=Ablation(ablation)),
            vlm=VLMOptions(model=model, base_url=base_url),
        )
    method = get_method(config.method, config)  # as the command line: fails before any work
    out = Path(out)
    sample = _task_or_none(task)
    with staged_run(out) as stage:
        try:
            run = method.imitate(Path(video), list(objects), stage, progress=progress)
        finally:
            write_report(stage, sample, location=out)
    if run.result is not None:
        return Imitation(out, run.result.result, run.result.plan, run.result.trace)
    return Imitation(out, read_json(out / "Result.json"), None, None)


def _task_or_none(task: str | Path | None) -> TaskSample | None:
    """The sample with its ground truth, or ``None`` (no task, or one reduced to its objects)."""
    if task is None:
        return None
    from longvil.bench.dataset import load_task
    from longvil.errors import DatasetError

    try:
        return load_task(task)
    except DatasetError:
        return None


def load_benchmark(
    root: str | Path,
    conditions: Iterable[str] = ("clean", "complex"),
    levels: Sequence[int] | None = None,
    limit: int | None = None,
) -> list[BenchSample]:
    """The samples (one per task and condition) of a benchmark in the published layout
    ``ROOT/level{1,2,3}/<id>/<id>.json``, sorted by level and id; ``limit`` keeps the first N
    tasks."""
    from longvil.bench.dataset import load_benchmark as load

    return load(root, conditions=conditions, levels=levels, limit=limit)


def evaluate(
    data: str | Path | Sequence[BenchSample],
    pred: str | Path,
    mode: Mode = "strict",
    *,
    name: str | None = None,
) -> Evaluation:
    """Score predictions (EMA / FSA / SMS), as ``longvil eval``.

    ``data`` is a benchmark root (or samples from :func:`load_benchmark`); ``pred`` a folder of
    ``bench run`` (``PRED/<id>_<condition>/Result.json``) or one :func:`imitate` output folder
    (scored as the one sample its video names).  ``mode``: ``strict`` (the paper's definitions;
    every sample counts) or ``official`` (the published evaluate.py to the digit).  The result's
    ``summary["overall"]`` holds the means and ``n``; ``samples`` each sample's scores.
    """
    from longvil.bench.metrics import evaluate as score
    from longvil.bench.single_run import evaluate_run, is_run_folder

    samples = load_benchmark(data) if isinstance(data, (str, Path)) else list(data)
    if is_run_folder(Path(pred)):
        return evaluate_run(samples, pred, mode, name)
    return score(samples, pred, mode, name)


def synthesize(
    out: str | Path,
    tasks: int,
    seed: int,
    *,
    levels: Sequence[int] = (1, 2, 3),
    render: bool = True,
    conditions: Sequence[str] = ("clean", "complex"),
    size: tuple[int, int] = DEMONSTRATION.size,
    fps: float = DEMONSTRATION.fps,
    jobs: int = 1,
    progress: bool = False,
    photometric: bool = False,
) -> SynthResult:
    """Generate a synthetic LongVILBench of ``tasks`` tasks under ``out`` (as ``longvil synth``):
    valid tasks in the published layout, their demonstrations rendered with a simulated hand
    (``render=False``: ground truth only; ``photometric``: the complex videos also vary white
    balance, light colour temperature, exposure and gamma, docs/synthetic.md).  Needs the
    ``sim`` extra to render.  Into an ``out`` that holds part of the same benchmark (a run that
    was stopped) the videos already rendered with these settings are kept
    (``result.kept``) and only the rest are rendered (``result.rendered``)."""
    from longvil.bench.synth.generate import SynthOptions, generate

    return generate(
        SynthOptions(
            out=Path(out), tasks=tasks, seed=seed, levels=tuple(levels), render=render,
            conditions=tuple(conditions), size=size, fps=fps, jobs=jobs, progress=progress,
            photometric=photometric,
        )
    )  # fmt: skip


def execute(
    task: str | Path | TaskSample,
    program: str | Path,
    *,
    video: str | Path | None = None,
    size: tuple[int, int] = EXECUTION.size,
    fps: float = EXECUTION.fps,
    progress: bool = False,
) -> Execution:
    """Run a robot program on a simulated Franka Panda (PyBullet), as ``longvil execute``.

    ``task`` is a sample (a path or a loaded :class:`~longvil.bench.dataset.TaskSample`): its
    positions build the scene.  ``program`` is a ``Result.json`` or program file path, or the
    program text itself.  The result says whether every step ran (``ok``), whether the final
    physical state matches the strict world's (``matches_symbolic``), and why not.  ``video``:
    also write an MP4 of the run.
    """
    from longvil.bench.dataset import TaskSample, load_task
    from longvil.progress import progress_bar
    from longvil.sim.execute import execute_program, read_program

    sample = task if isinstance(task, TaskSample) else load_task(task)
    text = _program_text(program, read_program)
    with progress_bar(desc="executing", unit="action", enabled=progress) as bar:

        def on_action(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        return execute_program(sample, text, video=video, size=size, fps=fps, on_action=on_action)


def _program_text(program: str | Path, read: Any) -> str:
    if isinstance(program, Path):
        return str(read(program))
    looks_like_path = "\n" not in program and "(" not in program
    return str(read(Path(program))) if looks_like_path else program


def report(
    pred: str | Path | Sequence[str | Path],
    *,
    data: str | Path | None = None,
    out: str | Path | None = None,
    names: Sequence[str] | None = None,
) -> Path:
    """Write an HTML report and return its path.

    For one :func:`imitate` output folder: its ``report.html`` (with ``data``, the benchmark
    it came from, also the diff against the ground truth).  For ``bench run`` folders (one or
    several, one table row each; ``data`` required): the benchmark report — paper-style tables
    with ``n`` per cell, scores against horizon, worst samples, run records — at ``out``
    (default ``PRED/report.html`` of the first).
    """
    from longvil.bench.bench_report import default_run_names, write_benchmark_report
    from longvil.bench.single_run import is_run_folder, sample_of_run
    from longvil.errors import ConfigError, DatasetError
    from longvil.harness.report import write_report

    preds = [Path(pred)] if isinstance(pred, (str, Path)) else [Path(p) for p in pred]
    if not preds:
        raise ConfigError("report needs a prediction folder")
    if len(preds) == 1 and (is_run_folder(preds[0]) or (preds[0] / "trace.json").is_file()):
        task = None
        if data is not None:
            try:
                task = sample_of_run(load_benchmark(data), preds[0]).task
            except DatasetError:
                task = None
        page = write_report(preds[0], task)
        if out is not None and Path(out).resolve() != page.resolve():
            from longvil.io_utils import atomic_write_text

            atomic_write_text(Path(out), page.read_text(encoding="utf-8"))
            return Path(out)
        return page
    if data is None:
        raise ConfigError("a benchmark report needs data= (the benchmark root)")
    labels = list(names or []) + default_run_names(preds)[len(names or []) :]
    target = Path(out) if out is not None else preds[0] / "report.html"
    write_benchmark_report(
        load_benchmark(data), list(zip(labels, preds, strict=True)), Path(data), target
    )
    return target
