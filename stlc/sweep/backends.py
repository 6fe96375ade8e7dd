"""Backends: where the chunks of a sweep run. Each yields the rows of a chunk as it finishes.

`local` runs a process pool of `jobs` workers (in this process for one job); `ray` sends each
chunk as a Ray task to the cluster at `address` (or RAY_ADDRESS; a local Ray instance of `jobs`
CPUs when neither is set). Ray is imported here only, when that backend is chosen.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from stlc.errors import StlcError
from stlc.raycluster import RAY_RETRIES, connect, ray_module
from stlc.sweep.worker import Chunk, run_chunk

BACKENDS = ("local", "ray")

Rows = list[dict[str, Any]]


def check_backend(backend: str) -> None:
    """Refuse an unknown backend, or Ray when it is not installed, before anything is opened."""
    if backend not in BACKENDS:
        raise StlcError(f"unknown backend {backend!r} (known: {', '.join(BACKENDS)})")
    if backend == "ray":
        ray_module()


def run_chunks(
    chunks: Sequence[Chunk],
    backend: str = "local",
    jobs: int | None = None,
    address: str | None = None,
) -> Iterator[Rows]:
    """The rows of every chunk, chunk by chunk as they finish (in any order)."""
    if backend == "local":
        return _local(chunks, jobs or os.cpu_count() or 1)
    if backend == "ray":
        return _ray(chunks, jobs, address)
    raise StlcError(f"unknown backend {backend!r} (known: {', '.join(BACKENDS)})")


def _ignore_interrupt() -> None:
    """Workers leave Ctrl-C to the driver, which stops them; they print no tracebacks."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _local(chunks: Sequence[Chunk], jobs: int) -> Iterator[Rows]:
    if jobs <= 1 or len(chunks) <= 1:
        for chunk in chunks:
            yield run_chunk(chunk)
        return
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(chunks)), initializer=_ignore_interrupt)
    try:
        pending: set[Future[Rows]] = {pool.submit(run_chunk, c) for c in chunks}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                yield future.result()
    finally:  # also on Ctrl-C or an error: queued chunks are dropped, running ones finish
        pool.shutdown(wait=True, cancel_futures=True)


def _ray(chunks: Sequence[Chunk], jobs: int | None, address: str | None) -> Iterator[Rows]:
    ray = connect(jobs, address)
    task = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, retry_exceptions=False)(run_chunk)
    pending = [task.remote(c) for c in chunks]
    try:
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as exc:
                    raise StlcError(f"a Ray task failed for good: {exc}") from None
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
