"""Command-line options generated from the configuration, and the options several commands share.

Each pipeline option is declared once, on its :class:`~longvil.config.PipelineConfig` field: the
default, the bounds and the help text are the field's (``Field(default, ge=..., le=...,
description=...)``), the flag and metavar its :class:`~longvil.config.Cli` metadata.  From them
:func:`add_pipeline_options` generates the argparse options — ``type=`` from the bounds
(``cli_types.int_in`` / ``float_in``), ``choices=`` from a ``Literal`` or an enum, a flag for a
``bool`` — and :func:`config_from_args` reads them back into a configuration.  ``imitate`` and
``bench run`` call the same two functions, so they list the same options with the same defaults
and help text.
"""

from __future__ import annotations

import argparse
import enum
import types
import typing
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import annotated_types
from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from longvil import cli_types as num
from longvil.config import GROUPS, Cli, PipelineConfig
from longvil.errors import ConfigError
from longvil.video_formats import VideoFormat

DATA_HELP = "benchmark root, or hf://owner/name[@REV] (fetched from the Hub on first use)"

#: the attribute prefix of the generated options on the parsed namespace (no clash with a
#: command's own options such as ``--keyframes``)
PREFIX = "config__"


@dataclass(frozen=True)
class ConfigOption:
    """One generated option: the field it sets (``group`` is ``""`` for a top-level field)."""

    group: str
    field: str
    info: FieldInfo
    cli: Cli

    @property
    def dest(self) -> str:
        return f"{PREFIX}{self.group}__{self.field}"


def _cli_of(info: FieldInfo) -> Cli | None:
    return next((m for m in info.metadata if isinstance(m, Cli)), None)


def config_options() -> Iterator[ConfigOption]:
    """The configuration's command-line fields, in declaration order (top level, then groups)."""
    for name, info in PipelineConfig.model_fields.items():
        if name in GROUPS:
            group = info.annotation
            assert isinstance(group, type) and issubclass(group, BaseModel)
            for field, sub in group.model_fields.items():
                cli = _cli_of(sub)
                if cli is not None:
                    yield ConfigOption(name, field, sub, cli)
        elif (cli := _cli_of(info)) is not None:
            yield ConfigOption("", name, info, cli)


def _bare(annotation: Any) -> Any:
    """``int | None`` → ``int``."""
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return args[0] if len(args) == 1 else annotation
    return annotation


def _bounds(info: FieldInfo) -> tuple[float | None, float | None, bool]:
    lo: float | None = None
    hi: float | None = None
    open_low = False
    for m in info.metadata:
        if isinstance(m, annotated_types.Ge):
            lo = float(m.ge)  # type: ignore[arg-type]
        elif isinstance(m, annotated_types.Gt):
            lo, open_low = float(m.gt), True  # type: ignore[arg-type]
        elif isinstance(m, annotated_types.Le):
            hi = float(m.le)  # type: ignore[arg-type]
    return lo, hi, open_low


def _numeric(option: ConfigOption, kind: type) -> Callable[[str], Any]:
    lo, hi, open_low = _bounds(option.info)
    if lo is None or hi is None:  # every numeric option is bounded (tests/test_cli_options.py)
        raise TypeError(f"{option.cli.flag}: the field {option.field} needs ge/gt and le")
    if kind is int:
        return num.int_in(int(lo) + int(open_low), int(hi))
    return num.float_in(lo, hi, open_low=open_low)


def _shown_default(option: ConfigOption) -> object:
    if option.cli.shown is not None:
        return option.cli.shown
    default = option.info.get_default(call_default_factory=True)
    return default.value if isinstance(default, enum.Enum) else default


def help_of(option: ConfigOption) -> str:
    """The field's description, with its default where it has a plain one."""
    text = (option.info.description or "").replace("%", "%%")
    shown = _shown_default(option)
    if option.cli.negate or isinstance(shown, bool) or shown in (None, "", {}, []):
        return text
    if isinstance(shown, BaseModel):
        return text
    return f"{text} (default {shown})"


