"""Requests, images and their hashes."""

from __future__ import annotations

import base64

import cv2
import numpy as np
import pytest

from longvil.errors import ConfigError
from longvil.vlm.base import ImagePart, Message, VLMRequest, extract_json


def frame(h: int = 540, w: int = 960, value: int = 0) -> np.ndarray:
    rng = np.random.default_rng(value)
    return rng.integers(0, 255, (h, w, 3), dtype=np.uint8)


def test_image_is_downscaled_jpeg() -> None:
    img = ImagePart.from_array(frame(), max_side=256, label="Frame 7")
    assert (img.width, img.height) == (256, 144)
    decoded = cv2.imdecode(np.frombuffer(img.data, np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == (144, 256, 3)
    assert img.data_url().startswith("data:image/jpeg;base64,")
    assert base64.b64decode(img.data_url().split(",", 1)[1]) == img.data
    small = ImagePart.from_array(frame(100, 50), max_side=256)
    assert (small.width, small.height) == (50, 100)  # never upscaled


def test_image_rejects_bad_arrays() -> None:
    with pytest.raises(ConfigError, match="RGB uint8"):
        ImagePart.from_array(np.zeros((4, 4, 3), np.float32))


def test_image_from_file(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "f.png"
    cv2.imwrite(str(path), frame(60, 80)[:, :, ::-1])
    img = ImagePart.from_file(path, max_side=40)
    assert (img.width, img.height) == (40, 30)
    with pytest.raises(ConfigError, match="not a readable image"):
        ImagePart.from_file(tmp_path / "missing.png")


def test_request_hash_covers_images_and_model_not_tags() -> None:
    a = ImagePart.from_array(frame(value=1), 128, "Frame 1")
    b = ImagePart.from_array(frame(value=2), 128, "Frame 1")
    r1 = VLMRequest((Message.system("s"), Message.user("u", a)), role="GetPlan")
    r2 = VLMRequest((Message.system("s"), Message.user("u", b)), role="GetPlan")
    r1_tagged = VLMRequest(r1.messages, role="GetPlan", tags={"steps": "1"})
    assert r1.hash("m") != r2.hash("m")
    assert r1.hash("m") != r1.hash("other-model")
    assert r1.hash("m") == r1_tagged.hash("m")
    canon = r1.canonical()
    assert canon["messages"][1]["content"][1] == {
        "type": "image", "sha256": a.sha256, "media_type": "image/jpeg", "label": "Frame 1",
    }  # fmt: skip
    assert "base64" not in str(canon)


def test_extract_json() -> None:
    assert extract_json('{"a": 1}') == {"a": 1}
    assert extract_json('Sure:\n```json\n{"a": [1, 2]}\n```\nDone') == {"a": [1, 2]}
    assert extract_json('The answer is {"x": "}"} as asked') == {"x": "}"}
    assert extract_json("no json here") is None
    assert extract_json("") is None
