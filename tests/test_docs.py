"""The README and the pages of docs/ say what stlc does: their examples run as printed.

- Every ```console block is a list of `$ stlc ...` commands, each followed by its exact output.
  A command is run as printed (in a scratch directory holding specs/, examples/ and the FIXTURES)
  and its output compared line for line, stdout alone or stderr then stdout; a long run
  (`stlc train`, `eval`, `reproduce`, `sweep`) is parsed by stlc's own argument parser instead,
  and its printed figures are re-run by hand (docs/benchmarks.md says how).
- Every `stlc` command of a ```sh block is parsed by stlc's argument parser.
- The Python blocks that are whole programs run as printed; every `stlc` import of every Python
  block resolves.
- The README is a front door: the two set-up commands first, at most 250 lines, a map whose
  links resolve; every page is in the site's nav.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
import re
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest

import stlc
from stlc.cli import build_parser, main
from stlc.commands.common import UsageError

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
#: Files the pages' examples read that are not in the repository: each is described in the text
#: beside the example that uses it.
FIXTURES = {
    "bad.stl": "signal x, y\nspec s := F[0,3) xs > 1\n",
    "wide.stl": "signal x in [-100, 100]\nspec s := F[0,3) x > 0\n",
    "reach.stl": (ROOT / "specs" / "reach.stl").read_text(),
}
#: Subcommands whose console blocks show a long run: parsed, not run.
LONG = ("train", "eval", "reproduce", "sweep")
#: Commands being added on other branches (the sweep runner and the follow-up's Table II): not
#: checked until they land. The lead deletes this at merge.
PENDING_COMMANDS: tuple[str, ...] = ()
#: Pages being written on other branches, named in the nav and the README's map.
PENDING_PAGES: set[str] = set()


def fenced(page: Path, info: str) -> list[str]:
    """The bodies of the page's fenced blocks whose info string is `info`."""
    bodies, body, inside = [], [], None
    for line in page.read_text().splitlines():
        if inside is None and line.startswith("```"):
            inside, body = line[3:].strip(), []
        elif inside is not None and line.strip() == "```":
            if inside == info:
                bodies.append("\n".join(body))
            inside = None
        elif inside is not None:
            body.append(line)
    return bodies


def _name(page: Path) -> str:
    return page.relative_to(ROOT).as_posix()


def console_commands() -> list[tuple[str, list[str], str]]:
    """(page, argv, expected output) of every command of every console block."""
    found = []
    for page in PAGES:
        for body in fenced(page, "console"):
            lines = body.splitlines()
            assert lines and lines[0].startswith("$ stlc "), f"{_name(page)}: {lines[:1]}"
            starts = [i for i, line in enumerate(lines) if line.startswith("$ ")]
            for i, j in zip(starts, [*starts[1:], len(lines)], strict=True):
                argv = shlex.split(lines[i][2:], comments=True)
                assert argv[0] == "stlc", f"{_name(page)}: {lines[i]}"
                found.append((_name(page), argv[1:], "\n".join(lines[i + 1 : j])))
    return found


def _pending(argv: list[str]) -> bool:
    return " ".join(argv).startswith(PENDING_COMMANDS)


def _parses(argv: list[str]) -> str | None:
    """None if stlc's parser accepts argv, else its usage error."""
    try:
        build_parser().parse_args(argv)
    except UsageError as err:
        return str(err)
    return None


def test_every_console_block_runs_as_printed(tmp_path, monkeypatch, capsys):
    commands = console_commands()
    assert len([c for c in commands if c[0] == "README.md"]) == 4
    wrong = []
    for k, (page, argv, expected) in enumerate(commands):
        if _pending(argv):
            continue
        if argv[0] in LONG:
            if (error := _parses(argv)) is not None:
                wrong.append(f"{page}: stlc {' '.join(argv)}\n{error}")
            continue
        scratch = tmp_path / str(k)
        shutil.copytree(ROOT / "specs", scratch / "specs")
        shutil.copytree(ROOT / "examples", scratch / "examples")
        shutil.copytree(ROOT / "docs" / "examples", scratch / "docs" / "examples")
        for name, text in FIXTURES.items():
            (scratch / name).write_text(text)
        monkeypatch.chdir(scratch)
        main(argv)
        out, err = capsys.readouterr()
        if expected not in (out.rstrip("\n"), (err + out).rstrip("\n")):
            wrong.append(f"{page}: stlc {' '.join(argv)}\nprinted:\n{err}{out}")
    assert not wrong, "console blocks that are not what stlc prints (a file an example reads " + (
        "goes into FIXTURES):\n\n" + "\n\n".join(wrong)
    )


