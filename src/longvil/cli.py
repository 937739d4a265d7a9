"""The ``longvil`` command line.  Thin: parse arguments, call the library, print.

Exit codes: 0 success, 2 bad input (one clear line on stderr, no traceback), 1 internal error.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from longvil import __version__
from longvil.errors import LongvilError

log = logging.getLogger("longvil")

Handler = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors exit with code 2 and one line (argparse's own convention)."""


def _levels(text: str) -> list[int]:
    try:
        levels = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"levels must look like 1,2,3, not {text!r}") from None
    if not levels or any(lvl < 1 for lvl in levels):
        raise argparse.ArgumentTypeError(f"levels must look like 1,2,3, not {text!r}")
    return levels


def _conditions(text: str) -> tuple[str, ...]:
    if text == "all":
        return ("clean", "complex")
    if text in ("clean", "complex"):
        return (text,)
    raise argparse.ArgumentTypeError(f"condition must be clean, complex or all, not {text!r}")


# --------------------------------------------------------------------------------------------
# eval


def _add_eval(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "eval",
        help="score predictions against LongVILBench (EMA / FSA / SMS)",
        description="Score PRED/<id>_<condition>/Result.json against the samples under ROOT.",
    )
    p.add_argument("--data", required=True, type=Path, metavar="ROOT", help="benchmark root")
    p.add_argument(
        "--pred",
        required=True,
        type=Path,
        action="append",
        metavar="PRED",
        help="prediction folder; repeat for several methods (one table row each)",
    )
    p.add_argument(
        "--name", action="append", help="row name for each --pred (default: folder name)"
    )
    p.add_argument("--mode", choices=("strict", "official"), default="strict")
    p.add_argument(
        "--condition", type=_conditions, default=("clean", "complex"), metavar="clean|complex|all"
    )
    p.add_argument("--levels", type=_levels, default=None, metavar="1,2,3")
    p.add_argument("--json", type=Path, metavar="FILE", help="write per-sample scores and summary")
    p.add_argument("--markdown", type=Path, metavar="FILE", help="write the paper-style table")
    p.set_defaults(handler=_run_eval)


def _run_eval(args: argparse.Namespace) -> int:
    from longvil.bench.dataset import load_benchmark
    from longvil.bench.metrics import evaluate
    from longvil.bench.report import counts_line, markdown_table, text_table
    from longvil.io_utils import atomic_write_json, atomic_write_text

    names: list[str] = args.name or []
    if len(names) > len(args.pred):
        raise LongvilError("more --name than --pred options")
    samples = load_benchmark(args.data, conditions=args.condition, levels=args.levels)
    evals = [
        evaluate(samples, pred, args.mode, names[i] if i < len(names) else None)
        for i, pred in enumerate(args.pred)
    ]
    digits = 3 if args.mode == "official" else 4
    rows = [(e.name, e.summary) for e in evals]
    print(f"LongVILBench ({args.mode} metrics) — {len(samples)} samples from {args.data}")
    print(text_table(rows, digits), end="")
    for e in evals:
        print(f"{e.name}: {counts_line(e.counts, e.mode)}")
    if args.json:
        if len(evals) == 1:
            payload = evals[0].to_json()
        else:
            payload = {"mode": args.mode, "runs": [e.to_json() for e in evals]}
        atomic_write_json(args.json, payload)
        print(f"wrote {args.json}")
    if args.markdown:
        atomic_write_text(args.markdown, markdown_table(rows, digits))
        print(f"wrote {args.markdown}")
    return 0


