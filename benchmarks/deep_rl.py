"""Deep RL with STL rewards on the point robot: do temporally-robust rewards buy robustness?

    python benchmarks/deep_rl.py [--envs reach,patrol] [--rewards rho,rho-dense,1A,2A,2A@5,product]
                                 [--seeds 3] [--steps N] [--episodes 1000] [--algo ppo|sac]

Trains Stable-Baselines3 (PPO by default) on `stlc/PointReach-v0` and `stlc/PointPatrol-v0`
wrapped in `stlc.gym.TemporalRobustReward`, once per reward and seed, and evaluates each
deterministic policy over `--episodes` fresh episodes. One row per (env, reward), mean ± std
over seeds, of Pr(sat), Pr(theta- >= delta), mean rho, mean theta- (Definition 2, capped at
T + hrz(phi) as in `stlc reproduce`), mean rho_delta, and the wall time per seed (train, eval).

Rewards: `rho` (rho of the trajectory at the end, STLGym's sparse mode), `rho-dense` (rho of
phi's newest window every step), `1A`, `2A` (the paper's, on the tau-window, beta = 50 unless
written `2A@5`), `product` (the exact product state with Problem 2's rho_delta as terminal
reward plus potential-based shaping), `product1` (the same with Problem 1). 2A rows use the
case study's exact range of rho (`CASE_STUDIES[...].rho_bounds`) for the normalisation.
Needs the rl extra: pip install '.[rl]'. Runs on one CPU thread.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from stlc.gym import CASE_STUDIES, TemporalRobustReward

try:
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.vec_env import DummyVecEnv
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise SystemExit(
        f"{exc}: this benchmark needs Stable-Baselines3: pip install '.[rl]'"
    ) from None

ENV_IDS = {"reach": "stlc/PointReach-v0", "patrol": "stlc/PointPatrol-v0"}
STEPS = {"reach": 50_000, "patrol": 200_000}
REWARDS: dict[str, dict[str, str]] = {
    "rho": {"problem": "rho", "observe": "tau"},
    "rho-dense": {"problem": "rho-dense", "observe": "tau"},
    "1A": {"problem": "1A", "observe": "tau"},
    "2A": {"problem": "2A", "observe": "tau"},
    "product": {"problem": "2A", "observe": "product"},
    "product1": {"problem": "1A", "observe": "product"},
}
METRICS = ("pr_sat", "pr_robust", "mean_rho", "mean_theta", "mean_rho_delta")


@dataclass
class Row:
    task: str
    reward: str
    steps: int
    results: list[dict[str, float]] = field(default_factory=list)

    def stat(self, key: str) -> tuple[float, float]:
        values = np.array([r[key] for r in self.results])
        return float(values.mean()), float(values.std())


def parse_reward(token: str) -> tuple[str, float]:
    """'2A@5' -> ('2A', 5.0); '1A' -> ('1A', 50.0)."""
    name, _, beta = token.partition("@")
    if name not in REWARDS:
        raise SystemExit(f"unknown reward {name!r} (known: {', '.join(REWARDS)})")
    return name, float(beta) if beta else 50.0


def env_maker(
    task: str, token: str, gamma: float, **env_kwargs: Any
) -> Callable[[], gym.Env[Any, Any]]:
    name, beta = parse_reward(token)
    env_id = ENV_IDS[task]
    case = CASE_STUDIES[env_id]

    def make() -> gym.Env[Any, Any]:
        return TemporalRobustReward(
            gym.make(env_id, **env_kwargs),
            case.spec,
            delta=case.delta,
            beta=beta,
            rho_bounds=case.rho_bounds,
            shaping_gamma=gamma,
            **REWARDS[name],
        )

    return make


def train(
    args: argparse.Namespace, make: Callable[[], gym.Env[Any, Any]], steps: int, seed: int
) -> BaseAlgorithm:
    venv = DummyVecEnv([make] * args.n_envs)
    venv.seed(seed)
    model: BaseAlgorithm
    if args.algo == "sac":
        model = SAC("MlpPolicy", venv, gamma=args.gamma, seed=seed, device="cpu", verbose=0)
    else:
        model = PPO(
            "MlpPolicy",
            venv,
            n_steps=args.n_steps,
            batch_size=args.batch_size,
            n_epochs=args.n_epochs,
            learning_rate=args.lr,
            gamma=args.gamma,
            ent_coef=args.ent_coef,
            seed=seed,
            device="cpu",
            verbose=0,
        )
    model.learn(steps)
    return model


def evaluate(
    model: BaseAlgorithm, make: Callable[[], gym.Env[Any, Any]], episodes: int, seed: int
) -> dict[str, float]:
    """Roll the deterministic policy in a batch of envs until `episodes` have ended."""
    n = min(50, episodes)
    venv = DummyVecEnv([make] * n)
    venv.seed(seed)
    wrapper = venv.envs[0]
    assert isinstance(wrapper, TemporalRobustReward)
    f, delta = wrapper.formula, wrapper.delta
    cap = f.hrz - 1 + f.require_fragment().hrz_inner
    verdicts: list[dict[str, Any]] = []
    obs = venv.reset()
    while len(verdicts) < episodes:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, dones, infos = venv.step(action)
        verdicts += [info["stl"] for done, info in zip(dones, infos, strict=True) if done]
    v = verdicts[:episodes]
    theta = np.array([x["theta"] for x in v])
    return {
        "pr_sat": float(np.mean([x["satisfied"] for x in v])),
        "pr_robust": float(np.mean(theta >= delta)),
        "mean_rho": float(np.mean([x["robustness"] for x in v])),
        "mean_theta": float(np.mean(np.sign(theta) * np.minimum(np.abs(theta), cap))),
        "mean_rho_delta": float(np.mean([x["delayed_robustness"] for x in v])),
    }


def run_row(args: argparse.Namespace, task: str, token: str) -> Row:
    steps = args.steps or STEPS[task]
    row = Row(task, token, steps)
    make = env_maker(task, token, args.gamma)
    for seed in range(args.seeds):
        start = time.perf_counter()
        model = train(args, make, steps, seed)
        mid = time.perf_counter()
        result = evaluate(model, make, args.episodes, seed=10_000 + 1000 * seed)
        end = time.perf_counter()
        row.results.append({**result, "train_s": mid - start, "eval_s": end - mid})
        print(
            f"  {task:6s} {token:9s} seed {seed}: "
            + ", ".join(f"{k} {row.results[-1][k]:.3f}" for k in (*METRICS, "train_s")),
            file=sys.stderr,
            flush=True,
        )
    return row


HEAD = (
    f"{'env':6s} {'reward':9s} {'obs':7s} {'steps':>7s} {'Pr(sat)':>12s} {'Pr(θ≥δ)':>12s} "
    f"{'mean ρ':>13s} {'mean θ':>12s} {'mean ρ_δ':>13s} {'train s':>8s} {'eval s':>7s}"
)


def row_line(r: Row) -> str:
    """One table row: mean±std over seeds; times are the mean per seed."""
    cells = []
    for key, width, digits in zip(METRICS, (12, 12, 13, 12, 13), (3, 3, 3, 2, 3), strict=True):
        m, s = r.stat(key)
        cells.append(f"{m:.{digits}f}±{s:.{digits}f}".rjust(width))
    obs = REWARDS[parse_reward(r.reward)[0]]["observe"]
    return (
        f"{r.task:6s} {r.reward:9s} {obs:7s} {r.steps:7d} {' '.join(cells)} "
        f"{r.stat('train_s')[0]:8.1f} {r.stat('eval_s')[0]:7.1f}"
    )


def footer(args: argparse.Namespace) -> str:
    return (
        f"{args.algo.upper()}, mean±std over {args.seeds} seeds of {args.episodes} deterministic "
        "episodes each; θ = θ- of Definition 2 capped at T + hrz(φ); times are per seed."
    )


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", default="reach,patrol", help="comma-separated: reach, patrol")
    p.add_argument("--rewards", default="rho,rho-dense,1A,2A,2A@5,product")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument(
        "--steps", type=int, default=0, help="training steps (default: reach 50k, patrol 200k)"
    )
    p.add_argument("--episodes", type=int, default=1000, help="evaluation episodes per policy")
    p.add_argument("--algo", choices=("ppo", "sac"), default="ppo")
    p.add_argument("--n-envs", type=int, default=8)
    p.add_argument("--n-steps", type=int, default=256, help="PPO rollout length per env")
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--n-epochs", type=int, default=10)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--json", action="store_true", help="also print the rows as one JSON object")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(1)
    tasks = [t for t in args.envs.split(",") if t]
    unknown = [t for t in tasks if t not in ENV_IDS]
    if unknown:
        raise SystemExit(f"unknown env {unknown[0]!r} (known: {', '.join(ENV_IDS)})")
    tokens = [t for t in args.rewards.split(",") if t]
    for token in tokens:
        parse_reward(token)
    start = time.perf_counter()
    print(f"{HEAD}\n{'-' * len(HEAD)}", flush=True)
    rows = []
    for task in tasks:
        for token in tokens:  # each row is printed as soon as its seeds are done
            rows.append(run_row(args, task, token))
            print(row_line(rows[-1]), flush=True)
    wall = time.perf_counter() - start
    print(f"\n{footer(args)}\nwall time {wall:.0f} s")
    if args.json:
        print(json.dumps({"wall_s": wall, "rows": [r.__dict__ for r in rows]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
