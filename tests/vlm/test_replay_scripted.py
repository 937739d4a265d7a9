"""Replay transcripts and scripted models."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from longvil.errors import BackendError, ConfigError
from longvil.vlm.base import Message, VLMRequest
from longvil.vlm.replay import ReplayVLM
from longvil.vlm.scripted import ScriptedVLM


def req(role: str, text: str = "q") -> VLMRequest:
    return VLMRequest((Message.user(text),), role=role)


def test_replay_by_role_and_hash(tmp_path: Path) -> None:
    r1, r2 = req("GetPlan", "a"), req("GetPlan", "b")
    path = tmp_path / "t.jsonl"
    path.write_text(
        "\n".join(
            json.dumps(e)
            for e in [
                {
                    "role": "GetPlan",
                    "request_hash": r1.hash("gpt-4o"),
                    "text": "first",
                    "model": "gpt-4o",
                },
                {
                    "role": "GetPlan",
                    "request_hash": r2.hash("gpt-4o"),
                    "text": "second",
                    "model": "gpt-4o",
                },
                {"role": "SpatialVerify", "request_hash": "*", "text": "any"},
            ]
        )
    )
    vlm = ReplayVLM(path)
    assert vlm.complete(r2).text == "second"
    assert vlm.complete(r1).text == "first"
    assert vlm.complete(req("SpatialVerify", "whatever")).text == "any"
    with pytest.raises(BackendError, match="no recorded reply for role TemporalVerify"):
        vlm.complete(req("TemporalVerify"))
    with pytest.raises(BackendError, match="role GetPlan"):
        vlm.complete(req("GetPlan", "never asked"))


def test_replay_reads_a_trace(tmp_path: Path) -> None:
    r = req("CorrectPlan")
    trace = {"entries": [
        {"role": "GenerateCode", "backend": "compiler", "reply": None},
        {"role": "CorrectPlan", "request_hash": r.hash("m"), "reply": "fixed", "model": "m"},
    ]}  # fmt: skip
    path = tmp_path / "trace.json"
    path.write_text(json.dumps(trace))
    assert ReplayVLM(path).complete(r).text == "fixed"


def test_replay_bad_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        ReplayVLM(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="JSON"):
        ReplayVLM(bad)


def test_scripted_forms() -> None:
    seq = ScriptedVLM(["a", "b"])
    assert [seq.complete(req("X")).text for _ in range(2)] == ["a", "b"]
    with pytest.raises(BackendError, match="no reply left for role X"):
        seq.complete(req("X"))
    by_role = ScriptedVLM({"A": ["1"], "B": ["2"]})
    assert by_role.complete(req("B")).text == "2" and by_role.complete(req("A")).text == "1"
    fn = ScriptedVLM(lambda r: f"echo {r.role}")
    assert fn.complete(req("Z")).text == "echo Z" and len(fn.requests) == 1
    boom = ScriptedVLM([BackendError("down")])
    with pytest.raises(BackendError, match="down"):
        boom.complete(req("A"))


def test_script_server_from_the_command_line(tmp_path: Path) -> None:
    import subprocess
    import sys

    from longvil.vlm.openai_compat import OpenAICompatVLM, RetryPolicy

    script = tmp_path / "s.json"
    script.write_text(json.dumps({"GetPlan": ["first", "again"]}))
    proc = subprocess.Popen(
        [sys.executable, "-m", "longvil.vlm.testing", str(script)],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        url = line.split(" at ", 1)[1].split(" ", 1)[0]
        vlm = OpenAICompatVLM(base_url=url, environ={}, retry=RetryPolicy(attempts=3, base_s=0.05))
        texts = [vlm.complete(req("GetPlan", str(i))).text for i in range(3)]
        assert texts == ["first", "again", "again"]
    finally:
        proc.terminate()
        proc.wait(timeout=10)


DEEP = b"[" * 1000 + b"]" * 1000


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (DEEP, "nested deeper than"),
        (b'[{"role": "GetPlan", "text": "x", "prompt_tokens": NaN}]', "NaN"),
        (b'{"role": "GetPlan", "text": "x"}\n' + DEEP, "nested deeper than"),
    ],
)
def test_a_transcript_that_is_not_usable_json_is_one_clear_error(
    tmp_path: Path, content: bytes, reason: str
) -> None:
    path = tmp_path / "t.json"
    path.write_bytes(content)
    with pytest.raises(ConfigError) as err:
        ReplayVLM(path)
    assert str(err.value).startswith(str(path)) and reason in str(err.value)
    assert "\n" not in str(err.value)


def test_a_transcript_with_a_bom_is_read(tmp_path: Path) -> None:
    path = tmp_path / "t.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps([{"role": "GetPlan", "text": "hi"}]).encode())
    assert ReplayVLM(path).complete(req("GetPlan")).text == "hi"


def test_a_deep_script_file_is_one_clear_error(tmp_path: Path) -> None:
    from longvil.agent.vlm_roles import build_vlm
    from longvil.config import PipelineConfig, VLMOptions

    path = tmp_path / "script.json"
    path.write_bytes(b'{"GetPlan": ' + DEEP + b"}")
    config = PipelineConfig(backend="scripted", vlm=VLMOptions(script=path))
    with pytest.raises(ConfigError) as err:
        build_vlm("scripted", config)
    assert str(err.value).startswith(f"{path}: the script is not usable JSON (")
    assert "nested deeper than" in str(err.value)
    proc = subprocess.run(
        [sys.executable, "-m", "longvil.vlm.testing", str(path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "nested deeper than" in proc.stderr.strip().splitlines()[-1]
