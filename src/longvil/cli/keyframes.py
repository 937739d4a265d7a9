"""``longvil keyframes``: keyframes of a demonstration video from its hand motion."""

from __future__ import annotations

import argparse
from pathlib import Path

from longvil import cli_types as num
from longvil.cli.parser import Subparsers
from longvil.errors import LongvilError
from longvil.outpaths import check_output_dir


def add_keyframes(sub: Subparsers) -> None:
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
    p.add_argument(
        "video", type=Path, metavar="VIDEO", help="a video file or a folder of numbered frames"
    )
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    p.add_argument(
        "--hands",
        default="auto",
        metavar="TRACKER",
        help="hand tracker: auto (default), mediapipe, skin or a plug-in's (docs/extending.md)",
    )
    delta = p.add_mutually_exclusive_group()
    delta.add_argument(
        "--delta", type=num.delta_s, metavar="SECONDS", help="completion gap Δ in seconds"
    )
    delta.add_argument(
        "--delta-frames",
        type=num.int_in(1, 1_000_000),
        metavar="N",
        help="completion gap Δ in frames",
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
        type=num.int_in(16, 8192),
        metavar="N",
        help="downscale frames to this longest side before tracking",
    )
    p.add_argument(
        "--detect-every",
        type=num.int_in(1, 1000),
        metavar="K",
        help="MediaPipe: look for new hands every K frames (default 3; 1 = stock MediaPipe)",
    )
    p.add_argument("--fps", type=num.fps, help="frame rate of a folder of frames (default 30)")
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

    check_output_dir(args.out)
    params = KeyframeParams(
        completion="none" if args.no_completion else args.completion,
        delta_s=args.delta,
        delta_frames=args.delta_frames,
        condition=args.condition,
    )
    options = {"max_side": args.max_side, "detect_every": args.detect_every}
    if args.hands == "skin":
        options.pop("detect_every")
    from longvil.video.hands import get_tracker

    tracker = get_tracker(args.hands, **options)  # an unknown name or option: before any work
    with open_video(args.video, fps=args.fps) as video:
        try:  # before the minutes of tracking, not after
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise LongvilError(
                f"{args.out}: cannot create the output folder ({exc.strerror or exc})"
            ) from None
        result = extract_keyframes(video, tracker, params, progress=not args.no_progress)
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
