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

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    field_serializer,
    field_validator,
    model_validator,
)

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


class Cli:
    """How a configuration field appears on the command line (``Annotated`` metadata).

    The field itself holds the default, the bounds (``ge``/``le``, from which the argparse
    ``type=`` is generated) and the help text (``description``); this adds only what is the
    command line's own: the flag, its metavar, and where the option's value is not the field's
    (``--retries`` counts retries, the field ``attempts``), the parser and the conversion.
    """

    __slots__ = ("flag", "metavar", "negate", "parse", "repeat", "shown", "to_field")

    def __init__(
        self,
        flag: str,
        metavar: str | None = None,
        *,
        parse: Callable[[str], Any] | None = None,
        to_field: Callable[[Any], Any] | None = None,
        shown: object = None,
        negate: bool = False,
        repeat: bool = False,
    ) -> None:
        self.flag = flag
        self.metavar = metavar
        self.parse = parse  # replaces the type generated from the field's bounds
        self.to_field = to_field  # the option's value -> the field's value
        self.shown = shown  # the default as the option states it (where to_field converts)
        self.negate = negate  # a bool field that is on by default; the flag turns it off
        self.repeat = repeat  # may be given several times (a list, converted by to_field)


def _price(text: str) -> tuple[float, float]:
    from longvil import cli_types as num

    return num.price(text)


def _mb_to_bytes(mb: float) -> int:
    return round(mb * 1e6)


def _plus_one(n: int) -> int:
    return n + 1


def _retries(text: str) -> int:
    from longvil import cli_types as num

    return num.int_in(0, 19)(text)


def _reply_mb(text: str) -> float:
    from longvil import cli_types as num

    return num.float_in(0.001, 1000.0)(text)


def _vision_file(path: Path | None) -> Any:
    from longvil.perception.config import VisionConfig, load_vision_config

    return VisionConfig() if path is None else load_vision_config(path)


def _roles_of(items: list[str] | None) -> dict[str, str]:
    return parse_role_overrides(items)


def _method_options_of(items: list[str] | None) -> dict[str, str]:
    return parse_method_options(items)


class VLMOptions(BaseModel):
    """The ``vlm`` group: how to reach the model (never the key itself: only the name of its
    variable), how to sample it, and the request cache."""

    model_config = ConfigDict(extra="forbid")

    preset: Annotated[str | None, Cli("--preset")] = Field(
        None, description="gpt-4o, qwen-vl-max, gemini, vllm, ollama, lmstudio"
    )
    model: Annotated[str | None, Cli("--model")] = Field(
        None, description="model name (default: the preset's)"
    )
    base_url: Annotated[str | None, Cli("--base-url", "URL")] = Field(
        None, description="any OpenAI-compatible endpoint"
    )
    api_key_env: Annotated[str | None, Cli("--api-key-env", "VAR")] = Field(
        None, description="environment variable holding the key"
    )
    timeout_s: Annotated[float, Cli("--timeout", "S")] = Field(
        120.0, gt=0, le=3600, description="per-call timeout"
    )
    attempts: Annotated[int, Cli("--retries", "N", parse=_retries, to_field=_plus_one, shown=4)] = (
        Field(5, ge=1, le=20, description="retries after the first attempt")
    )
    backoff_s: Annotated[float, Cli("--backoff", "S")] = Field(
        0.5, ge=0, le=600, description="first retry delay"
    )
    price: Annotated[tuple[float, float] | None, Cli("--price", "IN,OUT", parse=_price)] = Field(
        None, description="USD per million input,output tokens"
    )
    replay: Annotated[Path | None, Cli("--replay", "FILE")] = Field(
        None, description="transcript for --backend replay"
    )
    script: Annotated[Path | None, Cli("--script", "FILE")] = Field(
        None, description="replies for --backend scripted"
    )
    max_retry_after_s: Annotated[float, Cli("--max-retry-after", "S")] = Field(
        60.0,
        gt=0,
        le=3600,
        description="longest Retry-After honoured; a longer one is cut to it",
    )
    max_reply_bytes: Annotated[
        int, Cli("--max-reply-mb", "MB", parse=_reply_mb, to_field=_mb_to_bytes, shown=2)
    ] = Field(2_000_000, ge=1024, le=1_000_000_000, description="reply size cap")
    temperature: Annotated[float, Cli("--temperature", "T")] = Field(
        0.0,
        ge=0,
        le=2,
        description="sampling temperature of the model calls (above 0 calls are not cached)",
    )
    max_tokens: Annotated[int, Cli("--max-tokens", "N")] = Field(
        2048, ge=16, le=131072, description="longest model reply"
    )
    cache: Annotated[bool, Cli("--no-cache", negate=True)] = Field(
        True, description="do not read or write the request cache"
    )
    cache_dir: Annotated[Path | None, Cli("--cache-dir", "DIR")] = Field(
        None, description="the request cache (default $LONGVIL_CACHE_DIR or ~/.cache/longvil)"
    )
    force_cache: Annotated[bool, Cli("--force-cache")] = Field(
        False, description="cache calls even with temperature > 0"
    )

    @field_serializer("base_url")
    def _public_base_url(self, url: str | None) -> str | None:
        """Recorded without user info or secret query values (``trace.json``, ``run.json``)."""
        from longvil.redact import redact_url

        return redact_url(url) if url is not None else None


