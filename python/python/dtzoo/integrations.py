"""POGEMA's integrations on dtzoo's environment: ``integration="PettingZoo"`` (a
parallel environment, agents by name) and ``integration="gymnasium"`` (one agent, the
others acting at random), as ``pogema.pogema_v0`` gives them."""
import numpy as np


def spaces(grid_config):
    """POGEMA's observation and action spaces for the configuration (gymnasium's)."""
    import gymnasium

    f = 2 * grid_config.obs_radius + 1
    box = gymnasium.spaces.Box
    if grid_config.observation_type == "default":
        observation = box(-1.0, 1.0, shape=(3, f, f))
    else:
        observation = gymnasium.spaces.Dict(
            obstacles=box(0.0, 1.0, shape=(f, f)),
            agents=box(0.0, 1.0, shape=(f, f)),
            xy=box(low=-1024, high=1024, shape=(2,), dtype=int),
            target_xy=box(low=-1024, high=1024, shape=(2,), dtype=int),
        )
    return observation, gymnasium.spaces.Discrete(5)


class ParallelEnv:
    """PettingZoo's parallel API over :class:`dtzoo.PogemaEnv`: observations, rewards,
    flags and infos as dicts by agent name (``player_0`` ...); an agent leaves
    ``agents`` when it is no longer on the grid or the episode is over."""

    metadata = {"render_modes": ["ansi"], "name": "pogema"}

    def __init__(self, env):
        self.pogema = env
        self.possible_agents = [f"player_{i}" for i in range(env.get_num_agents())]
        self.agent_name_mapping = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents = None
        self.render_mode = "ansi"

    def observation_space(self, agent):
        assert agent in self.agent_name_mapping, agent
        return self.pogema.observation_space

    def action_space(self, agent):
        assert agent in self.agent_name_mapping, agent
        return self.pogema.action_space

    def _named(self, values, cast=None):
        index = self.agent_name_mapping
        return {a: cast(values[index[a]]) if cast else values[index[a]] for a in self.agents}

    def reset(self, seed=None, options=None):
        observations, infos = self.pogema.reset(seed=seed, options=options)
        self.agents = self.possible_agents[:]
        return self._named(observations, _float32), self._named(infos)

    def step(self, actions):
        joint = [actions.get(a, 0) for a in self.possible_agents]
        observations, rewards, terminated, truncated, infos = self.pogema.step(joint)
        out = (self._named(observations, _float32), self._named(rewards), self._named(terminated),
               self._named(truncated), self._named(infos))
        over = all(terminated) or all(truncated)
        self.agents = [a for a in self.agents if not over and infos[self.agent_name_mapping[a]]["is_active"]]
        return out

    @property
    def unwrapped(self):
        return self

    def close(self):
        pass


def _float32(observation):
    """POGEMA's PettingZoo observations are float32 arrays (its dicts left as they are)."""
    return observation.astype(np.float32) if isinstance(observation, np.ndarray) else observation


class SingleAgentEnv:
    """gymnasium's single-agent API over :class:`dtzoo.PogemaEnv`: agent 0 is played,
    every other agent takes ``action_space.sample()`` each step."""

    def __init__(self, env):
        self.env = env
        self.observation_space, self.action_space = env.observation_space, env.action_space

    def reset(self, seed=None, options=None):
        observations, infos = self.env.reset(seed=seed, options=options)
        return observations[0], infos[0]

    def step(self, action):
        others = [self.action_space.sample() for _ in range(self.env.get_num_agents() - 1)]
        observations, rewards, terminated, truncated, infos = self.env.step([action] + others)
        return observations[0], rewards[0], terminated[0], truncated[0], infos[0]

    def __getattr__(self, name):
        return getattr(self.env, name)
