"""A Ray cluster on one machine: a sweep survives a lost node, and what Ray costs beside a pool.

    .venv/bin/python -m benchmarks.sweep_cluster [--seeds 10] [--episodes 1000]

Starts a Ray head (`ray start --head --num-cpus 1`) and, for the two-worker runs, a second node
(`ray start --address HEAD --num-cpus 1`), both on this machine under a private temporary
directory and free ports, so that nothing else's Ray is touched. Then runs one sweep of
2 configs x 2 delays x SEEDS seeds (40 runs by default), one run per task:

- `--backend local --jobs 1` and `--jobs 2`: the reference store and the pool's wall time;
- `--backend ray --address HEAD` with the head alone (1 worker) and with the second node
  (2 workers);
- again with 2 workers, killing the second node (its raylet and its workers) once a quarter of
  the runs are stored: the sweep must still finish, with every run in the store exactly once
  and every row identical (outside "timing") to the local store.

Prints the wall times (each includes the command's start, validation and, for Ray, connecting);
they are taken on whatever else the machine is running.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
RAY = str(Path(sys.executable).with_name("ray"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def processes_with(text: str) -> list[int]:
    """This machine's processes whose command line contains `text` (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                line = (
                    (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                )
            except OSError:
                continue
            if text in line:
                out.append(int(entry.name))
    return out


def kill(pids: list[int]) -> None:
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def write_sweep(directory: Path, seeds: int, episodes: int) -> Path:
    configs = [str(SPECS / "reach-1A.toml"), str(SPECS / "patrol-1A.toml")]
    path = directory / "sweep.toml"
    path.write_text(
        f"[sweep]\nconfigs = {json.dumps(configs)}\nseeds = {seeds}\n\n[sweep.axes]\n"
        f'"task.delta" = [0, 1]\n"learning.episodes" = [{episodes}]\n'
        '"evaluation.rollouts" = [200]\n'
    )
    return path


def sweep(path: Path, out: Path, *options: str) -> subprocess.Popen[bytes]:
    argv = [sys.executable, "-m", "stlc.cli", "sweep", str(path), "--out", str(out), "--json"]
    argv += ["--chunk", "1", *options]
    return subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def finish(proc: subprocess.Popen[bytes], what: str) -> dict[str, Any]:
    out, err = proc.communicate()
    if proc.returncode != 0 or not out.strip():
        sys.exit(f"{what} failed ({proc.returncode}):\n{err.decode()}")
    try:
        payload: dict[str, Any] = json.loads(out)
    except json.JSONDecodeError:
        sys.exit(f"{what}: not JSON on stdout:\n{out[:3000].decode()}\n{err[-3000:].decode()}")
    return payload


def timed(path: Path, out: Path, what: str, *options: str) -> float:
    start = time.perf_counter()
    finish(sweep(path, out, *options), what)
    return time.perf_counter() - start


def rows(out: Path) -> list[dict[str, Any]]:
    lines = (out / "runs.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines]


def stable(store: list[dict[str, Any]]) -> dict[tuple[str, int], dict[str, Any]]:
    return {
        (r["cell"], r["seed_index"]): {k: v for k, v in r.items() if k != "timing"} for r in store
    }


class Cluster:
    """A Ray head and optional second node, private to this benchmark."""

    def __init__(self, temp: Path) -> None:
        self.temp = temp
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.node_port: int | None = None

    def ray(self, *argv: str) -> None:
        subprocess.run([RAY, *argv], check=True, capture_output=True, cwd=ROOT)

    def start_head(self) -> None:
        self.ray(
            "start",
            "--head",
            "--num-cpus",
            "1",
            "--port",
            str(self.port),
            "--node-ip-address",
            "127.0.0.1",
            "--include-dashboard",
            "false",
            "--temp-dir",
            str(self.temp),
            "--disable-usage-stats",
        )

    def add_node(self) -> None:
        self.node_port = free_port()
        self.ray(
            "start",
            "--address",
            self.address,
            "--num-cpus",
            "1",
            "--node-ip-address",
            "127.0.0.1",
            "--node-manager-port",
            str(self.node_port),
            "--temp-dir",
            str(self.temp),
            "--disable-usage-stats",
        )
        time.sleep(2)  # the node registers with the head

    def kill_node(self) -> int:
        """Kill the second node's raylet and every process it started; the number killed."""
        raylets = processes_with(f"--node_manager_port={self.node_port}")
        children = [p for r in raylets for p in descendants(r)]
        kill(raylets + children)
        self.node_port = None
        return len(raylets + children)

    def stop(self) -> None:
        ours = processes_with(str(self.temp))  # only this cluster's processes carry its directory
        kill(ours + [p for pid in ours for p in descendants(pid)])


def descendants(pid: int) -> list[int]:
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            parents[int(entry.name)] = int(fields[1])
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, parent in parents.items() if parent == p]
        out += kids
        todo += kids
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds per cell (4 cells)")
    parser.add_argument("--episodes", type=int, default=1000, help="training episodes per run")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="stlc-sweep-cluster-") as tmp:
        work = Path(tmp)
        path = write_sweep(work, args.seeds, args.episodes)
        runs = 4 * args.seeds
        print(f"sweep of {runs} runs ({args.episodes} episodes each), one run per task")
        times = {
            "local, 1 worker": timed(path, work / "local1", "local", "--jobs", "1"),
            "local, 2 workers": timed(path, work / "local2", "local", "--jobs", "2"),
        }
        reference = stable(rows(work / "local1"))
        cluster = Cluster(Path(tempfile.mkdtemp(prefix="stlcray-")))  # short: Ray's sockets
        try:
            cluster.start_head()
            ray = ("--backend", "ray", "--address", cluster.address)
            times["ray, 1 worker"] = timed(path, work / "ray1", "ray 1", *ray)
            cluster.add_node()
            times["ray, 2 workers"] = timed(path, work / "ray2", "ray 2", *ray)
            out = work / "ray-killed"
            start = time.perf_counter()
            proc = sweep(path, out, *ray)
            while proc.poll() is None:
                store = out / "runs.jsonl"
                if store.exists() and store.read_bytes().count(b"\n") >= runs // 4:
                    break
                time.sleep(0.05)
            stored = (out / "runs.jsonl").read_bytes().count(b"\n")
            killed = cluster.kill_node()
            finish(proc, "ray with a killed node")
            times["ray, 2 workers, one killed"] = time.perf_counter() - start
        finally:
            cluster.stop()
            shutil.rmtree(cluster.temp, ignore_errors=True)
        for name in ("local2", "ray1", "ray2", "ray-killed"):
            store = rows(work / name)
            keys = [(r["cell"], r["seed_index"]) for r in store]
            if len(keys) != len(set(keys)) or len(keys) != runs:
                sys.exit(f"{name}: {len(keys)} rows, {len(set(keys))} runs; expected {runs} once")
            if stable(store) != reference:
                sys.exit(f"{name}: rows differ from the local store")
        print(f"killed the second node ({killed} processes) after {stored} of {runs} runs")
        print(f"every store holds each of the {runs} runs once, identical to the local store")
        base = times["local, 1 worker"]
        for name, seconds in times.items():
            print(f"{name:<28} {seconds:7.1f} s  ({base / seconds:.2f}x local, 1 worker)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
