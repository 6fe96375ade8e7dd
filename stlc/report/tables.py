"""The tables of `stlc reproduce`: each row's metrics beside the paper's, and the ablations."""

from __future__ import annotations

from typing import Any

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


def _task_names(rows: list[dict[str, Any]]) -> list[str]:
    """Each row's task, or its config's label where two configs share a task name (two files
    exp.toml in two directories), so that no two rows of different configs look the same."""
    configs: dict[tuple[str, str], set[str]] = {}
    for r in rows:
        configs.setdefault((r["problem"], r["task"]), set()).add(r.get("config", r["task"]))
    return [
        r["task"] if len(configs[(r["problem"], r["task"])]) == 1 else r.get("config", r["task"])
        for r in rows
    ]


def reproduce_report(result: dict[str, Any]) -> str:
    """The rows as a text table: ours mean±sd (paper, z) | exact value, optimum and ratio."""
    rows = result["rows"]
    names = _task_names(rows)
    tw = max([6, *(len(n) for n in names)])
    cells = [[_cell(r, key, digits) for _, key, digits in _COLUMNS] for r in rows]
    widths = [
        max([len(title), *(len(c[i]) for c in cells)]) for i, (title, _, _) in enumerate(_COLUMNS)
    ]
    head = f"{'prob':4} {'task':{tw}} δ {'state':7} {'protocol':10} " + " ".join(
        f"{title:>{w}}" for (title, _, _), w in zip(_COLUMNS, widths, strict=True)
    )
    head += f" {'exact':>7} {'optimum':>7} {'ratio':>6}"
    lines = [head, "-" * len(head)]
    for r, c, name in zip(rows, cells, names, strict=True):
        target = r["optimum_pr_robust"] if r["problem"] == "1A" else r["optimum_rho_delta"]
        ratio = "-" if r["value_over_optimum"] is None else f"{r['value_over_optimum']:.3f}"
        lines.append(
            f"{r['problem']:4} {name:{tw}} {r['delta']} {r['state']:7} {r['protocol']:10} "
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


def _key(row: dict[str, Any]) -> tuple[str, str]:
    """A row's experiment: its problem and config (two configs may share a task name)."""
    return row["problem"], row.get("config", row["task"])


def ablation_report(result: dict[str, Any]) -> str:
    """The authors' protocol with one choice changed at a time: the exact value of the
    learned policies per row, mean±sd over the seeds, beside the protocol itself."""
    authors = [r for r in result["rows"] if r["protocol"] == "authors"]
    shown_as = dict(zip((_key(r) for r in authors), _task_names(authors), strict=True))
    base = {_key(r): r for r in authors}
    variants: dict[str, dict[tuple[str, str], dict[str, Any]]] = {}
    for r in result["ablations"]:
        variants.setdefault(r["protocol"].split(", ", 1)[1], {})[_key(r)] = r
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
            f"{key[0]:4} {shown_as[key]:6} "
            + " ".join(f"{x:>{width}}" for x in shown)
            + f" {target:8.3f}"
        )
    return "\n".join(lines)
