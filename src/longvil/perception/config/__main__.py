"""``python -m longvil.perception.config --markdown | --write PAGE``: the documentation tables
of every vision threshold (:mod:`longvil.perception.config.markdown`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from longvil.errors import LongvilError
from longvil.perception.config.markdown import markdown_tables, write_tables


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m longvil.perception.config",
        description="The vision backend's thresholds (VisionConfig) as Markdown tables.",
    )
    what = ap.add_mutually_exclusive_group(required=True)
    what.add_argument("--markdown", action="store_true", help="print the tables")
    what.add_argument(
        "--write", type=Path, metavar="PAGE", help="replace the tables in PAGE (docs/vision.md)"
    )
    args = ap.parse_args(argv)
    if args.markdown:
        sys.stdout.write(markdown_tables())
        return 0
    try:
        changed = write_tables(args.write)
    except LongvilError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.write}: {'updated' if changed else 'already up to date'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
