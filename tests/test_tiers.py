"""The slow-tier table names tests that exist (a renamed test must not silently join the fast tier)."""

from __future__ import annotations

import re

from tests.conftest import REPO
from tests.tiers import SLOW_FILES, SLOW_TESTS


def test_every_entry_names_an_existing_test() -> None:
    for path in SLOW_FILES:
        assert (REPO / path).is_file(), path
    for entry in SLOW_TESTS:
        path, name = entry.split("::")
        assert re.search(rf"^(async )?def {name}\(", (REPO / path).read_text(), re.M), entry
