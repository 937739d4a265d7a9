"""``longvil demo``: the whole job offline, real and synthetic videos to scores and a report."""

from __future__ import annotations

import argparse
from pathlib import Path

from longvil import cli_types as num
from longvil.cli.parser import Subparsers
from longvil.extras import require
from longvil.outpaths import check_output_dir


def add_demo(sub: Subparsers) -> None:
    p = sub.add_parser(
        "demo",
        help="the whole job offline: real + synthetic videos -> programs -> scores -> report",
        description=(
            "Runs LongVIL with the offline vision backend (no network, no API key) on the real "
            "LongVILBench sample and one synthetic task (clean and complex), scores the programs "
            "and writes an HTML report."
        ),
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("demo_out"),
        metavar="DIR",
        help="output folder (default demo_out): benchmark/, predictions/, report.html",
    )
    p.add_argument(
        "--jobs", type=num.jobs, default=1, metavar="N", help="videos run in parallel (1)"
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="run every video again (by default the predictions of an earlier demo are reused)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar or lines")
    p.set_defaults(handler=_run_demo)


def _run_demo(args: argparse.Namespace) -> int:
    from longvil.bench.report import text_table
    from longvil.demo import run_demo

    check_output_dir(args.out)
    require("longvil demo", "cv2", "matplotlib", "longvil.sim._pybullet", "imageio_ffmpeg")

    def say(text: str) -> None:
        print(f"longvil demo: {text}", flush=True)

    res = run_demo(
        args.out, progress=not args.no_progress, jobs=args.jobs, fresh=args.fresh, notify=say
    )
    m = res.methods[0]
    absent = res.no_video
    print(
        f"longvil demo: {len(res.runnable)} video(s) in {res.data}"
        + (
            f" ({len(absent)} sample(s) without a video, not run: "
            f"{', '.join(s.key for s in absent)})"
            if absent
            else ""
        )
    )
    if res.reused:
        print(f"  {len(res.reused)} of them reused from an earlier demo (--fresh redoes them)")
    for s in m.strict.samples:
        print(
            f"  {s.id}_{s.condition}: EMA {s.EMA:.0f}  FSA {s.FSA:.0f}  SMS {s.SMS:.3f}  ({s.status})"
        )
    print("strict metrics:")
    print(text_table([(m.name, m.strict.summary)]), end="")
    print("official metrics (published evaluate.py):")
    print(text_table([(m.name, m.official.summary)], 3), end="")
    if res.run.failed:
        print(f"{res.run.failed} video(s) failed; see {res.predictions}/*/failure.json")
    print(f"report: {res.report.resolve()}")
    print(f"per-video reports: {res.predictions.resolve()}/<id>_<condition>/report.html")
    return 0