# --------------------------------------------------------------------------------------------
# keyframes


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a positive whole number, not {text!r}"
        ) from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, not {text!r}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, not {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, not {text!r}")
    return v


def _add_keyframes(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "keyframes",
        help="keyframes of a demonstration video from its hand motion",
        description=(
            "Track the hands through VIDEO (a video file or a folder of numbered frames), take the "
            "minima of their smoothed speed as keyframes, complete long gaps, and write "
            "keyframes.json, keyframelist.json, frames_with_hand.json, speed_plot.png and "
            "contact_sheet.png into DIR."
        ),
    )
    p.add_argument("video", type=Path, metavar="VIDEO")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    p.add_argument(
        "--hands",
        choices=("auto", "mediapipe", "skin"),
        default="auto",
        help="hand tracker (default auto)",
    )
    delta = p.add_mutually_exclusive_group()
    delta.add_argument(
        "--delta", type=_positive_float, metavar="SECONDS", help="completion gap Δ in seconds"
    )
    delta.add_argument(
        "--delta-frames", type=_positive_int, metavar="N", help="completion gap Δ in frames"
    )
    p.add_argument(
        "--no-completion", action="store_true", help="keyframes from the speed minima only"
    )
    p.add_argument(
        "--condition",
        choices=("clean", "complex"),
        default="clean",
        help="default Δ: 100 frames at 30 fps for clean, 50 for complex",
    )
    p.add_argument(
        "--completion",
        choices=("paper", "upstream"),
        default="paper",
        help="completion rule (default paper)",
    )
    p.add_argument(
        "--max-side",
        type=_positive_int,
        metavar="N",
        help="downscale frames to this longest side before tracking",
    )
    p.add_argument(
        "--detect-every",
        type=_positive_int,
        metavar="K",
        help="MediaPipe: look for new hands every K frames (default 3; 1 = stock MediaPipe)",
    )
    p.add_argument(
        "--fps", type=_positive_float, help="frame rate of a folder of frames (default 30)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_run_keyframes)


def _run_keyframes(args: argparse.Namespace) -> int:
    try:
        from longvil.video.io import open_video
        from longvil.video.keyframes import (
            KeyframeParams,
            extract_keyframes,
            write_keyframe_outputs,
        )
    except ImportError as exc:
        missing = exc.name or "a video package"
        raise LongvilError(
            f"longvil keyframes needs {missing}: pip install 'longvil[video]'"
        ) from None

    params = KeyframeParams(
        completion="none" if args.no_completion else args.completion,
        delta_s=args.delta,
        delta_frames=args.delta_frames,
        condition=args.condition,
    )
    options = {"max_side": args.max_side, "detect_every": args.detect_every}
    if args.hands == "skin":
        options.pop("detect_every")
    with open_video(args.video, fps=args.fps) as video:
        try:  # before the minutes of tracking, not after
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise LongvilError(
                f"{args.out}: cannot create the output folder ({exc.strerror or exc})"
            ) from None
        result = extract_keyframes(
            video, args.hands, params, progress=not args.no_progress, tracker_options=options
        )
        paths = write_keyframe_outputs(result, video, args.out)
    rng = result.tracks.hand_frame_range
    seen = f"frames {rng[0]}..{rng[1]}" if rng else "no frame"
    print(
        f"{args.video}: {result.frame_count} frames at {result.fps:g} fps; "
        f"tracker {result.tracks.tracker}: hand on {len(result.frames_with_hand)} frames ({seen})"
    )
    print(f"keyframes ({len(result.keyframes)}): {result.keyframes}")
    if params.completion != "none":
        print(
            f"completion ({params.completion}, Δ = {result.delta_frames} frames) added: {result.added}"
        )
        print(f"final ({len(result.final)}): {result.final}")
    for name in ("keyframes", "keyframelist", "frames_with_hand", "speed_plot", "contact_sheet"):
        print(f"wrote {paths[name]}")
    return 0


# --------------------------------------------------------------------------------------------


COMMANDS: list[Callable[[argparse._SubParsersAction[_Parser]], None]] = [_add_eval, _add_keyframes]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="longvil",
        description="Long-horizon visual imitation learning: video in, robot program out.",
    )
    parser.add_argument("--version", action="version", version=f"longvil {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for add in COMMANDS:
        add(sub)
    return parser


def _setup_logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="longvil: %(levelname)s: %(message)s",
        stream=sys.stderr,
    )
    logging.getLogger("longvil").setLevel(logging.DEBUG if verbose else logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _setup_logging(args.verbose)
    handler: Handler = args.handler
    try:
        return handler(args)
    except LongvilError as exc:
        print(f"longvil: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("longvil: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
