"""LongVILBench from the Hugging Face Hub: ``longvil bench download`` and ``--data hf://...``.

Files come through ``huggingface_hub`` (the ``hub`` extra) into the Hub's own cache
(``$HF_HUB_CACHE``, default ``~/.cache/huggingface/hub``), so a second download — by longvil or
anything else — reuses them and an interrupted one resumes from its ``.incomplete`` blob.  They
are then placed in the published layout (``ROOT/level{L}/<id>/``) as hard links to the cached bytes
(copies across file systems), archives extracted.  ``ROOT/.longvil-download.json`` records the
repository, the revision asked for and the commit it resolved to.

A token for gated copies is read from ``HF_TOKEN`` and handed to ``huggingface_hub`` only; it is
never written to the record, a log or an error message.
"""

from __future__ import annotations

import datetime as dt
import logging
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit, urlunsplit

from pydantic import BaseModel, ValidationError

from longvil.bench.dataset import DEFAULT_REPO
from longvil.bench.hub_layout import (
    Layout,
    archives_for,
    check_unique,
    extract_tasks,
    place_file,
    plan_layout,
    select,
    task_files,
)
from longvil.errors import ConfigError, DatasetError, LongvilError
from longvil.io_utils import atomic_write_text
from longvil.jsonio import JsonInputError, read_json
from longvil.version import __version__

if TYPE_CHECKING:
    from huggingface_hub import HfApi

log = logging.getLogger(__name__)

MIRROR_REPO = "TOWERMonster/LongVILBench"
RECORD_FILE = ".longvil-download.json"
HF_SCHEME = "hf://"
_REPO_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*/[A-Za-z0-9][A-Za-z0-9._-]*$")


class HubError(LongvilError):
    """The Hub could not give what was asked (offline, gated, missing, wrong revision)."""


class DownloadRecord(BaseModel):
    """``ROOT/.longvil-download.json``: what was fetched, from where, at which commit."""

    repo: str
    revision: str
    commit: str
    endpoint: str
    layout: Layout
    levels: list[int]
    conditions: list[str]
    annotations_only: bool
    tasks: int
    files: int
    longvil_version: str
    finished_at: str


@dataclass(frozen=True)
class DownloadResult:
    root: Path
    record: DownloadRecord
    placed: int  # files written into ROOT by this run (0 when everything was there)
    offline: bool  # served from the Hub cache because the Hub could not be reached


def _hub() -> Any:
    try:
        import huggingface_hub
    except ImportError:
        raise ConfigError(
            "downloading LongVILBench needs huggingface_hub: pip install 'longvil[hub]'"
        ) from None
    return huggingface_hub


def _endpoint() -> str:
    """``HF_ENDPOINT`` (default the Hub) without any user:password part."""
    url = os.environ.get("HF_ENDPOINT", "https://huggingface.co").rstrip("/")
    parts = urlsplit(url)
    host = parts.hostname or ""
    if parts.port:
        host = f"{host}:{parts.port}"
    return urlunsplit((parts.scheme, host, parts.path, "", ""))


def _token() -> str | None:
    return os.environ.get("HF_TOKEN") or None


def check_repo(repo: str) -> str:
    if not _REPO_RE.match(repo):
        raise ConfigError(f"--repo must look like owner/name (e.g. {DEFAULT_REPO}), not {repo!r}")
    return repo


