"""Reading a baseline's ``--method-option KEY=VALUE`` into its typed options model."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

from pydantic import BaseModel, ValidationError

from longvil.errors import ConfigError

T = TypeVar("T", bound=BaseModel)


def read_options(model: type[T], method: str, raw: Mapping[str, str]) -> T:
    """``raw`` validated by ``model`` (strings are coerced to its field types); a bad or unknown
    key is a :class:`ConfigError` naming the valid ones."""
    try:
        return model.model_validate(dict(raw))
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(x) for x in err["loc"])
        valid = ", ".join(model.model_fields)
        if err["type"] == "extra_forbidden":
            raise ConfigError(f"{method} has no option {key!r} (its options: {valid})") from None
        raise ConfigError(f"{method} option {key}: {err['msg']} (its options: {valid})") from None
