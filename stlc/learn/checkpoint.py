"""Checkpoints of a training run: written atomically, read back only after full validation.

A checkpoint is an `.npz` archive (no pickles) with a JSON `meta` (format, stlc version, the
learning config, seed, the MDP's fingerprint, state option, episodes done, the generator's
state and the schedule) and the arrays of the Q table in row order and of the learning curve.
Reading checks each array's header (dtype, shape, the bytes it claims against the bytes the
archive member holds) and estimates the memory of them all against STLC_MAX_MEMORY before
inflating any; then the shape, range and finiteness of every array and the type of every
metadata field: a crafted or corrupt file gets a `ConfigError`, never a traceback or a
silently different answer. Only the arrays needed are read: evaluation skips the curve.
"""

from __future__ import annotations

import hashlib
import json
import math
import stat
import zipfile
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from stlc._version import __version__
from stlc.errors import ConfigError, StlcError
from stlc.fileio import write_atomic
from stlc.learn.config import MDP_STATES, QLearningConfig, is_int, is_number
from stlc.limits import check_memory, memory_limit

FORMAT = 4  # 4: the metadata carries a seal (a sha256 over it, the generator state included)
ARRAYS = ("keys", "q", "acted", "visits", "returns", "satisfied")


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
    meta["seal"] = _seal(meta)
    arrays = {name: getattr(state, name) for name in ARRAYS}

    def write(fh: BinaryIO) -> None:  # uncompressed: Q values barely compress, and fast
        np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)

    write_atomic(path, write)