def _add(p: argparse._ActionsContainer, option: ConfigOption) -> None:
    cli = option.cli
    kw: dict[str, Any] = {"dest": option.dest, "default": None, "help": help_of(option)}
    kind = _bare(option.info.annotation)
    if cli.repeat:
        kw.update(action="append", metavar=cli.metavar)
    elif kind is bool:
        kw["action"] = "store_true"
    else:
        kw["metavar"] = cli.metavar
        if cli.parse is not None:
            kw["type"] = cli.parse
        elif typing.get_origin(kind) is typing.Literal:
            kw["choices"] = list(typing.get_args(kind))
            kw.pop("metavar")  # argparse shows the choices
        elif isinstance(kind, type) and issubclass(kind, enum.Enum):
            kw["choices"] = [e.value for e in kind]
            kw.pop("metavar")
        elif kind in (int, float):
            kw["type"] = _numeric(option, kind)
        elif kind is Path:
            kw["type"] = Path
        if kw.get("metavar", "") is None:
            kw["metavar"] = cli.flag.lstrip("-").replace("-", "_").upper()
    p.add_argument(cli.flag, **kw)


#: the help's section of each group (docs/configuration.md)
_GROUP_TITLES: dict[str, tuple[str, str]] = {
    "": ("method and backend", "which method, and which backend answers each role"),
    "keyframes": ("keyframes", "where the keyframes come from"),
    "reflection": ("reflection", "the ablation preset; who writes and checks the code"),
    "vlm": ("model", "how the model is reached, sampled and cached"),
    "frames": ("frames", "the pictures sent to a model"),
    "budget": ("budget", "model calls per video, and at once"),
}


def add_pipeline_options(p: argparse.ArgumentParser) -> None:
    """The method and pipeline options ``imitate`` and ``bench run`` share, generated from
    :class:`~longvil.config.PipelineConfig`; then ``--keyframes`` (one video's keyframes)."""
    groups: dict[str, argparse._ArgumentGroup] = {}
    for option in config_options():
        group = groups.get(option.group)
        if group is None:
            group = groups[option.group] = p.add_argument_group(*_GROUP_TITLES[option.group])
        _add(group, option)
    groups["keyframes"].add_argument(
        "--keyframes",
        type=num.keyframes_arg,
        metavar="LIST|FILE",
        help="use these keyframes (0,43,75 or keyframes.json)",
    )


def config_from_args(args: argparse.Namespace) -> PipelineConfig:
    """The configuration the generated options describe (a field not given keeps its default);
    a value the configuration refuses is a :class:`ConfigError` naming the field."""
    data: dict[str, Any] = {}
    for option in config_options():
        value = getattr(args, option.dest, None)
        if value is None:  # not given: the field's default
            continue
        if option.cli.negate:
            value = not value
        if option.cli.to_field is not None:
            value = option.cli.to_field(value)
        target = data.setdefault(option.group, {}) if option.group else data
        target[option.field] = value
    try:
        return PipelineConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err["loc"])
        raise ConfigError(f"{where}: {err['msg']}") from None


def conditions(text: str) -> tuple[str, ...]:
    """``--condition``: clean, complex or all (both)."""
    if text == "all":
        return ("clean", "complex")
    if text in ("clean", "complex"):
        return (text,)
    raise argparse.ArgumentTypeError(f"condition must be clean, complex or all, not {text!r}")


def add_selection(
    p: argparse.ArgumentParser,
    *,
    levels: bool = True,
    levels_default: list[int] | None = None,
    levels_help: str = "these levels only (default all)",
    condition_help: str = "which videos of each task (default all: clean and complex)",
) -> None:
    """``--condition`` and ``--levels``: which samples of a benchmark (one declaration for
    eval, report, bench run, bench check and synth)."""
    p.add_argument(
        "--condition",
        type=conditions,
        default=("clean", "complex"),
        metavar="clean|complex|all",
        help=condition_help,
    )
    if levels:
        p.add_argument(
            "--levels",
            type=num.levels,
            default=levels_default,
            metavar="1,2,3",
            help=levels_help,
        )


def add_video_options(
    p: argparse.ArgumentParser, fmt: VideoFormat, *, noun: str, no_render: str
) -> None:
    """``--no-render``, ``--size WxH`` and ``--fps F`` with ``fmt``'s defaults (``execute``'s
    execution video, ``synth``'s demonstrations: :mod:`longvil.video_formats`)."""
    p.add_argument("--no-render", action="store_true", help=no_render)
    p.add_argument(
        "--size",
        type=num.frame_size,
        default=fmt.size,
        metavar="WxH",
        help=f"{noun} size ({fmt.size_text})",
    )
    rate = "video frame rate" if noun == "video" else "frame rate"
    p.add_argument(
        "--fps", type=num.fps, default=fmt.fps, metavar="F", help=f"{rate} ({fmt.fps_text})"
    )
