"""Checkpoints of a training run: written atomically, read back only after full validation.

A checkpoint is an `.npz` archive (no pickles) with a JSON `meta` (format, stlc version, the
learning config, seed, the MDP's fingerprint, state option, episodes done, the generator's
state and the schedule) and the arrays of the Q table in row order and of the learning curve.
Reading checks the archive's sizes before inflating anything, then the dtype, shape, range and
finiteness of every array and the type of every metadata field: a crafted or corrupt file gets
a `ConfigError`, never a traceback or a silently different answer.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from stlc._version import __version__
from stlc.errors import ConfigError
from stlc.fileio import write_atomic
from stlc.learn.config import QLearningConfig, is_int, is_number

FORMAT = 3
ARRAYS = ("keys", "q", "acted", "visits", "returns", "satisfied")
#: The largest checkpoint member, inflated (a larger one is refused before it is read).
MAX_MEMBER_BYTES = 4 << 30


@dataclass(frozen=True)
class Checkpoint:
    """The state of a training run after `episodes_done` episodes."""

    keys: NDArray[np.int64]  # (n, 2) learner states, in row order
    q: NDArray[np.float64]  # (n, A)
    acted: NDArray[np.bool_]  # (n,)
    visits: NDArray[np.float32]  # (n, A) updates of each state-action pair
    returns: NDArray[np.float64]  # (episodes_done,)
    satisfied: NDArray[np.bool_]  # (episodes_done,), or (0,) without a learning curve
    episodes_done: int
    schedule: NDArray[np.float64]  # (alpha, epsilon) before the next episode
    rng: dict[str, Any]  # numpy bit generator state


def save_checkpoint(
    path: str | Path,
    state: Checkpoint,
    config: QLearningConfig,
    seed: int,
    fingerprint: str,
    option: str,
) -> None:
    meta = {
        "format": FORMAT,
        "stlc": __version__,
        "config": asdict(config),
        "seed": seed,
        "fingerprint": fingerprint,
        "state": option,
        "episodes_done": state.episodes_done,
        "schedule": [float(x) for x in state.schedule],
        "rng": state.rng,
    }
    arrays = {name: getattr(state, name) for name in ARRAYS}

    def write(fh: BinaryIO) -> None:  # uncompressed: Q values barely compress, and fast
        np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)

    write_atomic(path, write)


def read_meta(path: str | Path) -> dict[str, Any]:
    """The metadata of a checkpoint, validated."""
    return _read(Path(path), arrays=False)[0]


def load_checkpoint(
    path: str | Path,
    n_actions: int,
    fingerprint: str,
    config: QLearningConfig | None = None,
    seed: int | None = None,
    curve: bool = False,
) -> Checkpoint:
    """A checkpoint for the MDP with `fingerprint`; with `config` and `seed`, also of that run;
    with `curve`, it must hold the learning curve of every episode done."""
    p = Path(path)
    meta, arrays = _read(p, arrays=True)
    if meta["fingerprint"] != fingerprint:
        raise ConfigError(
            f"checkpoint {p} was written for other tables ({meta['fingerprint']}); these are "
            f"{fingerprint}",
            hint="use the config and state option it was trained with",
        )
    if config is not None and (meta["config"] != asdict(config) or meta["seed"] != seed):
        raise ConfigError(f"checkpoint {p} was written with another learning config or seed")
    state = _validate(p, meta, arrays, n_actions)
    if curve and state.satisfied.shape[0] != state.episodes_done:
        raise ConfigError(f"checkpoint {p} was written without a learning curve")
    if config is not None and state.episodes_done > config.episodes:
        raise ConfigError(f"checkpoint {p} has more episodes than the config asks for")
    return state


def _read(p: Path, arrays: bool) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    try:
        with zipfile.ZipFile(p) as archive:
            for info in archive.infolist():
                if info.file_size > MAX_MEMBER_BYTES:
                    raise ConfigError(
                        f"checkpoint {p}: member {info.filename} inflates to {info.file_size} "
                        f"bytes (the limit is {MAX_MEMBER_BYTES})"
                    )
        with np.load(p, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"][()]))
            loaded = {name: data[name] for name in ARRAYS} if arrays else {}
    except FileNotFoundError:
        raise ConfigError(f"checkpoint {p} does not exist") from None
    except ConfigError:
        raise
    except Exception as exc:  # zip, npy and JSON errors alike: the file is not a checkpoint
        raise ConfigError(f"checkpoint {p} is corrupt or not an stlc checkpoint ({exc})") from None
    return _check_meta(p, meta), loaded


def _check_meta(p: Path, meta: Any) -> dict[str, Any]:
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise ConfigError(f"checkpoint {p} has format {found!r}, expected {FORMAT}")
    kinds: dict[str, Any] = {
        "fingerprint": str,
        "state": str,
        "config": dict,
        "rng": dict,
        "schedule": list,
    }
    for key, kind in kinds.items():
        if not isinstance(meta.get(key), kind):
            raise ConfigError(f"checkpoint {p}: '{key}' is missing or not a {kind.__name__}")
    for key in ("seed", "episodes_done"):
        if not is_int(meta.get(key)) or meta[key] < 0:
            raise ConfigError(f"checkpoint {p}: '{key}' must be an integer >= 0")
    schedule = meta["schedule"]
    if len(schedule) != 2 or not all(is_number(x) and 0 <= x <= 1 for x in schedule):
        raise ConfigError(f"checkpoint {p}: 'schedule' must be two numbers in [0, 1]")
    return meta


def _validate(
    p: Path, meta: dict[str, Any], arrays: dict[str, NDArray[Any]], n_actions: int
) -> Checkpoint:
    keys, q, acted, visits = arrays["keys"], arrays["q"], arrays["acted"], arrays["visits"]
    returns, satisfied = arrays["returns"], arrays["satisfied"]
    done = meta["episodes_done"]
    n = keys.shape[0] if keys.ndim == 2 else -1
    expected = {
        "keys": (keys, np.int64, (n, 2)),
        "q": (q, np.float64, (n, n_actions)),
        "acted": (acted, np.bool_, (n,)),
        "visits": (visits, np.float32, (n, n_actions)),
        "returns": (returns, np.float64, (done,)),
        "satisfied": (satisfied, np.bool_, (done if satisfied.shape == (done,) else 0,)),
    }
    for name, (arr, dtype, shape) in expected.items():
        if arr.dtype != dtype or arr.shape != shape:
            raise ConfigError(
                f"checkpoint {p}: '{name}' must be {np.dtype(dtype).name} of shape {shape}, "
                f"got {arr.dtype} {arr.shape}"
            )
    if n < 1 or np.any(keys < 0):
        raise ConfigError(f"checkpoint {p}: the state keys must be non-negative codes")
    if np.unique(keys, axis=0).shape[0] != n:
        raise ConfigError(f"checkpoint {p}: a state appears twice in the Q table")
    for name, arr in (("q", q), ("returns", returns), ("visits", visits)):
        if not np.all(np.isfinite(arr)):
            raise ConfigError(f"checkpoint {p}: '{name}' holds NaN or infinite values")
    if np.any(visits < 0) or np.any(visits != np.floor(visits)):
        raise ConfigError(f"checkpoint {p}: 'visits' must hold counts (integers >= 0)")
    rng = np.random.default_rng()
    try:
        rng.bit_generator.state = meta["rng"]
    except (TypeError, ValueError, KeyError) as exc:
        raise ConfigError(
            f"checkpoint {p}: the random generator state is malformed ({exc})"
        ) from None
    schedule = np.array(meta["schedule"], dtype=np.float64)
    if not all(math.isfinite(x) for x in schedule):
        raise ConfigError(f"checkpoint {p}: the schedule is not finite")
    return Checkpoint(
        keys=keys,
        q=q,
        acted=acted,
        visits=visits,
        returns=returns,
        satisfied=satisfied,
        episodes_done=done,
        schedule=schedule,
        rng=dict(rng.bit_generator.state),
    )
