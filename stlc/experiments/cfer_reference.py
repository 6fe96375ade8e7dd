"""Reference numbers of the follow-up, restated in docs/cfer.md (Table II's fixed columns).

`OPTIMA`: the exact optima of an independent dynamic program over the same model (max Pr[Phi],
max Pr[theta- >= delta]) per bundled cell, as printed: "1-5.4e-15" means 1 minus that. stlc's
own DPs (the flag DP and the product DP) are tested against them.

`SAVED`: the exact value of each of the authors' saved greedy policies (their final Q-tables,
ties and unseen states uniform), per run: (Pr[Phi], Pr[theta- >= delta], the stored test
p_sat of their 500 rollouts or None where the log is lost); None where no such run exists and
"absent" where the Q-table is lost. Runs are keyed (task, grid, T, tau, delta, date suffix);
delta None marks the earlier code without the delta flag (plain satisfaction).
"""

from __future__ import annotations

from typing import TypeAlias

Saved: TypeAlias = tuple[float, float, float | None] | str | None

ALGORITHMS = ("naive", "naiveER", "cfer", "cfper")

_T10 = {
    ("reaching", 5, 5): ("1-5.4e-15", "1-1.8e-12", "1-5.9e-10"),
    ("reaching", 5, 10): ("1", "1", "1-2.2e-16"),
    ("reaching", 5, 20): ("1", "1", "1"),
    ("reaching", 10, 5): ("1-6.6e-14", "1-2.8e-11", "1-1.1e-08"),
    ("reaching", 10, 10): ("1", "1", "1-3.1e-15"),
    ("reaching", 10, 20): ("1", "1", "1"),
    ("charging", 5, 5): ("1-9.9e-08", "0.999984", "0.997890"),
    ("charging", 5, 10): ("1-9.9e-08", "0.999984", "0.997890"),
    ("charging", 5, 20): ("1-9.9e-08", "0.999984", "0.997890"),
    ("charging", 10, 5): ("0.999971", "0.996257", "0.766831"),
    ("charging", 10, 10): ("0.999971", "0.996257", "0.766831"),
    ("charging", 10, 20): ("0.999971", "0.996257", "0.766831"),
    ("patrolling", 5, 5): ("0.690626", "0", "0"),
    ("patrolling", 5, 10): ("0.999993", "0.999398", "0.958819"),
    ("patrolling", 5, 15): ("1-2.7e-11", "1-3.6e-09", "0.999999"),
    ("patrolling", 5, 20): ("1", "1-9.5e-15", "1-1.7e-12"),
    ("patrolling", 10, 5): ("0", "0", "0"),
    ("patrolling", 10, 10): ("0.998293", "0.929600", "0"),
    ("patrolling", 10, 15): ("1-1.2e-08", "0.999999", "0.999842"),
    ("patrolling", 10, 20): ("1-2.2e-14", "1-4.0e-12", "1-7.6e-10"),
}
_T_TAU = {
    (5, 5): "0.737948",
    (5, 15): "1-3.1e-11",
    (5, 20): "1",
    (5, 25): "1",
    (10, 5): "0",
    (10, 15): "1-1.4e-08",
    (10, 20): "1-2.7e-14",
    (10, 25): "1",
}


def _optima() -> dict[str, tuple[str, str]]:
    out = {}
    for (task, n, tau), (sat, d2, d4) in _T10.items():
        for delta, robust in ((0, sat), (2, d2), (4, d4)):
            out[f"{task}-grid{n}-tau{tau}-delta{delta}"] = (sat, robust)
    out["charging-grid5-tau5-delta1"] = ("1-9.9e-08", "0.999999")
    for (n, tau), sat in _T_TAU.items():
        out[f"patrolling-T{tau}-grid{n}-tau{tau}-delta0"] = (sat, sat)
    return out


#: cell name -> (max Pr[Phi], max Pr[theta- >= delta]) as printed by the independent DP.
OPTIMA: dict[str, tuple[str, str]] = _optima()


