"""POGEMA's PettingZoo and gymnasium integrations on dtzoo's environment against
POGEMA's own: the same dicts by agent name, the same agents leaving, the same spaces,
and the single agent's episode equal when both action spaces are seeded alike."""
import random

import numpy as np
import pytest

import dtzoo

pogema = pytest.importorskip("pogema")


def config(**kw):
    values = dict(num_agents=6, size=8, density=0.2, seed=5, obs_radius=2, max_episode_steps=24,
                  collision_system="soft", on_target="finish")
    values.update(kw)
    return pogema.GridConfig(**values)


def same(a, b):
    if isinstance(b, dict):
        return isinstance(a, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in b)
    if isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    if isinstance(b, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("on_target", ["finish", "nothing"])
def test_pettingzoo_equals_pogema(on_target):
    """(POGEMA's PettingZoo integration takes the planes only: its dicts fail there.)"""
    gc = config(integration="PettingZoo", on_target=on_target)
    theirs, ours = pogema.pogema_v0(grid_config=gc), dtzoo.pogema_v0(gc)
    assert ours.possible_agents == theirs.possible_agents
    assert ours.observation_space("player_0") == theirs.observation_space("player_0")
    assert ours.action_space("player_0") == theirs.action_space("player_0")
    assert same(ours.reset(), theirs.reset())
    rng, steps = random.Random(1), 0
    while theirs.agents:
        actions = {a: rng.randrange(5) for a in theirs.agents}
        assert same(ours.step(actions), theirs.step(actions)), steps
        assert ours.agents == theirs.agents, steps
        steps += 1
    assert ours.agents == [] and steps > 1


def test_gymnasium_single_agent_equals_pogema():
    gc = config(integration="gymnasium", on_target="nothing", num_agents=4)
    theirs, ours = pogema.pogema_v0(grid_config=gc), dtzoo.pogema_v0(gc)
    assert ours.observation_space == theirs.observation_space and ours.action_space == theirs.action_space
    theirs.action_space.seed(3)
    ours.action_space.seed(3)
    assert same(ours.reset(), theirs.reset())
    for t in range(24):
        step_o, step_t = ours.step(t % 5), theirs.step(t % 5)
        assert all(same(a, b) for a, b in zip(step_o, step_t)), t
        if step_t[2] or step_t[3]:
            break


def test_an_unknown_integration_is_named():
    with pytest.raises(ValueError, match="integration"):
        dtzoo.pogema_v0(collision_system="soft", integration="rllib")
