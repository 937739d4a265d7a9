"""``PRED/run.json``: every ``bench run`` invocation into a prediction folder, oldest first.

Partial runs into one ``PRED`` (``--levels 1`` then ``--levels 2``, or two machines one after the
other) each append their :class:`Invocation`; none overwrites another's view.  For the readers
of a single run the latest invocation's ``config``, ``versions``, ``git_revision``, ``command``
and ``summary`` are repeated at the top level, as in the one-invocation record of earlier
versions (which is read back as one invocation).
"""

from __future__ import annotations

import contextlib
import platform
import socket
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from longvil.errors import DatasetError
from longvil.io_utils import atomic_write_json
from longvil.redact import redact_argv, redact_json
from longvil.tasks import read_json_object
from longvil.version import __version__

RUN_FILE = "run.json"


class RunCounts(BaseModel):
    """What one invocation did."""

    model_config = ConfigDict(extra="allow")

    samples: int
    skipped_as_finished: int
    done: int
    failed: int
    calls: int
    cost_usd: float
    seconds: float
    #: ``completed``, ``interrupted`` (Ctrl-C / SIGTERM) or ``stopped`` (an error such as a full
    #: disk); what finished before is kept either way
    ended: str = "completed"
    not_run: int = 0


class Invocation(BaseModel):
    model_config = ConfigDict(extra="allow")

    config: dict[str, Any] = Field(default_factory=dict)
    versions: dict[str, str] = Field(default_factory=dict)
    git_revision: str | None = None
    command: list[str] = Field(default_factory=list)
    host: str = ""
    pid: int = 0
    started: str = ""
    #: ``None`` while the invocation runs (or if it was killed before it could say)
    summary: RunCounts | None = None


class RunRecord(BaseModel):
    model_config = ConfigDict(extra="allow")

    invocations: list[Invocation] = Field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.invocations:
            latest = self.invocations[-1].model_dump(mode="json")
            out = {k: latest[k] for k in ("config", "versions", "git_revision", "command")}
            out["summary"] = latest["summary"]
        out["invocations"] = [i.model_dump(mode="json") for i in self.invocations]
        return out


def versions() -> dict[str, str]:
    out = {"longvil": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "opencv-contrib-python", "mediapipe", "openai", "pybullet", "pydantic"):
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[pkg] = metadata.version(pkg)
    return out


def git_revision() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        return out + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def new_invocation(config: dict[str, Any]) -> Invocation:
    import os

    return Invocation(
        config=config,
        versions=versions(),
        git_revision=git_revision(),
        command=redact_argv([Path(sys.argv[0]).name, *sys.argv[1:]]),
        host=socket.gethostname(),
        pid=os.getpid(),
        started=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    )


def read_run_record(pred_root: Path) -> RunRecord:
    """The record under ``pred_root`` (empty when there is none); a file that cannot be read is
    a :class:`DatasetError` naming it, never silently replaced."""
    path = pred_root / RUN_FILE
    try:
        data = read_json_object(path)
    except FileNotFoundError:
        return RunRecord()
    try:
        if "invocations" in data:
            return RunRecord.model_validate({"invocations": data["invocations"]})
        return RunRecord(invocations=[Invocation.model_validate(data)])  # one-run record
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or None
        raise DatasetError(path, err["msg"].lower(), field=where) from None


def write_run_record(pred_root: Path, record: RunRecord) -> None:
    atomic_write_json(pred_root / RUN_FILE, redact_json(record.to_json()))
