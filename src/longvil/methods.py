"""Video-to-program methods under one harness (``--method``).

A :class:`Method` turns one demonstration video and its object list into the published outputs
(``Result.json`` and friends) in a folder.  LongVIL is ``longvil``; baselines register themselves
here by name (a ``module:attribute`` string is imported on first use, so optional methods cost
nothing until asked for).  An unknown name is a :class:`ConfigError` listing the valid ones.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

from pydantic import BaseModel, ConfigDict

from longvil.config import PipelineConfig
from longvil.errors import ConfigError
from longvil.registry import Registry, callable_entry

if TYPE_CHECKING:
    from longvil.agent.outputs import ImitationResult


@dataclass
class MethodRun:
    """What a method reports about one video."""

    calls: int = 0  # model calls not served by the cache
    cost_usd: float = 0.0
    action_sequences: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: LongVIL's whole result (plan, trace, usage) for the command line to print; None for a
    #: baseline
    result: ImitationResult | None = None


class Method(Protocol):
    name: str

    def imitate(
        self, video: Path, objects: Sequence[str], out_dir: Path, progress: bool = False
    ) -> MethodRun: ...


def method_details(method: Method) -> dict[str, Any]:
    """What a method says about itself for ``run.json`` (its variant, options, sampling): its
    ``describe()`` when it has one, else only its name."""
    describe = getattr(method, "describe", None)
    details = describe() if callable(describe) else {}
    return {"name": method.name, **(details if isinstance(details, dict) else {})}


MethodFactory = Callable[[PipelineConfig], Method]


class GivenKeyframes(NamedTuple):
    """``--keyframes``: the keyframes to use, and the completed list where one was given."""

    initial: list[int]
    final: list[int] | None = None


class LongvilOptions(BaseModel):
    """LongVIL's own ``--method-option`` values: none (its options are the configuration's)."""

    model_config = ConfigDict(extra="forbid")


class LongvilMethod:
    """LongVIL: keyframes → GetPlan → plan reflection → code generation → code reflection."""

    name = "longvil"
    options_model = LongvilOptions

    def __init__(self, config: PipelineConfig) -> None:
        if config.method_options:
            raise ConfigError(
                "--method-option is for the baselines (seedo, gpt4v); longvil takes none "
                f"(got {', '.join(sorted(config.method_options))})"
            )
        self.options = LongvilOptions()
        self.config = config

    def describe(self) -> dict[str, Any]:
        return {"ablation": self.config.ablation.value, "backend": self.config.backend}

    def imitate(
        self,
        video: Path,
        objects: Sequence[str],
        out_dir: Path,
        progress: bool = False,
        *,
        keyframes: GivenKeyframes | None = None,
    ) -> MethodRun:
        from longvil.agent.pipeline import Pipeline, imitate

        given = keyframes or GivenKeyframes([], None)
        res = imitate(
            video,
            objects,
            out_dir,
            pipeline=Pipeline(self.config, progress=progress),
            keyframes=given.initial if keyframes is not None else None,
            keyframes_final=given.final,
        )
        u = res.trace.usage
        return MethodRun(
            calls=u.calls - u.cached_calls,
            cost_usd=u.cost_usd,
            action_sequences=list(res.result["action_sequences"]),
            notes=list(res.plan.code_issues),
            result=res,
        )


#: the methods by name (``--method``); packages add theirs through the ``longvil.methods``
#: entry-point group — the target is a factory ``(PipelineConfig) -> Method`` (docs/extending.md)
METHODS: Registry[MethodFactory] = Registry(
    "method", "longvil.methods", check=callable_entry("method")
)
METHODS.register("longvil", LongvilMethod)
# baselines, imported on first use (docs/baselines.md)
METHODS.register("seedo", "longvil.baselines.seedo:SeeDoMethod")
METHODS.register("gpt4v", "longvil.baselines.gpt4v:GPT4VMethod")


def register_method(name: str, factory: str | MethodFactory) -> None:
    """Register a method factory (or a ``"module:attribute"`` path to one)."""
    METHODS.register(name, factory)


def method_names() -> list[str]:
    return METHODS.names()


def get_method(name: str, config: PipelineConfig) -> Method:
    method = METHODS.get(name)(config)
    if not isinstance(getattr(method, "name", None), str) or not callable(
        getattr(method, "imitate", None)
    ):
        raise ConfigError(
            f"method {name!r}: its factory made a {type(method).__name__}, which has no "
            "name and imitate(video, objects, out_dir, progress)"
        )
    return method


class MethodSample:
    """A picklable ``bench run`` sample function: runs a method on one sample's video with **only**
    its ``object_list``; returns (model calls not served by the cache, cost in USD)."""

    def __init__(self, method: str, config: PipelineConfig) -> None:
        self.method = method
        self.config = config
        # fail fast on an unknown name or bad options; keep what it says about itself
        self.details = method_details(get_method(method, config))

    def __call__(self, sample: Any, out_dir: Path) -> tuple[int, float]:
        video = getattr(sample, "video", None)
        if video is None:
            raise ConfigError(f"{getattr(sample, 'key', sample)}: the sample names no video")
        from longvil.domain import check_object_names

        try:  # as imitate checks --objects: what reaches a method's prompts and folders
            objects = check_object_names(list(sample.task.object_list))
        except ValueError as exc:
            key = getattr(sample, "key", sample)
            raise ConfigError(f"{key}: field 'object_list': {exc}") from None
        run = get_method(self.method, self.config).imitate(Path(video), objects, out_dir)
        # Only now, with the method's outputs written, does the ground truth enter: the report.
        from longvil.bench.runner import published_folder
        from longvil.harness.report import write_report

        write_report(
            out_dir,
            sample.task,
            title=getattr(sample, "key", None),
            location=published_folder(out_dir),
        )
        return run.calls, run.cost_usd
