"""Every numeric option of every command is validated while the command line is parsed, with a
lower and an upper bound: NaN, infinities, huge and negative values are one line, exit 2, before
any work (issue J 12, 20)."""

from __future__ import annotations

import argparse
from collections.abc import Iterator

import pytest

from longvil import cli_types
from longvil.cli import build_parser, main


def _subparsers(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> Iterator[
    tuple[tuple[str, ...], argparse.ArgumentParser]
]:  # fmt: skip
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*path, name), sub
                yield from _subparsers(sub, (*path, name))


def numeric_options() -> list[tuple[tuple[str, ...], argparse.Action]]:
    skip = (cli_types.keyframes_arg, cli_types.levels)  # lists, tested below
    return [
        (path, action)
        for path, sub in _subparsers(build_parser())
        for action in sub._actions
        if action.option_strings
        and getattr(action.type, "__module__", "") == cli_types.__name__
        and action.type not in skip
    ]


OPTIONS = numeric_options()


def test_no_option_is_a_bare_int_or_float() -> None:
    """A plain ``type=int``/``float`` accepts 0, -5, nan, inf and 10**100000: not one is left."""
    bare = []
    for path, sub in _subparsers(build_parser()):
        for action in sub._actions:
            numeric_default = isinstance(action.default, int | float) and not isinstance(
                action.default, bool
            )
            if action.type in (int, float) or (
                action.option_strings
                and action.type is None
                and numeric_default
                and action.nargs != 0
            ):
                bare.append(f"{' '.join(path)} {action.option_strings[0]}")
    assert not bare, bare
    assert len(OPTIONS) >= 25  # the numeric options of keyframes, imitate, bench, synth, execute


@pytest.mark.parametrize(
    ("path", "action"), OPTIONS, ids=[f"{' '.join(p)} {a.option_strings[0]}" for p, a in OPTIONS]
)
def test_each_numeric_option_has_bounds(
    path: tuple[str, ...], action: argparse.Action, capsys: pytest.CaptureFixture[str]
) -> None:
    assert callable(action.type)
    if action.default is not None:  # the default passes its own rule
        action.type(str(action.default) if not isinstance(action.default, tuple) else "640x360")
    for bad in ("nan", "inf", "-inf", "-1e30", "1e30", "9" * 100_000, "", "x", "1e400"):
        with pytest.raises(argparse.ArgumentTypeError) as exc:
            action.type(bad)
        message = str(exc.value)
        assert "set_int_max_str_digits" not in message and len(message) < 120, message


@pytest.mark.parametrize(
    "argv",
    [
        ["execute", "--task", "t.json", "--program", "r.json", "--fps", "0"],
        ["synth", "--out", "o", "--tasks", "1", "--seed", "1", "--jobs", "100000"],
        ["imitate", "v.mp4", "--objects", "a", "--out", "o", "--timeout", "nan"],
        ["imitate", "v.mp4", "--objects", "a", "--out", "o", "--temperature", "7"],
        ["bench", "run", "--data", "d", "--out", "o", "--limit", "0"],
        ["keyframes", "v.mp4", "--out", "o", "--delta=-1"],
        ["eval", "--data", "d", "--pred", "p", "--levels", "0,4"],
        ["imitate", "v.mp4", "--objects", "a", "--out", "o", "--keyframes=-5,3"],
        ["imitate", "v.mp4", "--objects", "a", "--out", "o", "--price", "nan,10"],
        ["imitate", "v.mp4", "--objects", "a", "--out", "o", "--price=-1,10"],
    ],
)
def test_a_bad_value_is_one_line_exit_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("longvil") and "error: argument" in err


@pytest.mark.parametrize(
    ("parse", "good", "bad"),
    [
        (
            cli_types.frame_size,
            {"640x360": (640, 360), "3840X2160": (3840, 2160)},
            ["0x0", "15x15", "3841x2160", "640", "axb"],
        ),
        (cli_types.fps, {"30": 30.0, "1": 1.0, "240": 240.0}, ["0", "-5", "nan", "0.5", "241"]),
        (cli_types.jobs, {"1": 1, "64": 64}, ["0", "65", "100000", "1.5"]),
        (cli_types.levels, {"1,2,3": [1, 2, 3], "2": [2]}, ["0", "4", "1,x", ""]),
        (cli_types.timeout_s, {"0.5": 0.5, "3600": 3600.0}, ["0", "-1", "3601"]),
    ],
)
def test_validators_accept_the_sane_range_only(
    parse: object, good: dict[str, object], bad: list[str]
) -> None:
    assert callable(parse)
    for text, value in good.items():
        assert parse(text) == value
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError):
            parse(text)


def test_keyframes_list_or_file() -> None:
    assert cli_types.keyframes_arg("0,43,75") == "0,43,75"
    assert cli_types.keyframes_arg("keyframes.json") == "keyframes.json"  # a file: read later
    for bad in ("-5,3", "3,-1", "99999999999", "9" * 100_000):
        with pytest.raises(argparse.ArgumentTypeError, match="frame numbers"):
            cli_types.keyframes_arg(bad)
