"""Every text and JSON report of the CLI, rendered from computed results (nothing is computed
here; the CLI's emitter encodes the JSON, infinities included). The tables of `stlc reproduce`
are in stlc.report.tables."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from stlc.errors import SpecWarning, StlcWarning
from stlc.jsontext import json_text as json_text  # re-exported: the CLI's encoder
from stlc.limits import size_text
from stlc.monitor.verdicts import Verdicts
from stlc.report.tables import ablation_report as ablation_report  # re-exported
from stlc.report.tables import reproduce_report as reproduce_report  # re-exported
from stlc.semantics.measures import Measures, MeasureSignals
from stlc.spec import Spec, SpecFormula
from stlc.syntax.printer import to_text

if TYPE_CHECKING:  # types only: `stlc check` must not import the learning stack
    from stlc.compiler.reward import Reward
    from stlc.experiments.config import ExperimentConfig
    from stlc.experiments.run import RunResult, TrainPlan
    from stlc.learn.evaluate import Evaluation
    from stlc.learn.optimum import Optimum, Plan


def check_report(
    spec: Spec,
    delta: int | None,
    ranges: Mapping[str, Mapping[str, Any]],
    degenerate: Sequence[StlcWarning] = (),
) -> tuple[dict[str, Any], str]:
    """The `stlc check` JSON payload and its text; `ranges`: each fragment formula's reward
    ranges (stlc.compiler.reward.check_rewards), `degenerate`: its degeneracy warnings."""
    entries = [_entry(f, delta, ranges.get(f.name)) for f in spec]
    warned: list[SpecWarning | StlcWarning] = [*spec.warnings, *degenerate]
    payload = {
        "file": spec.filename,
        "specs": entries,
        "warnings": [w.format("warning").splitlines()[0] for w in warned],
    }
    n = len(entries)
    lines = [f"{spec.filename}: {n} formula{'s' if n != 1 else ''}, {len(warned)} warning(s)"]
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
            f"  rho       {_shown(m.robustness)}",
            f"  theta-    {_shown(m.theta_left)}  (left shifts / delays, Definition 2)",
            f"  theta+    {_shown(m.theta_right)}  (right shifts / advances)",
        ]
        if delta is not None:
            row["delayed_robustness"] = m.delayed_robustness
            worst = _shown(float("nan") if m.delayed_robustness is None else m.delayed_robustness)
            lines.append(f"  rho_delta {worst}  (worst rho over delays 0..{delta})")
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


#: The columns of `stlc monitor --all`, CSV and JSON lines alike (the last one with --delta).
SAMPLE_COLUMNS = ("name", "t", "satisfied", "robustness", "theta_left", "theta_right")
DELAYED_COLUMN = "delayed_robustness"


def sample_lines(results: Sequence[MeasureSignals], json_lines: bool) -> Iterator[str]:
    """`stlc monitor --all`: one line per formula and sample, formula after formula: CSV with a
    header (inf, -inf and nan as such) or JSON lines (those as strings, as json_text writes)."""
    delayed = any(m.delayed_robustness is not None for m in results)
    names = (*SAMPLE_COLUMNS, DELAYED_COLUMN) if delayed else SAMPLE_COLUMNS
    if not json_lines:
        yield ",".join(names)
    for m in results:
        sat = m.satisfied.tolist()
        columns = [m.t.tolist(), sat if json_lines else ["true" if s else "false" for s in sat]]
        columns += [x.tolist() for x in (m.robustness, m.theta_left, m.theta_right)]
        if m.delayed_robustness is not None:
            columns.append(m.delayed_robustness.tolist())
        for row in zip(*columns, strict=True):
            if json_lines:
                yield json_text(dict(zip(names, (m.name, *row), strict=True)))
            else:
                yield ",".join((m.name, *map(str, row)))


def _num(value: float) -> str:
    return f"{value:.6g}"


def _shown(value: float) -> str:
    """A measure for reading: 12 significant digits, so that float noise (-0.10060000000000001)
    does not show; JSON keeps every digit."""
    return repr(float(f"{value:.12g}"))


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
            f"  max E[rho_delta]       {best.rho_delta:.6f}   (Problem 2, delta = {config.delta})"
            if best.rho_delta is not None
            else f"  max E[rho_delta]       not computed: {best.rho_delta_issue}",
            f"  max Pr[sat]            {best.pr_sat:.6f}",
        ]
    )
    return best.to_json(), text


def train_plan_text(p: TrainPlan) -> str:
    """`stlc train`'s plan: what it builds and runs, before it starts."""
    # the tau states enumerate phi's windows; the product state builds phi's window machine
    read = "(state, node) pairs of phi's machine" if p.classes is not None else "windows of phi"
    if p.layered:
        read = "(sample, state, node) triples of phi's machine layered by sample"
    capped = f" (capped: {p.capped_from} asked for)" if p.capped_from is not None else ""
    head = (
        f"{p.label}: state '{p.state}', protocol '{p.protocol}', {p.episodes} episodes{capped} "
        f"of {p.steps} steps, {p.phi_windows} {read}"
    )
    if p.reachable_states is not None:
        head += f", {p.histories} {'triples' if p.layered else 'histories'} in {p.classes} classes"
        table = (
            f"the states seen, {p.bytes_per_state} B each (the optimum reaches "
            f"{p.reachable_states} undecided ones: "
            f"{size_text(p.reachable_states * p.bytes_per_state)})"
        )
    else:
        most = p.max_table_states
        table = (
            f"the states seen, {p.bytes_per_state} B each (at most {most}, one per step: "
            f"{size_text(most * p.bytes_per_state)})"
        )
    return f"{head}; Q table: {table}; learning curve {size_text(p.curve_bytes)}"


def plan_text(p: Plan) -> str:
    """One line: a dynamic program's sizes and memory."""
    return (
        f"{p.name}: {p.world_nodes} world nodes, {p.phi_windows} "
        f"{'(sample, state, node) triples' if p.layered else '(state, node) pairs'} of phi's "
        f"{'machine layered by sample' if p.layered else 'machine'} "
        f"with {p.phi_values} distinct values, {p.horizon} steps, {p.delays} "
        f"delay{'s' if p.delays != 1 else ''}: {p.states} product states "
        f"(widest layer {max(p.layer_states)}), "
        f"about {size_text(p.peak_bytes)}"
    )


def plans_report(
    plans: list[Plan],
    skipped: Sequence[tuple[str, str]] = (),
    unsized: Sequence[tuple[str, str]] = (),
) -> tuple[dict[str, Any], str]:
    """`stlc optimum --dry-run`: the sizes of the three dynamic programs, the programs that will
    not be computed, and those the dry run does not size (name, reason)."""
    payload: dict[str, Any] = {
        "programs": [{**asdict(p), "states": p.states, "peak_bytes": p.peak_bytes} for p in plans]
    }
    if skipped:
        payload["not_computed"] = [{"name": n, "reason": r} for n, r in skipped]
    if unsized:
        payload["not_sized"] = [{"name": n, "reason": r} for n, r in unsized]
    lines = [plan_text(p) for p in plans] + [f"{n}: not computed: {r}" for n, r in skipped]
    lines += [f"{n}: not sized by --dry-run: {r}" for n, r in unsized]
    return payload, "\n".join(lines)