def sh_commands() -> list[tuple[str, list[str]]]:
    """(page, argv) of every `stlc` command in a sh block (after `&&` or `|` too)."""
    found = []
    for page in PAGES:
        for body in fenced(page, "sh"):
            for line in body.splitlines():
                for part in re.split(r"&&|\|", line):
                    words = shlex.split(part, comments=True)
                    if words and words[0] in ("stlc", ".venv/bin/stlc"):
                        found.append((_name(page), words[1:]))
    return found


def test_every_stlc_command_of_a_sh_block_parses():
    commands = sh_commands()
    assert len(commands) >= 10
    wrong = [
        f"{page}: stlc {' '.join(argv)}\n{error}"
        for page, argv in commands
        if not _pending(argv) and (error := _parses(argv)) is not None
    ]
    assert not wrong, "\n\n".join(wrong)


def test_every_stlc_import_of_a_python_block_resolves():
    wrong = []
    for page in PAGES:
        for body in fenced(page, "python"):
            for node in ast.walk(ast.parse(body, _name(page))):
                if isinstance(node, ast.Import):
                    pairs = [(a.name, None) for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module:
                    pairs = [(node.module, a.name) for a in node.names]
                else:
                    continue
                for module, name in pairs:
                    if module.split(".")[0] != "stlc":
                        continue
                    try:
                        imported = importlib.import_module(module)
                        if name is not None and not hasattr(imported, name):
                            importlib.import_module(f"{module}.{name}")
                    except ImportError as err:
                        wrong.append(f"{_name(page)}: {module} {name or ''}: {err}")
    assert not wrong, "\n".join(wrong)


def _python_block(page: Path, marker: str) -> str:
    blocks = [b for b in fenced(page, "python") if marker in b]
    assert blocks, f"{_name(page)} has no Python block with {marker!r}"
    return blocks[0]


def test_readme_semantics_example():
    """The values the README's comments give, and the block itself run as printed."""
    xs = {"x": np.array([0.0, 0.2, 0.9, 1.0, 0.7])}
    assert stlc.robustness("F[0,3) (x > 0.5)", xs) == 0.4
    assert stlc.satisfied("F[0,3) (x > 0.5)", xs)
    assert np.allclose(stlc.robustness_signal("F[0,3) (x > 0.5)", xs), [0.4, 0.5, 0.5, 0.5, 0.2])
    assert stlc.temporal_robustness("x > 0.5", xs, t=2) == 0
    assert stlc.temporal_robustness("x > 0.5", xs, t=2, side="right") == np.inf
    assert np.isclose(stlc.delayed_robustness("F[0,3) (x > 0.5)", xs, 1), -0.3)
    exec(compile(_python_block(README, "stlc.delayed_robustness("), "README.md", "exec"), {})


def test_the_semantics_page_runs_as_printed(monkeypatch, capsys):
    """The Python blocks of docs/semantics.md, in order in one scope (the data-frame block only
    with pandas installed), and the values their comments give."""
    monkeypatch.chdir(ROOT)
    page = ROOT / "docs" / "semantics.md"
    scope: dict[str, object] = {}
    for body in fenced(page, "python"):
        if "import pandas" in body and importlib.util.find_spec("pandas") is None:
            continue
        exec(compile(body, _name(page), "exec"), scope)
    x, y, phi = scope["x"], scope["y"], scope["phi"]
    assert stlc.robustness(phi, {"x": x, "y": y}) == -0.25
    assert stlc.robustness(phi, np.column_stack([x, y]), signals=["x", "y"]) == -0.25
    assert stlc.robustness(phi, scope["record"]) == -0.25
    signal = stlc.robustness_signal("F[0,2) x > 0.5", {"x": x})
    assert signal.tolist() == [0.5, 0.5, 0.25, 0.5, 0.5, 0, 0.5, 0.5]
    delayed = stlc.delayed_robustness_signal("F[0,2) x > 0.5", {"x": x}, 2)
    assert delayed.tolist() == [-0.5, -0.5, 0.25, 0.25, 0.25, 0, 0, 0]
    printed = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in printed] == ["0", "1", "2", "3", "4"]  # t = k - 3
    assert [int(t) for t in scope["rest"].t] == [5, 6, 7]


