"""An OpenAI-compatible chat-completions server on 127.0.0.1 that answers from a script.

It speaks the real wire protocol (``POST /v1/chat/completions``, ``GET /v1/models``), so the
official ``openai`` SDK talks to it exactly as to a hosted model; tests and demos use it to run
``longvil imitate --backend openai --base-url http://127.0.0.1:PORT/v1`` over a real socket.

A script maps a tool role (sent by longvil in the ``X-Longvil-Role`` header) — or ``role#step``
for one plan step (``X-Longvil-Steps``) — to a list of items consumed in order: a reply text,
a :class:`Fault` (an HTTP error with headers, e.g. 429 + ``Retry-After``) or a :class:`Slow`
reply (for timeouts).  Every request is recorded with its headers, texts and images.

The faults a real server shows, for the fault-injection suite (``tests/vlm/test_faults.py``):
:class:`Drip` (a reply sent a byte at a time), :class:`RawBody` (an HTTP 200 whose body is not
JSON, or JSON without ``choices``), :class:`Reset` (the connection reset in the middle of the
body); a 10 MB reply is a plain 10 MB string, and a responder that echoes
:attr:`RecordedRequest.api_key` is a server that repeats the key.

    with ChatServer(RoleScript({"GetPlan": [plan_text]})) as server:
        ... server.url ...  server.requests ...
"""

from __future__ import annotations

import base64
import contextlib
import json
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import urlsplit


@dataclass(frozen=True)
class Fault:
    """Answer with an HTTP error."""

    status: int = 500
    headers: Mapping[str, str] = field(default_factory=dict)
    message: str = "scripted failure"


@dataclass(frozen=True)
class Slow:
    """Wait ``seconds`` before answering with ``then``."""

    seconds: float
    then: str = ""


@dataclass(frozen=True)
class Drip:
    """Send the headers at once, then the reply ``text``'s body one byte every ``interval_s``."""

    text: str = "ok"
    interval_s: float = 1.0


@dataclass(frozen=True)
class RawBody:
    """Answer with exactly ``body`` (an HTML error page, invalid JSON, ``{"choices": []}``)."""

    body: bytes
    status: int = 200
    content_type: str = "application/json"

    @staticmethod
    def json(payload: Any, status: int = 200) -> RawBody:
        return RawBody(json.dumps(payload).encode("utf-8"), status)


@dataclass(frozen=True)
class Reset:
    """Announce the reply ``text``, send ``after_bytes`` of its body, then reset the connection."""

    text: str = "ok"
    after_bytes: int = 20


Item = str | Fault | Slow | Drip | RawBody | Reset


@dataclass
class RecordedRequest:
    path: str
    headers: dict[str, str]
    body: dict[str, Any]

    @property
    def role(self) -> str:
        return self.headers.get("x-longvil-role", "")

    @property
    def api_key(self) -> str:
        """The bearer token the client sent (a server that echoes it is a test of redaction)."""
        auth = self.headers.get("authorization", "")
        return auth[7:] if auth.lower().startswith("bearer ") else ""

    @property
    def credentials(self) -> str:
        """Every credential the request carried, as one text: the bearer token, the user and
        password of HTTP basic auth, the query string (for a server that echoes them all)."""
        auth = self.headers.get("authorization", "")
        out = [self.api_key] if self.api_key else []
        if auth.lower().startswith("basic "):
            with contextlib.suppress(ValueError):
                out.append(base64.b64decode(auth[6:]).decode("utf-8", "replace"))
        query = urlsplit(self.path).query
        return " ".join([*out, query] if query else out)

    @property
    def steps(self) -> str:
        return self.headers.get("x-longvil-steps", "")

    def _parts(self) -> Iterable[dict[str, Any]]:
        for m in self.body.get("messages", []):
            content = m.get("content")
            if isinstance(content, str):
                yield {"type": "text", "text": content}
            elif isinstance(content, list):
                yield from (p for p in content if isinstance(p, dict))

    @property
    def texts(self) -> list[str]:
        return [str(p.get("text", "")) for p in self._parts() if p.get("type") == "text"]

    @property
    def image_urls(self) -> list[str]:
        return [
            str(p.get("image_url", {}).get("url", ""))
            for p in self._parts()
            if p.get("type") == "image_url"
        ]

    @property
    def frame_labels(self) -> list[int]:
        """Frame numbers of the ``Frame N:`` labels that precede images."""
        out: list[int] = []
        for t in self.texts:
            t = t.strip()
            if t.startswith("Frame ") and t.endswith(":") and t[6:-1].isdigit():
                out.append(int(t[6:-1]))
        return out


Responder = Callable[[RecordedRequest], Item]


