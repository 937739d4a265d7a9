"""The one object catalog: pure data, and every table of object knowledge reads it."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from longvil.catalog import OBJECTS, ObjectKind
from longvil.domain import CATALOG, object_kind


def test_the_pure_kernel_imports_the_catalog_without_anything_heavy() -> None:
    code = (
        "import json, sys; import longvil.domain, longvil.catalog; "
        "print(json.dumps(sorted(m for m in ('numpy', 'cv2', 'pybullet', 'pydantic_core', "
        "'longvil.sim', 'longvil.perception') if m in sys.modules)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    # domain uses pydantic for its records; nothing of the simulator, perception or numpy
    assert not {"numpy", "cv2", "pybullet", "longvil.sim", "longvil.perception"} & set(
        json.loads(out)
    )


def test_domain_reads_the_catalog() -> None:
    assert CATALOG is OBJECTS
    assert object_kind("Drawer") is ObjectKind.DRAWER
    assert object_kind("tomato") is ObjectKind.VEGETABLE


@pytest.mark.parametrize("name", sorted(n for n, o in OBJECTS.items() if o.body is not None))
def test_perception_and_the_simulator_see_the_same_size(name: str) -> None:
    pytest.importorskip("numpy")
    from longvil.perception.objects import appearance_from_name
    from longvil.sim.catalog import spec_of

    spec = spec_of(name)
    shape = appearance_from_name(name).shape
    assert (shape.width, shape.depth, shape.height) == tuple(2 * h for h in spec.half)
    assert shape.container == (spec.interior is not None)
    assert spec.kind is OBJECTS[name].kind
    assert spec.rgba == OBJECTS[name].body.rgba  # type: ignore[union-attr]


def test_every_catalog_shape_word_has_a_prior_and_the_generic_block_keeps_its_place() -> None:
    pytest.importorskip("numpy")
    from longvil.perception.objects import GENERIC_BLOCK, SHAPES, shape_word

    assert {o.shape for o in OBJECTS.values()} | {"block"} == set(SHAPES)
    order = list(SHAPES)
    assert order.index("block") == order.index("cube") + 1
    assert SHAPES["block"] is GENERIC_BLOCK
    # the longest-match order of shape words: "block" before "glass" (same length)
    assert shape_word("glass block") == "block"
    assert shape_word("yellow cylinder") == "cylinder"


def test_glass_has_no_simulator_body() -> None:
    from longvil.errors import ConfigError
    from longvil.sim.catalog import SPECS, spec_of

    assert "glass" in OBJECTS and "glass" not in SPECS
    with pytest.raises(ConfigError, match="no simulation model"):
        spec_of("glass")
    assert spec_of("box").name == "blue box"
