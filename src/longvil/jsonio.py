"""Reading JSON written by someone else (a user, a model, an earlier run) without surprises.

:func:`parse_json` is the one place every input file's JSON goes through. It accepts a UTF-8 byte
order mark, and turns each way a document can be unreadable into a :class:`JsonInputError` with a
one-line reason instead of a traceback:

* not JSON at all (the decoder's line and column),
* nested deeper than :data:`MAX_DEPTH` levels (Python's parser would raise ``RecursionError``),
* an integer longer than Python's digit limit (whose own message suggests an interpreter setting),
* ``NaN``, ``Infinity`` or a number that overflows to infinity — JSON has no such values, and a
  non-finite position would silently compare as equal or unequal to anything.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

#: The deepest nesting accepted (levels of arrays/objects). No file longvil reads legitimately
#: nests more than a dozen levels; Python's recursive decoder fails at about 1,000.
MAX_DEPTH = 200


class JsonInputError(ValueError):
    """A JSON document that cannot be used; ``reason`` is one line, fit for an error message."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


def _reject_constant(name: str) -> Any:
    raise JsonInputError(f"'{name}' is not a JSON number (non-finite values are not allowed)")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise JsonInputError(f"number {text[:20]} is out of range (overflows to infinity)")
    return value


def _depth_exceeds(text: str, limit: int) -> bool:
    """Whether brackets nest deeper than ``limit`` (strings skipped), without recursion."""
    depth = 0
    in_string = False
    escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            if depth > limit:
                return True
        elif ch in "]}":
            depth -= 1
    return False


def parse_json(text: str | bytes) -> Any:
    """Parse ``text`` (``str`` or UTF-8 bytes, BOM allowed) strictly; raise :class:`JsonInputError`."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise JsonInputError(f"not UTF-8 text (byte {exc.start})") from None
    elif text.startswith("\ufeff"):
        text = text[1:]
    if _depth_exceeds(text, MAX_DEPTH):
        raise JsonInputError(f"nested deeper than {MAX_DEPTH} levels")
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float)
    except JsonInputError:
        raise
    except json.JSONDecodeError as exc:
        raise JsonInputError(
            f"not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
        ) from None
    except RecursionError:
        raise JsonInputError(f"nested too deeply (more than {MAX_DEPTH} levels)") from None
    except ValueError as exc:  # e.g. an integer beyond the interpreter's digit limit
        if "digits" in str(exc):
            raise JsonInputError("an integer has too many digits") from None
        raise JsonInputError(f"not valid JSON ({exc})") from None


def read_json(path: str | Path) -> Any:
    """Read and :func:`parse_json` a file; ``OSError`` propagates (the caller names the file)."""
    return parse_json(Path(path).read_bytes())
