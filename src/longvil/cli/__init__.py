"""The ``longvil`` command line.  Thin: parse arguments, call the library, print.

One module per command group (:mod:`.imitate`, :mod:`.bench`, :mod:`.evaluate`, ...); the
pipeline options are generated from the configuration by :mod:`.options`.

Exit codes: 0 success, 2 bad input (one clear line on stderr, no traceback), 1 internal error.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence

from longvil import __version__
from longvil.cli.bench import add_bench
from longvil.cli.demo import add_demo
from longvil.cli.evaluate import add_eval, add_report
from longvil.cli.execute import add_execute
from longvil.cli.imitate import add_imitate
from longvil.cli.keyframes import add_keyframes
from longvil.cli.parser import Handler, Parser, Subparsers
from longvil.cli.plugins import add_plugins
from longvil.cli.synth import add_synth
from longvil.errors import LongvilError
from longvil.extras import missing_extra
from longvil.outpaths import error_of

COMMANDS: list[Callable[[Subparsers], None]] = [
    add_keyframes,
    add_imitate,
    add_eval,
    add_report,
    add_synth,
    add_bench,
    add_demo,
    add_execute,
    add_plugins,
]


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="longvil",
        description="Long-horizon visual imitation learning: video in, robot program out.",
    )
    parser.add_argument("--version", action="version", version=f"longvil {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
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
    for noisy in ("httpx", "httpcore", "httpx2", "httpcore2", "openai"):
        logging.getLogger(noisy).setLevel(logging.DEBUG if verbose else logging.WARNING)
    from longvil.redact import install_log_filter

    install_log_filter()  # no log line carries a key, a password or a URL's credentials


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed in one line
        return exc.code if isinstance(exc.code, int) else 2
    _setup_logging(args.verbose)
    handler: Handler = args.handler
    try:
        return handler(args)
    except LongvilError as exc:
        from longvil.redact import redact_text

        print(f"longvil: error: {redact_text(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:  # Ctrl-C: 130; SIGTERM (bench run): 143
        print("longvil: interrupted", file=sys.stderr)
        return int(getattr(exc, "exit_code", 130))
    except ImportError as exc:  # an optional package missing where no check caught it earlier
        err = missing_extra(exc, f"longvil {args.command}")
        if err is None:
            raise
        print(f"longvil: error: {err}", file=sys.stderr)
        return err.exit_code
    except BrokenPipeError:
        return 0
    except OSError as exc:  # a write that failed mid-run (disk full, ...): one line, exit 1/2
        out = error_of(exc, str(exc.filename) if exc.filename else "an output file")
        print(f"longvil: error: {out}", file=sys.stderr)
        return out.exit_code


__all__ = ["COMMANDS", "build_parser", "main"]
