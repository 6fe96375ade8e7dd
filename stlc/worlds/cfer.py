"""The world of the authors' follow-up (flag states and counterfactual experience replay).

The unit square cut into n x n cells of side d = 1/n (n = 5 or 10); the agent is a point at a
cell centre, labelled x = (i + 0.5) d and y = (j + 0.5) d. Nine actions in the follow-up's
order: stay, N, S, W, E, NW, SW, NE, SE. An action other than stay slips with probability
0.07 to one of its three listed alternatives (drawn uniformly, one of them stay); stay never
slips. A move whose new point leaves the open unit square or falls in a *closed* obstacle box
is rejected (the agent stays). The regions are open boxes, tested by the specs
(specs/cfer/*.stl). docs/cfer.md restates all of it.
"""

from __future__ import annotations

from collections.abc import Mapping

import networkx as nx
import numpy as np

from stlc.errors import ConfigError
from stlc.worlds.slip import SlipModel
from stlc.worlds.world import World, world_from_graph

#: Action order of the follow-up (its Q-table columns).
ACTIONS = ("stay", "N", "S", "W", "E", "NW", "SW", "NE", "SE")
STEPS: Mapping[str, tuple[int, int]] = {
    "stay": (0, 0),
    "N": (0, 1),
    "S": (0, -1),
    "W": (-1, 0),
    "E": (1, 0),
    "NW": (-1, 1),
    "SW": (-1, -1),
    "NE": (1, 1),
    "SE": (1, -1),
}
#: The three actions an intended action may slip to, each drawn with probability 1/3.
SLIPS: Mapping[str, tuple[str, str, str]] = {
    "stay": ("stay", "stay", "stay"),
    "N": ("stay", "NW", "NE"),
    "S": ("stay", "SW", "SE"),
    "W": ("stay", "NW", "SW"),
    "E": ("stay", "NE", "SE"),
    "NW": ("stay", "N", "W"),
    "SW": ("stay", "S", "W"),
    "NE": ("stay", "N", "E"),
    "SE": ("stay", "S", "E"),
}
#: prob_right = 0.93 in every task script: the executed action differs w.p. 0.07.
SLIP_PROBABILITY = 0.07
#: Closed obstacle boxes [x, y, w, h] in the unit square.
OBSTACLES = (
    (0.0, 0.2, 0.2, 0.2),
    (0.0, 0.4, 0.4, 0.2),
    (0.4, 0.0, 0.2, 0.2),
    (0.6, 0.4, 0.4, 0.2),
    (0.4, 0.8, 0.2, 0.2),
)
#: Open region boxes [x, y, w, h]: R0 = A (bottom right), R1 = B (top left), R2 = C (top right).
REGIONS = {
    "A": (0.6, 0.0, 0.4, 0.4),
    "B": (0.0, 0.6, 0.4, 0.4),
    "C": (0.6, 0.6, 0.4, 0.4),
}
#: The start point per grid size, and so the start cell.
STARTS = {5: (0.3, 0.1), 10: (0.35, 0.15)}
SIZES = tuple(STARTS)


def cfer_slip(p: float = SLIP_PROBABILITY) -> SlipModel:
    """Pr(execute b | intend a): 1 - p on a and p/3 per listed alternative (stay: 1)."""
    if not 0 <= p <= 1:
        raise ConfigError(f"slip probability must be in [0, 1], got {p}")
    index = {a: k for k, a in enumerate(ACTIONS)}
    m = (1 - p) * np.eye(len(ACTIONS))
    for a, alternatives in SLIPS.items():
        for b in alternatives:
            m[index[a], index[b]] += p / 3
    m[index["stay"]] = np.eye(len(ACTIONS))[index["stay"]]  # exactly 1, whatever the rounding
    return SlipModel("cfer", ACTIONS, m)


def centre(cell: tuple[int, int], n: int) -> tuple[float, float]:
    """The point of a cell: ((i + 0.5) / n, (j + 0.5) / n)."""
    return ((cell[0] + 0.5) / n, (cell[1] + 0.5) / n)


def blocked(point: tuple[float, float]) -> bool:
    """The follow-up's collision test: outside the open unit square or in a closed obstacle."""
    x, y = point
    if min(x, y) <= 0 or max(x, y) >= 1:
        return True
    return any(ox <= x <= ox + w and oy <= y <= oy + h for ox, oy, w, h in OBSTACLES)


def in_region(point: tuple[float, float], region: str) -> bool:
    """The open-box membership test of a region (the specs state the same boxes)."""
    ox, oy, w, h = REGIONS[region]
    return ox < point[0] < ox + w and oy < point[1] < oy + h


def check_size(n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n not in STARTS:
        raise ConfigError(f"the follow-up's world has size 5 or 10, got {n!r}")
    return n


def start_cell(n: int) -> tuple[int, int]:
    """The cell whose centre is the start point (cell (1, 0) for n = 5, (3, 1) for n = 10)."""
    x, y = STARTS[check_size(n)]
    return (int(x * n), int(y * n))


def free_cells(n: int) -> list[tuple[int, int]]:
    """The cells whose centre is not blocked, row by row from the bottom."""
    check_size(n)
    return [(i, j) for j in range(n) for i in range(n) if not blocked(centre((i, j), n))]


def cfer_graph(n: int) -> nx.MultiDiGraph:
    """Free cells labelled with their centre; one edge per action to the cell it moves to."""
    cells = free_cells(n)
    g = nx.MultiDiGraph()
    for c in cells:
        x, y = centre(c, n)
        g.add_node(c, labels={"x": x, "y": y})
    for i, j in cells:
        for action, (di, dj) in STEPS.items():
            target = (i + di, j + dj)
            if blocked(centre(target, n)):  # rejected move: the agent stays
                target = (i, j)
            g.add_edge((i, j), target, action=action)
    return g


def cfer_world(n: int, slip_probability: float = SLIP_PROBABILITY) -> World:
    """The follow-up's n x n world (n = 5 or 10) as an stlc World."""
    return world_from_graph(cfer_graph(n), start_cell(n), ACTIONS, cfer_slip(slip_probability))


def render(n: int) -> str:
    """The map, top row first: # obstacle, S start, A/B/C regions, . free."""
    start = start_cell(n)
    rows = []
    for j in reversed(range(n)):
        row = ""
        for i in range(n):
            p = centre((i, j), n)
            if blocked(p):
                row += "#"
            elif (i, j) == start:
                row += "S"
            else:
                row += next((r for r in REGIONS if in_region(p, r)), ".")
        rows.append(row)
    return "\n".join(rows)
