"""Deep RL with STL rewards: do temporally-robust rewards buy policies that survive delays?

    python benchmarks/deep_rl.py [--quick] [--envs reach,patrol,charge,tight-patrol,cartpole,
                                 mountaincar] [--rewards rho,rho-dense,1A,2A,product]
                                 [--seeds 5] [--steps N] [--episodes 200] [--json]

Trains Stable-Baselines3 PPO on each env wrapped in `stlc.gym.TemporalRobustReward`, once per
reward and seed, and evaluates each deterministic policy on `--episodes` fresh episodes, first
as trained and then with every action held back by d = 1..delta steps (`stlc.gym.ActionDelay`).
One row per (env, reward), over seeds: the IQM (interquartile mean) with a 95 % bootstrap
interval (scipy, percentile method, seeded) and the median of

    Pr(sat)       the trace satisfies Phi                  (no delay)
    Pr(θ≥δ)       theta-(Phi) >= delta: robust to delays    (no delay)
    sat|d=k       Pr(sat) when every action arrives k steps late
    ρ_δ           mean delayed robustness rho_delta         (no delay)

Envs: the point robot's reach and patrol (the paper's tasks), charge and tight-patrol (tasks
where delays matter: their grid versions' exact optimum has max Pr[sat] - max Pr[theta- >=
delta] >= 0.15, docs/deep-rl.md), and CartPole-v1 / MountainCarContinuous-v0 with the specs
in specs/. Rewards: `rho` (STLGym's sparse robustness), `rho-dense` (rho of phi's newest
window every step), `1A`, `2A` (the paper's, beta="auto"; `2A@50` picks beta), `1A+shape`,
`2A+shape` (with shaping="rho"), `product` (the exact product state, Problem 2) and
`product1` (Problem 1). The case studies pass their exact rho range as `rho_bounds`.
`--quick` is a small setting (2 envs, 3 rewards, 2 seeds, 10k steps) that finishes in under
10 minutes on a loaded 2-core machine. Needs the rl extra: pip install '.[rl]'.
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
from scipy import stats

from stlc.gym import CASE_STUDIES, CLASSIC_CONTROL, ActionDelay, TemporalRobustReward

try:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.vec_env import DummyVecEnv
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise SystemExit(
        f"{exc}: this benchmark needs Stable-Baselines3: pip install '.[rl]'"
    ) from None

ENV_IDS = {
    "reach": "stlc/PointReach-v0",
    "patrol": "stlc/PointPatrol-v0",
    "charge": "stlc/PointCharge-v0",
    "tight-patrol": "stlc/PointTightPatrol-v0",
    "cartpole": "CartPole-v1",
    "mountaincar": "MountainCarContinuous-v0",
}
STEPS = {"reach": 40_000, "patrol": 200_000, "charge": 40_000, "tight-patrol": 200_000}
CLASSIC_STEPS = 100_000
REWARDS: dict[str, dict[str, str]] = {
    "rho": {"problem": "rho"},
    "rho-dense": {"problem": "rho-dense"},
    "1A": {"problem": "1A"},
    "2A": {"problem": "2A"},
    "1A+shape": {"problem": "1A", "shaping": "rho"},
    "2A+shape": {"problem": "2A", "shaping": "rho"},
    "product": {"problem": "2A", "observe": "product"},
    "product1": {"problem": "1A", "observe": "product"},
}
QUICK = {"envs": "reach,charge", "rewards": "rho-dense,1A,2A", "seeds": 2, "steps": 10_000}


def parse_reward(token: str) -> tuple[str, float | str]:
    """'2A@50' -> ('2A', 50.0); '1A' -> ('1A', 'auto')."""
    name, _, beta = token.partition("@")
    if name not in REWARDS:
        raise SystemExit(f"unknown reward {name!r} (known: {', '.join(REWARDS)})")
    return name, float(beta) if beta else "auto"


def task_args(task: str) -> tuple[Any, dict[str, Any]]:
    """The spec and the wrapper's task arguments (labels, delta, rho_bounds) of an env."""
    env_id = ENV_IDS[task]
    if env_id in CLASSIC_CONTROL:
        c = CLASSIC_CONTROL[env_id]
        return c.spec, {"labels": c.label_index, "delta": c.delta}
    case = CASE_STUDIES[env_id]
    return case.spec, {"delta": case.delta, "rho_bounds": case.rho_bounds}


def env_maker(task: str, token: str, gamma: float, delay: int = 0) -> Callable[[], gym.Env]:
    name, beta = parse_reward(token)
    spec, kwargs = task_args(task)

    def make() -> gym.Env[Any, Any]:
        env = gym.make(ENV_IDS[task])
        if delay:  # CartPole has no no-op: it waits pushing left
            env = ActionDelay(env, delay, noop=0 if task == "cartpole" else None)
        return TemporalRobustReward(
            env, spec, beta=beta, shaping_gamma=gamma, **kwargs, **REWARDS[name]
        )

    return make


def train(args: argparse.Namespace, make: Callable[[], gym.Env], steps: int, seed: int) -> Any:
    venv = DummyVecEnv([make] * args.n_envs)
    venv.seed(seed)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        n_epochs=args.n_epochs,
        learning_rate=args.lr,
        gamma=args.gamma,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    model.learn(steps)
    return model


def rollouts(model: BaseAlgorithm, make: Callable[[], gym.Env], episodes: int, seed: int) -> list:
    """info["stl"] of `episodes` deterministic episodes, in a batch of envs."""
    n = min(25, episodes)
    venv = DummyVecEnv([make] * n)
    venv.seed(seed)
    verdicts: list[dict[str, Any]] = []
    obs = venv.reset()
    while len(verdicts) < episodes:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, dones, infos = venv.step(action)
        verdicts += [info["stl"] for done, info in zip(dones, infos, strict=True) if done]
    return verdicts[:episodes]


