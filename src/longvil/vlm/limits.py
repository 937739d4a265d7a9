"""Bounds on one HTTP call as a whole: a deadline for connect + write + every read, and a size cap.

httpx's timeouts bound each socket operation, not the call: a server that sends one byte a
second never trips a 5 s read timeout and can hold a call for minutes.  :class:`DeadlineBackend`
wraps the network backend of the SDK's connection pools so that every connect, TLS handshake,
write and read of a call gets at most the time the call has left, and every byte read counts
against the call's size cap.  The limits live in a context variable set by :func:`call_limits`
around one attempt, so concurrent calls from several threads each keep their own.

    with call_limits(timeout_s=5.0, max_bytes=2_000_000) as limits:
        ... client.chat.completions.create(...) ...
    limits.expired / limits.too_large  # what ended the call, for the error message
"""

from __future__ import annotations

import contextvars
import logging
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import httpcore2

log = logging.getLogger(__name__)


@dataclass
class CallLimits:
    """One call's deadline (``time.monotonic()`` seconds) and byte budget, and what was used."""

    deadline: float
    max_bytes: int
    received: int = 0
    expired: bool = False
    too_large: bool = False

    def remaining(self) -> float:
        left = self.deadline - time.monotonic()
        if left <= 0:
            self.expired = True
            raise httpcore2.ReadTimeout("the call ran past its deadline")
        return left

    def bound(self, timeout: float | None) -> float:
        left = self.remaining()
        return left if timeout is None else min(timeout, left)

    def count(self, n: int) -> None:
        self.received += n
        if self.received > self.max_bytes:
            self.too_large = True
            raise httpcore2.ReadError(f"reply larger than {self.max_bytes} bytes")


_CURRENT: contextvars.ContextVar[CallLimits | None] = contextvars.ContextVar(
    "longvil_call_limits", default=None
)


@contextmanager
def call_limits(timeout_s: float, max_bytes: int) -> Iterator[CallLimits]:
    """Bound every network operation in this block to ``timeout_s`` in all and ``max_bytes``."""
    limits = CallLimits(time.monotonic() + timeout_s, max_bytes)
    token = _CURRENT.set(limits)
    try:
        yield limits
    finally:
        _CURRENT.reset(token)


class DeadlineStream(httpcore2.NetworkStream):
    """A network stream whose every operation is bounded by the current call's limits."""

    def __init__(self, inner: httpcore2.NetworkStream) -> None:
        self._inner = inner

    def read(self, max_bytes: int, timeout: float | None = None) -> bytes:
        limits = _CURRENT.get()
        if limits is None:
            return self._inner.read(max_bytes, timeout)
        data = self._inner.read(max_bytes, limits.bound(timeout))
        limits.count(len(data))
        return data

    def write(self, buffer: bytes, timeout: float | None = None) -> None:
        limits = _CURRENT.get()
        self._inner.write(buffer, timeout if limits is None else limits.bound(timeout))

    def close(self) -> None:
        self._inner.close()

    def start_tls(
        self,
        ssl_context: Any,
        server_hostname: str | None = None,
        timeout: float | None = None,
    ) -> httpcore2.NetworkStream:
        limits = _CURRENT.get()
        bounded = timeout if limits is None else limits.bound(timeout)
        return DeadlineStream(self._inner.start_tls(ssl_context, server_hostname, bounded))

    def get_extra_info(self, info: str) -> Any:
        return self._inner.get_extra_info(info)


class DeadlineBackend(httpcore2.NetworkBackend):
    """Wraps a network backend so that its streams are :class:`DeadlineStream` s."""

    def __init__(self, inner: httpcore2.NetworkBackend) -> None:
        self._inner = inner

    def connect_tcp(
        self,
        host: str,
        port: int,
        timeout: float | None = None,
        local_address: str | None = None,
        socket_options: Iterable[Any] | None = None,
    ) -> httpcore2.NetworkStream:
        limits = _CURRENT.get()
        bounded = timeout if limits is None else limits.bound(timeout)
        return DeadlineStream(
            self._inner.connect_tcp(host, port, bounded, local_address, socket_options)
        )

    def connect_unix_socket(
        self,
        path: str,
        timeout: float | None = None,
        socket_options: Iterable[Any] | None = None,
    ) -> httpcore2.NetworkStream:
        limits = _CURRENT.get()
        bounded = timeout if limits is None else limits.bound(timeout)
        return DeadlineStream(self._inner.connect_unix_socket(path, bounded, socket_options))

    def sleep(self, seconds: float) -> None:
        self._inner.sleep(seconds)


def install(client: Any) -> bool:
    """Put a :class:`DeadlineBackend` under every connection pool of an ``httpx2.Client``
    (its default transport and its proxy mounts).  ``False`` when a pool has no network
    backend to wrap (a transport of another kind): calls then have only per-operation timeouts."""
    transports = [getattr(client, "_transport", None)]
    transports += list(getattr(client, "_mounts", {}).values())
    done = 0
    for transport in transports:
        pool = getattr(transport, "_pool", None)
        backend = getattr(pool, "_network_backend", None)
        if backend is None:
            continue
        if not isinstance(backend, DeadlineBackend):
            pool._network_backend = DeadlineBackend(backend)  # type: ignore[union-attr]
        done += 1
    if not done:
        log.debug("no connection pool to bound: per-operation timeouts only")
    return done > 0