@pytest.mark.parametrize("page", [README, ROOT / "docs" / "gym.md"], ids=lambda p: p.name)
def test_the_gymnasium_wrapper_block_runs_as_printed(page, monkeypatch):
    monkeypatch.chdir(ROOT)
    scope: dict[str, object] = {}
    exec(compile(_python_block(page, "TemporalRobustReward("), _name(page), "exec"), scope)
    assert isinstance(scope["reward"], float)


def test_the_plugin_loop_runs_as_printed(tmp_path, monkeypatch):
    """The plug-in loop of docs/compiler.md, executed as printed, on the paper's 4 x 4 grid."""
    import importlib.util
    import sys

    from stlc.compiler.plugin import write_plugin
    from stlc.gym.world_env import WorldEnv
    from stlc.worlds.grid import grid_world

    page = ROOT / "docs" / "compiler.md"
    block = _python_block(page, "import reward_patrol as R")
    spec = stlc.load_spec(ROOT / "specs" / "patrol.stl")
    path = write_plugin(stlc.compile_reward(spec, "1A", delta=1), tmp_path / "reward_patrol.py")
    loader = importlib.util.spec_from_file_location("reward_patrol", path)
    assert loader is not None and loader.loader is not None
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)
    monkeypatch.setitem(sys.modules, "reward_patrol", module)
    rng = np.random.default_rng(0)
    seen = []

    def policy(obs, window):
        assert window.shape == (module.TAU, len(module.SIGNALS))
        seen.append(obs)
        return np.int64(rng.integers(9))

    env = WorldEnv(grid_world(4, (2, 2)), horizon=module.H + module.HRZ_INNER - 2)
    scope = {"env": env, "policy": policy}
    exec(compile(block, _name(page), "exec"), scope)
    assert len(seen) == module.H + module.HRZ_INNER - 2 == 13
    assert isinstance(scope["r"], float) and -1.0 <= scope["r"] <= 0.0


def test_readme_opens_with_the_two_setup_commands():
    first = README.read_text().split("```sh", 1)[1].split("```", 1)[0]
    assert "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/stlc reproduce" in first
    assert (
        "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/pytest" in first
    )


def test_ci_runs_the_readme_commands_and_builds_the_docs():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "python3 -m venv .venv && .venv/bin/pip install -q -e '.[test]'" in ci
    assert ".venv/bin/pytest" in ci
    assert "mkdocs build --strict" in ci


def test_the_readme_is_a_front_door():
    text = README.read_text()
    assert len(text.splitlines()) <= 250
    assert not re.search(r"\bissue \d", text, re.IGNORECASE)
    linked = set(re.findall(r"\]\(docs/([\w-]+)\.md", text))
    for target in linked:
        assert (ROOT / "docs" / f"{target}.md").exists() or target in PENDING_PAGES, target
    pages = {p.stem for p in (ROOT / "docs").glob("*.md")} - {"index"}
    assert pages <= linked, f"pages missing from the README's map: {sorted(pages - linked)}"


def test_every_page_is_in_the_nav_and_every_nav_entry_is_a_page():
    nav = set(re.findall(r":\s*([\w-]+)\.md", (ROOT / "mkdocs.yml").read_text()))
    pages = {p.stem for p in (ROOT / "docs").glob("*.md")}
    assert pages <= nav, f"pages missing from the nav of mkdocs.yml: {sorted(pages - nav)}"
    assert nav <= pages | PENDING_PAGES, f"nav entries without a page: {sorted(nav - pages)}"


def test_no_page_refers_to_an_issue_by_number():
    for page in PAGES:
        assert not re.search(r"\bissues? \d", page.read_text(), re.IGNORECASE), _name(page)


def test_the_monitor_json_keys_are_the_documented_ones(monkeypatch, capsys):
    text = (ROOT / "docs" / "semantics.md").read_text()
    described = text.split('JSON: `{"specs": [{', 1)[1].split("}]}`", 1)[0]
    documented = set(re.findall(r'"(\w+)"', described))
    monkeypatch.chdir(ROOT)
    argv = ["monitor", "specs/patrol.stl", "examples/patrol_trace.csv", "--delta", "1", "--json"]
    assert main(argv) == 0
    (row,) = json.loads(capsys.readouterr().out)["specs"]
    assert set(row) == documented
