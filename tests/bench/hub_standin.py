"""A stand-in for the Hugging Face Hub on 127.0.0.1, for the calls ``huggingface_hub`` makes.

It answers what ``snapshot_download`` / ``hf_hub_download`` (huggingface_hub 0.2x–0.36) ask, as
the Hub does:

* ``GET /api/datasets/{repo}/revision/{rev}`` → the dataset's info: ``id``, ``sha`` (the commit
  the revision resolves to) and ``siblings`` (its file list); an unknown repository is ``404`` with
  ``X-Error-Code: RepoNotFound``, an unknown revision ``404`` with ``RevisionNotFound``, a gated
  one without a token ``401`` with ``GatedRepo``;
* ``HEAD /datasets/{repo}/resolve/{rev}/{path}`` → ``X-Repo-Commit``, ``ETag`` (the git blob
  sha1) and ``Content-Length`` for a regular file; for an LFS file (the videos and archives) a
  ``302`` to the blob store with ``X-Linked-Etag`` (its sha256) and ``X-Linked-Size``, as the
  Hub redirects LFS files to its CDN;
* ``GET`` of either → the bytes, honouring ``Range: bytes=N-`` with ``206`` (how an interrupted
  download resumes).

Every request is logged (method, path, Range, whether a token came) so tests can say what was
fetched; ``cut_after`` makes the first GET of a file stop after that many bytes and drop the
connection, like a network outage mid-download.
"""

from __future__ import annotations

import hashlib
import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import unquote, urlsplit

LFS_SUFFIXES = (".mp4", ".zip", ".tar", ".gz", ".tgz")


def git_blob_sha1(data: bytes) -> str:
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


@dataclass
class StandInRepo:
    files: dict[str, bytes]
    commit: str = "0123456789abcdef0123456789abcdef01234567"
    branches: dict[str, str] = field(default_factory=dict)  # name → commit (main by default)
    gated_token: str | None = None  # gated: only this token may read

    def resolve(self, rev: str) -> str | None:
        refs = {"main": self.commit, **self.branches}
        if rev in refs:
            return refs[rev]
        return rev if rev in (self.commit, *self.branches.values()) else None


@dataclass
class Request:
    method: str
    path: str
    range: str | None
    authorization: str | None


class StandInHub:
    def __init__(self) -> None:
        self.repos: dict[str, StandInRepo] = {}
        self.log: list[Request] = []
        self.cut_after: dict[str, int] = {}  # repo path → bytes sent by its first GET
        self._lock = threading.Lock()
        self._server = ThreadingHTTPServer(("127.0.0.1", 0), _handler(self))
        self._server.daemon_threads = True
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)

    @property
    def url(self) -> str:
        host, port = self._server.server_address[:2]
        return f"http://{host!s}:{port}"

    def start(self) -> StandInHub:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._server.shutdown()
        self._server.server_close()

    def record(self, req: Request) -> None:
        with self._lock:
            self.log.append(req)

    def gets(self, kind: str = "/resolve/") -> list[Request]:
        """The GET requests for file bytes (``/resolve/`` or the blob store ``/lfs/``)."""
        return [r for r in self.log if r.method == "GET" and (kind in r.path or "/lfs/" in r.path)]

    def take_cut(self, path: str) -> int | None:
        with self._lock:
            return self.cut_after.pop(path, None)


@contextmanager
def running_hub() -> Iterator[StandInHub]:
    hub = StandInHub().start()
    try:
        yield hub
    finally:
        hub.stop()


