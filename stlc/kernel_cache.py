"""Keeping the compiled kernels' on-disk cache true to the source they are compiled from.

numba's `cache=True` checks a cached function against its own file only (its modification time
and size). A kernel compiles in more than its own file: the njit functions it calls from other
modules (inlined or linked) and the module-level constants it reads (stlc.mdp.layout's
slots). Edit one of those files and numba would go on loading the old machine code. So each
kernel module ends with `drop_stale_caches(__name__)`: a cached function whose index file is
older than any file compiled into it has its cache emptied, and numba compiles it afresh on its
first call. At run time this costs a few `stat` calls per module.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

from numba.core.dispatcher import Dispatcher


def sources(name: str) -> set[Path]:
    """The files that module `name` may compile in: its own, and those of the modules of its
    package (stlc) that it imports at module level, directly or through one another."""
    package = name.split(".")[0]
    seen = {name}
    todo = [name]
    while todo:
        path = Path(sys.modules[todo.pop()].__file__ or "")
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.Import):
                found = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
            else:
                continue
            for dep in found:
                if dep.split(".")[0] == package and dep in sys.modules and dep not in seen:
                    seen.add(dep)
                    todo.append(dep)
    return {Path(sys.modules[dep].__file__ or "") for dep in seen}


def drop_stale_caches(name: str) -> list[str]:
    """Empty the cache of every cached njit function defined in module `name` that is older
    than a file it may compile in (see `sources`); returns the names of those functions."""
    newest = max(path.stat().st_mtime for path in sources(name))
    dropped = []
    for attr, value in vars(sys.modules[name]).items():
        cache = getattr(value, "_cache", None)
        if not isinstance(value, Dispatcher) or value.py_func.__module__ != name:
            continue
        index = Path(getattr(getattr(cache, "_cache_file", None), "_index_path", ""))
        if cache is not None and index.name and index.exists() and index.stat().st_mtime < newest:
            cache.flush()
            dropped.append(attr)
    return dropped
