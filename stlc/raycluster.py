"""Ray, imported only here and only when asked for: connecting to a cluster (or starting a
local instance), and the executor interface over Ray tasks that `stlc reproduce --backend ray`
uses. Without Ray installed, asking for it is an error that says what to install."""

from __future__ import annotations

import logging
import os
import socket
from concurrent.futures import Executor, Future
from typing import Any

from stlc.errors import StlcError

#: A Ray task whose worker dies (a node lost, a process killed) is run again this many times.
RAY_RETRIES = 5


def connect(jobs: int | None, address: str | None) -> Any:
    """The `ray` module, connected to the cluster at `address` (or RAY_ADDRESS; a local
    instance of `jobs` CPUs when neither is set)."""
    ray = ray_module()
    address = address or os.environ.get("RAY_ADDRESS") or None
    if not ray.is_initialized():
        if address is not None:
            check_reachable(address)
        # "local": a new instance, never one that `ray start` left running on this machine
        options: dict[str, Any] = {"address": address or "local", "log_to_driver": False}
        options["logging_level"] = logging.WARNING
        if address is None:
            options["num_cpus"] = jobs or os.cpu_count() or 1
            options["include_dashboard"] = False
        try:
            ray.init(**options)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise StlcError(f"cannot reach the Ray cluster at {address}: {exc}") from None
    return ray


def ray_module() -> Any:
    """The `ray` module, imported; without Ray installed, the error that says what to install."""
    try:
        import ray
    except ImportError:
        raise StlcError(
            "--backend ray needs Ray, which is not installed",
            hint="pip install 'stlc[ray]'",
        ) from None
    return ray


def check_reachable(address: str) -> None:
    """Refuse a HOST:PORT that accepts no connection at once (Ray itself would retry for
    minutes); other forms (ray://...) are left to Ray."""
    host, sep, port = address.rpartition(":")
    if not sep or "/" in address or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=10).close()
    except OSError as exc:
        raise StlcError(
            f"cannot reach the Ray cluster at {address}: {exc.strerror or exc}",
            hint="start one with `ray start --head`, or give its address (HOST:6379)",
        ) from None


class _RayFuture(Future[Any]):
    """A future whose result is a Ray object's value."""

    def __init__(self, ray: Any, ref: Any) -> None:
        super().__init__()
        self._ray, self._ref = ray, ref

    def result(self, timeout: float | None = None) -> Any:
        try:
            return self._ray.get(self._ref, timeout=timeout)
        except self._ray.exceptions.RayTaskError as exc:
            raise exc.as_instanceof_cause() from None  # the task's own error, e.g. StlcError


class RayExecutor(Executor):
    """The executor interface over Ray tasks (for `stlc reproduce --backend ray`): each
    `submit` is one task, retried when its worker dies."""

    def __init__(self, jobs: int | None = None, address: str | None = None) -> None:
        self._ray = connect(jobs, address)

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        task = self._ray.remote(num_cpus=1, max_retries=RAY_RETRIES, retry_exceptions=False)(fn)
        return _RayFuture(self._ray, task.remote(*args, **kwargs))
