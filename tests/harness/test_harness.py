"""The shared harness: one call record, one usage summary, one writer, frame access."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import numpy as np
import pytest

from longvil.agent.records import Trace
from longvil.agent.roles import Evidence
from longvil.baselines.records import BaselineTrace, CallEntry
from longvil.errors import ConfigError, VideoError
from longvil.harness.frames import SharedFrames, check_objects, open_frames, video_fingerprint
from longvil.harness.outputs import write_run_files
from longvil.harness.records import CallRecord, summarize_calls
from longvil.harness.report import write_report
from longvil.outpaths import OutputError
from longvil.vlm.base import ImagePart, Message, TextPart, VLMRequest
from longvil.vlm.scripted import ScriptedVLM
from tests.conftest import SAMPLE_JSON, SAMPLE_VIDEO, requires_shared_video

#: the published layout of a LongVIL trace entry (``trace.json``'s ``entries``), in order
TRACE_ENTRY_KEYS = [
    "seq", "stage", "role", "backend", "steps", "verdict", "changed", "summary", "evidence",
    "model", "endpoint", "request_hash", "latency_s", "prompt_tokens", "completion_tokens",
    "cost_usd", "cached", "http_attempts", "images", "reply", "error",
]  # fmt: skip
#: the published layout of a baseline's trace entry, in order
CALL_ENTRY_KEYS = [
    "seq", "role", "step", "frames", "backend", "model", "endpoint", "request_hash",
    "temperature", "top_p", "max_tokens", "latency_s", "prompt_tokens", "completion_tokens",
    "cost_usd", "cached", "http_attempts", "images", "reply", "parsed",
]  # fmt: skip


def _request(temperature: float = 0.3, top_p: float | None = 0.9) -> VLMRequest:
    image = ImagePart.from_array(np.zeros((8, 8, 3), dtype=np.uint8), 8, "Frame 4")
    return VLMRequest(
        messages=(Message("user", (TextPart("what happens?"), image)),),
        role="GetPlan",
        temperature=temperature,
        max_tokens=77,
        top_p=top_p,
    )


def _call(**kw: object) -> tuple[CallRecord, VLMRequest]:
    request = _request()
    reply = ScriptedVLM(["A hand picks up the green cuboid."], model="m1").complete(request)
    return CallRecord.of(reply, request, "http://127.0.0.1:9/v1", **kw), request  # type: ignore[arg-type]


def test_a_record_carries_the_call_and_sampling_only_when_asked() -> None:
    plain, _ = _call()
    assert (plain.model, plain.reply) == ("m1", "A hand picks up the green cuboid.")
    assert plain.images == ["Frame 4"]  # the image's label
    assert (plain.temperature, plain.top_p, plain.max_tokens) == (None, None, None)
    sampled, _ = _call(sampling=True, images=["frame 4 abc"])
    assert (sampled.temperature, sampled.top_p, sampled.max_tokens) == (0.3, 0.9, 77)
    assert sampled.images == ["frame 4 abc"]


def test_trace_entries_keep_the_published_layout() -> None:
    call, _ = _call()
    trace = Trace()
    trace.add("G_plan", "SelectKeyframes", "vision", Evidence(summary="no call"))
    trace.add("G_plan", "GetPlan", "openai", Evidence(calls=[call]), steps=[1])
    entries = trace.model_dump(mode="json")["entries"]
    assert [list(e) for e in entries] == [TRACE_ENTRY_KEYS, TRACE_ENTRY_KEYS]
    assert entries[0]["request_hash"] is None and entries[0]["reply"] is None
    assert entries[1]["request_hash"] == call.request_hash and entries[1]["model"] == "m1"
    assert entries[1]["backend"] == "openai"  # the role's backend, not the reply's
    # the JSON dump is the same document
    assert json.loads(trace.model_dump_json())["entries"] == entries


def test_trace_entries_write_sampling_once_it_is_recorded() -> None:
    call, _ = _call(sampling=True)
    trace = Trace()
    trace.add("G_plan", "GetPlan", "openai", Evidence(calls=[call]))
    entry = trace.model_dump(mode="json")["entries"][0]
    assert (entry["temperature"], entry["top_p"], entry["max_tokens"]) == (0.3, 0.9, 77)


def test_baseline_entries_keep_the_published_layout() -> None:
    request = _request(temperature=0, top_p=None)
    reply = ScriptedVLM(["Objects: a"], model="m2").complete(request)
    entry = CallEntry.of(
        reply, request, "e", sampling=True, seq=1, role="objects", step=None, frames=[3]
    )
    trace = BaselineTrace(method="seedo", entries=[entry])
    (dumped,) = trace.model_dump(mode="json")["entries"]
    assert list(dumped) == CALL_ENTRY_KEYS
    assert (dumped["temperature"], dumped["top_p"], dumped["max_tokens"]) == (0.0, None, 77)


def test_one_usage_summary_for_both_traces() -> None:
    first, _ = _call()
    second = first.model_copy(update={"cached": True, "cost_usd": 0.25, "http_attempts": 2})
    trace = Trace()
    trace.add("G_plan", "GetPlan", "openai", Evidence(calls=[first, second]))
    trace.add("R_plan", "TemporalVerify", "vision")  # no call: not counted
    base = BaselineTrace(
        method="gpt4v",
        entries=[
            CallEntry(seq=i + 1, role="GetPlan", **c.model_dump())
            for i, c in enumerate([first, second])
        ],
    )
    assert trace.summarize() == base.summarize()
    usage = summarize_calls([("GetPlan", first), ("GetPlan", second)])
    assert usage == trace.usage
    assert (usage.calls, usage.cached_calls, usage.http_attempts) == (2, 1, 2 + first.http_attempts)
    assert usage.calls_by_role == {"GetPlan": 2}


def test_the_writer_writes_every_file_in_the_published_format(tmp_path: Path) -> None:
    trace = Trace(video="v.mp4")
    paths = write_run_files(
        tmp_path / "run",
        result={"action_sequences": ["é"], "code": ["pick()"]},
        trace=trace,
        program="pick()\n",
        json_files={"extra.json": {"a": 1}},
        pictures={"k.png": lambda: b"\x89PNG", "s.png": b"PNG2"},
    )
    assert sorted(paths) == ["extra.json", "k.png", "program", "result", "s.png", "trace"]
    text = paths["result"].read_text(encoding="utf-8")
    assert text == '{\n  "action_sequences": [\n    "é"\n  ],\n  "code": [\n    "pick()"\n  ]\n}\n'
    assert json.loads(paths["trace"].read_text())["video"] == "v.mp4"
    assert paths["k.png"].read_bytes() == b"\x89PNG"
    assert not list((tmp_path / "run").glob("*.tmp"))


def test_the_writer_names_the_file_it_cannot_write(tmp_path: Path) -> None:
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "trace.json").mkdir()  # a folder in the way of the file
    with pytest.raises(OutputError, match=r"trace\.json") as info:
        write_run_files(tmp_path / "run", result={"code": []}, trace=Trace())
    assert info.value.exit_code == 2
    # what was finished before the failure stays, whole
    assert json.loads((tmp_path / "run" / "Result.json").read_text()) == {"code": []}


def test_object_lists_are_checked_once() -> None:
    assert check_objects([" red cube ", "", "blue bowl"]) == ("red cube", "blue bowl")
    with pytest.raises(ConfigError, match="listed twice"):
        check_objects(["red cube", "Red  Cube"])
    with pytest.raises(ConfigError, match="empty"):
        check_objects([" "])


def test_open_frames_refuses_a_missing_video(tmp_path: Path) -> None:
    with pytest.raises(VideoError, match="no such video"):
        open_frames(tmp_path / "absent.mp4")


@requires_shared_video()
def test_shared_frames_over_the_real_video_from_many_threads() -> None:
    source = open_frames(SAMPLE_VIDEO)
    frames = SharedFrames(source, capacity=4)
    try:
        expected = {i: source.read(i).copy() for i in (0, 30, 60)}
        seen: list[bool] = []

        def read() -> None:
            for i in (60, 0, 30, 60):
                seen.append(bool(np.array_equal(frames.read(i), expected[i])))

        threads = [threading.Thread(target=read) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert seen and all(seen)
        assert frames.frame_count == source.frame_count > 60
    finally:
        frames.close()
    assert len(video_fingerprint(SAMPLE_VIDEO)) == 64


@pytest.mark.skipif(not SAMPLE_JSON.is_file(), reason="the real sample is absent")
def test_one_report_writer_takes_a_task_or_its_file(tmp_path: Path) -> None:
    run = tmp_path / "run"
    write_run_files(run, result={"action_sequences": [], "code": []}, trace=Trace())
    with_task = write_report(run, SAMPLE_JSON).read_text(encoding="utf-8")
    assert "pick(" in with_task  # the ground truth is compared
    reduced = tmp_path / "objects_only.json"
    reduced.write_text('{"object_list": ["a"]}', encoding="utf-8")  # no id, no level: not a task
    without = write_report(run, reduced).read_text(encoding="utf-8")
    assert "pick(" not in without
    assert write_report(run).read_text(encoding="utf-8") == without
