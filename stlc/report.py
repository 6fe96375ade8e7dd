"""Human-readable and JSON reports of `stlc check` (one place that formats a checked spec)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from stlc.spec import Spec, SpecFormula

if TYPE_CHECKING:  # types only: `stlc check` must not import the learning stack
    from stlc.compiler.reward import Reward
    from stlc.experiments.config import ExperimentConfig
    from stlc.experiments.run import RunResult
    from stlc.learn.evaluate import Evaluation
    from stlc.learn.optimum import Optimum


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
        f"  #Q entries         {m['q_entries']}   (states seen in training)",
        f"  exact value        {m['exact_value']:.6f}   (of the problem's objective, no sampling)",
    ]


def _objective(problem: str) -> str:
    return "Pr[theta- >= delta]" if problem == "1A" else "E[rho_delta]"


def run_report(result: RunResult, out: Path) -> tuple[dict[str, Any], str]:
    """`stlc train`: what was trained, where it was written, how the greedy policy scores."""
    ev = result.evaluation.to_json()
    config = result.experiment.config
    payload = {
        "config": str(config.path),
        "state": result.experiment.state,
        "protocol": result.experiment.protocol,
        "seed": result.seed,
        "episodes": result.training.episodes_done,
        "output": str(out),
        **ev,
    }
    lines = [
        f"trained {config.label} (Problem {config.problem}, delta = {config.delta}) with state "
        f"'{result.experiment.state}', protocol '{result.experiment.protocol}', seed "
        f"{result.seed}, {result.training.episodes_done} episodes",
        f"  wrote {out / 'checkpoint.npz'}, {out / 'curve.csv'} and {out / 'eval.json'}",
        f"greedy policy over {ev['rollouts']} rollouts (exact value = "
        f"{_objective(config.problem)}):",
        *_metric_lines(ev, config.delta),
    ]
    return payload, "\n".join(lines)


def eval_report(
    config: ExperimentConfig, state: str, meta: dict[str, Any], ev: Evaluation
) -> tuple[dict[str, Any], str]:
    data = ev.to_json()
    payload = {
        "config": str(config.path),
        "state": state,
        "seed": meta["seed"],
        "episodes_done": meta["episodes_done"],
        **data,
    }
    lines = [
        f"{config.label}, state '{state}', trained {meta['episodes_done']} episodes "
        f"(seed {meta['seed']}); greedy policy over {data['rollouts']} rollouts:",
        *_metric_lines(data, config.delta),
    ]
    return payload, "\n".join(lines)


def optimum_report(config: ExperimentConfig, best: Optimum) -> tuple[dict[str, Any], str]:
    text = "\n".join(
        [
            f"{config.label}: exact optimum over all policies (dynamic programming, known model)",
            f"  max Pr[theta- >= {config.delta}]   {best.pr_robust:.6f}   (Problem 1)",
            f"  max E[rho_delta]       {best.rho_delta:.6f}   (Problem 2, delta = {config.delta})",
            f"  max Pr[sat]            {best.pr_sat:.6f}",
        ]
    )
    return best.to_json(), text


# ---------------------------------------------------------------- stlc reproduce

_COLUMNS = (
    ("#Q entries", "q_entries", 0),
    ("Pr(sat)", "pr_sat", 3),
    ("Pr(θ≥δ)", "pr_robust", 3),
    ("mean ρ", "mean_rho", 3),
    ("mean θ (Table I)", "mean_theta_first_change", 2),
)


def _cell(row: dict[str, Any], key: str, digits: int) -> str:
    text = f"{row[key]:.{digits}f}±{row['spread'][key]:.{digits}f}"
    beside = row["paper_beside"].get(key)
    if beside is None:
        return text
    z = beside["z"]
    shown = "" if z is None else f" {z:+.1f}"
    return f"{text} ({beside['paper']:g}{shown})"


def reproduce_report(result: dict[str, Any]) -> str:
    """The rows as a text table: ours mean±sd (paper, z) | exact value, optimum and ratio."""
    rows = result["rows"]
    cells = [[_cell(r, key, digits) for _, key, digits in _COLUMNS] for r in rows]
    widths = [
        max([len(title), *(len(c[i]) for c in cells)]) for i, (title, _, _) in enumerate(_COLUMNS)
    ]
    head = f"{'prob':4} {'task':6} δ {'state':7} {'protocol':10} " + " ".join(
        f"{title:>{w}}" for (title, _, _), w in zip(_COLUMNS, widths, strict=True)
    )
    head += f" {'exact':>7} {'optimum':>7} {'ratio':>6}"
    lines = [head, "-" * len(head)]
    for r, c in zip(rows, cells, strict=True):
        target = r["optimum_pr_robust"] if r["problem"] == "1A" else r["optimum_rho_delta"]
        ratio = "-" if r["value_over_optimum"] is None else f"{r['value_over_optimum']:.3f}"
        lines.append(
            f"{r['problem']:4} {r['task']:6} {r['delta']} {r['state']:7} {r['protocol']:10} "
            + " ".join(f"{x:>{w}}" for x, w in zip(c, widths, strict=True))
            + f" {r['exact_value']:7.3f} {target:7.3f} {ratio:>6}"
        )
    caps = ", ".join(sorted({f"{r['task']} {r['theta_cap']}" for r in rows}))
    lines += [
        "",
        f"ours: mean±sd over {result['seeds']} seeds of 1000 rollouts each; (paper's Table I and "
        "z = (paper - ours) / (sd·√(1+1/n)),",
        "  the standard errors of one run that separate them). Pr(θ≥δ) uses Definition 2; mean θ "
        f"is Table I's first-change variant (capped at T+hrz(φ): {caps}).",
        "exact: the learned policy's exact value of its problem's objective (Pr[θ≥δ] for 1A, "
        "E[ρ_δ] for 2A); optimum: dynamic programming;",
        "  ratio = exact / optimum. states: tau = the paper's tau-MDP; product = (step, last "
        "hrz(φ)-1 nodes, running max/min per delay).",
        "protocols: authors = the authors' scripts step for step; long = stlc's schedule for "
        "the product state with the exact objective.",
    ]
    return "\n".join(lines)


def ablation_report(result: dict[str, Any]) -> str:
    """The authors' protocol with one choice changed at a time: the exact value of the
    learned policies per row, mean±sd over the seeds, beside the protocol itself."""
    base = {(r["problem"], r["task"]): r for r in result["rows"] if r["protocol"] == "authors"}
    variants: dict[str, dict[tuple[str, str], dict[str, Any]]] = {}
    for r in result["ablations"]:
        variants.setdefault(r["protocol"].split(", ", 1)[1], {})[(r["problem"], r["task"])] = r
    names = ["authors", *variants]
    width = max(14, *(len(n) for n in names))
    lines = [
        "the authors' protocol with one choice changed at a time: exact value of the learned "
        f"policies (mean±sd over {result['seeds']} seeds)",
        f"{'prob':4} {'task':6} " + " ".join(f"{n:>{width}}" for n in names) + f" {'optimum':>8}",
    ]
    for key, row in base.items():
        cells = [row, *(variants[n].get(key) for n in variants)]
        shown = [
            "-" if c is None else f"{c['exact_value']:.3f}±{c['spread']['exact_value']:.3f}"
            for c in cells
        ]
        target = row["optimum_pr_robust"] if row["problem"] == "1A" else row["optimum_rho_delta"]
        lines.append(
            f"{key[0]:4} {key[1]:6} " + " ".join(f"{x:>{width}}" for x in shown) + f" {target:8.3f}"
        )
    return "\n".join(lines)
