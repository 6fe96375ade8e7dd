"""Use a compiled reward plug-in from a plain RL loop: no stlc API inside the loop.

Compiles Problem 1A of the patrolling task to `reward_patrol.py` (what `stlc compile` writes),
imports it as an ordinary module, and runs episodes of a random policy in the Gymnasium face of
the paper's 4 x 4 grid, keeping the tau-window by hand.

    python examples/plain_rl_loop.py
"""

from __future__ import annotations

import collections
import importlib.util
import tempfile
from pathlib import Path

import numpy as np

import stlc
from stlc.compiler.plugin import write_plugin
from stlc.compiler.reward import compile_reward
from stlc.gym.world_env import WorldEnv
from stlc.worlds.grid import grid_world

HERE = Path(__file__).resolve().parent


def main(episodes: int = 3) -> list[float]:
    spec = stlc.load_spec(HERE.parent / "specs" / "patrol.stl")
    with tempfile.TemporaryDirectory() as tmp:
        path = write_plugin(compile_reward(spec, "1A", delta=1), Path(tmp) / "reward_patrol.py")
        loader = importlib.util.spec_from_file_location("reward_patrol", path)
        assert loader is not None and loader.loader is not None
        R = importlib.util.module_from_spec(loader)
        loader.loader.exec_module(R)
    env = WorldEnv(grid_world(4, (2, 2)), horizon=R.H + R.HRZ_INNER - 2)
    rng = np.random.default_rng(0)
    returns = []
    for episode in range(episodes):
        _, info = env.reset(seed=episode)
        sample = [info["labels"][s] for s in R.SIGNALS]
        history = collections.deque([sample] * R.TAU, maxlen=R.TAU)  # pad with s0
        total, done = 0.0, False
        while not done:
            _, _, terminated, truncated, info = env.step(np.int64(rng.integers(9)))
            history.append([info["labels"][s] for s in R.SIGNALS])
            total += R.reward(np.array(history))
            done = terminated or truncated
        returns.append(total)
        print(f"episode {episode}: return {total:.4f} (Problem {R.PROBLEM}, tau = {R.TAU})")
    return returns


if __name__ == "__main__":
    main()
