"""The house rules of the source tree: no import cycle between modules or between packages, no
module over 400 lines, and compiled kernels whose cache follows every file compiled into them.

Run as a script (`python -m tests.test_house`) to print the import cycles (of modules, then of
packages) and the long modules.
"""

from __future__ import annotations

import ast
import functools
import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "stlc"
MAX_LINES = 400


def modules() -> dict[str, Path]:
    """Every module of stlc by its dotted name (a package by its own name)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


@functools.cache
def import_graph() -> dict[str, set[str]]:
    """module -> the stlc modules it imports anywhere in its body, function-level imports and
    `TYPE_CHECKING` blocks included; `from p import x` counts as importing p.x if that is a
    module, else p. Built once a run: the tests only read it."""
    known = modules()
    graph: dict[str, set[str]] = {name: set() for name in known}
    for name, path in known.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.append(sub if sub in known else base)
            graph[name].update(t for t in targets if t in known and t != name)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The module graph folded into stlc's packages (stlc.x for stlc/x/ and stlc/x.py): p -> q
    when a module of p imports one of q."""

    def package(module: str) -> str:
        return ".".join(module.split(".")[:2])

    out: dict[str, set[str]] = {package(m): set() for m in graph}
    for module, targets in graph.items():
        out[package(module)].update(package(t) for t in targets if package(t) != package(module))
    return out


#: Package loops allowed for now: none, so a new loop fails the test.
KNOWN_PACKAGE_CYCLES: list[list[str]] = []


def long_modules() -> dict[str, int]:
    """The modules of MAX_LINES lines or more, with their line counts."""
    counts = {
        name: len(path.read_text(encoding="utf-8").splitlines()) for name, path in modules().items()
    }
    return {name: n for name, n in sorted(counts.items()) if n >= MAX_LINES}


def test_the_graph_sees_imports_at_every_level() -> None:
    graph = import_graph()
    assert "stlc.mdp.layout" in graph["stlc.mdp.tables"]
    assert "stlc.learn.qtable_kernel" in graph["stlc.learn.qlearning_kernel"]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle() -> None:
    assert cycles(import_graph()) == []


def test_no_package_import_cycle() -> None:
    assert package_graph({"stlc.a.x": {"stlc.b.y"}, "stlc.b.y": set()}) == {
        "stlc.a": {"stlc.b"},
        "stlc.b": set(),
    }
    assert cycles(package_graph(import_graph())) == KNOWN_PACKAGE_CYCLES


def test_every_module_is_under_the_line_limit() -> None:
    assert long_modules() == {}, f"modules of {MAX_LINES} lines or more"


def test_a_kernel_cache_follows_the_files_compiled_into_it(tmp_path: Path) -> None:
    """numba checks a cached function against its own file only: editing a function it calls,
    or a constant it reads, in another file must still reach it (stlc.kernel_cache)."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    callee = pkg / "callee.py"
    callee.write_text(
        "from numba import njit\nK = 1\n\n\n"
        '@njit(cache=True, inline="always")\ndef g(x):\n    return x + 1\n'
    )
    (pkg / "caller.py").write_text(
        textwrap.dedent(
            """\
            from numba import njit

            from pkg.callee import K, g
            from stlc.kernel_cache import drop_stale_caches


            @njit(cache=True)
            def f(x):
                return g(x) * 10 + K


            drop_stale_caches(__name__)
            """
        )
    )

    cache = tmp_path / "cache"
    env = {
        **os.environ,
        "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}",
        "NUMBA_CACHE_DIR": str(cache),
        "PYTHONDONTWRITEBYTECODE": "1",  # an edited module is read afresh, never from a .pyc
    }
    # One interpreter (one numba start-up) plays four: each run imports the package afresh, so
    # f is a new dispatcher with nothing compiled in memory and only the disk cache to load.
    code = textwrap.dedent(
        f"""\
        import importlib, os, sys, time
        from pathlib import Path

        def run():
            for name in ("pkg.caller", "pkg.callee", "pkg"):
                sys.modules.pop(name, None)
            f = importlib.import_module("pkg.caller").f
            print(f(1), sum(f.stats.cache_hits.values()))

        run()  # compiled
        run()  # loaded from the cache
        callee = Path({str(callee)!r})
        callee.write_text(callee.read_text().replace("x + 1", "x + 2").replace("K = 1", "K = 5"))
        before = time.time() - 10  # the cache is older than the edit, whatever the clock's grain
        for index in Path({str(cache)!r}).rglob("*.nbi"):
            os.utime(index, (before, before))
        run()  # the stale cache was dropped: compiled afresh
        run()
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env
    )
    assert out.stdout.splitlines() == ["21 0", "21 1", "35 0", "35 1"]


def test_every_cached_kernel_that_compiles_in_another_file_drops_its_stale_cache() -> None:
    """numba checks a cached function against its own file only: a kernel module that imports
    njit code of another stlc module must call `drop_stale_caches(__name__)` (stlc.kernel_cache),
    or an edit of that other file leaves the old machine code in use."""
    sources = {name: path.read_text(encoding="utf-8") for name, path in modules().items()}
    jitted = {name for name, text in sources.items() if "@njit" in text}
    graph = import_graph()
    missing = [
        name
        for name in sorted(jitted)
        if "cache=True" in sources[name]
        and (graph[name] & jitted) - {name}
        and "drop_stale_caches(__name__)" not in sources[name]
    ]
    assert missing == []


if __name__ == "__main__":
    for component in cycles(import_graph()):
        print("import cycle:", " <-> ".join(component))
    for component in cycles(package_graph(import_graph())):
        print("package import cycle:", " <-> ".join(component))
    for name, n in long_modules().items():
        print(f"{n:5d} lines: {name}")
