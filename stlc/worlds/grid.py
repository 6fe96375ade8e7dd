"""n x n grid worlds as in the paper's case studies.

Cells are (i, j) with i the column (x) and j the row (y); the agent sits at cell centres, so a
cell's labels are x = i + 0.5 and y = j + 0.5. The 9 actions are the compass moves N, NE, E, SE,
S, SW, W, NW and stay; a move that would leave the grid or enter an obstacle is cancelled.
"""

from __future__ import annotations

from collections.abc import Iterable

import networkx as nx

from stlc.errors import ConfigError, require_int
from stlc.worlds.slip import COMPASS, SlipModel, paper_slip
from stlc.worlds.world import World, check_world_size, world_from_graph

STEPS = {
    "N": (0, 1),
    "NE": (1, 1),
    "E": (1, 0),
    "SE": (1, -1),
    "S": (0, -1),
    "SW": (-1, -1),
    "W": (-1, 0),
    "NW": (-1, 1),
    "stay": (0, 0),
}


def grid_graph(n: int, obstacles: Iterable[tuple[int, int]] = ()) -> nx.MultiDiGraph:
    """The grid as a graph: nodes (i, j) labelled with their centre, one edge per action."""
    n = require_int(n, "grid size", 1, ConfigError)
    check_world_size(n * n, len(STEPS))  # before building a graph of that size
    blocked = {tuple(c) for c in obstacles}
    for c in blocked:
        if not (0 <= c[0] < n and 0 <= c[1] < n):
            raise ConfigError(f"obstacle {list(c)} is outside the {n} x {n} grid")
    g = nx.MultiDiGraph()
    cells = [(i, j) for j in range(n) for i in range(n) if (i, j) not in blocked]
    for i, j in cells:
        g.add_node((i, j), labels={"x": i + 0.5, "y": j + 0.5})
    for i, j in cells:
        for action, (di, dj) in STEPS.items():
            target = (i + di, j + dj)
            if target not in g:  # off the grid or into an obstacle: cancelled
                target = (i, j)
            g.add_edge((i, j), target, action=action)
    return g


def grid_world(
    n: int,
    start: tuple[int, int],
    slip: SlipModel | None = None,
    obstacles: Iterable[tuple[int, int]] = (),
) -> World:
    """An n x n grid with the paper's actions; `slip` defaults to the paper's slip model."""
    start = (int(start[0]), int(start[1]))
    g = grid_graph(n, obstacles)
    if start not in g:
        raise ConfigError(f"the start cell {list(start)} is outside the grid or an obstacle")
    return world_from_graph(g, start, COMPASS, slip or paper_slip())
