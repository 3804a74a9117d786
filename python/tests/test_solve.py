"""dtzoo.solve: every built-in expert's plan is valid where it starts and ends, equals
`dtzoo expert solve`'s for the same instance, and bad arguments raise ValueError
naming the argument."""
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import dtzoo

ROOT = Path(__file__).resolve().parents[2]
DTZOO = os.environ.get("DTZOO_BIN", str(ROOT / "target" / "release" / "dtzoo"))

MAP = """
.....#..
.##..#..
........
..#.##..
........
"""
STARTS = [(0, 0), (4, 7), (2, 3), (4, 0)]
GOALS = [(4, 7), (0, 0), (0, 4), (2, 7)]


def moves_are_legal(paths, grid):
    """Each step stays or moves one cell, onto free cells, with no two agents in one
    cell and no two swapping."""
    agents, steps, _ = paths.shape
    for t in range(steps):
        cells = {tuple(paths[i, t]) for i in range(agents)}
        assert len(cells) == agents, f"a vertex conflict at t = {t}"
        for i in range(agents):
            r, c = paths[i, t]
            assert grid[r][c] == ".", f"agent {i} on an obstacle at t = {t}"
            if t:
                assert np.abs(paths[i, t] - paths[i, t - 1]).sum() <= 1
                for j in range(agents):
                    if i != j:
                        swapped = (paths[i, t] == paths[j, t - 1]).all() and (paths[j, t] == paths[i, t - 1]).all()
                        assert not swapped, f"agents {i}, {j} swap at t = {t}"


@pytest.mark.parametrize("expert", ["lacam", "lacam-first", "cbs", "odrmstar"])
def test_every_expert_plans_from_the_starts_to_the_goals(expert):
    grid = [r for r in MAP.split() if r]
    paths, info = dtzoo.solve(MAP, STARTS, GOALS, expert=expert, time_limit=5.0)
    assert paths.dtype == np.int64 and paths.shape[0] == len(STARTS) and paths.shape[2] == 2
    assert [tuple(p) for p in paths[:, 0]] == STARTS
    assert [tuple(p) for p in paths[:, -1]] == GOALS
    moves_are_legal(paths, grid)
    assert info["makespan"] == paths.shape[1] - 1
    assert info["expert"] and info["soc"] >= info["makespan"]


def test_optimal_experts_agree_on_the_sum_of_costs_and_lacam_is_no_better():
    costs = {e: dtzoo.solve(MAP, STARTS, GOALS, expert=e, time_limit=5.0)[1]["soc"]
             for e in ["cbs", "odrmstar", "lacam"]}
    assert costs["cbs"] == costs["odrmstar"] <= costs["lacam"]


def pogema_instances():
    """The hand-drawn map, and POGEMA's random maps and placements (its generator)."""
    yield [r for r in MAP.split() if r], STARTS, GOALS
    for seed, agents in [(0, 8), (1, 16), (2, 24)]:
        obstacles = dtzoo._dtzoo.random_grid(17, 17, 0.3, seed)
        starts, goals = dtzoo._dtzoo.placement(obstacles, agents, seed)
        rows = ["".join("#" if x else "." for x in row) for row in obstacles]
        yield rows, starts, goals


def test_the_plan_is_the_command_lines_for_the_same_instance(tmp_path):
    path = tmp_path / "i.json"
    for k, (rows, starts, goals) in enumerate(pogema_instances()):
        instance = {"name": "python", "grid": rows, "starts": [list(p) for p in starts],
                    "goals": [list(p) for p in goals], "max_steps": 256}
        path.write_text(json.dumps(instance))
        # CBS on the small map only: POGEMA's crowds are past a 200-check budget for it.
        for expert in ["lacam:seed=3", "lacam-first"] + (["cbs"] if k == 0 else []):
            out = subprocess.run([DTZOO, "expert", "solve", "--instance", str(path), "--expert", expert,
                                  "--work-limit", "200", "--time-limit", "30", "--json"],
                                 capture_output=True, text=True, check=True)
            cli = json.loads(out.stdout)
            name, _, option = expert.partition(":")
            kwargs = dict([option.split("=")]) if option else {}
            paths, info = dtzoo.solve("\n".join(rows), starts, goals, expert=name, time_limit=30.0,
                                      work_limit=200, **kwargs)
            assert info["soc"] == cli["soc"] and info["makespan"] == cli["makespan"], expert
            for i, cli_path in enumerate(cli["paths"]):
                held = [list(p) for p in paths[i, : len(cli_path)]]
                assert held == cli_path, f"{expert}: agent {i}"


def test_the_work_limit_gives_one_plan_anywhere_and_options_reach_the_expert():
    a = dtzoo.solve(MAP, STARTS, GOALS, expert="lacam", time_limit=30.0, work_limit=50)
    b = dtzoo.solve(MAP, STARTS, GOALS, expert="lacam", time_limit=30.0, work_limit=50)
    # The check that finds the budget spent is counted too.
    assert (a[0] == b[0]).all() and 0 < a[1]["work"] == b[1]["work"] <= 51
    assert not a[1]["stopped_by_time"]
    eps = dtzoo.solve(MAP, STARTS, GOALS, expert="odrmstar", eps=2.0, time_limit=5.0)[1]
    assert eps["expert"].startswith("odrmstar")


@pytest.mark.parametrize("kwargs, names", [
    (dict(grid="..x.."), "grid"),
    (dict(grid=np.zeros((2, 2, 2))), "grid"),
    (dict(starts=[(0, 0, 1)]), "starts"),
    (dict(starts=[(0, 0)], goals=[(4, 7), (0, 0)]), "starts / goals"),
    (dict(goals=[(4, 7), (0, 0), (0, 4), (1, 1)]), "goals"),  # (1, 1) is a wall
    (dict(goals=[(4, 7), (0, 0), (0, 4), (9, 9)]), "goals"),  # off the grid
    (dict(goals=[(4, 7), (0, 0), (0, 4), (0, 0)]), "starts / goals"),  # two agents, one goal
    (dict(expert="astar"), "expert"),
    (dict(expert="cbs", nonsense=1), "expert"),
    (dict(expert="odrmstar", eps=0.5), "expert"),
    (dict(time_limit=-1.0), "time_limit"),
    (dict(work_limit=0), "work_limit"),
    (dict(work_limit=1.5), "work_limit"),
])
def test_bad_arguments_raise_value_errors_that_name_them(kwargs, names):
    args = dict(grid=MAP, starts=STARTS, goals=GOALS)
    args.update(kwargs)
    with pytest.raises(ValueError, match="^" + names):
        dtzoo.solve(**args)


def test_an_unsolvable_instance_raises_runtime_error():
    # Two agents must swap in a corridor with no room to pass.
    with pytest.raises(RuntimeError):
        dtzoo.solve("....", [(0, 0), (0, 3)], [(0, 3), (0, 0)], expert="lacam-first", time_limit=0.5)
