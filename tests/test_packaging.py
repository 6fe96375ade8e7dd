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
    venv.EnvBuilder(with_pip=True).create(env_dir)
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
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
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


def test_installed_reproduce_finds_the_bundled_configs(installed, tmp_path):
    env_dir, _ = installed
    out = subprocess.run(
        [
            str(env_dir / "bin" / "stlc"),
            "reproduce",
            "--seeds",
            "1",
            "--states",
            "tau",
            "--jobs",
            "2",
            "--json",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=True,
    )
    rows = json.loads(out.stdout)["rows"]
    assert [(r["problem"], r["task"]) for r in rows] == [
        ("1A", "reach"),
        ("2A", "reach"),
        ("1A", "patrol"),
        ("2A", "patrol"),
    ]
    assert all(r["paper"] for r in rows)
