"""The VLM protocol: requests of text and images in, a reply with text, JSON, usage and latency out.

* :class:`ImagePart` holds an already-encoded JPEG (numpy frames and image files are downscaled to
  a configurable longest side and encoded once, so the bytes that are hashed for the cache are the
  bytes that are sent).
* :class:`VLMRequest` is what a tool role asks: messages, an optional JSON schema, temperature,
  max tokens, and the role's name (for replay transcripts, the trace and test servers).
* :meth:`VLMRequest.canonical` is the request with every image replaced by its SHA-256 — the
  ``request_hash`` in ``trace.json`` and, with the endpoint, the cache key
  (:func:`~longvil.vlm.cache.cache_key`).  No credential is ever part of it.
* :class:`VLM` is the protocol every backend implements (``openai_compat``, ``replay``,
  ``scripted``; :class:`~longvil.vlm.cache.CachedVLM` wraps any of them).
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from longvil.errors import ConfigError

MessageRole = Literal["system", "user", "assistant"]

#: Default longest side (pixels) of images sent to a model.
DEFAULT_MAX_SIDE = 768
#: Default JPEG quality.
DEFAULT_JPEG_QUALITY = 85


# --------------------------------------------------------------------------------------------
# Message parts


@dataclass(frozen=True, slots=True)
class TextPart:
    text: str

    def canonical(self) -> dict[str, Any]:
        return {"type": "text", "text": self.text}


@dataclass(frozen=True, slots=True)
class ImagePart:
    """An encoded image.  ``label`` (``"Frame 43"``) is sent as a text part just before it."""

    data: bytes
    media_type: str = "image/jpeg"
    label: str | None = None
    width: int = 0
    height: int = 0

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.data).hexdigest()

    def data_url(self) -> str:
        return f"data:{self.media_type};base64,{base64.b64encode(self.data).decode('ascii')}"

    def canonical(self) -> dict[str, Any]:
        return {
            "type": "image",
            "sha256": self.sha256,
            "media_type": self.media_type,
            "label": self.label,
        }

    @staticmethod
    def from_array(
        rgb: npt.NDArray[np.uint8],
        max_side: int = DEFAULT_MAX_SIDE,
        label: str | None = None,
        quality: int = DEFAULT_JPEG_QUALITY,
    ) -> ImagePart:
        """Encode an RGB ``uint8`` H×W×3 frame as JPEG, downscaled so its longest side ≤ ``max_side``."""
        cv2 = _cv2()
        arr = np.asarray(rgb)
        if arr.ndim == 2:
            arr = np.stack([arr] * 3, axis=-1)
        if arr.ndim != 3 or arr.shape[2] not in (3, 4) or arr.dtype != np.uint8:
            raise ConfigError(
                f"an image must be an RGB uint8 HxWx3 array, got {arr.dtype} {arr.shape}"
            )
        arr = arr[:, :, :3]
        h, w = arr.shape[:2]
        scale = min(1.0, max_side / max(h, w)) if max_side > 0 else 1.0
        if scale < 1.0:
            size = (max(1, round(w * scale)), max(1, round(h * scale)))
            arr = cv2.resize(arr, size, interpolation=cv2.INTER_AREA)
        bgr = np.ascontiguousarray(arr[:, :, ::-1])
        ok, buf = cv2.imencode(".jpg", bgr, [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)])
        if not ok:  # pragma: no cover - OpenCV only fails on absurd input
            raise ConfigError("could not encode an image as JPEG")
        return ImagePart(
            bytes(buf.tobytes()), "image/jpeg", label, int(bgr.shape[1]), int(bgr.shape[0])
        )

    @staticmethod
    def from_file(
        path: str | Path,
        max_side: int = DEFAULT_MAX_SIDE,
        label: str | None = None,
        quality: int = DEFAULT_JPEG_QUALITY,
    ) -> ImagePart:
        """Read an image file (any format OpenCV reads) and encode it as :meth:`from_array` does."""
        cv2 = _cv2()
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ConfigError(f"{path}: not a readable image")
        return ImagePart.from_array(bgr[:, :, ::-1].copy(), max_side, label, quality)


def _cv2() -> Any:
    try:
        import cv2
    except ImportError:  # pragma: no cover - part of the [video] extra
        raise ConfigError("images need OpenCV: pip install 'longvil[video]'") from None
    return cv2


Part = TextPart | ImagePart


@dataclass(frozen=True, slots=True)
class Message:
    role: MessageRole
    parts: tuple[Part, ...]

    @staticmethod
    def system(text: str) -> Message:
        return Message("system", (TextPart(text),))

    @staticmethod
    def user(*parts: Part | str) -> Message:
        return Message("user", tuple(TextPart(p) if isinstance(p, str) else p for p in parts))

    @property
    def images(self) -> list[ImagePart]:
        return [p for p in self.parts if isinstance(p, ImagePart)]

    def text(self) -> str:
        return "\n".join(p.text for p in self.parts if isinstance(p, TextPart))


# --------------------------------------------------------------------------------------------
# Requests and replies


@dataclass(frozen=True)
class VLMRequest:
    """One model call.

    ``role`` names the tool role (``GetPlan`` …) that asks; ``tags`` are routing hints (the steps
    a verification covers) sent as HTTP headers, never part of the cache key.  ``force_cache``
    caches a call even when ``temperature > 0``.  ``top_p`` (nucleus sampling) is sent only when
    set, and only then part of the canonical request (so requests without it hash as before).
    """

    messages: tuple[Message, ...]
    role: str = "chat"
    json_schema: Mapping[str, Any] | None = None
    temperature: float = 0.0
    max_tokens: int = 1024
    force_cache: bool = False
    tags: Mapping[str, str] = field(default_factory=dict)
    top_p: float | None = None

    @property
    def images(self) -> list[ImagePart]:
        return [img for m in self.messages for img in m.images]

    def canonical(self) -> dict[str, Any]:
        """The request as a JSON-able dict with images replaced by their hashes."""
        out: dict[str, Any] = {
            "role": self.role,
            "messages": [
                {"role": m.role, "content": [p.canonical() for p in m.parts]} for m in self.messages
            ],
            "json_schema": dict(self.json_schema) if self.json_schema is not None else None,
            "temperature": float(self.temperature),
            "max_tokens": int(self.max_tokens),
        }
        if self.top_p is not None:
            out["top_p"] = float(self.top_p)
        return out

    def hash(self, model: str = "") -> str:
        """SHA-256 of the canonical request and the model it goes to: the ``request_hash`` of the
        trace (never any credential; not the endpoint either, so a trace replays anywhere)."""
        payload = {"model": model, "request": self.canonical()}
        text = json.dumps(payload, sort_keys=True, ensure_ascii=False, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Usage:
    prompt_tokens: int = 0
    completion_tokens: int = 0

    @property
    def total_tokens(self) -> int:
        return self.prompt_tokens + self.completion_tokens

    def __add__(self, other: Usage) -> Usage:
        return Usage(
            self.prompt_tokens + other.prompt_tokens,
            self.completion_tokens + other.completion_tokens,
        )


@dataclass(frozen=True)
class VLMReply:
    """A model's answer.  ``json`` is the parsed JSON object when the text holds one."""

    text: str
    model: str
    backend: str
    request_hash: str
    json: Any = None
    usage: Usage = field(default_factory=Usage)
    latency_s: float = 0.0
    cost_usd: float = 0.0
    cached: bool = False
    http_attempts: int = 0

    def to_record(self) -> dict[str, Any]:
        """What the cache stores (no request, no credentials)."""
        return {
            "text": self.text,
            "model": self.model,
            "prompt_tokens": self.usage.prompt_tokens,
            "completion_tokens": self.usage.completion_tokens,
            "latency_s": self.latency_s,
            "cost_usd": self.cost_usd,
        }


