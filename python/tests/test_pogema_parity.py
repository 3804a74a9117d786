"""dtzoo.pogema_v0 against pogema.pogema_v0 itself: observations, rewards, flags, infos
and metrics equal at every step, on random configurations and action sequences."""
import os
import random

import numpy as np
import pytest

import dtzoo

pogema = pytest.importorskip("pogema")

CASES = int(os.environ.get("DTZOO_PARITY_CASES", "500"))
MOVES = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)]


def configs(count):
    """Random POGEMA configurations that POGEMA can place (it refuses some)."""
    rng = random.Random(20261224)
    made = 0
    while made < count:
        size = rng.randint(3, 20)
        density = rng.choice([0.0, 0.1, 0.2, 0.3, 0.4])
        free = int(size * size * (1 - density))
        gc = pogema.GridConfig(
            size=size, density=density, seed=rng.randrange(10**6),
            num_agents=rng.randint(1, max(1, min(24, free // 3))),
            obs_radius=rng.randint(1, 5), max_episode_steps=rng.randint(4, 48),
            on_target=rng.choice(["nothing", "finish"]), collision_system="soft",
            observation_type=rng.choice(["default", "default", "POMAPF", "MAPF"]),
        )
        try:
            pogema.pogema_v0(grid_config=gc).reset()
        except (OverflowError, IndexError):
            continue
        made += 1
        yield gc, rng.random()


def greedy(env, rng, noise):
    """Mostly towards each agent's target, else at random (from POGEMA's own state)."""
    actions = []
    for (x, y), (fx, fy) in zip(env.grid.positions_xy, env.grid.finishes_xy):
        if rng.random() < noise:
            actions.append(rng.randrange(5))
            continue
        toward = [a for a, (dx, dy) in enumerate(MOVES)
                  if a and abs(x + dx - fx) + abs(y + dy - fy) < abs(x - fx) + abs(y - fy)]
        actions.append(rng.choice(toward) if toward else 0)
    return actions


def same_types(a, b):
    """Equal and of the same types all the way down (1 and 1.0 are not the same)."""
    if isinstance(b, dict):
        return isinstance(a, dict) and a.keys() == b.keys() and all(same_types(a[k], b[k]) for k in b)
    if isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    if isinstance(b, tuple):
        return type(a) is tuple and len(a) == len(b) and all(same_types(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def assert_same(ours, theirs, where):
    assert len(ours) == len(theirs), where
    for i, (a, b) in enumerate(zip(ours, theirs)):
        if isinstance(b, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape, f"{where}, agent {i}"
            assert np.array_equal(a, b), f"{where}, agent {i}"
        else:
            assert same_types(a, b), f"{where}, agent {i}: {a!r} != {b!r}"


@pytest.mark.parametrize("case", range(CASES))
def test_every_step_equals_pogema(case, _cases=list(configs(CASES))):
    gc, noise = _cases[case]
    theirs, ours = pogema.pogema_v0(grid_config=gc), dtzoo.pogema_v0(gc)
    obs_t, info_t = theirs.reset()
    obs_o, info_o = ours.reset()
    assert_same(obs_o, obs_t, "reset observations")
    assert_same(info_o, info_t, "reset infos")
    rng = random.Random(case)
    for t in range(gc.max_episode_steps):
        actions = greedy(theirs.unwrapped, rng, noise)
        step_t = theirs.step(actions)
        step_o = ours.step(actions)
        for name, a, b in zip(["observations", "rewards", "terminated", "truncated", "infos"], step_o, step_t):
            assert_same(a, b, f"step {t}, {name}")
        if all(step_t[2]) or all(step_t[3]):
            assert "metrics" in step_o[4][0]
            break


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="collision_system"):
        dtzoo.pogema_v0(dtzoo.GridConfig(collision_system="priority"))
    with pytest.raises(ValueError, match="on_target"):
        dtzoo.pogema_v0(collision_system="soft", on_target="restart")
    with pytest.raises(ValueError, match="observation_type"):
        dtzoo.pogema_v0(collision_system="soft", observation_type="global")
    with pytest.raises(TypeError, match="grid_config"):
        dtzoo.pogema_v0(collision_system="soft", colour="red")
    env = dtzoo.pogema_v0(collision_system="soft", num_agents=2, seed=3)
    env.reset()
    with pytest.raises(ValueError, match="actions"):
        env.step([0])
    with pytest.raises(ValueError, match="actions"):
        env.step([0, 7])
    with pytest.raises(ValueError, match="num_agents"):
        dtzoo.pogema_v0(collision_system="soft", size=2, density=0.0, num_agents=9, seed=0).reset()
    with pytest.raises(ValueError, match="targets_xy"):
        dtzoo.pogema_v0(collision_system="soft", map="...", agents_xy=[(0, 0), (0, 0)],
                        targets_xy=[(0, 1), (0, 2)], num_agents=2).reset()
    with pytest.raises(ValueError, match="map"):
        dtzoo.pogema_v0(collision_system="soft", map="..x").reset()
