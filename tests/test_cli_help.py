"""Every option of every command says what it does; ``imitate --help`` names what it writes."""

from __future__ import annotations

import argparse

import pytest

from longvil.cli import build_parser


def actions(parser: argparse.ArgumentParser, name: str) -> list[tuple[str, argparse.Action]]:
    out = []
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for sub, p in a.choices.items():
                out += actions(p, f"{name} {sub}")
        elif not isinstance(a, argparse._HelpAction):
            out.append((name, a))
    return out


def test_every_option_has_help() -> None:
    missing = [
        f"{cmd} {a.option_strings[0] if a.option_strings else a.dest}"
        for cmd, a in actions(build_parser(), "longvil")
        if not (a.help and a.help.strip()) and a.dest not in ("command", "bench_command")
    ]
    assert missing == []


def test_imitate_help_names_its_files(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["imitate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in ("Result.json", "trace.json", "report.html", "keyframes/", "--no-progress"):
        assert name in text
