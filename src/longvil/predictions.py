"""Reading a prediction: a run's ``Result.json`` (``{"action_sequences": [...], "code": [...]}``).

:func:`read_prediction` reads the file strictly (:mod:`longvil.jsonio`), :func:`prediction_blocks`
takes its code blocks; both raise :class:`PredictionUnreadable` for a file that exists but cannot
be used (the metrics score it ``invalid``, the executor refuses it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from longvil.jsonio import JsonInputError, read_json

RESULT_FILE = "Result.json"


class PredictionUnreadable(Exception):
    """A ``Result.json`` that exists but cannot be used (scored ``invalid``)."""


def read_prediction(path: Path) -> Any:
    try:
        return read_json(path)
    except OSError as exc:
        raise PredictionUnreadable(f"cannot read {RESULT_FILE}: {exc.strerror or exc}") from None
    except JsonInputError as exc:
        raise PredictionUnreadable(f"{RESULT_FILE}: {exc.reason}") from None


def prediction_blocks(pred: Any) -> list[str]:
    """The code blocks of a loaded ``Result.json`` (strict reading)."""
    if not isinstance(pred, dict):
        raise PredictionUnreadable(f"{RESULT_FILE} must hold a JSON object")
    if "code" not in pred:
        raise PredictionUnreadable(f"{RESULT_FILE} has no 'code' field")
    code = pred["code"]
    if isinstance(code, str):
        return [code]
    if not isinstance(code, list) or not all(isinstance(b, str) for b in code):
        raise PredictionUnreadable(f"{RESULT_FILE}: 'code' must be a list of strings")
    return code