def _reason(exc: BaseException) -> str:
    """The first line of an exception, with any token value taken out."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    token = _token()
    return text.replace(token, "***") if token else text


def _hub_error(exc: BaseException, repo: str, revision: str) -> LongvilError | None:
    """One clear error for what ``huggingface_hub`` raised, or None for anything else."""
    import requests
    from huggingface_hub import errors as e

    where = f"{_endpoint()}/datasets/{repo}"
    if isinstance(exc, e.GatedRepoError):
        hint = (
            "the token in HF_TOKEN has no access yet"
            if _token()
            else "set HF_TOKEN to a token of an account that has"
        )
        return HubError(
            f"{repo} is gated: accept its conditions at {where} ({hint}); "
            f"or use the mirror {MIRROR_REPO}"
        )
    if isinstance(exc, e.RepositoryNotFoundError):
        private = " or no access with the token in HF_TOKEN" if _token() else ""
        return HubError(
            f"{repo}: no such dataset on {_endpoint()}{private} (if it is private or gated, "
            "set HF_TOKEN)"
        )
    if isinstance(exc, e.RevisionNotFoundError):
        return HubError(
            f"{repo}: no revision {revision!r} (give a branch, tag or commit of {where})"
        )
    if isinstance(exc, e.OfflineModeIsEnabled | e.LocalEntryNotFoundError):
        offline = os.environ.get("HF_HUB_OFFLINE", "") not in ("", "0")
        cause = "HF_HUB_OFFLINE is set" if offline else f"cannot reach {_endpoint()}"
        remedy = (
            "unset HF_HUB_OFFLINE to download it"
            if offline
            else "connect to the network (or check HF_ENDPOINT) and try again"
        )
        return HubError(
            f"{cause} and {repo}@{revision} is not in the Hub cache ({_cache_dir()}); {remedy}"
        )
    if isinstance(exc, requests.ConnectionError | requests.Timeout):
        return HubError(
            f"cannot reach {_endpoint()} ({_reason(exc)}); check the network or HF_ENDPOINT "
            "and run the command again: finished files are kept and the rest resumes"
        )
    if isinstance(exc, requests.RequestException):  # broken streams, 5xx after retries
        return HubError(
            f"downloading {repo} from {_endpoint()} failed ({_reason(exc)}); run the command "
            "again: finished files are kept and the rest resumes"
        )
    if isinstance(exc, e.HFValidationError):
        return ConfigError(f"{repo}@{revision}: {_reason(exc)}")
    if isinstance(exc, OSError) and "Consistency check failed" in str(exc):
        return HubError(
            f"{repo}: a file arrived incomplete ({_reason(exc)}); run the command again"
        )
    return None


def _cache_dir() -> str:
    from huggingface_hub import constants

    return str(constants.HF_HUB_CACHE)


@dataclass(frozen=True)
class _Snapshot:
    commit: str
    names: list[str]
    offline: bool


def _resolve(api: HfApi, repo: str, revision: str) -> _Snapshot:
    """The commit ``revision`` names and the repository's files; the cache when offline."""
    import requests
    from huggingface_hub import errors as e
    from huggingface_hub import snapshot_download

    try:
        info = api.repo_info(repo, repo_type="dataset", revision=revision)
    except (requests.ConnectionError, requests.Timeout, e.OfflineModeIsEnabled) as exc:
        try:
            folder = Path(
                snapshot_download(
                    repo, repo_type="dataset", revision=revision, local_files_only=True
                )
            )
        except Exception as cached_exc:
            err = _hub_error(cached_exc, repo, revision)
            raise (err or _hub_error(exc, repo, revision) or cached_exc) from None
        log.warning(
            "%s unreachable (%s); using the cached snapshot %s", _endpoint(), _reason(exc), folder
        )
        names = [p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()]
        return _Snapshot(folder.name, sorted(names), offline=True)
    except Exception as exc:
        err = _hub_error(exc, repo, revision)
        if err is None:
            raise
        raise err from None
    names = [s.rfilename for s in (info.siblings or [])]
    if not names:
        names = list(api.list_repo_files(repo, repo_type="dataset", revision=info.sha))
    assert info.sha is not None
    return _Snapshot(info.sha, sorted(names), offline=False)


def _fetch(repo: str, revision: str, patterns: list[str], offline: bool) -> tuple[Path, str]:
    """The snapshot folder holding ``patterns`` at ``revision``, and its commit.

    ``revision`` as asked (a branch, not its commit), so the Hub cache records which commit the
    branch named (``refs/main``) and a later offline run finds it.
    """
    from huggingface_hub import snapshot_download

    try:
        folder = snapshot_download(
            repo,
            repo_type="dataset",
            revision=revision,
            allow_patterns=patterns,
            token=_token(),
            local_files_only=offline,
        )
    except Exception as exc:
        err = _hub_error(exc, repo, revision)
        if err is None:
            raise
        raise err from None
    return Path(folder), Path(folder).name


def _glob_escape(name: str) -> str:
    """An exact file name as an ``fnmatch`` pattern (``allow_patterns`` are globs)."""
    return re.sub(r"([*?\[])", r"[\1]", name)


