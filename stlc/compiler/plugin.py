"""Writing and loading reward plug-ins; a loaded plug-in has the interface of a `Reward`.

Loading a plug-in runs its code, so load only files you trust. Before anything is run, the
source is parsed (Python's `ast`, no execution) and refused unless it has the stlc header, this
version, a matching checksum, and only the shapes of top-level statement that `stlc compile`
writes: the allowed imports, constants and function definitions, with no call anywhere that is
evaluated at load time, no top-level dunder name (a module `__getattr__` would run on every
lookup of a missing name) and no name bound twice. The metadata constants are read from the
syntax tree as literals and checked before the module is executed, so no code of a refused file
runs. The constants are the fields of the `RewardHeader` (compiler.header), each read back by
its field's type. The checksum detects damage and edits, not forgery: anyone can
recompute a sha256.
"""

from __future__ import annotations

import ast
import math
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from stlc.compiler.emit import HEADER, PLUGIN_VERSION, checksum, emit_plugin
from stlc.compiler.header import FIELDS, RewardHeader, decoded
from stlc.compiler.reward import PROBLEMS, OneWindow, Reward
from stlc.errors import PluginError, require
from stlc.fileio import write_atomic
from stlc.syntax.horizon import hrz

#: The largest plug-in file read (a generated one is tens of kB).
MAX_PLUGIN_BYTES = 8 << 20


class RewardFunction(Protocol):
    """What a learner needs of a step reward: `Reward` and loaded plug-ins both provide it."""

    problem: str
    delta: int
    signals: tuple[str, ...]

    @property
    def tau(self) -> int: ...

    def reward_batch(self, windows: Any) -> NDArray[np.float64]: ...

    def rb_batch(self, windows: Any) -> NDArray[np.int64]: ...

    def rho_delayed_batch(self, windows: Any) -> NDArray[np.float64]: ...


def write_plugin(reward: Reward, path: str | Path) -> Path:
    """Emit the plug-in for `reward` and write it atomically to `path`."""
    return write_atomic(path, emit_plugin(reward))


@dataclass(frozen=True)
class Plugin(RewardHeader, OneWindow):
    """A reward plug-in loaded from disk, checked for version, checksum and metadata: its
    header and its module's window functions."""

    path: Path
    module: types.ModuleType

    def _call(self, fn: str, windows: Any) -> Any:
        try:
            return getattr(self.module, fn)(windows)
        except (TypeError, ValueError) as exc:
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
    """Load a plug-in written by `stlc compile`; corrupt, edited or foreign files are refused
    before any of their code runs. Loading runs the plug-in: load only files you trust."""
    require(path, (str, Path), "a plug-in path", PluginError)
    p = Path(path)
    try:
        if p.stat().st_size > MAX_PLUGIN_BYTES:
            raise PluginError(f"{p} is larger than {MAX_PLUGIN_BYTES} bytes: not a plug-in")
        source = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PluginError(f"cannot read plug-in {p}: {exc}") from None
    tree = _validate_source(source, p)
    meta = _metadata(_constants(tree), _functions(tree), p)
    module = types.ModuleType(f"stlc_plugin_{p.stem}")
    module.__file__ = str(p)
    try:
        exec(compile(tree, str(p), "exec"), module.__dict__)
    except Exception as exc:
        raise PluginError(f"cannot load plug-in {p}: {type(exc).__name__}: {exc}") from None
    return Plugin(path=p, module=module, **meta)


_IMPORTS = {"math", "numpy", "numpy.typing", "collections.abc", "typing"}


def _validate_source(source: str, p: Path) -> ast.Module:
    """Refuse, without running anything, what `stlc compile` would not have written."""
    if HEADER not in source[:200]:
        raise PluginError(f"{p} is not an stlc reward plug-in (no '{HEADER}' header)")
    body, sep, last = source.rstrip("\n").rpartition("\n")
    if not sep or not last.startswith("CHECKSUM = "):
        raise PluginError(f"{p} is truncated or corrupt: its last line is not the checksum")
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError, RecursionError) as exc:
        raise PluginError(f"{p} is not valid Python: {exc}") from None
    version: object = next(
        (
            s.value.value
            for s in tree.body
            if isinstance(s, ast.Assign)
            and [getattr(t, "id", None) for t in s.targets] == ["STLC_PLUGIN_VERSION"]
            and isinstance(s.value, ast.Constant)
        ),
        None,
    )
    if version != PLUGIN_VERSION:
        raise PluginError(
            f"{p} is a version {version!r} plug-in; this stlc reads version {PLUGIN_VERSION}",
            hint="recompile it with `stlc compile`",
        )
    if last != f"CHECKSUM = {checksum(body + chr(10))!r}":
        raise PluginError(f"{p} is corrupt or was edited: its checksum does not match its contents")
    for statement in tree.body:
        if not _allowed(statement):
            raise PluginError(
                f"{p}:{statement.lineno}: a statement stlc compile does not write "
                f"({type(statement).__name__}); the file is refused without running it"
            )
    seen: set[str] = set()
    for statement in tree.body:
        for name in _bound(statement):
            if name.startswith("__") and name.endswith("__"):
                raise PluginError(
                    f"{p}:{statement.lineno}: a top-level dunder name {name!r}, which stlc "
                    "compile does not write; the file is refused without running it"
                )
            if name in seen:
                raise PluginError(
                    f"{p}:{statement.lineno}: the name {name!r} is bound twice, which stlc "
                    "compile does not write; the file is refused without running it"
                )
            seen.add(name)
    return tree


