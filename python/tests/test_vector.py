"""dtzoo.VecEnv against POGEMA itself, one pogema_v0 per configuration: the same
observations, rewards and flags at every step, the same metrics and last observations
where an episode ends, and the next episode's start in its row; bad input named."""
import numpy as np
import pytest

import dtzoo

pogema = pytest.importorskip("pogema")


def configs():
    """Configurations of one agent count and radius: maps, densities, lengths differ."""
    return [
        pogema.GridConfig(size=size, density=density, seed=seed, num_agents=6, obs_radius=3,
                          max_episode_steps=steps, on_target=on_target, collision_system="soft")
        for size, density, seed, steps, on_target in [
            (8, 0.2, 1, 12, "nothing"), (12, 0.3, 2, 20, "finish"), (6, 0.0, 3, 9, "nothing"), (10, 0.1, 4, 30, "finish"),
        ]
    ]


def stacked(pogema_obs):
    return np.stack([np.asarray(o) for o in pogema_obs])


def test_every_step_equals_pogema_with_resets_in_place():
    rng = np.random.default_rng(0)
    cs = configs()
    theirs = [pogema.pogema_v0(grid_config=c) for c in cs]
    ours = dtzoo.VecEnv(cs)
    obs, _ = ours.reset()
    assert obs.shape == (4, 6, 3, 7, 7) and obs.dtype == np.float32
    for i, env in enumerate(theirs):
        assert np.array_equal(obs[i], stacked(env.reset()[0]))
    ended = 0
    for t in range(70):
        actions = rng.integers(0, 5, size=(4, 6))
        obs, rewards, terminated, truncated, infos = ours.step(actions)
        for i, env in enumerate(theirs):
            o, r, te, tr, inf = env.step(actions[i].tolist())
            assert np.array_equal(rewards[i], np.array(r, dtype=np.float32)), (t, i)
            assert terminated[i].tolist() == te and truncated[i].tolist() == tr, (t, i)
            if all(te) or all(tr):
                ended += 1
                assert infos["_final_info"][i]
                assert infos["final_info"][i]["metrics"] == inf[0]["metrics"], (t, i)
                assert np.array_equal(infos["final_observation"][i], stacked(o)), (t, i)
                o, _ = env.reset()
            else:
                assert not infos or not infos["_final_info"][i]
            assert np.array_equal(obs[i], stacked(o)), (t, i)
    assert ended >= 8, "every configuration ended at least twice"


def test_bytes_are_the_floats_cell_for_cell():
    cs = [pogema.GridConfig(**{**c.dict(), "obs_radius": 5}) for c in configs()]
    floats, bytes_ = dtzoo.VecEnv(cs), dtzoo.VecEnv(cs, dtype=np.uint8)
    a, _ = floats.reset()
    b, _ = bytes_.reset()
    assert b.dtype == np.uint8 and b.shape == a.shape == (4, 6, 3, 11, 11)
    rng = np.random.default_rng(1)
    for t in range(40):
        actions = rng.integers(0, 5, size=(4, 6))
        a, ra, *_ = floats.step(actions)
        b, rb, *_ = bytes_.step(actions)
        assert np.array_equal(a, b.astype(np.float32)) and np.array_equal(ra, rb), t
    with pytest.raises(ValueError, match="dtype"):
        dtzoo.VecEnv(cs, dtype=np.int32)


def test_a_configuration_without_a_seed_draws_new_episodes():
    c = dtzoo.GridConfig(size=8, density=0.2, seed=None, num_agents=4, obs_radius=2,
                         max_episode_steps=1, collision_system="soft", on_target="nothing")
    env = dtzoo.VecEnv([c])
    first, _ = env.reset()
    starts = [env.step(np.zeros((1, 4), dtype=np.int64))[0].copy() for _ in range(4)]
    assert any(not np.array_equal(first, s) for s in starts)


def test_bad_input_raises_value_error_naming_it():
    cs = configs()
    with pytest.raises(ValueError, match="grid_configs"):
        dtzoo.VecEnv([])
    with pytest.raises(ValueError, match="6 agents"):
        dtzoo.VecEnv([cs[0], dtzoo.GridConfig(num_agents=5, obs_radius=3, seed=1, collision_system="soft")]).reset()
    env = dtzoo.VecEnv(cs)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((4, 6), dtype=np.int64))
    before, _ = env.reset()
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((4, 5), dtype=np.int64))
    bad = np.ones((4, 6), dtype=np.int64)
    bad[3, 2] = 7
    with pytest.raises(ValueError, match="7 is not in"):
        env.step(bad)
    with pytest.raises(ValueError, match="integers"):
        env.step(np.zeros((4, 6)))
    # Nothing moved on a refused step: the next one plays from the start.
    fresh = dtzoo.VecEnv(cs)
    fresh.reset()
    assert np.array_equal(env.step(np.ones((4, 6), dtype=np.int64))[0], fresh.step(np.ones((4, 6), dtype=np.int64))[0])
