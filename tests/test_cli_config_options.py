"""The pipeline options are generated from :class:`PipelineConfig` (one declaration): ``imitate``
and ``bench run`` list the same ones, with the same defaults and help text, and what they parse
is the configuration the fields describe."""

from __future__ import annotations

import argparse

import pytest

from longvil.cli import build_parser, main
from longvil.cli.options import config_from_args, config_options
from longvil.config import FLAT, PipelineConfig, VLMOptions


def subparser(*path: str) -> argparse.ArgumentParser:
    parser: argparse.ArgumentParser = build_parser()
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return parser


def pipeline_actions(*path: str) -> list[tuple[str, object, object, str | None, object]]:
    dests = {o.dest for o in config_options()}
    return [
        (a.option_strings[0], a.default, getattr(a.type, "__name__", a.type), a.help, a.choices)
        for a in subparser(*path)._actions
        if a.dest in dests
    ]


def test_imitate_and_bench_run_list_the_same_pipeline_options() -> None:
    imitate, bench = pipeline_actions("imitate"), pipeline_actions("bench", "run")
    assert imitate == bench
    flags = [flag for flag, *_ in imitate]
    assert len(flags) == len(list(config_options())) >= 30
    for flag in ("--max-side", "--max-calls", "--ablation", "--hands", "--no-cache", "--method"):
        assert flag in flags


def test_help_text_and_default_come_from_the_field(capsys: pytest.CaptureFixture[str]) -> None:
    field = PipelineConfig.model_fields["frames"].annotation.model_fields["max_side"]  # type: ignore[union-attr]
    for path in (["imitate"], ["bench", "run"]):
        with pytest.raises(SystemExit):
            build_parser().parse_args([*path, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert f"--max-side N {field.description} (default {field.default})" in text


def parse(*argv: str) -> PipelineConfig:
    ns = build_parser().parse_args(["imitate", "v.mp4", "--objects", "a", "--out", "o", *argv])
    return config_from_args(ns)


def test_nothing_given_is_the_default_configuration() -> None:
    assert parse() == PipelineConfig()
    assert parse().describe() == PipelineConfig().describe()


def test_options_reach_their_fields() -> None:
    c = parse(
        "--max-side", "512", "--retries", "2", "--max-reply-mb", "0.5", "--no-cache",
        "--keyframes-from", "hands", "--ablation", "B", "--max-calls", "7", "--role",
        "GetPlan=vision", "--price", "2.5,10",
    )  # fmt: skip
    assert c.frames.max_side == 512 and c.vlm.attempts == 3 and c.vlm.max_reply_bytes == 500_000
    assert c.vlm.cache is False and c.keyframes.source == "hands" and c.ablation.value == "B"
    assert c.budget.max_calls == 7 and c.roles == {"GetPlan": "vision"}
    assert c.vlm.price == (2.5, 10.0)


def test_the_backend_is_chosen_by_the_configuration() -> None:
    assert parse().backend == "vision"
    assert parse("--preset", "gpt-4o").backend == "openai"
    assert parse("--base-url", "http://127.0.0.1:1/v1").backend == "openai"
    assert parse("--method", "seedo").backend == "openai"
    assert parse("--replay", "t.json").backend == "replay"
    assert parse("--script", "s.json").backend == "scripted"
    assert parse("--backend", "scripted", "--preset", "gpt-4o").backend == "scripted"
    assert PipelineConfig(vlm=VLMOptions(model="m")).backend == "openai"  # the API too


def test_the_record_is_flat_and_validates_back() -> None:
    c = parse("--max-side", "512", "--hands", "skin", "--batched", "--temperature", "0.3")
    record = c.describe()
    assert list(record)[:2] == ["backend", "roles"] and record["max_side"] == 512
    assert record["hands"] == "skin" and record["batched"] is True
    assert set(FLAT) <= set(record) and "temperature" not in record["vlm"]  # type: ignore[operator]
    assert PipelineConfig.model_validate(record) == c


def test_a_value_the_field_refuses_is_one_line_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["imitate", "v.mp4", "--objects", "a", "--out", "o", "--max-tokens", "8"]
    assert main(argv) == 2  # the field says ge=16, so the generated option does
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--max-tokens" in err and "16" in err