def evaluate(model: Any, task: str, token: str, args: argparse.Namespace, seed: int) -> dict:
    delta = task_args(task)[1]["delta"]
    v = rollouts(model, env_maker(task, token, args.gamma), args.episodes, seed)
    out = {
        "pr_sat": float(np.mean([x["satisfied"] for x in v])),
        "pr_robust": float(np.mean([x["theta"] >= delta for x in v])),
        "mean_rho_delta": float(np.mean([x["delayed_robustness"] for x in v])),
    }
    for d in range(1, delta + 1):
        vd = rollouts(model, env_maker(task, token, args.gamma, d), args.episodes, seed)
        out[f"sat_d{d}"] = float(np.mean([x["satisfied"] for x in vd]))
    return out


def iqm(values: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.asarray(stats.trim_mean(values, 0.25, axis=axis))


@dataclass
class Row:
    task: str
    reward: str
    steps: int
    beta: float | None = None
    results: list[dict[str, float]] = field(default_factory=list)

    def summary(self, key: str) -> dict[str, float]:
        """IQM, its 95 % bootstrap interval (NaN with fewer than 3 seeds) and the median."""
        x = np.array([r[key] for r in self.results])
        lo = hi = float("nan")
        if len(x) >= 3 and np.ptp(x) > 0:
            ci = stats.bootstrap(
                (x,),
                iqm,
                n_resamples=2000,
                confidence_level=0.95,
                method="percentile",
                rng=np.random.default_rng(0),
            ).confidence_interval
            lo, hi = float(ci.low), float(ci.high)
        elif len(x) >= 3:
            lo = hi = float(x[0])
        return {"iqm": float(iqm(x)), "low": lo, "high": hi, "median": float(np.median(x))}


def run_row(args: argparse.Namespace, task: str, token: str) -> Row:
    steps = args.steps or STEPS.get(task, CLASSIC_STEPS)
    make = env_maker(task, token, args.gamma)
    row = Row(task, token, steps, getattr(make(), "beta", None))
    for seed in range(args.seeds):
        start = time.perf_counter()
        model = train(args, make, steps, seed)
        mid = time.perf_counter()
        result = evaluate(model, task, token, args, seed=10_000 + 1000 * seed)
        row.results.append({**result, "train_s": mid - start, "eval_s": time.perf_counter() - mid})
        shown = ", ".join(f"{k} {v:.3f}" for k, v in row.results[-1].items())
        print(f"  {task} {token} seed {seed}: {shown}", file=sys.stderr, flush=True)
    return row


def cell(s: dict[str, float]) -> str:
    if np.isnan(s["low"]):
        return f"{s['iqm']:.2f}"
    return f"{s['iqm']:.2f} [{s['low']:.2f},{s['high']:.2f}]"


def table(rows: list[Row]) -> str:
    keys = ["pr_sat", "pr_robust"]
    delays = sorted({k for r in rows for k in r.results[0] if k.startswith("sat_d")})
    head = ["env", "reward", "beta", "steps", "Pr(sat)", "Pr(θ≥δ)"]
    head += [f"sat|d={k[5:]}" for k in delays] + ["ρ_δ", "train s"]
    lines = []
    for r in rows:
        cells = [r.task, r.reward, "-" if r.beta is None else f"{r.beta:g}", str(r.steps)]
        cells += [cell(r.summary(k)) for k in keys]
        cells += [cell(r.summary(k)) if k in r.results[0] else "-" for k in delays]
        cells += [f"{r.summary('mean_rho_delta')['iqm']:.3f}"]
        cells += [f"{np.mean([x['train_s'] for x in r.results]):.0f}"]
        lines.append(cells)
    widths = [max(len(x) for x in col) for col in zip(head, *lines, strict=True)]
    fmt = "  ".join(f"{{:{'<' if i < 2 else '>'}{w}}}" for i, w in enumerate(widths))
    out = [fmt.format(*head), "-" * (sum(widths) + 2 * len(widths) - 2)]
    return "\n".join(out + [fmt.format(*c) for c in lines])


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a small setting: under 10 minutes")
    p.add_argument(
        "--envs", default=",".join(ENV_IDS), help=f"comma-separated: {', '.join(ENV_IDS)}"
    )
    p.add_argument("--rewards", default="rho,rho-dense,1A,2A,product")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--steps", type=int, default=0, help="training steps (default: per env)")
    p.add_argument("--episodes", type=int, default=200, help="evaluation episodes per delay")
    p.add_argument("--n-envs", type=int, default=8)
    p.add_argument("--n-steps", type=int, default=256, help="PPO rollout length per env")
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--n-epochs", type=int, default=10)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--json", action="store_true", help="also print the rows as one JSON object")
    args = p.parse_args(argv)
    if args.quick:
        args.envs, args.rewards = QUICK["envs"], QUICK["rewards"]
        args.seeds, args.steps, args.episodes = QUICK["seeds"], QUICK["steps"], 100
    return args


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
    rows = []
    for task in tasks:
        for token in tokens:
            rows.append(run_row(args, task, token))
            print(table(rows[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    wall = time.perf_counter() - start
    print(table(rows))
    print(
        f"\nPPO, {args.seeds} seeds per row, {args.episodes} deterministic episodes per delay; "
        "cells: IQM over seeds [95 % bootstrap interval, from 3 seeds]; ρ_δ: IQM of the mean."
        f"\nwall time {wall:.0f} s"
    )
    if args.json:
        print(json.dumps({"wall_s": wall, "rows": [r.__dict__ for r in rows]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
