"""The seven tool roles of LongVIL, their typed inputs and outputs, and a registry of backends.

Roles (each a :class:`typing.Protocol`; every method takes the :class:`Scene` — the video's frames
and the object list, nothing else about the task — and typed items, and returns a typed result
whose :class:`Evidence` lands in ``trace.json``):

============== ================================================ ===================================
role           method                                           result
============== ================================================ ===================================
GetPlan        ``get_plan(scene, keyframes)``                   :class:`PlanProposal`
TemporalVerify ``verify(scene, items: [TemporalItem])``         :class:`TemporalResult`
SpatialVerify  ``verify(scene, items: [SpatialItem])``          :class:`SpatialResult`
CorrectPlan    ``correct(scene, plan, flags: [PlanFlag])``      :class:`PlanCorrection`
GenerateCode   ``generate(scene, steps)``                       :class:`CodeResult`
CodeVerify     ``verify(scene, items: [CodeItem])``             :class:`CodeVerifyResult`
CorrectCode    ``correct(scene, fixes: [CodeFix])``             :class:`CodeResult`
============== ================================================ ===================================

One optional role: **SelectKeyframes** — ``select_keyframes(scene, request: KeyframeRequest)`` →
:class:`KeyframeSelection` — keyframes from the backend's own look at the video.  Where the
planning backend answers it (the vision backend does, from its hand track), the pipeline uses it
instead of the hand-speed extractor (``PipelineConfig.keyframes_from``, docs/keyframes.md).

Verification roles take a list so one implementation serves both modes: the pipeline passes one
item per call (per-step mode) or all of them (``--batched``).

Backends register factories per role in :data:`REGISTRY`::

    from longvil.agent.tools import REGISTRY
    REGISTRY.register_backend("vision", {"GetPlan": lambda ctx: MyGetPlan(ctx.config), ...})

A factory receives a :class:`BackendContext` (the pipeline config and, for model backends, the
shared VLM).  Built in: ``openai``, ``replay``, ``scripted`` (all seven roles over a VLM),
``compiler`` (GenerateCode, CorrectCode) and ``static`` (CodeVerify).  ``vision`` is imported on
first use from :mod:`longvil.perception.backend`, and packages may add backends through the
``longvil.backends`` entry-point group.  An unknown name is a :class:`~longvil.errors.ConfigError`
listing the valid ones.
"""

from __future__ import annotations

from longvil.agent.code_roles import CompilerCode, StaticCodeVerify
from longvil.agent.parse import Label, ParsedStep
from longvil.agent.registry import (
    ENTRY_POINT_GROUP,
    PLUGIN_MODULES,
    REGISTRY,
    BackendContext,
    Registry,
    RoleFactory,
)
from longvil.agent.roles import (
    ROLE_PROTOCOLS,
    CallInfo,
    CodeFix,
    CodeItem,
    CodeJudgement,
    CodeResult,
    CodeVerify,
    CodeVerifyResult,
    CorrectCode,
    CorrectPlan,
    Evidence,
    GenerateCode,
    GetPlan,
    KeyframeRequest,
    KeyframeSelection,
    PlanCorrection,
    PlanFlag,
    PlanProposal,
    Scene,
    SelectKeyframes,
    SpatialItem,
    SpatialResult,
    SpatialVerdict,
    SpatialVerify,
    TemporalItem,
    TemporalResult,
    TemporalVerdict,
    TemporalVerify,
    is_pick_place,
)
from longvil.agent.vlm_roles import (
    SCHEMAS,
    VLM_ROLE_CLASSES,
    build_vlm,
    register_vlm_backend,
)
from longvil.errors import ModelReplyError
from longvil.vlm.providers import BUILTIN_PROVIDERS

for _name in BUILTIN_PROVIDERS:  # plug-in providers become backends on first use (registry.py)
    register_vlm_backend(_name)
REGISTRY.register_backend(
    "compiler",
    {"GenerateCode": lambda ctx: CompilerCode(), "CorrectCode": lambda ctx: CompilerCode()},
)
REGISTRY.register_backend("static", {"CodeVerify": lambda ctx: StaticCodeVerify()})

__all__ = [
    "ENTRY_POINT_GROUP",
    "PLUGIN_MODULES",
    "REGISTRY",
    "ROLE_PROTOCOLS",
    "SCHEMAS",
    "VLM_ROLE_CLASSES",
    "BackendContext",
    "CallInfo",
    "CodeFix",
    "CodeItem",
    "CodeJudgement",
    "CodeResult",
    "CodeVerify",
    "CodeVerifyResult",
    "CompilerCode",
    "CorrectCode",
    "CorrectPlan",
    "Evidence",
    "GenerateCode",
    "GetPlan",
    "KeyframeRequest",
    "KeyframeSelection",
    "Label",
    "ModelReplyError",
    "ParsedStep",
    "PlanCorrection",
    "PlanFlag",
    "PlanProposal",
    "Registry",
    "RoleFactory",
    "Scene",
    "SelectKeyframes",
    "SpatialItem",
    "SpatialResult",
    "SpatialVerdict",
    "SpatialVerify",
    "StaticCodeVerify",
    "TemporalItem",
    "TemporalResult",
    "TemporalVerdict",
    "TemporalVerify",
    "build_vlm",
    "is_pick_place",
    "register_vlm_backend",
]
