"""The model every method asks: built from the configuration, behind the request cache.

:func:`open_vlm` is the one place a method gets its VLM (LongVIL's roles and the baselines
alike): the one given, or :func:`build_vlm` from ``config.vlm`` (``openai`` / ``replay`` /
``scripted``), wrapped in the request cache when it is a remote (paid) model.
:func:`config_cache` is the cache the configuration asks for.
"""

from __future__ import annotations

from pathlib import Path

from longvil.config import PipelineConfig
from longvil.errors import ConfigError
from longvil.jsonio import JsonInputError, read_json
from longvil.vlm.base import VLM
from longvil.vlm.cache import Cache, CachedVLM


def open_vlm(
    backend: str, config: PipelineConfig, cache: Cache | None = None, given: VLM | None = None
) -> VLM:
    """The VLM every method asks: ``given`` or :func:`build_vlm` from ``config.vlm``, wrapped in
    the request cache when it is a remote (paid) model and ``cache`` is given."""
    raw = given or build_vlm(backend, config)
    if cache is not None and getattr(raw, "remote", False):
        return CachedVLM(raw, cache)
    return raw


def config_cache(config: PipelineConfig) -> Cache | None:
    """The request cache ``config`` asks for (``cache_dir``, else ``$LONGVIL_CACHE_DIR``), or
    ``None`` with ``cache=False``."""
    return Cache(config.cache_dir) if config.cache else None


def build_vlm(backend: str, config: PipelineConfig, scripted: VLM | None = None) -> VLM:
    """The VLM behind ``openai`` / ``replay`` / ``scripted`` (uncached; see :class:`CachedVLM`)."""
    opts = config.vlm
    if backend == "openai":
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
    if backend == "replay":
        from longvil.vlm.replay import ReplayVLM

        if opts.replay is None:
            raise ConfigError("the replay backend needs a transcript (--replay FILE)")
        return ReplayVLM(opts.replay, model=opts.model)
    if backend == "scripted":
        if scripted is not None:
            return scripted
        if opts.script is None:
            raise ConfigError("the scripted backend needs a script (--script FILE)")
        return _scripted_from_file(opts.script, opts.model)
    raise ConfigError(f"backend {backend!r} has no model to build")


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
