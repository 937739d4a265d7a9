"""``longvil bench download`` and ``longvil bench check``: their options and what they print.

Registered by :mod:`longvil.cli.bench`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from longvil.cli.options import add_selection
from longvil.errors import LongvilError


def add_download(bsub: Any) -> None:
    from longvil.bench.dataset import DEFAULT_REPO

    p = bsub.add_parser(
        "download",
        help="fetch LongVILBench from the Hugging Face Hub into the published layout",
        description=(
            "Download LongVILBench through huggingface_hub (into its cache, so a second run "
            "downloads nothing and an interrupted one resumes) and lay it out as "
            "ROOT/level{1,2,3}/<id>/<id>.json with the videos beside it; archives are extracted. "
            "A token for a gated copy is read from HF_TOKEN and never written anywhere. "
            "HF_ENDPOINT selects another Hub (a mirror); HF_HUB_CACHE another cache."
        ),
    )
    p.add_argument(
        "--repo", default=DEFAULT_REPO, help=f"dataset repository (default {DEFAULT_REPO})"
    )
    p.add_argument("--revision", metavar="REV", help="branch, tag or commit (default main)")
    p.add_argument(
        "--out", type=Path, default=Path("LongVILBench"), metavar="ROOT", help="(./LongVILBench)"
    )
    add_selection(
        p,
        levels_default=[1, 2, 3],
        levels_help="these levels only",
        condition_help="which videos to fetch (default all: clean and complex)",
    )
    p.add_argument("--annotations-only", action="store_true", help="the task files only, no videos")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(handler=run_download)


def run_download(args: argparse.Namespace) -> int:
    from longvil.bench.hub import RECORD_FILE, download

    res = download(
        args.out,
        repo=args.repo,
        revision=args.revision,
        levels=args.levels,
        conditions=args.condition,
        annotations_only=args.annotations_only,
        progress=not args.no_progress,
    )
    r = res.record
    source = "the Hub cache (offline)" if res.offline else r.endpoint
    print(
        f"{r.repo}@{r.revision} = commit {r.commit} ({r.layout} layout, from {source}): "
        f"{r.tasks} task(s), {r.files} file(s) in {res.root}, {res.placed} placed by this run"
    )
    print(f"wrote {res.root / RECORD_FILE}")
    print(f"next: longvil bench check {res.root}")
    return 0


def add_check(bsub: Any) -> None:
    from longvil.cli_types import jobs as positive

    p = bsub.add_parser(
        "check",
        help="is a LongVILBench complete, decodable and scorable?",
        description=(
            "Count tasks per level and class and videos per condition against the published "
            "LongVILBench (150 tasks, 50 per level, 300 videos), decode every video, validate "
            "every annotation and replay every ground truth in the strict world. Exit 0 when "
            "all is well, 1 when anything is wrong, 2 for bad usage."
        ),
    )
    p.add_argument("root", metavar="ROOT", help="benchmark root (or hf://owner/name[@REV])")
    p.add_argument("--json", type=Path, metavar="F", help="write the figures and findings as JSON")
    p.add_argument(
        "--subset",
        action="store_true",
        help="ROOT is not the published benchmark (a sample, a synthetic one): check every "
        "file but do not compare the counts with the published ones",
    )
    p.add_argument("--jobs", type=positive, default=1, metavar="N", help="videos decoded at a time")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=run_check)


def run_check(args: argparse.Namespace) -> int:
    from longvil.bench.check import check_benchmark, render_check
    from longvil.bench.hub import resolve_data
    from longvil.io_utils import atomic_write_text

    root = resolve_data(args.root)
    if not root.is_dir():
        raise LongvilError(f"{root}: not a benchmark folder")
    bar = None
    if not args.no_progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(desc="decoding videos", unit="video", file=sys.stderr)

    def on_video(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.n = done
            bar.refresh()

    try:
        report = check_benchmark(root, published=not args.subset, on_video=on_video, jobs=args.jobs)
    finally:
        if bar is not None:
            bar.close()
    print(render_check(report), end="")
    if args.json:
        atomic_write_text(args.json, report.model_dump_json(indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0 if report.ok else 1
