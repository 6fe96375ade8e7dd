"""Human-readable and JSON reports of `stlc check` (one place that formats a checked spec)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from stlc.check import Spec, SpecFormula

if TYPE_CHECKING:
    from stlc.compiler.reward import Reward


def check_report(spec: Spec, delta: int | None, beta: float = 50.0) -> tuple[dict[str, Any], str]:
    """The `stlc check` JSON payload and its text rendering."""
    entries = [_entry(f, delta, beta) for f in spec]
    payload = {
        "file": spec.filename,
        "specs": entries,
        "warnings": [w.format("warning").splitlines()[0] for w in spec.warnings],
    }
    n = len(entries)
    lines = [
        f"{spec.filename}: {n} formula{'s' if n != 1 else ''}, {len(spec.warnings)} warning(s)"
    ]
    for f, entry in zip(spec, entries, strict=True):
        lines.append("")
        lines.extend(_text(f, entry, delta))
    return payload, "\n".join(lines)


def _entry(f: SpecFormula, delta: int | None, beta: float) -> dict[str, Any]:
    entry = f.summary(delta)
    if delta is not None and f.outer is not None:
        from stlc.compiler.bounds import reward_ranges

        ranges = reward_ranges(f, delta, beta, f.signal_ranges())
        entry["reward_range"] = {
            problem: {k: _finite(v) if isinstance(v, float) else v for k, v in r.items()}
            for problem, r in ranges.items()
        }
    return entry


def _text(f: SpecFormula, entry: dict[str, Any], delta: int | None) -> list[str]:
    rows = [f"{f.name} := {entry['formula']}"]
    if f.outer is None:
        assert f.fragment_issue is not None
        rows.append(f"  fragment    none ({f.fragment_issue.message})")
    else:
        rows.append(f"  fragment    {f.outer}[0,H) phi with H = {f.H}")
        rows.append(f"  inner phi   {entry['inner']}")
        rows.append(f"  hrz(phi)    {f.hrz_inner} samples")
    rows.append(f"  hrz(Phi)    {f.hrz} samples (a trace needs this many)")
    if f.outer is not None and delta is not None:
        rows.append(f"  tau         {entry['tau']} = hrz(phi) + delta, delta = {delta}")
        for problem, r in entry["reward_range"].items():
            what = "rb" if problem == "1A" else "min_d rho"
            rows.append(
                f"  reward {problem}   [{_num(r['low'])}, {_num(r['high'])}] per step "
                f"({r['normalization']}; {what} in [{_num(r['rho_low'])}, {_num(r['rho_high'])}])"
            )
    rows.append(f"  signals     {', '.join(f.signals) or '-'}")
    rows.append(f"  predicates  {', '.join(f.predicates) or '-'}")
    return rows


def monitor_report(
    spec: Spec,
    trace: dict[str, Any],
    name: str | None,
    delta: int | None,
    t: int,
) -> tuple[dict[str, Any], str]:
    """The `stlc monitor` JSON payload and text: every measure of each formula at time t."""
    from stlc.semantics.api import delayed_robustness, robustness, temporal_robustness

    formulas = [spec.select(name)] if name is not None else list(spec)
    rows = []
    for f in formulas:
        row: dict[str, Any] = {"name": f.name, "t": t}
        rho = robustness(f, trace, t)
        row["satisfied"] = rho > 0
        row["robustness"] = _finite(rho)
        row["temporal_robustness"] = _finite(temporal_robustness(f, trace, t))
        row["temporal_robustness_right"] = _finite(temporal_robustness(f, trace, t, side="right"))
        if delta is not None:
            row["delayed_robustness"] = _finite(delayed_robustness(f, trace, delta, t))
        rows.append(row)
    lines = []
    for row in rows:
        parts = [
            f"{row['name']}: {'satisfied' if row['satisfied'] else 'violated'} at t={t}",
            f"  rho       {row['robustness']}",
            f"  theta-    {row['temporal_robustness']}  (left shifts / delays, Definition 2)",
            f"  theta+    {row['temporal_robustness_right']}  (right shifts / advances)",
        ]
        if delta is not None:
            parts.append(
                f"  rho_delta {row['delayed_robustness']}  (worst rho over delays 0..{delta})"
            )
        lines.extend(parts)
    return {"specs": rows}, "\n".join(lines)


def _finite(value: float) -> float | str:
    """JSON has no infinities: +-inf are reported as the strings "inf" and "-inf"."""
    if value == float("inf"):
        return "inf"
    if value == float("-inf"):
        return "-inf"
    return value


def _num(value: float | str) -> str:
    return value if isinstance(value, str) else f"{value:.6g}"


def compile_report(reward: Reward, output: str) -> tuple[dict[str, Any], str]:
    """The `stlc compile` JSON payload and its text."""
    low, high = reward.reward_range()
    meta = {k.lower(): v for k, v in reward.metadata().items()}
    meta["H"] = meta.pop("h")
    meta["signals"] = list(reward.signals)
    payload: dict[str, Any] = {"output": output, **meta, "reward_range": [low, high]}
    payload = {k: _finite(v) if isinstance(v, float) else v for k, v in payload.items()}
    what = "rb" if reward.problem == "1A" else "min_d rho"
    text = "\n".join(
        [
            f"wrote {output}: Problem {reward.problem} for {reward.name} := {reward.formula}",
            f"  outer {reward.outer}, H = {reward.H}, hrz(phi) = {reward.hrz_inner}, "
            f"delta = {reward.delta}, tau = {reward.tau}, beta = {reward.beta:g}",
            f"  window: {reward.tau} samples of ({', '.join(reward.signals)}), newest last",
            f"  reward range [{low:.6g}, {high:.6g}] per step ({reward.normalization}; "
            f"{what} in [{_num(reward.rho_low)}, {_num(reward.rho_high)}])",
        ]
    )
    return payload, text


def _metric_lines(m: dict[str, Any], delta: int) -> list[str]:
    return [
        f"  Pr(sat)            {m['pr_sat']:.3f}",
        f"  Pr(theta- >= {delta})    {m['pr_robust']:.3f}   (Definition 2)",
        f"  mean rho           {m['mean_rho']:.3f}",
        f"  mean theta-        {m['mean_theta']:.3f}   (capped at {m['theta_cap']}; "
        f"first-change variant {m['mean_theta_first_change']:.3f})",
        f"  mean rho_delta     {m['mean_rho_delta']:.3f}",
        f"  #Q entries         {m['q_entries']}",
        f"  exact value        {m['exact_value']:.6f}   (of the problem's objective, no sampling)",
    ]


def run_report(result: Any, out: Any) -> tuple[dict[str, Any], str]:
    """`stlc train`: what was trained, where it was written, how the greedy policy scores."""
    ev = result.evaluation.to_json()
    payload = {
        "config": str(result.config.path),
        "state": result.state,
        "seed": result.seed,
        "episodes": result.learning.episodes,
        "output": str(out),
        **ev,
    }
    objective = "Pr[theta- >= delta]" if result.config.problem == "1A" else "E[rho_delta]"
    lines = [
        f"trained {result.config.label} (Problem {result.config.problem}, delta = "
        f"{result.config.delta}) with state '{result.state}', seed {result.seed}, "
        f"{result.learning.episodes} episodes",
        f"  wrote {out}/checkpoint.npz and {out}/curve.csv",
        f"greedy policy over {ev['rollouts']} rollouts (exact value = {objective}):",
        *_metric_lines(ev, result.config.delta),
    ]
    return payload, "\n".join(lines)


def eval_report(
    config: Any, state: str, meta: dict[str, Any], ev: Any
) -> tuple[dict[str, Any], str]:
    data = ev.to_json()
    payload = {
        "config": str(config.path),
        "state": state,
        "seed": meta.get("seed"),
        "episodes_done": meta.get("episodes_done"),
        **data,
    }
    lines = [
        f"{config.label}, state '{state}', trained {meta.get('episodes_done')} episodes "
        f"(seed {meta.get('seed')}):",
        *_metric_lines(data, config.delta),
    ]
    return payload, "\n".join(lines)
