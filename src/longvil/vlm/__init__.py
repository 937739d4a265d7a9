"""Vision-language models behind one protocol (see :mod:`longvil.vlm.base`)."""

from longvil.vlm.base import (
    VLM,
    ImagePart,
    Message,
    TextPart,
    Usage,
    VLMReply,
    VLMRequest,
    extract_json,
)

__all__ = [
    "VLM",
    "ImagePart",
    "Message",
    "TextPart",
    "Usage",
    "VLMReply",
    "VLMRequest",
    "extract_json",
]