@runtime_checkable
class VLM(Protocol):
    """A vision-language model.  ``backend`` names the implementation, ``model`` the model."""

    @property
    def backend(self) -> str: ...

    @property
    def model(self) -> str: ...

    @property
    def endpoint(self) -> str:
        """Where calls go (a URL without credentials, a file, ``scripted``), for the trace."""
        ...

    def complete(self, request: VLMRequest) -> VLMReply: ...


# --------------------------------------------------------------------------------------------
# JSON in replies

_FENCE_RE = re.compile(r"```(?:json|JSON)?\s*\n(.*?)```", re.S)


def extract_json(text: str) -> Any:
    """The JSON value a reply holds: the whole text, a fenced ```json block, or the first
    balanced ``{...}`` / ``[...]``; ``None`` when there is none."""
    stripped = text.strip()
    if not stripped:
        return None
    candidates = [stripped]
    candidates += [m.group(1).strip() for m in _FENCE_RE.finditer(text)]
    for cand in candidates:
        try:
            return json.loads(cand)
        except ValueError:
            pass
    for opener in ("{", "["):
        start = stripped.find(opener)
        while start != -1:
            end = _balanced_end(stripped, start)
            if end is not None:
                try:
                    return json.loads(stripped[start : end + 1])
                except ValueError:
                    pass
            start = stripped.find(opener, start + 1)
    return None


def _balanced_end(text: str, start: int) -> int | None:
    """Index of the bracket closing the one at ``start`` (string-aware), or ``None``."""
    pairs = {"{": "}", "[": "]"}
    stack: list[str] = []
    in_str = False
    esc = False
    for i in range(start, len(text)):
        c = text[i]
        if in_str:
            if esc:
                esc = False
            elif c == "\\":
                esc = True
            elif c == '"':
                in_str = False
            continue
        if c == '"':
            in_str = True
        elif c in pairs:
            stack.append(pairs[c])
        elif c in "}]":
            if not stack or stack.pop() != c:
                return None
            if not stack:
                return i
    return None


def text_of(parts: Sequence[Part]) -> str:
    return "\n".join(p.text for p in parts if isinstance(p, TextPart))