def download(
    out: Path,
    repo: str = DEFAULT_REPO,
    revision: str | None = None,
    levels: Sequence[int] = (1, 2, 3),
    conditions: Sequence[str] = ("clean", "complex"),
    annotations_only: bool = False,
    progress: bool = True,
) -> DownloadResult:
    """Fetch LongVILBench (or the part asked for) into ``out`` in the published layout."""
    hub = _hub()
    check_repo(repo)
    revision = revision or "main"
    if not progress:
        from huggingface_hub.utils.tqdm import disable_progress_bars

        disable_progress_bars()
    api = hub.HfApi(token=_token())
    snap = _resolve(api, repo, revision)
    where = f"{repo}@{snap.commit[:12]}"
    layout = plan_layout(snap.names, where)
    commit = snap.commit
    levels, conditions = sorted(set(levels)), sorted(set(conditions))
    if layout == "tree":
        chosen = select(task_files(snap.names), levels, conditions, annotations_only)
        if not chosen:
            raise DatasetError(where, f"no task files of level(s) {_join(levels)}")
        check_unique(chosen, where)
        patterns = [_glob_escape(f.source) for f in chosen]
        folder, commit = _fetch(repo, revision, patterns, snap.offline)
        placed = 0
        for f in chosen:
            src = folder / f.source
            if not src.is_file():
                raise HubError(f"{where}: {f.source} is not in the Hub cache (run it online)")
            placed += place_file(src, out / f.dest)
        placed_files = chosen
    else:
        archives = archives_for(snap.names, levels, conditions)
        patterns = [_glob_escape(a) for a in archives]
        folder, commit = _fetch(repo, revision, patterns, snap.offline)
        placed, placed_files = 0, []
        for a in archives:
            got, n = extract_tasks(folder / a, out, levels, conditions, annotations_only)
            placed_files += got
            placed += n
        if not placed_files:
            raise DatasetError(
                where,
                f"unknown layout: its archives ({_join(archives)}) hold no "
                "level{L}/<id>/<id>.json task files"
                + (f" of level(s) {_join(levels)}" if levels else ""),
            )
        check_unique(placed_files, where)
    record = DownloadRecord(
        repo=repo,
        revision=revision,
        commit=commit,
        endpoint=_endpoint(),
        layout=layout,
        levels=list(levels),
        conditions=list(conditions),
        annotations_only=annotations_only,
        tasks=len({f.task_id for f in placed_files}),
        files=len(placed_files),
        longvil_version=__version__,
        finished_at=dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
    )
    atomic_write_text(out / RECORD_FILE, record.model_dump_json(indent=2) + "\n")
    return DownloadResult(out, record, placed, snap.offline)


def _join(items: Sequence[object]) -> str:
    return ", ".join(str(i) for i in items)


def read_record(root: Path) -> DownloadRecord | None:
    path = root / RECORD_FILE
    if not path.is_file():
        return None
    try:
        return DownloadRecord.model_validate(read_json(path))
    except (JsonInputError, ValidationError, OSError):
        return None


# --------------------------------------------------------------------------------------------
# --data hf://owner/name[@REV]


def parse_hf_uri(text: str) -> tuple[str, str | None]:
    """``hf://owner/name[@REV]`` → (repo, revision or None)."""
    body = text[len(HF_SCHEME) :].strip("/")
    repo, _, rev = body.partition("@")
    if repo.startswith("datasets/"):
        repo = repo[len("datasets/") :]
    if not _REPO_RE.match(repo) or (_ and not rev):
        raise ConfigError(f"--data {text!r}: expected hf://owner/name or hf://owner/name@REVISION")
    return repo, rev or None


def data_root(repo: str, revision: str | None) -> Path:
    """Where ``--data hf://...`` puts its published layout (hard links into the Hub cache)."""
    base = Path(os.environ.get("LONGVIL_CACHE_DIR") or Path.home() / ".cache" / "longvil")
    rev = re.sub(r"[^A-Za-z0-9._-]", "_", revision or "main")
    return base / "datasets" / repo.replace("/", "--") / PurePosixPath(rev).name


def resolve_data(value: str | Path) -> Path:
    """The benchmark root ``--data`` names: a folder as is, ``hf://...`` fetched on first use."""
    text = str(value)
    if not text.startswith(HF_SCHEME):
        return Path(value)
    repo, revision = parse_hf_uri(text)
    root = data_root(repo, revision)
    record = read_record(root)
    complete = record is not None and record.levels == [1, 2, 3] and not record.annotations_only
    if complete and record is not None and revision is not None and record.commit == revision:
        return root  # a commit never changes: no need to ask the Hub
    result = download(root, repo=repo, revision=revision, progress=True)
    if result.placed:
        log.warning("%s: %d file(s) placed in %s", text, result.placed, root)
    return root
