"""``longvil demo``: the whole job, offline, with no API key.

1. A small benchmark in ``OUT/benchmark``: the real LongVILBench sample (from ``../shared`` when
   present, else the copy bundled in the package) and one synthetic task rendered under the clean
   and complex conditions (generated once, then reused from the cache).
2. ``bench run`` with the offline vision backend (LongVIL, ablation D) into ``OUT/predictions``:
   keyframes, plan, plan reflection, code, code reflection, a ``report.html`` per video.
3. Strict and official scores, and ``OUT/report.html`` (the benchmark report linking every run).

A second demo into the same ``OUT`` reuses the predictions already in ``OUT/predictions`` (as a
resumed ``bench run`` does) and says so before it starts; ``fresh=True`` (``longvil demo
--fresh``) removes them first, so every video is run by the code installed now.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from longvil.bench.bench_report import Method, write_benchmark_report
from longvil.bench.dataset import BenchSample, load_benchmark
from longvil.bench.runner import RunSummary, run_benchmark, sample_state
from longvil.config import Ablation, PipelineConfig, ReflectionConfig
from longvil.methods import MethodSample

SAMPLE_ID = "level2_6_blockmanipulation_5"
#: The synthetic demo task: fixed, so every demo shows the same scene.
SYNTH_SEED = 2026
SYNTH_LEVEL = 2
SYNTH_VERSION = "v1"  # bump when the generator's output changes


@dataclass
class DemoResult:
    out: Path
    data: Path
    predictions: Path
    report: Path
    samples: list[BenchSample]
    run: RunSummary
    methods: list[Method]
    #: the samples run (those with their video); the others are listed by :attr:`no_video`
    runnable: list[BenchSample] = field(default_factory=list)
    #: keys (``<id>_<condition>``) of the predictions reused from an earlier demo
    reused: list[str] = field(default_factory=list)

    @property
    def no_video(self) -> list[BenchSample]:
        """Samples of the benchmark whose video is absent (the real sample has no complex one)."""
        keys = {s.key for s in self.runnable}
        return [s for s in self.samples if s.key not in keys]


def real_sample_root() -> Path:
    """``../shared/longvilbench_sample`` (next to the working directory or this checkout), else
    the bundled copy."""
    here = Path(__file__).resolve()
    for base in (Path.cwd(), *here.parents):
        cand = base.parent / "shared" / "longvilbench_sample"
        if (cand / "level2" / SAMPLE_ID / f"{SAMPLE_ID}_clean.mp4").is_file():
            return cand
    bundled = resources.files("longvil") / "data" / "longvilbench_sample"
    return Path(str(bundled))


def _cache_dir() -> Path:
    from longvil.vlm.cache import default_cache_dir

    return (
        default_cache_dir() / "demo" / f"synth-{SYNTH_VERSION}-seed{SYNTH_SEED}-level{SYNTH_LEVEL}"
    )


def synthetic_task(progress: bool) -> Path:
    """A rendered synthetic benchmark of one task (cached after the first demo)."""
    from longvil.bench.synth.generate import SynthOptions, generate

    cache = _cache_dir()
    if not any(cache.glob("level*/*/*_complex.mp4")):
        tmp = cache.with_name(cache.name + ".partial")
        shutil.rmtree(tmp, ignore_errors=True)
        generate(
            SynthOptions(
                out=tmp, tasks=1, seed=SYNTH_SEED, levels=(SYNTH_LEVEL,), progress=progress
            )
        )
        shutil.rmtree(cache, ignore_errors=True)
        cache.parent.mkdir(parents=True, exist_ok=True)
        tmp.rename(cache)
    return cache


def _copy_tree(src: Path, dst: Path) -> None:
    for path in sorted(src.rglob("*")):
        if path.is_file() and path.suffix in (".json", ".mp4"):
            target = dst / path.relative_to(src)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)


def build_benchmark(data: Path, progress: bool) -> None:
    data.mkdir(parents=True, exist_ok=True)
    _copy_tree(real_sample_root(), data)
    synth = synthetic_task(progress)
    _copy_tree(synth, data)


def reuse_note(reused: list[str], pred: Path) -> str:
    """What a demo says before it reuses earlier predictions."""
    return (
        f"reusing {len(reused)} prediction(s) of an earlier demo in {pred} "
        f"({', '.join(reused)}); run `longvil demo --fresh` to redo them with the code "
        "installed now"
    )


def run_demo(
    out: Path,
    progress: bool = True,
    jobs: int = 1,
    fresh: bool = False,
    notify: Callable[[str], None] | None = None,
) -> DemoResult:
    """The demo into ``out``; ``notify`` hears, before the run, which predictions are reused."""
    out = Path(out)
    data, pred = out / "benchmark", out / "predictions"
    if fresh and pred.is_dir():
        shutil.rmtree(pred)
    build_benchmark(data, progress)
    samples = load_benchmark(data)
    runnable = [s for s in samples if s.has_video]
    reused = [s.key for s in runnable if sample_state(pred, s.key) != "todo"]
    if reused and notify is not None:
        notify(reuse_note(reused, pred))
    config = PipelineConfig(backend="vision", reflection=ReflectionConfig(ablation=Ablation.D))
    record: dict[str, Any] = {
        "method": "longvil",
        "demo": True,
        "data": str(data),
        "pipeline": config.describe(),
    }
    run = run_benchmark(
        runnable, pred, MethodSample("longvil", config), jobs=jobs, progress=progress, config=record
    )
    report = out / "report.html"
    methods = write_benchmark_report(samples, [("LongVIL (vision, D)", pred)], data, report)
    return DemoResult(out, data, pred, report, samples, run, methods, runnable, reused)
