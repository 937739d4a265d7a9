"""Pipeline configuration and the paper's ablation presets.

=====  ===================  ====================  ===============  ===============
preset keyframe completion   plan reflection        code reflection  paper row
=====  ===================  ====================  ===============  ===============
A      no                   no                    no               base
B      yes                  no                    no               +keyframe completion
C      yes                  yes                   no               +R_plan
D      yes                  yes                   yes              +R_code (default)
=====  ===================  ====================  ===============  ===============

Which backend answers each role: ``backend`` for the visual roles (GetPlan, TemporalVerify,
SpatialVerify, CorrectPlan); GenerateCode is the deterministic ``compiler`` unless
``codegen="vlm"``; CodeVerify always runs the static checker and, with ``code_verify="vlm"``,
asks ``backend`` too; CorrectCode asks ``backend`` whenever a model wrote or reviewed the code
(else the ``compiler``; it also stands in when a correction fails the static check or the call
budget is spent).  ``roles`` overrides any of these by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_serializer, field_validator

from longvil.errors import ConfigError
from longvil.perception.config import VisionConfig

ROLES: tuple[str, ...] = (
    "GetPlan",
    "TemporalVerify",
    "SpatialVerify",
    "CorrectPlan",
    "GenerateCode",
    "CodeVerify",
    "CorrectCode",
)
#: Roles a backend may answer but the pipeline does not require.  ``SelectKeyframes``: the
#: keyframes from the backend's own look at the video (the vision backend's hand track), used
#: instead of the hand-speed extractor where ``keyframes_from`` allows it (docs/keyframes.md).
OPTIONAL_ROLES: tuple[str, ...] = ("SelectKeyframes",)
ALL_ROLES: tuple[str, ...] = ROLES + OPTIONAL_ROLES


class Ablation(StrEnum):
    A = "A"
    B = "B"
    C = "C"
    D = "D"


@dataclass(frozen=True)
class AblationPreset:
    name: Ablation
    keyframe_completion: bool
    plan_reflection: bool
    code_reflection: bool
    description: str


ABLATIONS: dict[Ablation, AblationPreset] = {
    Ablation.A: AblationPreset(
        Ablation.A, False, False, False, "base: keyframes, GetPlan, GenerateCode"
    ),
    Ablation.B: AblationPreset(Ablation.B, True, False, False, "+ keyframe completion"),
    Ablation.C: AblationPreset(Ablation.C, True, True, False, "+ plan reflection (R_plan)"),
    Ablation.D: AblationPreset(Ablation.D, True, True, True, "+ code reflection (R_code)"),
}


class VLMOptions(BaseModel):
    """How to reach the model (never the key itself: only the name of its variable)."""

    model_config = ConfigDict(extra="forbid")

    preset: str | None = None
    model: str | None = None
    base_url: str | None = None
    api_key_env: str | None = None
    timeout_s: float = Field(120.0, gt=0)
    attempts: int = Field(5, ge=1, le=20)
    backoff_s: float = Field(0.5, ge=0)
    price: tuple[float, float] | None = None
    replay: Path | None = None
    script: Path | None = None
    #: the longest ``Retry-After`` honoured (seconds); a longer one is cut to it and said so
    max_retry_after_s: float = Field(60.0, ge=0, le=3600)
    #: the largest reply body accepted (bytes)
    max_reply_bytes: int = Field(2_000_000, ge=1024, le=1_000_000_000)

    @field_serializer("base_url")
    def _public_base_url(self, url: str | None) -> str | None:
        """Recorded without user info or secret query values (``trace.json``, ``run.json``)."""
        from longvil.redact import redact_url

        return redact_url(url) if url is not None else None


class PipelineConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    backend: str = "vision"
    roles: dict[str, str] = Field(default_factory=dict)
    ablation: Ablation = Ablation.D
    batched: bool = False
    codegen: Literal["compiler", "vlm"] = "compiler"
    code_verify: Literal["static", "vlm"] = "static"
    temperature: float = Field(0.0, ge=0, le=2)
    max_tokens: int = Field(2048, ge=16)
    max_side: int = Field(768, ge=64, le=4096)
    jpeg_quality: int = Field(85, ge=30, le=100)
    max_calls: int | None = Field(None, ge=1)
    concurrency: int = Field(4, ge=1, le=32)
    segment_frames: int = Field(6, ge=2, le=16)
    cache: bool = True
    cache_dir: Path | None = None
    force_cache: bool = False
    hands: str = "auto"
    #: where the keyframes come from: ``auto`` — the planning backend's own SelectKeyframes role
    #: where it has one (the vision backend: its hand track), else the hand-speed extractor;
    #: ``hands`` — always the hand-speed extractor (MediaPipe / skin, ``hands``); ``backend`` —
    #: always the backend's role (an error where it has none)
    keyframes_from: Literal["auto", "backend", "hands"] = "auto"
    delta_frames: int | None = Field(None, ge=1)
    condition: Literal["clean", "complex"] | None = None
    vlm: VLMOptions = Field(default_factory=VLMOptions)
    #: the vision backend's thresholds (``--vision-config FILE.json``; docs/vision.md)
    vision: VisionConfig = Field(default_factory=VisionConfig)
    #: options of a baseline method (``--method-option KEY=VALUE``; each method validates its own)
    method_options: dict[str, str] = Field(default_factory=dict)

    @field_validator("roles")
    @classmethod
    def _roles(cls, v: dict[str, str]) -> dict[str, str]:
        for role in v:
            if role not in ALL_ROLES:
                raise ValueError(f"unknown role {role!r} (roles: {', '.join(ALL_ROLES)})")
        return v

    @property
    def preset(self) -> AblationPreset:
        return ABLATIONS[self.ablation]

    def role_backend(self, role: str) -> str:
        """The backend that answers ``role`` under this configuration."""
        if role not in ALL_ROLES:
            raise ConfigError(f"unknown role {role!r} (roles: {', '.join(ALL_ROLES)})")
        if role in self.roles:
            return self.roles[role]
        if role == "SelectKeyframes":
            return self.role_backend("GetPlan")  # the backend that plans picks its keyframes
        if role == "GenerateCode":
            return "compiler" if self.codegen == "compiler" else self.backend
        if role == "CorrectCode" and self.codegen == "compiler" and self.code_verify == "static":
            return "compiler"  # compiled code always passes the static check: nothing to ask
        return self.backend

    def call_budget(self, steps: int) -> int:
        """The most model calls one video may make with ``steps`` plan steps (see docs/calls.md)."""
        if self.max_calls is not None:
            return self.max_calls
        return 5 if self.batched else 2 * steps + 4

    def describe(self) -> dict[str, object]:
        """The configuration as written to ``trace.json`` (no secret is part of it)."""
        return self.model_dump(mode="json")


def parse_method_options(items: list[str] | None) -> dict[str, str]:
    """``["hand=right", "outlines=none"]`` → ``{"hand": "right", "outlines": "none"}``."""
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--method-option takes KEY=VALUE, not {item!r}")
        out[key.strip().replace("-", "_")] = value.strip()
    return out


def parse_role_overrides(items: list[str] | None) -> dict[str, str]:
    """``["GetPlan=vision", ...]`` → ``{"GetPlan": "vision"}``."""
    out: dict[str, str] = {}
    for item in items or []:
        role, sep, backend = item.partition("=")
        if not sep or not role.strip() or not backend.strip():
            raise ConfigError(f"--role takes ROLE=BACKEND, not {item!r}")
        if role.strip() not in ALL_ROLES:
            raise ConfigError(f"unknown role {role.strip()!r} (roles: {', '.join(ALL_ROLES)})")
        out[role.strip()] = backend.strip()
    return out
