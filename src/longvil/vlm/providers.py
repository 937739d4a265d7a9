"""The VLM providers by name: what ``--backend openai|replay|scripted|<plug-in>`` builds.

A provider is a factory ``(options: VLMOptions) -> VLM`` (:class:`~longvil.config.VLMOptions`:
the model, base URL, preset, key *variable*, timeouts, transcript or script the user gave).
Every provider is also a role backend: the seven tool roles over its VLM
(:func:`longvil.agent.vlm_roles.register_vlm_backend`), so ``--backend NAME`` plans, verifies and
corrects with it, and the baselines (SeeDo, GPT-4V) accept it.

Packages add theirs through the ``longvil.vlm_providers`` entry-point group::

    [project.entry-points."longvil.vlm_providers"]
    myvlm = "mypkg.vlm:make"          # def make(options: VLMOptions) -> VLM
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from longvil.errors import ConfigError
from longvil.jsonio import JsonInputError, read_json
from longvil.registry import Registry, callable_entry
from longvil.signatures import protocol_problems
from longvil.vlm.base import VLM

if TYPE_CHECKING:
    from longvil.config import VLMOptions

VLMFactory = Callable[["VLMOptions"], VLM]


def openai_vlm(opts: VLMOptions) -> VLM:
    """Any OpenAI-compatible chat-completions endpoint (remote: cached and priced)."""
    from longvil.vlm.openai_compat import OpenAICompatVLM, Price, RetryPolicy

    return OpenAICompatVLM(
        preset=opts.preset,
        model=opts.model,
        base_url=opts.base_url,
        api_key_env=opts.api_key_env,
        timeout_s=opts.timeout_s,
        retry=RetryPolicy(
            attempts=opts.attempts,
            base_s=opts.backoff_s,
            retry_after_cap_s=opts.max_retry_after_s,
        ),
        price=Price(*opts.price) if opts.price is not None else None,
        max_reply_bytes=opts.max_reply_bytes,
    )


def replay_vlm(opts: VLMOptions) -> VLM:
    """Replies from a recorded transcript (``--replay FILE``)."""
    from longvil.vlm.replay import ReplayVLM

    if opts.replay is None:
        raise ConfigError("the replay backend needs a transcript (--replay FILE)")
    return ReplayVLM(opts.replay, model=opts.model)


def scripted_vlm(opts: VLMOptions) -> VLM:
    """Replies from a script file (``--script FILE``): a list, or role → list."""
    if opts.script is None:
        raise ConfigError("the scripted backend needs a script (--script FILE)")
    return _scripted_from_file(opts.script, opts.model)


def _scripted_from_file(path: Path, model: str | None) -> VLM:
    from longvil.vlm.scripted import ScriptedVLM

    try:
        data = read_json(path)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the script ({exc.strerror or exc})") from None
    except JsonInputError as exc:
        raise ConfigError(f"{path}: the script is not usable JSON ({exc.reason})") from None
    if isinstance(data, dict) and all(isinstance(v, list) for v in data.values()):
        return ScriptedVLM(
            {str(k): [str(x) for x in v] for k, v in data.items()}, model=model or "scripted"
        )
    if isinstance(data, list):
        return ScriptedVLM([str(x) for x in data], model=model or "scripted")
    raise ConfigError(f"{path}: a script is a list of replies or an object of role → replies")


#: the VLM providers by name (see the module docstring)
VLM_PROVIDERS: Registry[VLMFactory] = Registry(
    "VLM provider", "longvil.vlm_providers", check=callable_entry("VLM provider")
)
_BUILTINS: dict[str, VLMFactory] = {
    "openai": openai_vlm,
    "replay": replay_vlm,
    "scripted": scripted_vlm,
}
#: the providers that come with longvil
BUILTIN_PROVIDERS = tuple(_BUILTINS)
for _name, _factory in _BUILTINS.items():
    VLM_PROVIDERS.register(_name, _factory)


def provider_names() -> list[str]:
    """Every VLM provider's name, plug-ins included."""
    return VLM_PROVIDERS.names()


def build_provider(name: str, opts: VLMOptions) -> VLM:
    """The VLM of provider ``name`` (uncached; see :class:`~longvil.vlm.cache.CachedVLM`)."""
    if name not in VLM_PROVIDERS:
        raise ConfigError(f"backend {name!r} has no model to build")
    vlm = VLM_PROVIDERS.get(name)(opts)
    problems = protocol_problems(vlm, VLM, ("complete",), types_too=False)
    problems += [
        f"no {attr} (a string)"
        for attr in ("backend", "model", "endpoint")
        if not isinstance(getattr(vlm, attr, None), str)
    ]
    if problems:
        raise ConfigError(
            f"VLM provider {name!r} made a {type(vlm).__name__}, which is not a VLM: "
            + "; ".join(problems)
        )
    return vlm


__all__ = ["BUILTIN_PROVIDERS", "VLM_PROVIDERS", "VLMFactory", "build_provider", "provider_names"]
