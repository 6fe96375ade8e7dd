"""Writing and loading reward plug-ins; a loaded plug-in has the interface of a `Reward`."""

from __future__ import annotations

import math
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from stlc.compiler.emit import HEADER, PLUGIN_VERSION, checksum, emit_plugin
from stlc.compiler.reward import PROBLEMS, Reward, SingleWindow
from stlc.errors import PluginError
from stlc.fileio import write_atomic


class RewardFunction(Protocol):
    """What a learner needs of a step reward: `Reward` and loaded plug-ins both provide it."""

    problem: str
    outer: str
    H: int
    hrz_inner: int
    tau: int
    delta: int
    beta: float
    signals: tuple[str, ...]

    def reward_batch(self, windows: Any) -> NDArray[np.float64]: ...

    def rb_batch(self, windows: Any) -> NDArray[np.int64]: ...

    def rho_delayed_batch(self, windows: Any) -> NDArray[np.float64]: ...


def write_plugin(reward: Reward, path: str | Path) -> Path:
    """Emit the plug-in for `reward` and write it atomically to `path`."""
    return write_atomic(path, emit_plugin(reward))


_FIELDS: dict[str, type | tuple[type, ...]] = {
    "PROBLEM": str,
    "NAME": str,
    "FORMULA": str,
    "INNER": str,
    "OUTER": str,
    "H": int,
    "HRZ_INNER": int,
    "TAU": int,
    "DELTA": int,
    "BETA": float,
    "SIGNALS": tuple,
    "RHO_LOW": (int, float),
    "RHO_HIGH": (int, float),
    "NORMALIZATION": str,
    "OFFSET": (int, float),
}


@dataclass(frozen=True)
class Plugin(SingleWindow):
    """A reward plug-in loaded from disk, checked for version, checksum and metadata."""

    path: Path
    module: types.ModuleType
    problem: str
    name: str
    formula: str
    outer: str
    H: int
    hrz_inner: int
    tau: int
    delta: int
    beta: float
    signals: tuple[str, ...]
    rho_low: float
    rho_high: float
    normalization: str
    offset: float

    def _call(self, fn: str, windows: Any) -> Any:
        try:
            return getattr(self.module, fn)(windows)
        except ValueError as exc:
            raise PluginError(str(exc)) from None

    def reward_batch(self, windows: Any) -> NDArray[np.float64]:
        out: NDArray[np.float64] = self._call("reward_batch", windows)
        return out

    def rb_batch(self, windows: Any) -> NDArray[np.int64]:
        out: NDArray[np.int64] = self._call("rb_batch", windows)
        return out

    def rho_delayed_batch(self, windows: Any) -> NDArray[np.float64]:
        out: NDArray[np.float64] = self._call("rho_delayed_batch", windows)
        return out


def load_plugin(path: str | Path) -> Plugin:
    """Load a plug-in written by `stlc compile`; corrupt, edited or foreign files are refused."""
    p = Path(path)
    try:
        source = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PluginError(f"cannot read plug-in {p}: {exc}") from None
    if HEADER not in source[:200]:
        raise PluginError(f"{p} is not an stlc reward plug-in (no '{HEADER}' header)")
    body, sep, last = source.rstrip("\n").rpartition("\n")
    if not sep or not last.startswith("CHECKSUM = "):
        raise PluginError(f"{p} is truncated or corrupt: its last line is not the checksum")
    if last != f"CHECKSUM = {checksum(body + chr(10))!r}":
        raise PluginError(f"{p} is corrupt or was edited: its checksum does not match its contents")
    module = types.ModuleType(f"stlc_plugin_{p.stem}")
    module.__file__ = str(p)
    try:
        exec(compile(source, str(p), "exec"), module.__dict__)
    except Exception as exc:
        raise PluginError(f"cannot load plug-in {p}: {type(exc).__name__}: {exc}") from None
    version = getattr(module, "STLC_PLUGIN_VERSION", None)
    if version != PLUGIN_VERSION:
        raise PluginError(
            f"{p} is a version {version} plug-in; this stlc reads version {PLUGIN_VERSION}",
            hint="recompile it with `stlc compile`",
        )
    meta = _metadata(module, p)
    return Plugin(path=p, module=module, **meta)


def _metadata(module: types.ModuleType, p: Path) -> dict[str, Any]:
    meta: dict[str, Any] = {}
    for key, kind in _FIELDS.items():
        if not hasattr(module, key):
            raise PluginError(f"{p} lacks the constant {key}")
        value = getattr(module, key)
        if isinstance(value, bool) or not isinstance(value, kind):
            raise PluginError(f"{p}: {key} has the wrong type {type(value).__name__}")
        meta["H" if key == "H" else key.lower()] = value
    if meta["problem"] not in PROBLEMS or meta["outer"] not in ("F", "G"):
        raise PluginError(f"{p}: unknown PROBLEM {meta['problem']!r} or OUTER {meta['outer']!r}")
    if meta["tau"] != meta["hrz_inner"] + meta["delta"] or min(meta["hrz_inner"], meta["H"]) < 1:
        raise PluginError(f"{p}: inconsistent TAU = {meta['tau']} (HRZ_INNER + DELTA expected)")
    if not (0 < meta["beta"] < math.inf) or not all(isinstance(s, str) for s in meta["signals"]):
        raise PluginError(f"{p}: BETA or SIGNALS is malformed")
    for fn in ("reward", "reward_batch", "rb", "rb_batch", "rho_delayed", "rho_delayed_batch"):
        if not callable(getattr(module, fn, None)):
            raise PluginError(f"{p} lacks the function {fn}()")
    del meta["inner"]
    meta["rho_low"], meta["rho_high"] = float(meta["rho_low"]), float(meta["rho_high"])
    meta["offset"] = float(meta["offset"])
    return meta