def _bound(s: ast.stmt) -> list[str]:
    """The top-level names an allowed statement binds."""
    if isinstance(s, ast.Assign):
        return [t.id for t in s.targets if isinstance(t, ast.Name)]
    if isinstance(s, ast.FunctionDef):
        return [s.name]
    if isinstance(s, ast.Import):
        return [(a.asname or a.name).split(".")[0] for a in s.names]
    if isinstance(s, ast.ImportFrom):
        return [a.asname or a.name for a in s.names]
    return []


def _allowed(s: ast.stmt) -> bool:
    if isinstance(s, ast.Expr):
        return isinstance(s.value, ast.Constant) and isinstance(s.value.value, str)
    if isinstance(s, ast.Import):
        return all(a.name in _IMPORTS for a in s.names)
    if isinstance(s, ast.ImportFrom):
        return s.module in _IMPORTS and s.level == 0
    if isinstance(s, ast.Assign):
        return all(isinstance(t, ast.Name) for t in s.targets) and _inert(s.value)
    if isinstance(s, ast.FunctionDef):
        a = s.args
        loaded = [*a.defaults, *a.kw_defaults, *s.decorator_list]
        annotations = [x.annotation for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
        annotations += [s.returns, getattr(a.vararg, "annotation", None)]
        annotations += [getattr(a.kwarg, "annotation", None)]
        return not s.decorator_list and all(_inert(x) for x in [*loaded, *annotations] if x)
    return False


def _inert(e: ast.expr) -> bool:
    """An expression that evaluates without calling anything: constants, names, attributes,
    subscripts, tuples, lists and dicts of them, a unary minus."""
    return all(isinstance(node, _INERT) for node in ast.walk(e))


_INERT = (
    ast.Constant,
    ast.Name,
    ast.Attribute,
    ast.Subscript,
    ast.Tuple,
    ast.List,
    ast.Dict,
    ast.UnaryOp,
    ast.USub,
    ast.Load,
    ast.Slice,
)


_MISSING = object()


def _literal(e: ast.expr) -> object:
    """The value of a literal constant as `stlc compile` writes it (numbers, strings, tuples
    of them, `math.inf`, a unary minus), or `_MISSING` for anything else; nothing is run."""
    if isinstance(e, ast.Constant):
        return e.value
    if isinstance(e, ast.Tuple):
        items = [_literal(x) for x in e.elts]
        return _MISSING if any(x is _MISSING for x in items) else tuple(items)
    if isinstance(e, ast.UnaryOp) and isinstance(e.op, ast.USub):
        inner = _literal(e.operand)
        ok = isinstance(inner, int | float) and not isinstance(inner, bool)
        return -inner if ok else _MISSING  # type: ignore[operator]
    if isinstance(e, ast.Attribute) and isinstance(e.value, ast.Name) and e.attr == "inf":
        return math.inf if e.value.id == "math" else _MISSING
    return _MISSING


def _constants(tree: ast.Module) -> dict[str, object]:
    """The top-level `NAME = literal` assignments of a validated tree."""
    out: dict[str, object] = {}
    for s in tree.body:
        if isinstance(s, ast.Assign):
            value = _literal(s.value)
            for t in s.targets:
                if isinstance(t, ast.Name):
                    out[t.id] = value
    return out


def _functions(tree: ast.Module) -> set[str]:
    return {s.name for s in tree.body if isinstance(s, ast.FunctionDef)}


#: The functions a plug-in defines: those of a `Reward`.
FUNCTIONS = ("reward", "reward_batch", "rb", "rb_batch", "rho_delayed", "rho_delayed_batch")


def _metadata(constants: dict[str, object], functions: set[str], p: Path) -> dict[str, Any]:
    """The header's fields from the plug-in's constants, each checked by its field's type, and
    checked against each other."""
    meta: dict[str, Any] = {}
    for key, field in FIELDS.items():
        if key not in constants:
            raise PluginError(f"{p} lacks the constant {key}")
        if constants[key] is _MISSING:
            raise PluginError(f"{p}: {key} is not a literal constant")
        try:
            meta[field.name] = decoded(key, constants[key])
        except ValueError as exc:
            raise PluginError(f"{p}: {exc}") from None
    if meta["problem"] not in PROBLEMS or meta["outer"] not in ("F", "G"):
        raise PluginError(f"{p}: unknown PROBLEM {meta['problem']!r} or OUTER {meta['outer']!r}")
    if not 0 < meta["beta"] < math.inf:
        raise PluginError(f"{p}: BETA = {meta['beta']!r} is not a finite number > 0")
    if hrz(meta["inner"]) != meta["hrz_inner"] or min(meta["H"], meta["delta"] + 1) < 1:
        raise PluginError(f"{p}: HRZ_INNER = {meta['hrz_inner']} is not hrz(INNER)")
    if meta["tau"] != meta["hrz_inner"] + meta["delta"]:
        raise PluginError(f"{p}: inconsistent TAU = {meta['tau']} (HRZ_INNER + DELTA expected)")
    for fn in FUNCTIONS:
        if fn not in functions:
            raise PluginError(f"{p} lacks the function {fn}()")
    return meta
