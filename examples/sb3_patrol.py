"""Deep RL on the patrolling task: spec file -> TemporalRobustReward -> PPO -> evaluation table.

The point robot of `stlc/PointPatrol-v0` must visit A and B within every 3 samples
(specs/patrol.stl). The wrapper observes the exact product state and pays Problem 2's
rho_delta (delta = 1) with potential-based shaping; PPO from Stable-Baselines3 learns a policy,
and the offline semantics score 200 fresh episodes, as trained and with every action arriving
one step late (`stlc.gym.ActionDelay`). With `--observe tau` and problem 1A/2A the step
rewards use beta="auto"; `--shaping rho` adds the potential-based shaping of rho.

    pip install '.[rl]'
    python examples/sb3_patrol.py [--steps 200000] [--problem 1A|2A|rho|rho-dense] [--observe tau]
                                  [--shaping rho]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import stlc.gym
from stlc.gym import TemporalRobustReward

SPEC = Path(__file__).resolve().parent.parent / "specs" / "patrol.stl"
ENV_ID = "stlc/PointPatrol-v0"


def main(argv: list[str] | None = None) -> dict[str, float]:
    p = argparse.ArgumentParser(description="PPO on the point robot's patrolling task")
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--problem", default="2A")
    p.add_argument("--observe", default="product")
    p.add_argument("--shaping", default="none")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv
    except ImportError as exc:  # the rl extra is optional
        hint = "this example needs Stable-Baselines3: pip install '.[rl]'"
        raise SystemExit(f"{exc}: {hint}") from None
    torch.set_num_threads(1)
    case = stlc.gym.CASE_STUDIES[ENV_ID]  # delta = 1 and the exact range of rho on the square

    def make(delay: int = 0) -> TemporalRobustReward:
        env = gym.make(ENV_ID)
        if delay:
            env = stlc.gym.ActionDelay(env, delay)
        options = {"delta": case.delta, "rho_bounds": case.rho_bounds, "shaping_gamma": 0.99}
        if args.shaping != "none":
            options["shaping"] = args.shaping
        return TemporalRobustReward(
            env, SPEC, problem=args.problem, observe=args.observe, **options
        )

    venv = DummyVecEnv([make] * 8)
    venv.seed(args.seed)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, seed=args.seed, device="cpu")
    model.learn(args.steps)

    def scores(env: TemporalRobustReward) -> list[dict[str, float]]:
        verdicts = []
        for episode in range(args.episodes):
            obs, _ = env.reset(seed=10_000 + episode)
            done = False
            while not done:
                action, _ = model.predict(obs, deterministic=True)
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
            verdicts.append(info["stl"])
        return verdicts

    verdicts = scores(make())
    late = scores(make(delay=case.delta))
    theta = np.array([v["theta"] for v in verdicts])
    table = {
        "Pr(sat)": float(np.mean([v["satisfied"] for v in verdicts])),
        "Pr(theta >= delta)": float(np.mean(theta >= case.delta)),
        "mean rho": float(np.mean([v["robustness"] for v in verdicts])),
        "mean theta (capped at 16)": float(np.mean(np.clip(theta, -16, 16))),
        "mean rho_delta": float(np.mean([v["delayed_robustness"] for v in verdicts])),
        f"Pr(sat), actions {case.delta} late": float(np.mean([v["satisfied"] for v in late])),
    }
    print(f"PPO, {args.steps} steps, problem {args.problem}, observe {args.observe}:")
    for name, value in table.items():
        print(f"  {name:26s} {value:8.3f}")
    return table


if __name__ == "__main__":
    main()
