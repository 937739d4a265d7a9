"""``longvil plugins``: every extension point and what is registered in it."""

from __future__ import annotations

import argparse

from longvil.cli.parser import Subparsers


def add_plugins(sub: Subparsers) -> None:
    p = sub.add_parser(
        "plugins",
        help="list every extension point and what is registered (plug-ins included)",
        description="Each kind, its entry-point group and its names (docs/extending.md).",
    )
    p.set_defaults(handler=run_plugins)


def run_plugins(args: argparse.Namespace) -> int:
    from longvil.plugins import describe

    print("\n".join(describe()))
    return 0
