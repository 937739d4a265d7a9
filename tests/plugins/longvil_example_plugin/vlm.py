"""A VLM provider (``longvil.vlm_providers``): ``(VLMOptions) -> VLM``.  This model answers
GetPlan from what it is sent: the object list in the prompt and the frame labels of the images
(a local model, no network); every other role is told "unclear"."""

from __future__ import annotations

import json
import re

from longvil.config import VLMOptions
from longvil.vlm.base import ImagePart, TextPart, Usage, VLMReply, VLMRequest

_OBJECTS = re.compile(r"Objects in the scene: (.+?)\.\n")


class ExampleVLM:
    remote = False

    def __init__(self, model: str) -> None:
        self._model = model

    @property
    def backend(self) -> str:
        return "example-vlm"

    @property
    def model(self) -> str:
        return self._model

    @property
    def endpoint(self) -> str:
        return "in-process example model"

    def complete(self, request: VLMRequest) -> VLMReply:
        texts = [p.text for m in request.messages for p in m.parts if isinstance(p, TextPart)]
        frames = [
            int(p.label.split()[-1])
            for m in request.messages
            for p in m.parts
            if isinstance(p, ImagePart) and p.label and p.label.startswith("Frame ")
        ]
        found = _OBJECTS.search("\n".join(texts) + "\n")
        objects = re.findall(r"'([^']+)'", found.group(1)) if found else []
        movable = [o for o in objects if o != "drawer"]
        if request.role == "GetPlan" and len(movable) >= 2 and frames:
            action = {
                "type": "pick_place", "object": movable[0], "relation": "behind",
                "reference": movable[1], "frames": frames[-2:], "reason": "example model",
            }  # fmt: skip
            text = json.dumps({"actions": [action]})
        else:
            text = json.dumps({"verdicts": [], "answer": "unclear"})
        return VLMReply(
            text=text,
            model=self._model,
            backend=self.backend,
            request_hash=request.hash(self._model),
            json=json.loads(text),
            usage=Usage(prompt_tokens=sum(len(t.split()) for t in texts), completion_tokens=1),
        )


def make(options: VLMOptions) -> ExampleVLM:
    return ExampleVLM(options.model or "example-model-1")