class KeyframeConfig(BaseModel):
    """The ``keyframes`` group: where the keyframes come from and how they are completed."""

    model_config = ConfigDict(extra="forbid")

    #: ``auto`` — the planning backend's own SelectKeyframes role where it has one (the vision
    #: backend: its hand track), else the hand-speed extractor; ``hands`` — always the
    #: hand-speed extractor (MediaPipe / skin, ``hands``); ``backend`` — always the backend's
    #: role (an error where it has none)
    source: Annotated[Literal["auto", "backend", "hands"], Cli("--keyframes-from")] = Field(
        "auto",
        description=(
            "auto: the backend's own keyframes where it has them (vision: its hand track, one "
            "decode, no MediaPipe), else hand speed; hands: always hand speed (--hands); "
            "backend: always the backend's (docs/keyframes.md)"
        ),
    )
    hands: Annotated[str, Cli("--hands")] = Field(
        "auto", description="hand tracker for keyframes (auto, mediapipe, skin or a plug-in's)"
    )
    delta_frames: Annotated[int | None, Cli("--delta-frames", "N")] = Field(
        None, ge=1, le=1_000_000, description="keyframe-completion gap threshold"
    )
    segment_frames: int = Field(
        6, ge=2, le=16, description="most frames TemporalVerify sees of one step"
    )
    condition: Literal["clean", "complex"] | None = Field(
        None, description="the video's condition (default: from its file name)"
    )


class ReflectionConfig(BaseModel):
    """The ``reflection`` group: the ablation preset and who generates and checks the code."""

    model_config = ConfigDict(extra="forbid")

    ablation: Annotated[Ablation, Cli("--ablation")] = Field(
        Ablation.D,
        description="the paper's ablation: A plan only, B + keyframe completion, "
        "C + plan reflection, D + code reflection (all of LongVIL)",
    )
    batched: Annotated[bool, Cli("--batched")] = Field(
        False, description="verify all steps in one call per check"
    )
    codegen: Annotated[Literal["compiler", "vlm"], Cli("--codegen")] = Field(
        "compiler", description="GenerateCode by the deterministic compiler or by the model"
    )
    code_verify: Annotated[Literal["static", "vlm"], Cli("--code-verify")] = Field(
        "static", description="static checker only, or static checker then the model"
    )


class FrameConfig(BaseModel):
    """The ``frames`` group: the pictures sent to a model."""

    model_config = ConfigDict(extra="forbid")

    max_side: Annotated[int, Cli("--max-side", "N")] = Field(
        768, ge=64, le=4096, description="longest image side sent"
    )
    jpeg_quality: int = Field(85, ge=30, le=100, description="JPEG quality of the images sent")


