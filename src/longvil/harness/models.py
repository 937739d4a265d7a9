"""The model every method asks: built from the configuration, behind the request cache.

:func:`open_vlm` is the one place a method gets its VLM (LongVIL's roles and the baselines
alike): the one given, or :func:`build_vlm` from ``config.vlm`` (a provider of
:mod:`longvil.vlm.providers`: ``openai``, ``replay``, ``scripted`` or a plug-in's), wrapped in the request cache when it is a remote (paid) model.
:func:`config_cache` is the cache the configuration asks for.
"""

from __future__ import annotations

from longvil.config import PipelineConfig
from longvil.vlm.base import VLM
from longvil.vlm.cache import Cache, CachedVLM
from longvil.vlm.providers import build_provider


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
    return Cache(config.vlm.cache_dir) if config.vlm.cache else None


def build_vlm(backend: str, config: PipelineConfig, scripted: VLM | None = None) -> VLM:
    """The VLM of provider ``backend`` (``openai``, ``replay``, ``scripted`` or a plug-in's; see
    :mod:`longvil.vlm.providers`), uncached (see :class:`CachedVLM`).  ``scripted``: an
    in-process VLM that stands for the ``scripted`` backend instead of a script file."""
    if backend == "scripted" and scripted is not None:
        return scripted
    return build_provider(backend, config.vlm)
