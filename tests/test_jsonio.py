"""The strict JSON reader every input file goes through (issue J items 10, 14, 20)."""

from __future__ import annotations

import pytest

from longvil.jsonio import MAX_DEPTH, JsonInputError, parse_json


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ('\ufeff{"a": 1}', {"a": 1}),
        (b"\xef\xbb\xbf[1, 2.5]", [1, 2.5]),
        ('{"s": "[[[[{{{{"}', {"s": "[[[[{{{{"}),
        ('{"s": "a\\"[["}', {"s": 'a"[['}),
        ("[" * MAX_DEPTH + "]" * MAX_DEPTH, parse_json("[" * MAX_DEPTH + "]" * MAX_DEPTH)),
    ],
)
def test_accepts(text: str | bytes, value: object) -> None:
    assert parse_json(text) == value


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[" * 1000 + "]" * 1000, "nested deeper"),
        ('{"x": NaN}', "non-finite"),
        ('{"x": -Infinity}', "non-finite"),
        ("[1e999]", "out of range"),
        ("1" * 100_000, "too many digits"),
        ("{'a': 1}", "not valid JSON"),
        (b"\xff\xfe[]", "not UTF-8"),
    ],
)
def test_rejects_with_one_line(text: str | bytes, words: str) -> None:
    with pytest.raises(JsonInputError) as err:
        parse_json(text)
    assert words in err.value.reason
    assert "\n" not in err.value.reason
    assert "set_int_max_str_digits" not in err.value.reason