class BudgetConfig(BaseModel):
    """The ``budget`` group: how many model calls, and how many at once."""

    model_config = ConfigDict(extra="forbid")

    max_calls: Annotated[int | None, Cli("--max-calls", "N")] = Field(
        None, ge=1, le=10000, description="model calls per video (default 2T+4, 5 batched)"
    )
    concurrency: Annotated[int, Cli("--concurrency", "N")] = Field(
        4, ge=1, le=32, description="model calls in flight at once during plan reflection"
    )


#: The flat names of the record format (``trace.json``'s and ``run.json``'s configuration,
#: unchanged since 0.1) and of keyword construction (``PipelineConfig(cache=False)``): flat
#: name -> (group, field), in the record's order.  ``vlm``'s own fields stay under ``vlm``.
FLAT: dict[str, tuple[str, str]] = {
    "ablation": ("reflection", "ablation"),
    "batched": ("reflection", "batched"),
    "codegen": ("reflection", "codegen"),
    "code_verify": ("reflection", "code_verify"),
    "temperature": ("vlm", "temperature"),
    "max_tokens": ("vlm", "max_tokens"),
    "max_side": ("frames", "max_side"),
    "jpeg_quality": ("frames", "jpeg_quality"),
    "max_calls": ("budget", "max_calls"),
    "concurrency": ("budget", "concurrency"),
    "segment_frames": ("keyframes", "segment_frames"),
    "cache": ("vlm", "cache"),
    "cache_dir": ("vlm", "cache_dir"),
    "force_cache": ("vlm", "force_cache"),
    "hands": ("keyframes", "hands"),
    "keyframes_from": ("keyframes", "source"),
    "delta_frames": ("keyframes", "delta_frames"),
    "condition": ("keyframes", "condition"),
}
#: ``vlm``'s fields that the record keeps at the top level (see :data:`FLAT`)
_VLM_FLAT = {field for group, field in FLAT.values() if group == "vlm"}
GROUPS = ("keyframes", "reflection", "vlm", "frames", "budget")


def implied_backend(method: str, vlm: VLMOptions) -> str:
    """The backend the other options imply when none is named: a transcript replays, a script
    is scripted, a model or a baseline asks an OpenAI-compatible server, and nothing at all runs
    the offline vision backend."""
    if vlm.replay is not None:
        return "replay"
    if vlm.script is not None:
        return "scripted"
    if vlm.preset or vlm.model or vlm.base_url or method != "longvil":
        return "openai"
    return "vision"


