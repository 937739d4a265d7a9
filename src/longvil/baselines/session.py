"""The harness every baseline runs in: the same VLM, cache, cost accounting and outputs as LongVIL.

A :class:`Session` is one video under one method.  It opens the video, builds the model exactly
as the pipeline does (:func:`longvil.harness.models.open_vlm`: ``--backend``, ``--base-url``,
``--model``, ``--preset``, retries, timeouts, the request cache), records every call in a
:class:`~longvil.baselines.records.BaselineTrace`, and :func:`run_session` writes the published
outputs: ``Result.json`` (``{"action_sequences": [sentences], "code": [one block per step]}``,
compiled from the method's steps by :func:`longvil.program.compile.compile_steps`),
``trace.json`` and the method's pictures (:func:`longvil.harness.outputs.write_run_files`, the
writer LongVIL's pipeline uses too).  On failure only ``trace.json`` is written (with the
error) and the error is raised.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel

from longvil.baselines.prompting import Turn
from longvil.baselines.records import BaselineTrace, CallEntry, StepOutcome
from longvil.config import PipelineConfig
from longvil.domain import PlanStep
from longvil.errors import ConfigError, LongvilError
from longvil.harness.frames import SharedFrames, check_objects, open_frames, video_fingerprint
from longvil.harness.models import config_cache, open_vlm
from longvil.harness.outputs import write_run_files
from longvil.methods import MethodRun
from longvil.program.compile import compile_steps
from longvil.vlm.base import VLM, ImagePart, Message, Part, TextPart, VLMReply, VLMRequest
from longvil.vlm.cache import Cache
from longvil.vlm.providers import VLM_PROVIDERS


class Session:
    """One video under one baseline method."""

    def __init__(
        self,
        method: str,
        config: PipelineConfig,
        video: Path,
        objects: Sequence[str],
        *,
        variant: dict[str, Any],
        options: dict[str, Any],
        vlm: VLM | None = None,
        cache: Cache | None = None,
        progress: bool = False,
    ) -> None:
        if config.roles:
            raise ConfigError(f"--role is for LongVIL's tool roles; {method} takes none")
        if vlm is None and config.backend not in VLM_PROVIDERS:
            raise ConfigError(
                f"{method} asks a vision-language model: --backend must be one of "
                f"{', '.join(VLM_PROVIDERS.names())}, not {config.backend!r}"
            )
        self.method = method
        self.config = config
        self.video = Path(video)
        self.progress = progress
        self.trace = BaselineTrace(
            method=method,
            variant=dict(variant),
            video=str(video),
            objects=[str(o) for o in objects],
            config={"method": method, **config.describe()},
            options=dict(options),
        )
        self.objects = check_objects(objects)
        self.cache = cache if cache is not None else config_cache(config)
        self._given_vlm = vlm
        self._vlm: VLM | None = None
        self._frames: SharedFrames | None = None
        self.pictures: dict[str, bytes] = {}
        self.files: dict[str, Any] = {}  # extra JSON files to write beside Result.json

    # -- the video ----------------------------------------------------------------------------

    @property
    def frames(self) -> SharedFrames:
        if self._frames is None:
            self._frames = SharedFrames(open_frames(self.video))
            if self.video.exists():
                self.trace.video_sha256 = video_fingerprint(self.video)
        return self._frames

    def close(self) -> None:
        if self._frames is not None:
            self._frames.close()

    # -- the model ----------------------------------------------------------------------------

    @property
    def vlm(self) -> VLM:
        if self._vlm is None:
            self._vlm = open_vlm(self.config.backend, self.config, self.cache, self._given_vlm)
        return self._vlm

    def calls_left(self) -> int | None:
        """Model calls ``--max-calls`` still allows (``None``: no limit)."""
        if self.config.budget.max_calls is None:
            return None
        return max(0, self.config.budget.max_calls - len(self.trace.entries))

    def image(
        self, rgb: npt.NDArray[np.uint8], max_side: int, label: str | None = None
    ) -> ImagePart:
        return ImagePart.from_array(rgb, max_side, label, self.config.frames.jpeg_quality)

    def ask(
        self,
        role: str,
        turns: Sequence[Turn],
        images: Sequence[ImagePart] = (),
        *,
        temperature: float,
        max_tokens: int,
        top_p: float | None = None,
        step: int | None = None,
        frames: Sequence[int] = (),
        fresh: bool = False,
    ) -> tuple[VLMReply, CallEntry]:
        """One model call: ``turns`` as messages, ``images`` appended to the last user turn.
        ``fresh`` skips the request cache (a retry after an unusable reply)."""
        messages: list[Message] = []
        last_user = max(i for i, t in enumerate(turns) if t.speaker == "user")
        for i, t in enumerate(turns):
            parts: list[Part] = [TextPart(t.text)]
            if i == last_user:
                parts.extend(images)
            messages.append(Message(t.speaker, tuple(parts)))
        tags = {"steps": str(step)} if step is not None else {}
        request = VLMRequest(
            messages=tuple(messages),
            role=role,
            temperature=temperature,
            max_tokens=max_tokens,
            top_p=top_p,
            force_cache=self.config.vlm.force_cache and not fresh,
            tags=tags,
        )
        vlm = self.vlm
        if fresh:
            vlm = getattr(vlm, "inner", vlm)
        reply = vlm.complete(request)
        labels = [f"frame {f}" for f in frames]
        entry = CallEntry.of(
            reply,
            request,
            vlm.endpoint,
            images=[
                f"{labels[k]} {img.sha256[:12]}" if k < len(labels) else img.sha256[:12]
                for k, img in enumerate(request.images)
            ],
            sampling=True,
            seq=len(self.trace.entries) + 1,
            role=role,
            step=step,
            frames=[int(f) for f in frames],
        )
        self.trace.entries.append(entry)
        return reply, entry


Body = Callable[[Session], tuple[list[PlanStep], list[StepOutcome]]]


class SessionMethod:
    """A baseline that runs as one :class:`Session`: :meth:`imitate` opens it with the
    method's :meth:`describe` (less its options) as the trace's variant, runs :meth:`_run` in it
    and writes the run folder (:func:`run_session`)."""

    name: str
    config: PipelineConfig
    options: BaseModel
    _vlm: VLM | None

    def describe(self) -> dict[str, Any]:
        raise NotImplementedError

    def _run(self, s: Session) -> tuple[list[PlanStep], list[StepOutcome]]:
        raise NotImplementedError

    def imitate(
        self, video: Path, objects: Sequence[str], out_dir: Path, progress: bool = False
    ) -> MethodRun:
        details = self.describe()
        session = Session(
            self.name,
            self.config,
            Path(video),
            objects,
            variant={k: v for k, v in details.items() if k != "options"},
            options=self.options.model_dump(mode="json"),
            vlm=self._vlm,
            progress=progress,
        )
        return run_session(session, self._run, Path(out_dir))


def run_session(session: Session, body: Body, out_dir: Path) -> MethodRun:
    """Run ``body`` (the method: steps in, outcomes for the trace) and write the outputs."""
    out = Path(out_dir)
    trace = session.trace
    started = time.monotonic()
    try:
        steps, outcomes = body(session)
    except LongvilError as exc:
        trace.status, trace.error = "failed", str(exc)
        trace.wall_s = round(time.monotonic() - started, 3)
        trace.summarize()
        write_run_files(out, trace=trace)
        raise
    finally:
        session.close()
    trace.steps = outcomes
    trace.wall_s = round(time.monotonic() - started, 3)
    usage = trace.summarize()
    blocks = compile_steps([s.atomic() for s in steps])
    result = {"action_sequences": [s.sentence() for s in steps], "code": blocks}
    write_run_files(
        out, result=result, trace=trace, json_files=session.files, pictures=session.pictures
    )
    return MethodRun(
        calls=usage.calls - usage.cached_calls,
        cost_usd=usage.cost_usd,
        action_sequences=list(result["action_sequences"]),
        notes=list(trace.notes),
    )
