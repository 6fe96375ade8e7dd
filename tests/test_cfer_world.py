"""The follow-up's world, tasks and bundled cells (docs/cfer.md)."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

import stlc
from stlc.errors import ConfigError
from stlc.experiments.config import build_world, load_config, load_formula
from stlc.worlds.cfer import (
    ACTIONS,
    OBSTACLES,
    REGIONS,
    SLIPS,
    STEPS,
    blocked,
    centre,
    cfer_world,
    free_cells,
    in_region,
    render,
    start_cell,
)

SPECS = Path(__file__).resolve().parent.parent / "specs" / "cfer"

MAP5 = """\
BB#CC
BB.CC
##.##
#..AA
.S#AA"""

MAP10 = """\
BBBB##CCCC
BBBB##CCCC
BBBB..CCCC
BBBB..CCCC
####..####
####..####
##....AAAA
##....AAAA
...S##AAAA
....##AAAA"""


def test_maps_free_cells_and_start() -> None:
    assert render(5) == MAP5
    assert render(10) == MAP10
    assert len(free_cells(5)) == 18 and len(free_cells(10)) == 72
    assert start_cell(5) == (1, 0) and start_cell(10) == (3, 1)
    w = cfer_world(5)
    assert w.nodes[w.start] == (1, 0)
    assert tuple(w.labels[w.start]) == pytest.approx((0.3, 0.1))
    assert cfer_world(10).n_nodes == 72


def test_action_order_and_slip_distribution() -> None:
    assert ACTIONS == ("stay", "N", "S", "W", "E", "NW", "SW", "NE", "SE")
    w = cfer_world(10)
    node = w.nodes.index((7, 7))  # open on every side
    for a, name in enumerate(ACTIONS):
        dist = {
            w.nodes[s]: p
            for s, p in zip(w.successors[node, a], w.probabilities[node, a], strict=True)
            if s >= 0
        }
        if name == "stay":
            assert dist == {(7, 7): 1.0}
            continue
        expect: dict[tuple[int, int], float] = {}
        for b, p in [(name, 0.93)] + [(alt, 0.07 / 3) for alt in SLIPS[name]]:
            di, dj = STEPS[b]
            cell = (7 + di, 7 + dj)
            expect[cell] = expect.get(cell, 0.0) + p
        assert dist.keys() == expect.keys()
        for cell, p in expect.items():
            assert dist[cell] == pytest.approx(p, abs=1e-15)


def test_collisions_closed_obstacles_open_square() -> None:
    assert blocked((0.2, 0.3)) and blocked((0.4, 0.1))  # on an obstacle's edge: closed box
    assert blocked((0.0, 0.5)) and blocked((0.5, 1.0))  # on the square's edge
    assert not blocked((0.3, 0.1))
    w = cfer_world(5)
    s = w.start
    assert w.nodes[w.moves[s, ACTIONS.index("E")]] == (1, 0)  # (2, 0) is an obstacle
    assert w.nodes[w.moves[s, ACTIONS.index("W")]] == (0, 0)
    assert w.nodes[w.moves[s, ACTIONS.index("S")]] == (1, 0)  # off the square
    assert w.nodes[w.moves[s, ACTIONS.index("NE")]] == (2, 1)


def _literal_step(pos: np.ndarray, action: int, n: int) -> np.ndarray:
    """The follow-up's float move: add d * move, reject if blocked (their collision test)."""
    new = pos + np.array(STEPS[ACTIONS[action]], dtype=float) / n
    inside = min(new) > 0 and max(new) < 1
    hit = any(ox <= new[0] <= ox + w and oy <= new[1] <= oy + h for ox, oy, w, h in OBSTACLES)
    return new if inside and not hit else pos


@pytest.mark.parametrize("n", [5, 10])
def test_moves_match_float_walks(n: int) -> None:
    """Floats accumulated by + d * move, as coded, visit the cells the world's moves give."""
    w = cfer_world(n)
    rng = random.Random(n)
    for _ in range(20):
        pos, node = np.array(centre(start_cell(n), n)), w.start
        for _ in range(60):
            a = rng.randrange(9)
            pos, node = _literal_step(pos, a, n), int(w.moves[node, a])
            assert tuple(pos) == pytest.approx(tuple(w.labels[node]), abs=1e-9)


CASES = [("reaching", "A"), ("charging", "C"), ("patrolling", "B")]


@pytest.mark.parametrize("task, region", CASES)
def test_region_predicates_are_the_open_boxes(task: str, region: str) -> None:
    spec = stlc.load_spec(SPECS / f"{task}.stl")
    pred = spec.predicates[region]
    ox, oy, w, _ = REGIONS[region]
    xs = np.array([ox, ox + 0.05, ox + w, ox + w / 2, 0.5])
    ys = np.array([oy + 0.1, oy + 0.1, oy + 0.1, oy, 0.5])
    got = [stlc.satisfied(pred, {"x": xs[k : k + 1], "y": ys[k : k + 1]}) for k in range(5)]
    assert got == [in_region((x, y), region) for x, y in zip(xs, ys, strict=True)]
    assert got == [False, True, False, False, False]


def expected_cells() -> set[str]:
    names = {
        f"{task}-grid{n}-tau{tau}-delta{d}"
        for task in ("reaching", "charging", "patrolling")
        for n in (5, 10)
        for tau in (5, 10, 20)
        for d in (0, 2, 4)
    }
    names |= {"charging-grid5-tau5-delta1"}
    names |= {f"patrolling-grid{n}-tau15-delta{d}" for n in (5, 10) for d in (0, 2, 4)}
    # T = tau = 10 is the cell patrolling-grid{n}-tau10-delta0
    names |= {f"patrolling-T{t}-grid{n}-tau{t}-delta0" for n in (5, 10) for t in (5, 15, 20, 25)}
    return names


def test_every_cell_is_bundled_and_loads() -> None:
    found = {p.stem for p in SPECS.glob("*.toml")}
    assert found == expected_cells() | {"flag-charging"}  # and one example config
    worlds = {n: cfer_world(n) for n in (5, 10)}
    for path in sorted(p for p in SPECS.glob("*.toml") if p.stem in expected_cells()):
        config = load_config(path)
        f = load_formula(config)
        task, *rest = path.stem.split("-")
        n = int(next(r for r in rest if r.startswith("grid"))[4:])
        tau = int(next(r for r in rest if r.startswith("tau"))[3:])
        T = int(rest[0][1:]) if rest[0].startswith("T") else 10
        assert config.delta == int(rest[-1][5:])
        assert f.require_fragment().outer == ("G" if task == "patrolling" else "F")
        assert f.hrz == T - 1 + tau
        assert build_world(config).nodes == worlds[n].nodes


def test_bad_world_size_is_a_config_error(tmp_path: Path) -> None:
    text = (SPECS / "reaching-grid5-tau5-delta0.toml").read_text().replace("size = 5", "size = 6")
    (tmp_path / "reaching.stl").write_text((SPECS / "reaching.stl").read_text())
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(ConfigError, match="5 or 10"):
        load_config(tmp_path / "bad.toml")
