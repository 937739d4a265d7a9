"""Error hierarchy.

Two families, as the design asks:

* errors that are *the user's or the input's fault* (a corrupt video, an unknown object, a
  malformed sample file, a failed API call) derive from :class:`LongvilError`; the command line
  prints them as one line and exits with code 2;
* errors that are *the model's fault* (a reply that cannot be parsed, a program that violates the
  robot language) are :class:`ModelReplyError` / :class:`ProgramError`; the pipeline feeds them back
  into its reflection loop and the metrics score them as ``invalid``.

Anything else is a bug of ours and exits with code 1.
"""

from __future__ import annotations


class LongvilError(Exception):
    """Base class of every error longvil raises on purpose."""

    exit_code = 2


class ConfigError(LongvilError):
    """Bad options or configuration (unknown backend, missing API key variable, ...)."""


class DatasetError(LongvilError):
    """A benchmark sample or prediction file that cannot be read, naming file and field."""

    def __init__(self, path: object, reason: str, field: str | None = None) -> None:
        self.path = str(path)
        self.field = field
        self.reason = reason
        where = f"{self.path}" + (f": field '{field}'" if field else "")
        super().__init__(f"{where}: {reason}")


class ProgramError(LongvilError):
    """A program outside the robot language, or one whose step violates a precondition.

    ``line`` is 1-based within the program text (``None`` when unknown), ``reason`` is a short
    human-readable explanation.  The message reads ``line 4: unknown function 'system'``.
    """

    def __init__(self, reason: str, line: int | None = None) -> None:
        self.reason = reason
        self.line = line
        super().__init__(f"line {line}: {reason}" if line is not None else reason)


class PreconditionError(ProgramError):
    """A well-formed program whose action ``index`` (0-based) cannot be carried out."""

    def __init__(self, reason: str, index: int, line: int | None = None) -> None:
        self.index = index
        super().__init__(reason, line)


class VideoError(LongvilError):
    """A video file that is missing, empty, or not decodable."""


class BackendError(LongvilError):
    """A model backend that failed after its retries (HTTP error, timeout, no key, ...)."""


class ModelReplyError(LongvilError):
    """A model reply that cannot be understood (the model's fault; fed back to reflection)."""

    def __init__(self, role: str, reason: str, reply: str | None = None) -> None:
        self.role = role
        self.reason = reason
        self.reply = reply
        super().__init__(f"{role}: {reason}")


class SimulationError(LongvilError):
    """A physics-simulation failure that is not a property of the program."""