def _seal(meta: dict[str, Any]) -> str:
    """A sha256 over the metadata but the seal itself: the tables are covered by the MDP's
    fingerprint, the generator state, schedule and counters by this. It detects damage and
    edits, not forgery."""
    body = {k: v for k, v in meta.items() if k != "seal"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def read_meta(path: str | Path) -> dict[str, Any]:
    """The metadata of a checkpoint, validated."""
    return _read(Path(path), ())[0]


#: Learning-config fields added after checkpoints were first written, with the value that an
#: older checkpoint was trained with.
ADDED_FIELDS: dict[str, Any] = {"counterfactual": False}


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
    needed = ARRAYS if config is not None or curve else ARRAYS[:4]  # no curve to evaluate

    def matches(meta: dict[str, Any]) -> None:  # before any array is looked at
        if meta["fingerprint"] != fingerprint:
            raise ConfigError(
                f"checkpoint {p} was written for other tables: "
                f"{_tables_differ(str(meta['fingerprint']), fingerprint)}",
                hint="use the config and state option it was trained with",
            )
        if isinstance(meta["config"], dict):  # a checkpoint from before a field existed
            meta["config"] = {**ADDED_FIELDS, **meta["config"]}
        if config is not None and (meta["config"] != asdict(config) or meta["seed"] != seed):
            raise ConfigError(
                f"checkpoint {p} was written with another learning config or seed: "
                f"{_config_differs(meta, asdict(config), seed)}",
                hint="resume with the config, --episodes and --seed it was trained with",
            )

    meta, arrays = _read(p, needed, n_actions, matches)
    state = _validate(p, meta, arrays, n_actions)
    if curve and state.satisfied.shape[0] != state.episodes_done:
        raise ConfigError(f"checkpoint {p} was written without a learning curve")
    if config is not None and state.episodes_done > config.episodes:
        raise ConfigError(f"checkpoint {p} has more episodes than the config asks for")
    return state


def _tables_differ(theirs: str, ours: str) -> str:
    """What differs between two MDP fingerprints (state:window:digest): the state option, the
    window, or else the world, spec, problem or delta behind the digest (and, for the product
    state, phi's machine)."""
    a, b = theirs.split(":"), ours.split(":")
    if len(a) == 3 and a[0] != b[0]:
        return f"state '{a[0]}', these are state '{b[0]}'"
    if len(a) == 3 and a[1] != b[1]:
        return f"windows of {a[1]} nodes, these have {b[1]}"
    machine = (
        ", or phi's machine (Problem 2A reads the time-free one or, past its budget, the one "
        "layered by sample: which fits follows STLC_MAX_MEMORY)"
        if b[0] == "product"
        else ""
    )
    return f"another world, spec, problem or delta{machine} ({theirs}; these are {ours})"


def _config_differs(meta: dict[str, Any], ours: dict[str, Any], seed: int | None) -> str:
    """The learning-config fields and the seed that differ, as `name theirs -> ours`."""
    theirs = meta["config"] if isinstance(meta["config"], dict) else {}
    names = sorted(k for k in ours if theirs.get(k) != ours[k])
    diffs = [f"{k} {theirs.get(k)!r} -> {ours[k]!r}" for k in names]
    if meta["seed"] != seed:
        diffs.append(f"seed {meta['seed']!r} -> {seed!r}")
    return ", ".join(diffs) or "the same fields, other types"


#: Each array's dtype and number of axes.
DTYPES: dict[str, tuple[type, int]] = {
    "keys": (np.int64, 2),
    "q": (np.float64, 2),
    "acted": (np.bool_, 1),
    "visits": (np.float32, 2),
    "returns": (np.float64, 1),
    "satisfied": (np.bool_, 1),
}
#: The largest metadata (a JSON string: the config, the generator state, a few numbers).
MAX_META_BYTES = 1 << 20


def _read(
    p: Path,
    names: tuple[str, ...],
    n_actions: int = 0,
    matches: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """The validated metadata and the arrays `names`: each array's header (dtype and shape) is
    read and checked, and the memory of them all estimated, before any of them is inflated."""
    _regular(p)
    try:
        with zipfile.ZipFile(p) as archive:
            files = _Archive.of(p, archive)
            text = files.array("meta", (np.str_, 0), MAX_META_BYTES)
            meta = _check_meta(p, json.loads(str(text[()])))
            if matches is not None:
                matches(meta)
            shapes = {name: files.header(name, DTYPES[name]) for name in names}
            _check_shapes(p, shapes, meta["episodes_done"], n_actions)
            nbytes = sum(math.prod(shapes[n]) * np.dtype(DTYPES[n][0]).itemsize for n in names)
            try:
                check_memory(f"the arrays of checkpoint {p}", nbytes)
            except StlcError as exc:
                raise ConfigError(exc.message, hint=exc.hint) from None
            budget = memory_limit()
            arrays = {n: files.array(n, DTYPES[n], budget) for n in names}
    except FileNotFoundError:
        raise ConfigError(f"checkpoint {p} does not exist") from None
    except ConfigError:
        raise
    except Exception as exc:  # zip, npy and JSON errors alike: the file is not a checkpoint
        raise ConfigError(f"checkpoint {p} is corrupt or not an stlc checkpoint ({exc})") from None
    return meta, arrays


def _regular(p: Path) -> None:
    """A checkpoint is a regular file: a FIFO or a device would block or never end."""
    try:
        info = p.stat()
    except FileNotFoundError:
        raise ConfigError(f"checkpoint {p} does not exist") from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read checkpoint {p}: {exc}") from None
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"checkpoint {p} is not a regular file (a FIFO, device or directory)")


@dataclass(frozen=True)
class _Archive:
    """An open checkpoint: its path (for the messages), the zip file and its members by name."""

    path: Path
    archive: zipfile.ZipFile
    members: dict[str, zipfile.ZipInfo]

    @classmethod
    def of(cls, p: Path, archive: zipfile.ZipFile) -> _Archive:
        return cls(p, archive, {info.filename: info for info in archive.infolist()})

    def info(self, name: str) -> zipfile.ZipInfo | None:
        """The member that holds array `name`, if there is one."""
        return self.members.get(f"{name}.npy")

    def header(self, name: str, kind: tuple[type, int]) -> tuple[int, ...]:
        """The shape of array `name` by its header, checked against the bytes the member
        holds."""
        p, info = self.path, self.info(name)
        if info is None:
            raise ConfigError(f"checkpoint {p} is corrupt or not an stlc checkpoint (no '{name}')")
        with self.archive.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            read = np.lib.format.read_array_header_1_0 if version == (1, 0) else None
            read = read or np.lib.format.read_array_header_2_0
            shape, _, dtype = read(fh)
            start = fh.tell()
        dtype_ok = dtype == np.dtype(kind[0]) and len(shape) == kind[1]
        if not dtype_ok or not all(isinstance(n, int) and n >= 0 for n in shape):
            raise ConfigError(
                f"checkpoint {p}: '{name}' must be {np.dtype(kind[0]).name} of {kind[1]} axes, "
                f"got {dtype} {shape}"
            )
        nbytes = math.prod(shape) * dtype.itemsize
        if info.file_size != start + nbytes:
            raise ConfigError(
                f"checkpoint {p}: '{name}' holds {info.file_size - start} bytes of data, its "
                f"header says {nbytes}: the file is corrupt"
            )
        return tuple(shape)

    def array(self, name: str, kind: tuple[type, int], limit: int) -> NDArray[Any]:
        """Array `name`, of at most `limit` bytes in the file, with the dtype and axes `kind`."""
        p, info = self.path, self.info(name)
        if info is None or info.file_size > limit:
            what = "missing" if info is None else f"{info.file_size} bytes (the limit is {limit})"
            raise ConfigError(f"checkpoint {p}: its '{name}' is {what}")
        with self.archive.open(info) as fh:
            arr: NDArray[Any] = np.lib.format.read_array(fh, allow_pickle=False)
        if arr.dtype.type is not kind[0] or arr.ndim != kind[1]:
            raise ConfigError(f"checkpoint {p}: '{name}' is a {arr.dtype} array of {arr.ndim} axes")
        return arr


def _check_shapes(p: Path, shapes: dict[str, tuple[int, ...]], done: int, n_actions: int) -> None:
    """The shapes the headers claim fit these tables: a row per state, n_actions columns, an
    entry per episode done (checked before anything is inflated)."""
    n = shapes["keys"][0] if "keys" in shapes else 0
    expected = {
        "keys": (n, 2),
        "q": (n, n_actions),
        "acted": (n,),
        "visits": (n, n_actions),
        "returns": (done,),
        "satisfied": (done if shapes.get("satisfied") == (done,) else 0,),
    }
    for name, shape in shapes.items():
        if shape != expected[name]:
            raise ConfigError(
                f"checkpoint {p}: '{name}' must be {np.dtype(DTYPES[name][0]).name} of shape "
                f"{expected[name]}, got {shape}"
            )


def _check_meta(p: Path, meta: Any) -> dict[str, Any]:
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise ConfigError(f"checkpoint {p} has format {found!r}, expected {FORMAT}")
    if meta.get("seal") != _seal(meta):
        raise ConfigError(
            f"checkpoint {p} is corrupt or was edited: the seal of its metadata (the generator "
            "state, the schedule and the counters) does not match",
            hint="train again, or resume from an intact copy",
        )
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
    if meta["state"] not in MDP_STATES:  # flag runs write no checkpoint
        raise ConfigError(f"checkpoint {p}: 'state' must be one of {', '.join(MDP_STATES)}")
    schedule = meta["schedule"]
    if len(schedule) != 2 or not all(is_number(x) and 0 <= x <= 1 for x in schedule):
        raise ConfigError(f"checkpoint {p}: 'schedule' must be two numbers in [0, 1]")
    return meta


def _validate(
    p: Path, meta: dict[str, Any], arrays: dict[str, NDArray[Any]], n_actions: int
) -> Checkpoint:
    keys, q, acted, visits = arrays["keys"], arrays["q"], arrays["acted"], arrays["visits"]
    done = meta["episodes_done"]
    curve = "returns" in arrays  # not loaded to evaluate: then empty
    returns = arrays["returns"] if curve else np.zeros(0)
    satisfied = arrays["satisfied"] if curve else np.zeros(0, dtype=bool)
    n = keys.shape[0] if keys.ndim == 2 else -1
    expected = {
        "keys": (keys, np.int64, (n, 2)),
        "q": (q, np.float64, (n, n_actions)),
        "acted": (acted, np.bool_, (n,)),
        "visits": (visits, np.float32, (n, n_actions)),
        "returns": (returns, np.float64, (done if curve else 0,)),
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
        if meta["rng"].get("bit_generator") != type(rng.bit_generator).__name__:
            raise ValueError(f"a {meta['rng'].get('bit_generator')!r:.40} state, not PCG64")
        rng.bit_generator.state = meta["rng"]
    except (TypeError, ValueError, KeyError, OverflowError) as exc:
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
