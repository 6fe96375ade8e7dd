"""Every text and JSON report of the CLI, rendered from computed results (nothing is computed
here; the CLI's emitter encodes the JSON, infinities included)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from stlc.semantics.api import Measures
from stlc.semantics.verdicts import Verdicts
from stlc.spec import Spec, SpecFormula
from stlc.syntax.printer import to_text

if TYPE_CHECKING:  # types only: `stlc check` must not import the learning stack
    from stlc.compiler.reward import Reward
    from stlc.experiments.config import ExperimentConfig
    from stlc.experiments.run import RunResult
    from stlc.learn.evaluate import Evaluation
    from stlc.learn.optimum import Optimum, Plan


def check_report(
    spec: Spec, delta: int | None, ranges: Mapping[str, Mapping[str, Any]]
) -> tuple[dict[str, Any], str]:
    """The `stlc check` JSON payload and its text; `ranges` holds the reward ranges of each
    fragment formula (with --delta), as stlc.compiler.bounds.reward_ranges computes them."""
    entries = [_entry(f, delta, ranges.get(f.name)) for f in spec]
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


def _entry(
    f: SpecFormula, delta: int | None, reward_range: Mapping[str, Any] | None
) -> dict[str, Any]:
    frag = f.fragment
    entry: dict[str, Any] = {
        "name": f.name,
        "formula": to_text(f.formula),
        "outer": None if frag is None else frag.outer,
        "H": None if frag is None else frag.H,
        "inner": None if frag is None else to_text(frag.inner),
        "hrz_inner": None if frag is None else frag.hrz_inner,
        "hrz": f.hrz,
        "tau": None if frag is None or delta is None else frag.tau(delta),
        "signals": list(f.signals),
        "predicates": list(f.predicates),
    }
    if reward_range is not None:
        entry["reward_range"] = {problem: dict(r) for problem, r in reward_range.items()}
    return entry


def _text(f: SpecFormula, entry: dict[str, Any], delta: int | None) -> list[str]:
    rows = [f"{f.name} := {entry['formula']}"]
    frag = f.fragment
    if frag is None:
        reason = f.fragment_issue.message if f.fragment_issue is not None else "-"
        rows.append(f"  fragment    none ({reason})")
    else:
        rows.append(f"  fragment    {frag.outer}[0,H) phi with H = {frag.H}")
        rows.append(f"  inner phi   {entry['inner']}")
        rows.append(f"  hrz(phi)    {frag.hrz_inner} samples")
    rows.append(f"  hrz(Phi)    {f.hrz} samples (a trace needs this many)")
    if frag is not None and delta is not None:
        rows.append(f"  tau         {entry['tau']} = hrz(phi) + delta, delta = {delta}")
        for problem, r in entry.get("reward_range", {}).items():
            what = "rb" if problem == "1A" else "min_d rho"
            rows.append(
                f"  reward {problem}   [{_num(r['low'])}, {_num(r['high'])}] per step "
                f"({r['normalization']}; {what} in [{_num(r['rho_low'])}, {_num(r['rho_high'])}])"
            )
    rows.append(f"  signals     {', '.join(f.signals) or '-'}")
    rows.append(f"  predicates  {', '.join(f.predicates) or '-'}")
    return rows


def monitor_report(results: list[Measures], delta: int | None) -> tuple[dict[str, Any], str]:
    """The `stlc monitor` JSON payload and text: every measure of each formula at time t."""
    rows = []
    lines = []
    for m in results:
        row: dict[str, Any] = {
            "name": m.name,
            "t": m.t,
            "satisfied": m.satisfied,
            "robustness": m.robustness,
            "temporal_robustness": m.theta_left,
            "temporal_robustness_right": m.theta_right,
        }
        verdict = "satisfied" if m.satisfied else "violated"
        lines += [
            f"{m.name}: {verdict} at t={m.t}",
            f"  rho       {m.robustness}",
            f"  theta-    {m.theta_left}  (left shifts / delays, Definition 2)",
            f"  theta+    {m.theta_right}  (right shifts / advances)",
        ]
        if delta is not None:
            row["delayed_robustness"] = m.delayed_robustness
            lines.append(f"  rho_delta {m.delayed_robustness}  (worst rho over delays 0..{delta})")
        rows.append(row)
    return {"specs": rows}, "\n".join(lines)


def verdict_lines(name: str, verdicts: Verdicts, json_lines: bool) -> list[str]:
    """`stlc monitor --follow`: one line per verdict, text or one JSON object."""
    out = []
    for v in verdicts:
        if json_lines:
            row: dict[str, Any] = {
                "t": v.t,
                "name": name,
                "satisfied": v.satisfied,
                "robustness": v.robustness,
                "theta_left": v.theta_left,
            }
            if v.delayed_robustness is not None:
                row["delayed_robustness"] = v.delayed_robustness
            out.append(json_text(row))
        else:
            verdict = "satisfied" if v.satisfied else "violated"
            text = f"{name}: t={v.t} {verdict} rho={v.robustness} theta-={v.theta_left}"
            if v.delayed_robustness is not None:
                text += f" rho_delta={v.delayed_robustness}"
            out.append(text)
    return out


def json_text(payload: Any) -> str:
    """One line of JSON, the one encoder of the CLI: JSON has no infinities or NaN, so they are
    the strings "inf", "-inf" and "nan"."""
    return json.dumps(_plain(payload), allow_nan=False)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def _num(value: float) -> str:
    return f"{value:.6g}"


def compile_report(reward: Reward, output: str) -> tuple[dict[str, Any], str]:
    """The `stlc compile` JSON payload and its text."""
    low, high = reward.reward_range()
    meta = {k.lower(): v for k, v in reward.metadata().items()}
    meta["H"] = meta.pop("h")
    meta["signals"] = list(reward.signals)
    payload: dict[str, Any] = {"output": output, **meta, "reward_range": [low, high]}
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
        _exact_line(m["exact_value"]),
    ]


def _exact_line(value: float | None) -> str:
    if value is None:
        return (
            "  exact value        not computed: the policy's state distribution outgrows 1/16 "
            "of STLC_MAX_MEMORY"
        )
    return f"  exact value        {value:.6f}   (of the problem's objective, no sampling)"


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
        "episodes": len(result.training.returns),
        "output": str(out),
        **ev,
    }
    lines = [
        f"trained {config.label} (Problem {config.problem}, delta = {config.delta}) with state "
        f"'{result.experiment.state}', protocol '{result.experiment.protocol}', seed "
        f"{result.seed}, {len(result.training.returns)} episodes",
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


def plans_report(plans: list[Plan]) -> tuple[dict[str, Any], str]:
    """`stlc optimum --dry-run`: the sizes of the three dynamic programs."""
    payload = {
        "programs": [{**asdict(p), "states": p.states, "peak_bytes": p.peak_bytes} for p in plans]
    }
    return payload, "\n".join(p.text() for p in plans)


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
        "  ratio = exact / optimum. states: tau = the paper's tau-MDP; product = (step, class "
        "of the last hrz(φ)-1 nodes, running max/min per delay).",
        "protocols: authors = the authors' scripts step for step; long = stlc's optimistic "
        "schedule for the product state with the exact objective.",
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
