"""dtzoo.Agent: pogema-toolbox's own evaluator runs dtzoo's agents on POGEMA's benchmark
maps and gets what `dtzoo eval` gets, episode for episode; on POGEMA itself the agents
play to the end; bad input and other rules raise ValueError naming what is wrong."""
import os
import sqlite3
import subprocess
from pathlib import Path

import pytest
import yaml
from pogema import GridConfig, pogema_v0

import dtzoo

ROOT = Path(__file__).resolve().parents[2]
DTZOO = os.environ.get("DTZOO_BIN", str(ROOT / "target" / "release" / "dtzoo"))
MAPS = ["validation-random-seed-000", "validation-random-seed-001"]
AGENTS = [8, 16]


def dtzoo_eval(data_dir):
    """`dtzoo eval`'s episodes of medium on the same maps and counts: (map, agents) ->
    (CSR, SoC, makespan)."""
    suite = f"pogema-random:{len(MAPS)}:a{','.join(map(str, AGENTS))}"
    subprocess.run(
        [DTZOO, "eval", "--model", "medium", "--suite", suite, "--data-dir", str(data_dir), "--json"],
        check=True,
        capture_output=True,
    )
    rows = sqlite3.connect(data_dir / "runs.db").execute("SELECT instance, agents, csr, soc, makespan FROM episodes")
    return {(i.rsplit("-a", 1)[0], a): (csr, soc, makespan) for i, a, csr, soc, makespan in rows}


def toolbox_eval():
    """pogema-toolbox's evaluator on the same, with dtzoo's agents registered in it."""
    from pogema_toolbox.create_env import Environment, create_env_base
    from pogema_toolbox.evaluator import evaluation
    from pogema_toolbox.registry import ToolboxRegistry

    import dtzoo.toolbox

    maps = yaml.safe_load((ROOT / "datasets/pogema/random-maps.yaml").read_text())
    ToolboxRegistry.setup_logger("WARNING")
    ToolboxRegistry.register_maps({m: maps[m] for m in MAPS})
    ToolboxRegistry.register_env("Environment", create_env_base, Environment)
    dtzoo.toolbox.register()
    config = {
        "environment": {
            "name": "Environment",
            "on_target": "nothing",
            "max_episode_steps": 128,
            "observation_type": "MAPF",
            "collision_system": "soft",
            "seed": 0,
            "num_agents": {"grid_search": AGENTS},
            "map_name": {"grid_search": MAPS},
        },
        "algorithms": {"dtzoo-medium": {"name": "dtzoo", "model": "medium"}},
    }
    results = evaluation(config)
    return {
        (r["env_grid_search"]["map_name"], r["env_grid_search"]["num_agents"]): (
            r["metrics"]["CSR"],
            r["metrics"]["SoC"],
            r["metrics"]["makespan"],
        )
        for r in results
    }


def test_the_toolbox_evaluator_gets_what_dtzoo_eval_gets(tmp_path):
    ours = dtzoo_eval(tmp_path)
    theirs = toolbox_eval()
    assert len(ours) == len(MAPS) * len(AGENTS)
    assert theirs == ours


def mapf_env(**overrides):
    values = dict(num_agents=8, size=12, density=0.3, seed=3, obs_radius=5, observation_type="MAPF",
                  collision_system="soft", on_target="nothing", max_episode_steps=64)
    values.update(overrides)
    return pogema_v0(grid_config=GridConfig(**values))


def play(env, agent):
    obs, _ = env.reset()
    agent.reset_states()
    while True:
        obs, _, terminated, truncated, infos = env.step(agent.act(obs))
        if all(terminated) or all(truncated):
            return infos[0]["metrics"]


def test_the_agents_play_pogema_to_the_end_and_again():
    agent = dtzoo.Agent("medium", preset="paper", sample=True, seed=2)
    assert agent.label == "paper, --sample true, --seed 2"
    env = mapf_env(max_episode_steps=48)
    first = play(env, agent)
    assert 0 < first["ep_length"] <= 48
    assert play(env, agent) == first, "the same episode and seed play alike"


def test_the_agents_play_dtzoo_s_environment_as_pogema_s():
    config = dict(num_agents=24, size=16, density=0.3, seed=11, obs_radius=5, observation_type="MAPF",
                  collision_system="soft", on_target="nothing", max_episode_steps=64)
    agent = dtzoo.Agent("medium")
    theirs = play(pogema_v0(grid_config=GridConfig(**config)), agent)
    ours = play(dtzoo.pogema_v0(**config), agent)
    assert ours == theirs


def test_an_episode_not_begun_anew_is_named():
    env, agent = mapf_env(), dtzoo.Agent("medium")
    play(env, agent)
    obs, _ = env.reset()
    with pytest.raises(ValueError, match="reset_states"):
        agent.act(obs)


def test_bad_input_raises_value_error_naming_it():
    with pytest.raises(ValueError, match="no-such-model"):
        dtzoo.Agent("no-such-model")
    with pytest.raises(ValueError, match="no-such-preset"):
        dtzoo.Agent("medium", preset="no-such-preset")
    with pytest.raises(ValueError, match="unstick-at"):
        dtzoo.Agent("medium", unstick_at=3)
    with pytest.raises(ValueError, match="temperature"):
        dtzoo.Agent("medium", temperature="hot")
    obs, _ = mapf_env(observation_type="default").reset()
    with pytest.raises(ValueError, match="observation_type='MAPF'"):
        dtzoo.Agent("medium").act(obs)
    with pytest.raises(ValueError, match="observations: none"):
        dtzoo.Agent("medium").act([])


def test_other_rules_are_refused():
    """An environment of other rules is named before or as it moves an agent otherwise."""
    from dtzoo.toolbox import EpisodeLength

    with pytest.raises(ValueError, match="on_target='finish'"):
        EpisodeLength(mapf_env(on_target="finish")).reset()
    # An agent told to stand on another's cell: POGEMA's priority rule lets it move.
    agent = dtzoo.Agent("medium")
    obs, _ = mapf_env(collision_system="priority", num_agents=24, density=0.1, size=8).reset()
    agent.act(obs)
    moved = [dict(o) for o in obs]
    x, y = moved[0]["global_xy"]
    moved[0]["global_xy"] = (x, y + 1) if (x, y + 1) != moved[1]["global_xy"] else (x + 1, y)
    with pytest.raises(ValueError, match="soft"):
        agent.act(moved)
