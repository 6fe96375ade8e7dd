"""Score a recorded trace against the patrolling spec: satisfaction, rho, theta-/theta+, rho_delta.

python examples/monitor_trace.py [TRACE.csv]
"""

from __future__ import annotations

import sys
from pathlib import Path

import stlc

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> dict[str, float]:
    args = sys.argv[1:] if argv is None else argv
    trace = stlc.load_csv(args[0] if args else HERE / "patrol_trace.csv")
    patrol = stlc.load_spec(HERE.parent / "specs" / "patrol.stl")["patrol"]
    scores = {
        "satisfied": float(stlc.satisfied(patrol, trace)),
        "rho": stlc.robustness(patrol, trace),
        "theta-": stlc.temporal_robustness(patrol, trace),
        "theta+": stlc.temporal_robustness(patrol, trace, side="right"),
        "rho_delta(1)": stlc.delayed_robustness(patrol, trace, 1),
    }
    for name, value in scores.items():
        print(f"{name:>14}: {value}")
    return scores


if __name__ == "__main__":
    main()
