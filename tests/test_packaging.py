"""The wheel carries the grammar: build it, install it in a fresh virtual environment, and run
`stlc check` on a bundled spec from a directory outside the checkout."""

import json
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    base = tmp_path_factory.mktemp("wheel")
    dist = base / "dist"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(ROOT),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(dist),
        ],
        check=True,
    )
    (wheel,) = dist.glob("stlc-*.whl")
    env_dir = base / "env"
    # no pip of its own (ensurepip costs seconds): this environment's pip installs into it
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    # the dependencies come from this environment's site-packages (a plain path entry, so the
    # editable stlc of this checkout is not visible); stlc itself only from the wheel
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    Path(purelib, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "-q",
            "--no-deps",
            str(wheel),
        ],
        check=True,
    )
    return env_dir, base


def test_wheel_contains_the_grammar(installed):
    env_dir, base = installed
    python = env_dir / "bin" / "python"
    code = (
        "import stlc; from importlib import resources; print(stlc.__file__); "
        "print(resources.files('stlc').joinpath('grammars/stl.lark').is_file())"
    )
    out = subprocess.run(
        [str(python), "-c", code], capture_output=True, text=True, check=True, cwd=base
    )
    where, packaged = out.stdout.split()
    assert where.startswith(str(env_dir)), where
    assert packaged == "True"


def test_installed_cli_checks_a_spec_outside_the_checkout(installed, tmp_path):
    env_dir, _ = installed
    spec = tmp_path / "patrol.stl"
    spec.write_text((ROOT / "specs" / "patrol.stl").read_text())
    out = subprocess.run(
        [str(env_dir / "bin" / "stlc"), "check", str(spec), "--delta", "1", "--json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=True,
    )
    (entry,) = json.loads(out.stdout)["specs"]
    assert (entry["outer"], entry["H"], entry["hrz_inner"], entry["hrz"], entry["tau"]) == (
        "G",
        12,
        3,
        14,
        4,
    )


def test_installed_cli_reports_errors_with_exit_1(installed, tmp_path):
    env_dir, _ = installed
    bad = tmp_path / "bad.stl"
    bad.write_text("spec s := F[0,3) &\n")
    out = subprocess.run(
        [str(env_dir / "bin" / "stlc"), "check", str(bad)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert out.returncode == 1
    assert "bad.stl:1:18: error: unexpected '&'" in out.stderr
    assert "Traceback" not in out.stderr


def test_installed_package_finds_and_loads_the_bundled_configs(installed, tmp_path):
    """`stlc reproduce` finds Table I's configs and the follow-up's cells inside the wheel, and
    each loads with its spec; the compiled kernels' modules import (their numba cache check runs
    at import). Training itself is the same code as in the checkout, tested there: compiling the
    kernels afresh for the installed copy cost half a minute of this suite."""
    env_dir, _ = installed
    code = (
        "import json, stlc.learn.qlearning_kernel, stlc.learn.evaluate_kernel, "
        "stlc.learn.optimum_kernel\n"
        "from stlc.bundled import specs_dir, table_i_configs\n"
        "from stlc.experiments.config import load_config\n"
        "rows = [load_config(p) for p in table_i_configs()]\n"
        "cells = sorted(specs_dir().joinpath('cfer').glob('*.toml'))\n"
        "load_config(cells[0])\n"
        "print(json.dumps({'dir': str(specs_dir()), 'rows': [(c.problem, p.stem) for c, p in "
        "zip(rows, table_i_configs())], 'cells': len(cells)}))"
    )
    out = subprocess.run(
        [str(env_dir / "bin" / "python"), "-c", code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=True,
    )
    found = json.loads(out.stdout)
    assert found["dir"].startswith(str(env_dir)), found["dir"]
    assert found["rows"] == [
        ["1A", "reach-1A"],
        ["2A", "reach-2A"],
        ["1A", "patrol-1A"],
        ["2A", "patrol-2A"],
    ]
    assert found["cells"] >= 54
