"""The seeds of a sweep: one `numpy.random.SeedSequence` per cell, spawned into its runs.

The entropy of a cell's sequence is the first 128 bits of SHA-256 of "stlc-sweep:" and the cell's
key; run i of the cell trains with the first 63 bits of child i of that sequence (spawn key
(i,)). A run's seed is therefore a function of its cell key and its index alone: the same
whatever the backend, the number of workers, the chunking or the other cells of the sweep.
"""

from __future__ import annotations

import hashlib

import numpy as np


def cell_entropy(key: str) -> int:
    """The entropy of the cell's SeedSequence."""
    digest = hashlib.sha256(f"stlc-sweep:{key}".encode()).digest()
    return int.from_bytes(digest[:16], "big")


def run_seed(key: str, index: int) -> int:
    """The training seed of run `index` of the cell `key`, an integer in [0, 2**63)."""
    child = np.random.SeedSequence(cell_entropy(key), spawn_key=(index,))
    return int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))


def run_seeds(key: str, n: int) -> tuple[int, ...]:
    """The seeds of the cell's first `n` runs: `SeedSequence(entropy).spawn(n)`."""
    children = np.random.SeedSequence(cell_entropy(key)).spawn(n)
    return tuple(int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in children)
