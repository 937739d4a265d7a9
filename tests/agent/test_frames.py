"""Keyframe inputs and the keyframe cache."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from longvil.agent.frames import Keyframes, condition_of, given_keyframes, read_keyframes_arg
from longvil.agent.pipeline import Pipeline
from longvil.config import PipelineConfig
from longvil.errors import ConfigError
from longvil.vlm.cache import Cache
from longvil.vlm.scripted import ScriptedVLM
from tests.agent.support import OBJECTS, RECORDED_KEYFRAMES, VIDEO


def test_read_keyframes_arg(tmp_path: Path) -> None:
    assert read_keyframes_arg("0, 43,75") == ([0, 43, 75], None)
    f = tmp_path / "k.json"
    f.write_text(
        json.dumps({"keyframes": [0, 43, 311], "added": [120], "final": [0, 43, 120, 311]})
    )
    assert read_keyframes_arg(str(f)) == ([0, 43, 311], [0, 43, 120, 311])
    f.write_text(json.dumps({"keyframes": [0, 43], "added": [20]}))
    assert read_keyframes_arg(str(f)) == ([0, 43], [0, 20, 43])
    f.write_text("[5, 1]")
    assert read_keyframes_arg(str(f)) == ([5, 1], None)
    with pytest.raises(ConfigError, match="cannot read"):
        read_keyframes_arg(str(tmp_path / "nope.json"))


def test_given_keyframes_validates() -> None:
    kf = given_keyframes([75, 0, 43, 43], 30.0, 312)
    assert kf.initial == kf.final == [0, 43, 75]
    with pytest.raises(ConfigError, match="outside the video"):
        given_keyframes([312], 30.0, 312)
    with pytest.raises(ConfigError, match="no keyframes"):
        given_keyframes([], 30.0, 312)


def test_condition_of() -> None:
    assert condition_of(Path("level1_x_complex.mp4")) == "complex"
    assert condition_of(Path("level1_x_clean.mp4")) == "clean"


def test_ablation_a_uses_keyframes_before_completion(frames: Any) -> None:
    vlm = ScriptedVLM(['{"actions": []}', '{"actions": []}'])
    initial, final = [0, 75, 311], [0, 43, 75, 138, 311]
    for ablation, want in (("A", initial), ("B", final)):
        pipe = Pipeline(
            PipelineConfig(backend="scripted", cache=False, ablation=ablation),
            vlms={"scripted": vlm},
        )
        res = pipe.run(VIDEO, OBJECTS, keyframes=initial, keyframes_final=final, frames=frames)
        assert res.plan.keyframes_used == want
        assert [i.label for i in vlm.requests[-1].images] == [f"Frame {k}" for k in want]


def test_extraction_is_injected_and_cached(frames: Any, tmp_path: Path) -> None:
    calls: list[tuple[Any, ...]] = []

    def extractor(
        video: Path, completion: bool, condition: str, delta: int | None, hands: str,
        out_dir: Path | None = None, progress: bool = False,
    ) -> Keyframes:  # fmt: skip
        calls.append((video, completion, condition, delta, hands, out_dir))
        return Keyframes(fps=30.0, frame_count=312, initial=[0, 75, 311], added=[43], final=[0, 43, 75, 311],
                         completion="paper", source="test")  # fmt: skip

    cache = Cache(tmp_path)
    for _ in range(2):
        vlm = ScriptedVLM(['{"actions": []}'])
        pipe = Pipeline(
            PipelineConfig(backend="scripted"),
            extractor=extractor,
            vlms={"scripted": vlm},
            cache=cache,
        )
        res = pipe.run(VIDEO, OBJECTS, frames=frames)
        assert res.plan.keyframes_used == [0, 43, 75, 311]
    assert calls == [
        (VIDEO, True, "clean", None, "auto", None)
    ]  # extracted once, then from the cache
    assert cache.count("keyframes") == 1
    assert RECORDED_KEYFRAMES  # (the recorded upstream keyframes are what the CLI tests pass)


def test_a_cached_extraction_writes_the_same_keyframe_files(frames: Any, tmp_path: Path) -> None:
    """The second run, served from the cache, still gets keyframes/ (speed plot and all)."""
    calls: list[Path | None] = []

    def extractor(
        video: Path, completion: bool, condition: str, delta: int | None, hands: str,
        out_dir: Path | None = None, progress: bool = False,
    ) -> Keyframes:  # fmt: skip
        calls.append(out_dir)
        assert out_dir is not None
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "speed_plot.png").write_bytes(b"\x89PNG plot " + bytes(range(256)))
        (out_dir / "keyframes.json").write_text('{"keyframes": [0, 75, 311]}')
        return Keyframes(fps=30.0, frame_count=312, initial=[0, 75, 311], final=[0, 75, 311],
                         completion="paper", source="test")  # fmt: skip

    cache = Cache(tmp_path / "cache")
    written = []
    for k in range(2):
        pipe = Pipeline(
            PipelineConfig(backend="scripted"),
            extractor=extractor,
            vlms={"scripted": ScriptedVLM(['{"actions": []}'])},
            cache=cache,
        )
        out = tmp_path / f"run{k}" / "keyframes"
        pipe.run(VIDEO, OBJECTS, frames=frames, keyframe_dir=out)
        written.append({p.name: p.read_bytes() for p in out.iterdir()})
    assert len(calls) == 1  # the second run was served from the cache
    assert written[1] == written[0] and set(written[0]) == {"speed_plot.png", "keyframes.json"}