def _handler(hub: StandInHub) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, format: str, *args: object) -> None:  # quiet
            pass

        # -- helpers -------------------------------------------------------------------

        def _send(
            self, status: int, body: bytes = b"", headers: dict[str, str] | None = None
        ) -> None:
            self.send_response(status)
            for k, v in (headers or {}).items():
                self.send_header(k, v)
            if "Content-Length" not in (headers or {}):
                self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            if self.command != "HEAD":
                self.wfile.write(body)

        def _error(self, status: int, code: str, message: str) -> None:
            body = json.dumps({"error": message}).encode()
            self._send(
                status,
                body,
                {
                    "Content-Type": "application/json",
                    "X-Error-Code": code,
                    "X-Error-Message": message,
                },
            )

        def _repo(self, repo_id: str) -> StandInRepo | None:
            repo = hub.repos.get(repo_id)
            if repo is None:
                self._error(404, "RepoNotFound", "Repository not found")
                return None
            token = (self.headers.get("Authorization") or "").removeprefix("Bearer ")
            if repo.gated_token is not None and token != repo.gated_token:
                status = 403 if token else 401
                self._error(
                    status,
                    "GatedRepo",
                    "Access to dataset is restricted. You must have access to it and be authenticated to access it. Please log in.",
                )
                return None
            return repo

        # -- routes --------------------------------------------------------------------

        def _route(self) -> None:
            path = unquote(urlsplit(self.path).path)
            hub.record(
                Request(
                    self.command,
                    path,
                    self.headers.get("Range"),
                    self.headers.get("Authorization"),
                )
            )
            parts = path.strip("/").split("/")
            if parts[:2] == ["api", "datasets"] and len(parts) >= 4:
                self._info("/".join(parts[2:4]), "/".join(parts[5:]) if len(parts) > 5 else "main")
            elif parts[:1] == ["datasets"] and len(parts) >= 6 and parts[3] == "resolve":
                self._resolve("/".join(parts[1:3]), parts[4], "/".join(parts[5:]))
            elif parts[:1] == ["lfs"] and len(parts) == 4:
                self._blob("/".join(parts[1:3]), parts[3])
            else:
                self._error(404, "EntryNotFound", f"no route {path}")

        def _info(self, repo_id: str, rev: str) -> None:
            repo = self._repo(repo_id)
            if repo is None:
                return
            commit = repo.resolve(rev)
            if commit is None:
                self._error(404, "RevisionNotFound", f"Invalid rev id: {rev}")
                return
            owner = repo_id.split("/")[0]
            info = {
                "_id": "66a0000000000000000000aa",
                "id": repo_id,
                "author": owner,
                "sha": commit,
                "lastModified": "2025-05-01T00:00:00.000Z",
                "private": False,
                "gated": "manual" if repo.gated_token else False,
                "disabled": False,
                "downloads": 0,
                "likes": 0,
                "tags": [],
                "cardData": {},
                "siblings": [{"rfilename": name} for name in sorted(repo.files)],
                "createdAt": "2025-05-01T00:00:00.000Z",
            }
            self._send(200, json.dumps(info).encode(), {"Content-Type": "application/json"})

        def _resolve(self, repo_id: str, rev: str, name: str) -> None:
            repo = self._repo(repo_id)
            if repo is None:
                return
            commit = repo.resolve(rev)
            if commit is None:
                self._error(404, "RevisionNotFound", f"Invalid rev id: {rev}")
                return
            data = repo.files.get(name)
            if data is None:
                self._error(404, "EntryNotFound", f"{name} does not exist on {rev}")
                return
            if name.lower().endswith(LFS_SUFFIXES):
                sha256 = hashlib.sha256(data).hexdigest()
                host, port = self.server.server_address[:2]
                self._send(
                    302,
                    b"",
                    {
                        "Location": f"http://{host!s}:{port}/lfs/{repo_id}/{sha256}",
                        "X-Repo-Commit": commit,
                        "X-Linked-Etag": f'"{sha256}"',
                        "X-Linked-Size": str(len(data)),
                        "ETag": f'"{git_blob_sha1(data)}"',
                        "Content-Length": "0",
                    },
                )
                return
            self._bytes(data, {"X-Repo-Commit": commit, "ETag": f'"{git_blob_sha1(data)}"'}, name)

        def _blob(self, repo_id: str, sha256: str) -> None:
            repo = hub.repos.get(repo_id)
            for name, data in (repo.files if repo else {}).items():
                if hashlib.sha256(data).hexdigest() == sha256:
                    self._bytes(data, {"ETag": f'"{sha256}"'}, name)
                    return
            self._error(404, "EntryNotFound", "no such blob")

        def _bytes(self, data: bytes, headers: dict[str, str], name: str) -> None:
            start = 0
            rng = self.headers.get("Range")
            if rng and rng.startswith("bytes=") and self.command == "GET":
                start = int(rng[len("bytes=") :].split("-")[0] or 0)
            body = data[start:]
            status = 206 if start else 200
            headers = dict(headers)
            headers["Content-Length"] = str(len(body))
            headers["Accept-Ranges"] = "bytes"
            if start:
                headers["Content-Range"] = f"bytes {start}-{len(data) - 1}/{len(data)}"
            cut = hub.take_cut(name) if self.command == "GET" else None
            if cut is None:
                self._send(status, body, headers)
                return
            self.send_response(status)
            for k, v in headers.items():
                self.send_header(k, v)
            self.end_headers()
            self.wfile.write(body[:cut])
            self.wfile.flush()
            self.close_connection = True
            self.connection.shutdown(2)  # the network goes away mid-file

        do_GET = _route
        do_HEAD = _route

    return Handler