class PipelineConfig(BaseModel):
    """Everything a run is configured by, in groups (docs/configuration.md).

    Keyword construction also takes the flat names of the record format
    (``PipelineConfig(backend="scripted", cache=False, max_calls=3)``), so a ``trace.json``'s
    ``config`` validates back into the configuration it came from.
    """

    model_config = ConfigDict(extra="forbid")

    method: Annotated[str, Cli("--method")] = Field(
        "longvil",
        description="longvil (default), a baseline: seedo, gpt4v, or a plug-in's (longvil plugins)",
    )
    backend: Annotated[str, Cli("--backend")] = Field(
        "",
        description=(
            "backend of the visual roles: vision (offline, no model; the default), openai (any "
            "OpenAI-compatible server; the default with --preset/--model/--base-url and for the "
            "baselines), replay (the default with --replay), scripted (with --script), or a "
            "plug-in's (longvil plugins)"
        ),
    )
    roles: Annotated[
        dict[str, str], Cli("--role", "ROLE=BACKEND", repeat=True, to_field=_roles_of)
    ] = Field(default_factory=dict, description="answer one role by another backend")
    keyframes: KeyframeConfig = Field(default_factory=KeyframeConfig)
    reflection: ReflectionConfig = Field(default_factory=ReflectionConfig)
    vlm: VLMOptions = Field(default_factory=VLMOptions)
    frames: FrameConfig = Field(default_factory=FrameConfig)
    budget: BudgetConfig = Field(default_factory=BudgetConfig)
    #: the vision backend's thresholds (``--vision-config FILE.json``; docs/vision.md)
    vision: Annotated[
        VisionConfig, Cli("--vision-config", "FILE.json", parse=Path, to_field=_vision_file)
    ] = Field(
        default_factory=VisionConfig,
        description="the vision backend's thresholds: any subset of VisionConfig's fields "
        "(docs/vision.md)",
    )
    #: options of the method (``--method-option KEY=VALUE``; validated by its options model)
    method_options: Annotated[
        dict[str, str],
        Cli("--method-option", "KEY=VALUE", repeat=True, to_field=_method_options_of),
    ] = Field(
        default_factory=dict,
        description="a baseline's own option (e.g. hand=right, planner_temperature=0); "
        "see docs/baselines.md",
    )

    @model_validator(mode="before")
    @classmethod
    def _from_flat(cls, data: Any) -> Any:
        """Flat names (the record format) into their groups; the backend implied if unnamed."""
        if not isinstance(data, dict):
            return data
        out = dict(data)
        groups: dict[str, dict[str, Any]] = {}
        for name in GROUPS:
            given = out.get(name)
            if isinstance(given, BaseModel):
                groups[name] = given.model_dump(exclude_unset=True)
            elif isinstance(given, dict):
                groups[name] = dict(given)
        for flat, (group, field) in FLAT.items():
            if flat in out:
                groups.setdefault(group, {})[field] = out.pop(flat)
        out.update(groups)
        return out

    @model_validator(mode="after")
    def _backend(self) -> PipelineConfig:
        if not self.backend:
            self.backend = implied_backend(self.method, self.vlm)
        return self

    @field_validator("roles")
    @classmethod
    def _roles(cls, v: dict[str, str]) -> dict[str, str]:
        for role in v:
            if role not in ALL_ROLES:
                raise ValueError(f"unknown role {role!r} (roles: {', '.join(ALL_ROLES)})")
        return v

    @property
    def ablation(self) -> Ablation:
        return self.reflection.ablation

    @property
    def preset(self) -> AblationPreset:
        return ABLATIONS[self.reflection.ablation]

    def role_backend(self, role: str) -> str:
        """The backend that answers ``role`` under this configuration."""
        if role not in ALL_ROLES:
            raise ConfigError(f"unknown role {role!r} (roles: {', '.join(ALL_ROLES)})")
        if role in self.roles:
            return self.roles[role]
        if role == "SelectKeyframes":
            return self.role_backend("GetPlan")  # the backend that plans picks its keyframes
        r = self.reflection
        if role == "GenerateCode":
            return "compiler" if r.codegen == "compiler" else self.backend
        if role == "CorrectCode" and r.codegen == "compiler" and r.code_verify == "static":
            return "compiler"  # compiled code always passes the static check: nothing to ask
        return self.backend

    def call_budget(self, steps: int) -> int:
        """The most model calls one video may make with ``steps`` plan steps (see docs/calls.md)."""
        if self.budget.max_calls is not None:
            return self.budget.max_calls
        return 5 if self.reflection.batched else 2 * steps + 4

    def describe(self) -> dict[str, object]:
        """The configuration in the record format, as written to ``trace.json`` and ``run.json``
        (flat names, see :data:`FLAT`; no secret is part of it)."""
        dumped = self.model_dump(mode="json")
        record: dict[str, object] = {"backend": dumped["backend"], "roles": dumped["roles"]}
        for flat, (group, field) in FLAT.items():
            record[flat] = dumped[group][field]
        record["vlm"] = {k: v for k, v in dumped["vlm"].items() if k not in _VLM_FLAT}
        record["vision"] = dumped["vision"]
        record["method_options"] = dumped["method_options"]
        return record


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
