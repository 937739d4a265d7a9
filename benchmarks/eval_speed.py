"""Time `longvil eval` on 300 samples (150 tasks x 2 conditions), both metric modes.

    .venv/bin/python benchmarks/eval_speed.py [--tasks 150] [--repeat 5]

Builds a benchmark of random valid tasks (3-18 atomic actions each) with predictions that are
the ground truth, a truncation, or a perturbed relation, then reports the median wall time of
scoring in-process and of the whole `longvil eval` command as a process.  Goal: under 2 s.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from longvil.bench.dataset import load_benchmark
from longvil.bench.metrics import evaluate
from longvil.domain import Action, Relation
from longvil.program.compile import compile_blocks
from longvil.world.strict import StrictWorld

BLOCKS = [
    "red cylinder",
    "green cuboid",
    "blue hexagonalprism",
    "purple triangularprism",
    "orange cube",
]


def random_task(rng: random.Random, k: int) -> tuple[dict[str, object], list[Action]]:
    objs = rng.sample(BLOCKS, 4)
    pos = {o: {"x": rng.uniform(-0.3, 0.3), "y": rng.uniform(-0.7, -0.25), "z": 0.03} for o in objs}
    n = rng.randint(2, 9)
    world = StrictWorld(objs, {o: (p["x"], p["y"]) for o, p in pos.items()})
    actions: list[Action] = []
    while len(actions) < 2 * n:
        a, b = rng.sample(objs, 2)
        step = [Action.pick(a), Action.place(b, rng.choice(list(Relation)[:5]))]
        trial = StrictWorld(objs, {o: (p["x"], p["y"]) for o, p in pos.items()})
        try:
            trial.run(actions + step)
        except Exception:
            continue
        actions += step
    world.run(actions)
    level = 1 if len(actions) <= 4 else 2 if len(actions) <= 8 else 3
    tid = f"level{level}_{k}_blockmanipulation_{k}"
    blocks = compile_blocks(actions)
    task = {
        "id": tid, "object_list": objs, "level": str(level), "action_sequences": [str(a) for a in actions],
        "class": "blockmanipulation", "positions": pos, "pre_action_sequences": None,
        "code": [line for b in blocks for line in b.split("\n")], "task_horizon": len(actions),
        "clean": f"./{tid}_clean.mp4", "complex": f"./{tid}_complex.mp4",
    }  # fmt: skip
    return task, actions


def build(root: Path, n_tasks: int, seed: int = 0) -> None:
    rng = random.Random(seed)
    for k in range(n_tasks):
        task, actions = random_task(rng, k)
        d = root / "data" / f"level{task['level']}" / str(task["id"])
        d.mkdir(parents=True)
        (d / f"{task['id']}.json").write_text(json.dumps(task))
        for cond in ("clean", "complex"):
            (d / f"{task['id']}_{cond}.mp4").write_bytes(b"")
            kind = rng.random()
            pred = (
                actions
                if kind < 0.4
                else actions[: len(actions) // 2]
                if kind < 0.7
                else [*actions[:-1], Action.place(str(actions[-1].obj), "behind")]
            )
            p = root / "pred" / f"{task['id']}_{cond}"
            p.mkdir(parents=True)
            (p / "Result.json").write_text(
                json.dumps({"action_sequences": [], "code": compile_blocks(pred)})
            )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tasks", type=int, default=150)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        build(root, args.tasks)
        samples = load_benchmark(root / "data")
        print(f"{len(samples)} samples")
        for mode in ("strict", "official"):
            times = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                samples = load_benchmark(root / "data")
                ev = evaluate(samples, root / "pred", mode)  # type: ignore[arg-type]
                times.append(time.perf_counter() - t0)
            o = ev.summary["overall"]
            print(
                f"{mode:8s} in-process: median {statistics.median(times):.3f} s over {args.repeat} runs "
                f"(EMA {o['EMA']:.3f} FSA {o['FSA']:.3f} SMS {o['SMS']:.3f}, n={o['n']})"
            )
        exe = Path(sys.executable).with_name("longvil")
        for mode in ("strict", "official"):
            times = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                subprocess.run(
                    [
                        str(exe),
                        "eval",
                        "--data",
                        str(root / "data"),
                        "--pred",
                        str(root / "pred"),
                        "--mode",
                        mode,
                    ],
                    check=True,
                    capture_output=True,
                )
                times.append(time.perf_counter() - t0)
            print(
                f"{mode:8s} `longvil eval` process: median {statistics.median(times):.3f} s (goal < 2 s)"
            )


if __name__ == "__main__":
    main()