class RoleScript:
    """Replies per role (or ``role#step``), in order.  Exhaustion answers HTTP 500 naming it."""

    def __init__(
        self, script: Mapping[str, Sequence[Item]], fallback: Responder | None = None
    ) -> None:
        self._queues = {k: list(v) for k, v in script.items()}
        self._fallback = fallback
        self._lock = threading.Lock()

    def __call__(self, req: RecordedRequest) -> Item:
        keys = [f"{req.role}#{req.steps}", req.role] if req.steps else [req.role]
        with self._lock:
            for k in keys:
                q = self._queues.get(k)
                if q:
                    return q.pop(0)
        if self._fallback is not None:
            return self._fallback(req)
        return Fault(500, {}, f"script has no reply left for {keys[0]}")

    def remaining(self) -> dict[str, int]:
        with self._lock:
            return {k: len(v) for k, v in self._queues.items() if v}


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:
        pass

    def _send(self, status: int, payload: Any, headers: Mapping[str, str] | None = None) -> None:
        data = json.dumps(payload).encode("utf-8")
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        for k, v in (headers or {}).items():
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(data)

    def do_GET(self) -> None:
        if urlsplit(self.path).path.rstrip("/").endswith("/models"):
            self._send(
                200, {"object": "list", "data": [{"id": self.server.model, "object": "model"}]}
            )
        else:
            self._send(404, {"error": {"message": f"no route {self.path}"}})

    def do_POST(self) -> None:
        length = int(self.headers.get("Content-Length") or 0)
        raw = self.rfile.read(length) if length else b""
        try:
            body = json.loads(raw or b"{}")
        except ValueError:
            self._send(400, {"error": {"message": "body is not JSON"}})
            return
        if not urlsplit(self.path).path.rstrip("/").endswith("/chat/completions"):
            self._send(404, {"error": {"message": f"no route {self.path}"}})
            return
        req = RecordedRequest(self.path, {k.lower(): v for k, v in self.headers.items()}, body)
        owner = self.server.owner
        with owner._lock:
            owner.requests.append(req)
        item = owner.responder(req)
        if isinstance(item, Slow):
            owner._stopping.wait(item.seconds)
            item = item.then
        if isinstance(item, Fault):
            self._send(
                item.status,
                {"error": {"message": item.message, "type": "scripted", "code": item.status}},
                item.headers,
            )
            return
        if isinstance(item, RawBody):
            self._send_raw(item.status, item.body, item.content_type)
            return
        if isinstance(item, Drip):
            self._drip(self._completion(req, body, item.text), item.interval_s)
            return
        if isinstance(item, Reset):
            self._reset(self._completion(req, body, item.text), item.after_bytes)
            return
        self._send(200, self._completion(req, body, str(item)))

    def _send_raw(self, status: int, data: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def _drip(self, payload: Any, interval_s: float) -> None:
        data = json.dumps(payload).encode("utf-8")
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.flush()
        stop = self.server.owner._stopping
        for i in range(len(data)):
            if stop.wait(interval_s):
                break
            self.wfile.write(data[i : i + 1])
            self.wfile.flush()
        self.close_connection = True

    def _reset(self, payload: Any, after_bytes: int) -> None:
        data = json.dumps(payload).encode("utf-8")
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data[:after_bytes])
        self.wfile.flush()
        # SO_LINGER with a zero timeout: close() sends RST, the client sees a reset mid-body
        self.connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        self.close_connection = True

    def _completion(self, req: RecordedRequest, body: dict[str, Any], text: str) -> Any:
        owner = self.server.owner
        n_images = len(req.image_urls)
        prompt_tokens = sum(len(t) for t in req.texts) // 4 + 85 * n_images
        completion_tokens = max(1, len(text) // 4)
        return {
            "id": f"chatcmpl-{len(owner.requests)}",
            "object": "chat.completion",
            "created": int(time.time()),
            "model": str(body.get("model") or self.server.model),
            "choices": [
                {
                    "index": 0,
                    "message": {"role": "assistant", "content": text},
                    "finish_reason": "stop",
                }
            ],
            "usage": {
                "prompt_tokens": prompt_tokens,
                "completion_tokens": completion_tokens,
                "total_tokens": prompt_tokens + completion_tokens,
            },
        }


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    owner: ChatServer
    model: str

    def handle_error(self, request: Any, client_address: Any) -> None:
        if isinstance(sys.exc_info()[1], (BrokenPipeError, ConnectionResetError, TimeoutError)):
            return  # the client gave up (a timeout test): nothing to report
        super().handle_error(request, client_address)


class ChatServer:
    """A real HTTP server on ``127.0.0.1:port`` (port 0 picks a free one); a context manager."""

    def __init__(self, responder: Responder, port: int = 0, model: str = "scripted-vlm") -> None:
        self.responder = responder
        self.requests: list[RecordedRequest] = []
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._httpd = _Server(("127.0.0.1", port), _Handler)
        self._httpd.owner = self
        self._httpd.model = model
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        return int(self._httpd.server_address[1])

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/v1"

    def start(self) -> ChatServer:
        self._thread = threading.Thread(
            target=self._httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        )
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stopping.set()  # ends drips and slow replies still being sent
        if self._thread is not None:
            self._httpd.shutdown()  # only returns once serve_forever has stopped
            self._thread.join(timeout=5)
            self._thread = None
        self._httpd.server_close()

    def __enter__(self) -> ChatServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def count(self, role: str | None = None) -> int:
        with self._lock:
            return sum(1 for r in self.requests if role is None or r.role == role)

    def roles(self) -> list[str]:
        with self._lock:
            return [r.role for r in self.requests]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m longvil.vlm.testing SCRIPT.json [--port N]``: serve a script over HTTP until
    interrupted (a role's last reply repeats once its list is used up)."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m longvil.vlm.testing", description=main.__doc__)
    p.add_argument("script", help='JSON object {"GetPlan": ["reply", ...], ...}')
    p.add_argument("--port", type=int, default=0)
    args = p.parse_args(argv)
    from longvil.jsonio import JsonInputError, read_json

    try:
        data = read_json(args.script)
    except OSError as exc:
        p.error(f"{args.script}: {exc.strerror or exc}")
    except JsonInputError as exc:
        p.error(f"{args.script}: {exc.reason}")
    if not isinstance(data, dict) or not all(isinstance(v, list) and v for v in data.values()):
        p.error("the script must map roles to non-empty lists of replies")
    last = {str(k): str(v[-1]) for k, v in data.items()}
    script = RoleScript(
        {str(k): [str(x) for x in v] for k, v in data.items()},
        fallback=lambda req: last.get(req.role, Fault(500, {}, f"no reply for {req.role}")),
    )
    with ChatServer(script, port=args.port) as server:
        print(f"serving {args.script} at {server.url} (Ctrl-C stops)", flush=True)
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
