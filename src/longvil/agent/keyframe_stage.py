"""G_plan's first half: the run's keyframes — given, from the planning backend's own
SelectKeyframes role, or from hand speed (cached by video and parameters)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from longvil.agent.frames import (
    FrameSource,
    KeyframeOrigin,
    Keyframes,
    condition_of,
    given_keyframes,
    video_fingerprint,
)
from longvil.agent.keyframe_files import pack_files, unpack_files
from longvil.agent.run_context import RunContext
from longvil.agent.tools import KeyframeRequest, KeyframeSelection, Scene

KEYFRAME_NAMESPACE = "keyframes"
KEYFRAME_VERSION = 1


def keyframe_source(ctx: RunContext) -> str:
    """``backend`` when the planning backend's SelectKeyframes picks the keyframes, else
    ``hands`` (the hand-speed extractor); see :attr:`PipelineConfig.keyframes_from`."""
    wanted = ctx.config.keyframes.source
    if wanted == "hands":
        return "hands"
    name = ctx.config.role_backend("SelectKeyframes")
    if wanted == "backend":
        return "backend"
    # auto: an extractor handed to the pipeline is asked for explicitly
    if not ctx.extractor_given and ctx.registry.has(name, "SelectKeyframes"):
        return "backend"
    return "hands"


def select_keyframes(
    ctx: RunContext,
    video: Path,
    scene: Scene,
    given: Sequence[int] | None,
    given_final: Sequence[int] | None,
    out_dir: Path | None,
) -> tuple[Keyframes, KeyframeSelection | None]:
    """The run's keyframes — given, from the planning backend's SelectKeyframes (its own
    pass over the video), or from hand speed (:meth:`keyframes`) — and where they came
    from, in ``ctx.trace.keyframes``.  The backend's answer is returned too (its kept frames
    draw the run's keyframe strip)."""
    if given is None and keyframe_source(ctx) == "backend":
        backend = ctx.config.role_backend("SelectKeyframes")
        request = KeyframeRequest(
            completion=True,
            condition=ctx.config.keyframes.condition or condition_of(video),
            delta_frames=ctx.config.keyframes.delta_frames,
        )
        sel = ctx.role("SelectKeyframes", backend).select_keyframes(scene, request)
        if out_dir is not None and sel.write_files is not None:
            sel.write_files(out_dir)
        kf = sel.keyframes
        ctx.trace.keyframes = KeyframeOrigin(
            source="backend", by=kf.source, initial=len(kf.initial), final=len(kf.final)
        )
        ctx.trace.add(
            "G_plan",
            "SelectKeyframes",
            backend,
            sel.evidence,
            verdict=f"{len(kf.initial)} keyframes, {len(kf.added)} added by completion",
        )
        return kf, sel
    kf = hand_keyframes(ctx, video, scene.frames, given, given_final, out_dir)
    source: Literal["given", "hands"] = "given" if given is not None else "hands"
    ctx.trace.keyframes = KeyframeOrigin(
        source=source,
        by=kf.source,
        initial=len(kf.initial),
        final=len(kf.final),
        cached=ctx.keyframe_hit,
    )
    return kf, None


def hand_keyframes(
    ctx: RunContext,
    video: Path,
    frames: FrameSource,
    given: Sequence[int] | None = None,
    given_final: Sequence[int] | None = None,
    out_dir: Path | None = None,
) -> Keyframes:
    """The hand-speed keyframe selection: given, from the cache, or extracted (writing the
    extractor's pictures into ``out_dir``)."""
    ctx.keyframe_hit = False
    if given is not None:
        kf = given_keyframes(given, frames.fps, frames.frame_count, "given")
        if given_final is not None:
            fin = given_keyframes(given_final, frames.fps, frames.frame_count)
            kf = kf.model_copy(
                update={
                    "final": fin.final,
                    "added": sorted(set(fin.final) - set(kf.initial)),
                    "completion": "given",
                }
            )
        return kf
    condition = ctx.config.keyframes.condition or condition_of(video)
    params = {
        "completion": True,
        "condition": condition,
        "delta_frames": ctx.config.keyframes.delta_frames,
        "hands": ctx.config.keyframes.hands,
        "version": KEYFRAME_VERSION,
    }
    cache = ctx.cache
    key = ""
    if cache is not None:
        key = (
            video_fingerprint(video) + ":" + ",".join(f"{k}={v}" for k, v in sorted(params.items()))
        )
        hit = cache.get(KEYFRAME_NAMESPACE, key)
        if isinstance(hit, dict) and isinstance(hit.get("keyframes"), dict):
            try:
                cached = Keyframes.model_validate(hit["keyframes"])
            except ValueError:
                cached = None
            # the extractor's files too, so a cached run writes what an uncached one does
            if cached is not None and (out_dir is None or unpack_files(hit.get("files"), out_dir)):
                ctx.keyframe_hit = True
                return cached
    kf = ctx.extractor(
        video,
        True,
        condition,
        ctx.config.keyframes.delta_frames,
        ctx.config.keyframes.hands,
        out_dir,
        ctx.progress,
    )
    if cache is not None:
        files = pack_files(out_dir)
        cache.put(
            KEYFRAME_NAMESPACE, key, {"keyframes": kf.model_dump(mode="json"), "files": files}
        )
    return kf