def printed_value(text: str) -> tuple[float, float]:
    """A printed optimum as (value, tolerance): "0.999984" to 5e-7, "1-5.4e-15" to 5% of
    the gap (at least 1e-13), "1" and "0" to 1e-13."""
    if text.startswith("1-"):
        gap = float(text[2:])
        return 1.0 - gap, max(0.05 * gap, 1e-13)
    if text in ("0", "1"):
        return float(text), 1e-13
    return float(text), 5e-7


#: (task, grid, T, tau, delta, suffix) -> (naive, naiveER, cfer, cfper) saved policies.
SAVED: dict[tuple[str, int, int, int, int | None, str], tuple[Saved, Saved, Saved, Saved]] = {
    ("reaching", 5, 10, 5, 0, "0420"): ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), None),
    ("reaching", 5, 10, 10, 0, "0420"): ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), None),
    ("reaching", 5, 10, 20, 0, "0420"): (
        (1.0, 1.0, None),
        (1.0, 1.0, None),
        (1.0, 1.0, None),
        None,
    ),
    ("reaching", 10, 10, 5, 0, "0420"): ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), None),
    ("reaching", 10, 10, 10, 0, "0420"): ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), None),
    ("reaching", 10, 10, 20, 0, "0420"): ((1.0, 1.0, None), (1.0, 1.0, None), None, None),
    ("reaching", 5, 10, 5, None, "0905"): (
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
    ),
    ("reaching", 5, 10, 10, None, "0905"): (
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
    ),
    ("reaching", 5, 10, 20, None, "0905"): (
        (1.0, 1.0, None),
        (1.0, 1.0, None),
        (1.0, 1.0, None),
        (1.0, 1.0, None),
    ),
    ("reaching", 10, 10, 5, None, "0905"): (
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
    ),
    ("reaching", 10, 10, 10, None, "0905"): (
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
    ),
    ("reaching", 10, 10, 20, None, "0905"): (
        (1.0, 1.0, None),
        (1.0, 1.0, None),
        (1.0, 1.0, None),
        (1.0, 1.0, None),
    ),
    ("charging", 5, 10, 5, 0, "0420"): (
        (0.9999, 0.9999, 1.0),
        (1.0, 1.0, None),
        (1.0, 1.0, None),
        None,
    ),
    ("charging", 5, 10, 5, 1, "0420"): (
        (0.9997, 0.999, 1.0),
        (1.0, 1.0, None),
        (1.0, 1.0, None),
        None,
    ),
    ("charging", 5, 10, 5, 2, "0420"): (
        (1.0, 1.0, None),
        (1.0, 0.9997, 1.0),
        (0.9999, 0.9981, 1.0),
        None,
    ),
    ("charging", 5, 10, 5, 4, "0420"): (
        (1.0, 0.9979, 1.0),
        (1.0, 0.9979, 1.0),
        (1.0, 0.9979, 1.0),
        None,
    ),
    ("charging", 5, 10, 10, 2, "0420"): (None, (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), None),
    ("charging", 5, 10, 10, 4, "0420"): (
        (0.9991, 0.97, 0.996),
        (0.9949, 0.9751, 1.0),
        (0.0, 0.0, 0.0),
        None,
    ),
    ("charging", 5, 10, 20, 2, "0420"): (None, (0.9566, 0.9555, None), (0.0, 0.0, None), None),
    ("charging", 5, 10, 20, 4, "0420"): (
        (0.9546, 0.9517, None),
        (0.959, 0.935, None),
        (0.0, 0.0, None),
        None,
    ),
    ("charging", 10, 10, 5, 2, "0420"): (
        (0.8651, 0.8298, None),
        (0.9999, 0.9955, None),
        (0.9988, 0.9949, None),
        None,
    ),
    ("charging", 10, 10, 5, 4, "0420"): (
        (0.0164, 0.0008, None),
        (0.9997, 0.7315, None),
        (0.0561, 0.0012, None),
        None,
    ),
    ("charging", 10, 10, 10, 2, "0420"): (
        (0.0006, 0.0006, None),
        (0.9996, 0.9895, None),
        (0.8903, 0.8859, None),
        None,
    ),
    ("charging", 10, 10, 10, 4, "0420"): (
        (0.0442, 0.0179, None),
        (0.9996, 0.7484, None),
        (0.9418, 0.7106, None),
        None,
    ),
    ("charging", 10, 10, 20, 2, "0420"): (
        (0.8383, 0.8356, None),
        (0.996, 0.9896, None),
        (0.0384, 0.0373, None),
        None,
    ),
    ("charging", 10, 10, 20, 4, "0420"): (
        (0.0, 0.0, None),
        (0.9994, 0.7494, None),
        (0.9426, 0.7459, None),
        None,
    ),
    ("charging", 5, 10, 5, None, "0905"): (
        (0.9979, 0.9979, 0.998),
        (0.9983, 0.9983, 0.998),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
    ),
    ("charging", 5, 10, 10, None, "0905"): (
        (1.0, 1.0, 1.0),
        (0.9995, 0.9995, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
    ),
    ("charging", 5, 10, 20, None, "0905"): (
        (0.977, 0.977, None),
        (0.976, 0.976, None),
        (1.0, 1.0, None),
        (1.0, 1.0, None),
    ),
    ("charging", 10, 10, 5, None, "0905"): (
        (0.9989, 0.9989, None),
        (0.9782, 0.9782, None),
        (1.0, 1.0, None),
        (0.9996, 0.9996, None),
    ),
    ("charging", 10, 10, 10, None, "0905"): (
        (0.0, 0.0, None),
        (0.9964, 0.9964, None),
        (1.0, 1.0, None),
        (0.9983, 0.9983, None),
    ),
    ("charging", 10, 10, 20, None, "0905"): (
        (0.0007, 0.0007, None),
        (0.9998, 0.9998, None),
        (0.9999, 0.9999, None),
        (0.9998, 0.9998, None),
    ),
    ("patrolling", 5, 10, 5, 2, "0420"): (
        (0.0, 0.0, 0.0),
        (0.5401, 0.0, 0.522),
        (0.4742, 0.0, 0.48),
        None,
    ),
    ("patrolling", 5, 10, 10, 2, "0420"): (
        (0.0001, 0.0001, None),
        (0.0004, 0.0003, None),
        (0.6541, 0.654, None),
        None,
    ),
    ("patrolling", 5, 10, 20, 2, "0420"): (
        (0.1327, 0.1327, None),
        (0.6525, 0.6525, None),
        (0.1118, 0.1102, None),
        None,
    ),
    ("patrolling", 10, 10, 5, 2, "0420"): ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None),
    ("patrolling", 10, 10, 10, 2, "0420"): (
        (0.0, 0.0, None),
        (0.6407, 0.6015, None),
        (0.0, 0.0, None),
        None,
    ),
    ("patrolling", 10, 10, 20, 2, "0420"): (
        (0.0002, 0.0001, None),
        (0.0096, 0.0093, None),
        "absent",
        None,
    ),
    ("patrolling", 5, 10, 10, 0, "0514"): (
        (0.002, 0.002, None),
        (0.0003, 0.0003, None),
        (0.0038, 0.0038, None),
        None,
    ),
    ("patrolling", 5, 10, 10, 2, "0514"): (None, None, (0.0033, 0.0033, None), None),
    ("patrolling", 5, 10, 10, 4, "0514"): (None, None, (0.0019, 0.0, None), None),
    ("patrolling", 5, 10, 15, 0, "0514"): (
        (0.0199, 0.0199, None),
        (0.0033, 0.0033, None),
        (0.036, 0.036, None),
        None,
    ),
    ("patrolling", 5, 10, 15, 2, "0514"): (None, None, (0.0257, 0.0255, None), None),
    ("patrolling", 5, 10, 15, 4, "0514"): (None, None, (0.0026, 0.0011, None), None),
    ("patrolling", 10, 10, 15, 0, "0514"): ((0.0, 0.0, None), (0.172, 0.172, None), "absent", None),
    ("patrolling", 10, 10, 15, 2, "0514"): (None, None, "absent", None),
    ("patrolling", 10, 10, 15, 4, "0514"): (None, None, "absent", None),
    ("patrolling", 10, 10, 20, 0, "0514"): (
        (0.0296, 0.0296, None),
        (0.0027, 0.0027, None),
        "absent",
        None,
    ),
    ("patrolling", 10, 10, 20, 2, "0514"): (None, None, "absent", None),
    ("patrolling", 5, 10, 10, 0, "0518"): (
        (0.0, 0.0, None),
        (0.7675, 0.7675, None),
        (0.0219, 0.0219, None),
        None,
    ),
    ("patrolling", 5, 10, 10, 2, "0518"): (None, None, (0.773, 0.7604, None), None),
    ("patrolling", 5, 10, 10, 4, "0518"): (None, None, (0.8904, 0.7949, None), None),
    ("patrolling", 5, 10, 15, 0, "0518"): (
        (0.0016, 0.0016, None),
        (0.0015, 0.0015, None),
        (0.0157, 0.0157, None),
        None,
    ),
    ("patrolling", 5, 10, 15, 2, "0518"): (None, None, (0.8196, 0.8167, None), None),
    ("patrolling", 10, 10, 15, 0, "0518"): (
        (0.0003, 0.0003, None),
        (0.0149, 0.0149, None),
        "absent",
        None,
    ),
    ("patrolling", 10, 10, 20, 0, "0518"): (
        (0.0298, 0.0298, None),
        (0.6451, 0.6451, None),
        "absent",
        None,
    ),
    ("patrolling", 5, 5, 5, None, "0905"): (
        (0.0155, 0.0155, 0.002),
        (0.0008, 0.0008, 0.0),
        (0.6493, 0.6493, 0.638),
        (0.0, 0.0, 0.0),
    ),
    ("patrolling", 5, 10, 10, None, "0905"): (
        (0.0198, 0.0198, 0.028),
        (0.0, 0.0, 0.0),
        (0.8263, 0.8263, 0.834),
        (0.0259, 0.0259, 0.02),
    ),
    ("patrolling", 5, 20, 20, None, "0905"): (
        (0.0035, 0.0035, None),
        None,
        (0.045, 0.045, None),
        None,
    ),
    ("patrolling", 10, 10, 10, None, "0905"): (
        (0.0018, 0.0018, None),
        None,
        (0.0318, 0.0318, None),
        None,
    ),
    ("patrolling", 5, 10, 10, None, "0905a"): (None, None, None, (0.0072, 0.0072, 0.006)),
    ("patrolling", 5, 15, 15, None, "0905a"): (
        (0.0193, 0.0193, None),
        (0.0, 0.0, None),
        (0.8266, 0.8266, None),
        (0.6327, 0.6327, None),
    ),
    ("patrolling", 5, 20, 20, None, "0905a"): ((0.0001, 0.0001, None), None, None, None),
    ("patrolling", 10, 5, 5, None, "0905a"): (None, (0.0, 0.0, None), (0.0, 0.0, None), None),
    ("patrolling", 10, 10, 10, None, "0905a"): (
        (0.0002, 0.0002, None),
        (0.0002, 0.0002, None),
        (0.5705, 0.5705, None),
        (0.0562, 0.0562, None),
    ),
    ("patrolling", 10, 15, 15, None, "0905a"): (
        (0.0, 0.0, None),
        (0.0, 0.0, None),
        (0.9393, 0.9393, None),
        (0.0, 0.0, None),
    ),
    ("patrolling", 10, 20, 20, None, "0905a"): (
        (0.0001, 0.0001, None),
        (0.0, 0.0, None),
        "absent",
        (0.0002, 0.0002, None),
    ),
    ("patrolling", 10, 25, 25, None, "0905a"): ((0.0, 0.0, None), None, None, None),
}
