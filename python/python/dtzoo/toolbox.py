"""dtzoo's agents in pogema-toolbox: ``dtzoo.toolbox.register()`` once, then the
toolbox's own evaluator runs them by name, with an algorithm entry such as::

    algorithms:
      dtzoo-medium:
        name: dtzoo
        model: medium
        preset: decentralised      # optional: the card's recommended one
        flags: {sample: true}      # optional: dtzoo eval's acting flags

The environment must be POGEMA's ``observation_type: MAPF`` with
``collision_system: soft`` and ``on_target: nothing``: the rules dtzoo's agents play.
"""
from typing import Optional

from gymnasium import Wrapper
from pogema_toolbox.algorithm_config import AlgoBase
from pogema_toolbox.registry import ToolboxRegistry

from .agent import Agent


class AgentConfig(AlgoBase):
    """An algorithm entry for dtzoo's agents; one process on the CPU by default."""

    name: str = "dtzoo"
    model: str = "medium"
    preset: Optional[str] = None
    flags: dict = {}
    data_dir: Optional[str] = None
    num_process: int = 1
    device: str = "cpu"
    parallel_backend: str = "sequential"
    preprocessing: Optional[str] = "dtzoo"


class EpisodeLength(Wrapper):
    """Tells the agents each episode's length, and refuses rules they do not play."""

    def __init__(self, env, config=None):
        super().__init__(env)

    def _check(self):
        c = self.env.unwrapped.grid_config
        wrong = [
            f"{field}={getattr(c, field)!r} (needs {want!r})"
            for field, want in (("collision_system", "soft"), ("on_target", "nothing"), ("observation_type", "MAPF"))
            if getattr(c, field) != want
        ]
        if wrong:
            raise ValueError(f"environment: {', '.join(wrong)}: dtzoo's agents play POGEMA's soft MAPF rules")
        return c.max_episode_steps

    def _tell(self, observations):
        steps = self._check()
        for o in observations:
            o["max_episode_steps"] = steps
        return observations

    def reset(self, **kwargs):
        observations, infos = self.env.reset(**kwargs)
        return self._tell(observations), infos

    def step(self, actions):
        observations, *rest = self.env.step(actions)
        return (self._tell(observations), *rest)


def _make(config):
    return Agent(config.model, config.preset, data_dir=config.data_dir, **config.flags)


def register(name="dtzoo"):
    """Registers dtzoo's agents with pogema-toolbox as the algorithm ``name``."""
    ToolboxRegistry.register_algorithm(name, _make, AgentConfig, EpisodeLength)
