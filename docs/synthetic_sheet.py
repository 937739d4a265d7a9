"""Regenerate the contact sheets of docs/synthetic.md: one task, rendered clean and complex.

    .venv/bin/python docs/synthetic_sheet.py            # writes docs/synthetic_clean.png, ..._complex.png

Each sheet shows six frames of the decoded H.264 video — the empty scene, a grasp, a carry, a
release, a drawer action, the final scene — labelled with frame numbers and planned actions.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

DOCS = Path(__file__).resolve().parent


def pick_task():  # type: ignore[no-untyped-def]
    from longvil.bench.synth.sampler import sample_task
    from longvil.domain import Op, Relation

    for seed in range(200):
        t = sample_task(np.random.default_rng(seed), 2, "tabletopcleanup")
        ops = [a.op for a in t.actions]
        into_drawer = any(a.rel is Relation.INTO and a.obj == "drawer" for a in t.actions)
        vegetables = any(
            n in t.object_list for n in ("tomato", "carrot", "corn", "banana", "chili")
        )
        if Op.OPEN in ops and into_drawer and vegetables and len(t.object_list) >= 5:
            return t
    raise SystemExit("no suitable task found")


def main() -> int:
    from longvil.sim.video import render_video

    task = pick_task()
    print("task:", ", ".join(str(a) for a in task.actions))
    with tempfile.TemporaryDirectory() as tmp:
        for cond in ("clean", "complex"):
            path = Path(tmp) / f"{cond}.mp4"
            out = render_video(task.object_list, task.xy(), task.drawer_open, task.actions, path,
                               cond, seed=5)  # fmt: skip
            reader = imageio.get_reader(str(path))
            frames = [np.asarray(f) for f in reader]
            reader.close()
            grasp = out.dwells[0]
            release = out.dwells[1]
            drawer = next(
                (d for d in out.dwells if d.action in ("open()", "close()")), out.dwells[2]
            )
            picks = [
                (0, "frame 0: before the hand enters"),
                (grasp.frame, f"{grasp.frame}: grasp — {grasp.action}"),
                ((grasp.end + release.start) // 2, f"{(grasp.end + release.start) // 2}: carry"),
                (release.frame, f"{release.frame}: release — {release.action}"),
                (drawer.frame, f"{drawer.frame}: {drawer.kind} — {drawer.action}"),
                (len(frames) - 1, f"{len(frames) - 1}: final scene"),
            ]
            sheet(frames, picks, DOCS / f"synthetic_{cond}.png", f"{cond} condition")
    return 0


def sheet(frames: list[np.ndarray], picks: list[tuple[int, str]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(9.6, 3.9), dpi=100)
    for ax, (i, label) in zip(axes.ravel(), picks, strict=True):
        ax.imshow(frames[i][::2, ::2])
        ax.set_title(label, fontsize=7)
        ax.axis("off")
    fig.suptitle(f"synthetic LongVILBench — {title} (640×360, shown at half size)", fontsize=9)
    fig.tight_layout(pad=0.3, rect=(0.0, 0.0, 1.0, 0.93))
    fig.savefig(path)
    plt.close(fig)
    print("wrote", path)


if __name__ == "__main__":
    sys.exit(main())
