"""The Ray backend on a local Ray instance of 2 CPUs: rows bit-identical to the local backend
(a failed cell among them). The tests marked `ray_cluster` (a killed worker, a killed driver)
run only when selected: `pytest -m ray_cluster tests/test_sweep_ray.py`."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from stlc.sweep import load_sweep, run_sweep
from tests.sweep_helpers import processes_with, stable, store_lines, write_sweep

ray = pytest.importorskip("ray")
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cluster():
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


@pytest.fixture
def selected(request):
    if "ray_cluster" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("a Ray cluster test: select it with -m ray_cluster")


def _sweep(directory: Path, seeds: int = 2, episodes: int = 60) -> Path:
    # a billion rollouts pass the config's checks and fail when the run evaluates
    axes = {"task.delta": [0, 1], "evaluation.rollouts": [20, 10**9]}
    return write_sweep(directory, axes, seeds=seeds, episodes=episodes)


def test_ray_rows_are_identical_to_local_ones(tmp_path, cluster):
    sweep = load_sweep(_sweep(tmp_path))
    local = run_sweep(sweep, tmp_path / "local", jobs=1)
    remote = run_sweep(sweep, tmp_path / "ray", backend="ray", chunk=1)
    assert remote.ran == local.ran == 8
    assert sum("error" in r for r in remote.rows) == 4
    assert stable(store_lines(tmp_path / "ray")) == stable(local.rows)
    assert run_sweep(sweep, tmp_path / "ray", backend="ray").ran == 0


@pytest.mark.ray_cluster
def test_a_killed_ray_worker_reruns_its_task(tmp_path, cluster, selected):
    sweep = load_sweep(_sweep(tmp_path, seeds=6, episodes=400))
    reference = run_sweep(sweep, tmp_path / "local", jobs=1)
    killed: list[int] = []

    def kill_one() -> None:
        deadline = time.monotonic() + 120
        while not killed and time.monotonic() < deadline:
            store = tmp_path / "ray" / "runs.jsonl"
            if store.exists() and store.read_bytes().count(b"\n") >= 2:
                for pid in processes_with("ray::run_chunk")[:1]:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
            time.sleep(0.02)

    killer = threading.Thread(target=kill_one)
    killer.start()
    outcome = run_sweep(sweep, tmp_path / "ray", backend="ray", chunk=1)
    killer.join()
    assert killed, "no Ray worker was running a chunk"
    assert outcome.ran == 24
    assert stable(store_lines(tmp_path / "ray")) == stable(reference.rows)


@pytest.mark.ray_cluster
def test_a_killed_ray_sweep_resumes(tmp_path, cluster, selected):
    path = _sweep(tmp_path, seeds=6, episodes=400)
    reference = run_sweep(load_sweep(path), tmp_path / "local", jobs=1)
    out = tmp_path / "ray"
    argv = [sys.executable, "-m", "stlc.cli", "sweep", str(path), "--out", str(out)]
    argv += ["--backend", "ray", "--address", cluster, "--chunk", "1"]
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "runs.jsonl").exists() and (out / "runs.jsonl").read_bytes().count(b"\n") >= 2:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    partial = store_lines(out)
    assert 2 <= len(partial) < 24
    outcome = run_sweep(load_sweep(path), out, backend="ray", chunk=1)
    assert outcome.ran == 24 - len(partial)
    assert stable(store_lines(out)) == stable(reference.rows)


@pytest.mark.ray_cluster
def test_reproduce_on_ray_gives_the_local_rows(tmp_path, cluster, selected):
    from stlc.experiments.reproduce import reproduce
    from tests.sweep_helpers import SPECS

    config = tmp_path / "reach-1A.toml"
    (tmp_path / "reach.stl").write_text((SPECS / "reach.stl").read_text())  # beside the config
    text = (SPECS / "reach-1A.toml").read_text()
    config.write_text(
        text.replace("seed = 0", "seed = 0\nepisodes = 60").replace(
            "rollouts = 1000", "rollouts = 20"
        )
    )
    local = reproduce(seeds=3, states=("tau",), configs=[config], jobs=1, progress=False)
    remote = reproduce(
        seeds=3, states=("tau",), configs=[config], jobs=2, progress=False, backend="ray"
    )
    assert remote == local


def test_table_ii_on_ray_stores_the_local_rows(tmp_path, cluster):
    from stlc.paper.cfer_table import cell_paths, cfer_table

    cells = cell_paths(["patrolling-T5-grid5-tau5-delta0"])
    kwargs = {"seeds": 1, "episodes": 100, "product": False}
    local = cfer_table(cells, tmp_path / "local", jobs=1, **kwargs)
    remote = cfer_table(cells, tmp_path / "ray", backend="ray", **kwargs)
    assert local["ran"] == remote["ran"] == 3
    assert stable(store_lines(tmp_path / "ray")) == stable(store_lines(tmp_path / "local"))

    def timeless(result):  # the table without its times
        rows = [{k: v for k, v in r.items() if k != "train_seconds"} for r in result["rows"]]
        cells = [{k: v for k, v in c.items() if k != "train_seconds"} for c in result["cells"]]
        return rows, cells

    assert timeless(remote) == timeless(local)
