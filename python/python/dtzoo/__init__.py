"""dtzoo from Python.

``dtzoo.pogema_v0(grid_config)`` is POGEMA 1.4's ``pogema.pogema_v0`` for its soft
collision system: the same map, placement, observations, rewards, flags and metrics
for the same configuration, from dtzoo's simulator::

    import dtzoo
    env = dtzoo.pogema_v0(dtzoo.GridConfig(num_agents=8, size=16, density=0.3, seed=1,
                                           collision_system="soft", on_target="nothing"))
    obs, infos = env.reset()
    obs, rewards, terminated, truncated, infos = env.step([0] * 8)

``grid_config`` may be POGEMA's own ``GridConfig``, this module's, a dict or keywords.

``dtzoo.solve(grid, starts, goals, expert="lacam")`` plans with one of dtzoo's experts
(LaCAM, CBS, ODrM*) and returns the paths as a numpy array with the solver's figures.

``dtzoo.Batches(variant, store)`` reads a trajectory store as ``dtzoo train`` does:
``batches.batch(step)`` is that step's batch (numpy arrays: ``observations [B, K, P,
F, F]``, ``actions``, ``returns_to_go``, ``timesteps``, ``mask [B, K]``), in the run's
own seeded order, so a PyTorch model trains on the same data.

``dtzoo.Agent("medium")`` is a zoo model's agents acting on POGEMA's observations
(``observation_type="MAPF"``) as ``dtzoo eval`` makes them act;
``dtzoo.toolbox.register()`` makes it an algorithm of pogema-toolbox's evaluator.
"""
from dataclasses import dataclass, fields
import os
import random
from typing import Optional, Sequence

import numpy as np

from . import _dtzoo
from ._common import data_dir as _data_dir, option_value
from .agent import Agent

__all__ = ["Agent", "Batches", "GridConfig", "PogemaEnv", "VecEnv", "episodes", "pogema_v0", "runs", "solve"]

Batches = _dtzoo.Batches


@dataclass
class GridConfig:
    """The fields of POGEMA's ``GridConfig`` that dtzoo's environment reads, with
    POGEMA's defaults (its collision system, ``priority``, is not dtzoo's: say
    ``collision_system="soft"``)."""

    num_agents: int = 1
    size: int = 8
    width: Optional[int] = None
    height: Optional[int] = None
    density: float = 0.3
    obs_radius: int = 5
    max_episode_steps: int = 64
    seed: Optional[int] = None
    on_target: str = "finish"
    collision_system: str = "priority"
    map: Optional[object] = None
    agents_xy: Optional[Sequence] = None
    targets_xy: Optional[Sequence] = None
    empty_outside: bool = True
    observation_type: str = "default"
    integration: Optional[str] = None


def _config(grid_config, overrides):
    """A GridConfig from POGEMA's, this module's, a dict, and keyword overrides."""
    names = [f.name for f in fields(GridConfig)]
    if grid_config is None:
        values = {}
    elif isinstance(grid_config, dict):
        values = dict(grid_config)
    else:
        values = {k: getattr(grid_config, k) for k in names if hasattr(grid_config, k)}
    values.update(overrides)
    if values.get("map") is not None:  # POGEMA's own config has already parsed it
        values.pop("size", None), values.pop("width", None), values.pop("height", None)
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise TypeError(f"grid_config: unknown field(s) {', '.join(unknown)}")
    return GridConfig(**values)


def _obstacles(c):
    """The map as a [height, width] uint8 array: given, or POGEMA's random one."""
    if c.map is None:
        height, width = c.height or c.size, c.width or c.size
        return _dtzoo.random_grid(height, width, float(c.density), c.seed)
    return _grid(c.map, "map")


def _grid(grid, name):
    """POGEMA's map string ('.' free, '#' obstacle, one row a line), or a 2-D array or
    list of lists (nonzero: obstacle), as a [height, width] uint8 array."""
    if isinstance(grid, str):
        rows = [r for r in (line.strip() for line in grid.split("\n")) if r]
        unknown = {ch for r in rows for ch in r} - set(".#")
        if unknown:
            raise ValueError(f"{name}: cells {''.join(sorted(unknown))!r} (only '.' free and '#' obstacle)")
        grid = [[ch == "#" for ch in r] for r in rows]
    a = np.asarray(grid)
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"{name}: a 2-D grid is needed, got shape {a.shape}")
    return (a != 0).astype(np.uint8)


def _cells(cells, name):
    """(row, col) pairs from a list of pairs or an [n, 2] array."""
    a = np.asarray(cells)
    if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] == 0:
        raise ValueError(f"{name}: (row, col) cells are needed, an [agents, 2] array; got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.integer) or a.min() < 0 or a.max() > 65535:
        raise ValueError(f"{name}: cells are whole numbers in 0..=65535")
    return [(int(r), int(c)) for r, c in a]


def solve(grid, starts, goals, expert="lacam", time_limit=1.0, work_limit=None, **options):
    """A plan for the agents at ``starts`` to reach ``goals`` on ``grid``, by one of
    dtzoo's experts, checked by dtzoo's validator before it is returned.

    ``grid``: POGEMA's map string or a 2-D array (nonzero: obstacle); ``starts``,
    ``goals``: ``(row, col)`` cells. ``expert``: ``"lacam"`` (anytime), ``"lacam-first"``,
    ``"cbs"``, ``"odrmstar"``, or ``"cmd:/path/to/solver"``; its options as keywords
    (``dtzoo expert list`` names them), e.g. ``solve(g, s, t, "odrmstar", eps=1.5)``.
    ``time_limit`` in seconds; ``work_limit`` (budget checks) makes the plan the same on
    every machine, the time limit then its safety net.

    Returns ``(paths, info)``: ``paths`` an ``[agents, T + 1, 2]`` int64 array of cells
    (each path held at its last cell to the longest), ``info`` the expert's name,
    ``soc``, ``makespan``, ``runtime_ms``, ``work`` and ``stopped_by_time``. A plan the
    expert cannot find within its budget raises ``RuntimeError``; bad arguments raise
    ``ValueError`` naming the argument.
    """
    obstacles = _grid(grid, "grid")
    starts, goals = _cells(starts, "starts"), _cells(goals, "goals")
    if len(starts) != len(goals):
        raise ValueError(f"starts / goals: {len(starts)} starts and {len(goals)} goals")
    for name, cells in (("starts", starts), ("goals", goals)):
        for r, c in cells:
            if r >= obstacles.shape[0] or c >= obstacles.shape[1]:
                raise ValueError(f"{name}: ({r}, {c}) is off the {obstacles.shape[0]} x {obstacles.shape[1]} grid")
            if obstacles[r, c]:
                raise ValueError(f"{name}: ({r}, {c}) is an obstacle")
    if not isinstance(expert, str) or not expert:
        raise ValueError(f"expert: {expert!r} is not an expert's name")
    if options:
        if ":" in expert:
            raise ValueError("expert: give options either in its name or as keywords, not both")
        expert += ":" + ",".join(f"{k}={option_value(v)}" for k, v in options.items())
    if work_limit is not None and (isinstance(work_limit, bool) or not isinstance(work_limit, int)):
        raise ValueError(f"work_limit: {work_limit!r} is not a whole number")
    return _dtzoo.solve(obstacles, starts, goals, expert, float(time_limit), work_limit)


def _runs_db(given):
    return os.path.join(_data_dir(given), "runs.db")


def runs(data_dir=None):
    """The run store's runs as a table (a dict of columns; ``pandas.DataFrame(runs())``):
    ``id``, ``model``, ``variant``, ``suite``, ``acting`` (the preset and its flags, as
    ``dtzoo runs`` labels them), ``status``, ``episodes``, ``seconds``, ``created``, ...
    ``data_dir``: the data folder (``$DTZOO_DATA``, else ``data``)."""
    return _dtzoo.runs_table(_runs_db(data_dir))


def episodes(run, data_dir=None):
    """Run ``run``'s episodes as a table (a dict of columns): ``episode`` (its index in
    the suite), ``instance``, ``agents``, ``width``, ``height``, ``density``, ``changed``
    (goal changes), POGEMA's metrics (``CSR``, ``ISR``, ``SoC``, ``makespan``,
    ``ep_length``, ...) and the LLM's counts."""
    if isinstance(run, bool) or not isinstance(run, int):
        raise ValueError(f"run: {run!r} is not a run's id")
    return _dtzoo.episodes_table(_runs_db(data_dir), run)


class PogemaEnv:
    """POGEMA 1.4's environment (``on_target`` "nothing" or "finish", soft collisions)
    on dtzoo's simulator. Observations are ``float32`` arrays of shape
    ``(3, 2r + 1, 2r + 1)``: obstacles, agents, the agent's target."""

    def __init__(self, grid_config=None, **overrides):
        c = _config(grid_config, overrides)
        if c.collision_system != "soft":
            raise ValueError(f"collision_system: {c.collision_system!r}; dtzoo plays POGEMA's 'soft' rules only")
        if c.on_target not in ("nothing", "finish"):
            raise ValueError(f"on_target: {c.on_target!r} (nothing, finish)")
        if not c.empty_outside:
            raise ValueError("empty_outside: False (random obstacles outside the map) is not supported")
        if c.observation_type not in ("default", "POMAPF", "MAPF"):
            raise ValueError(f"observation_type: {c.observation_type!r} (default, POMAPF, MAPF)")
        if c.integration not in (None, "PettingZoo", "gymnasium"):
            raise ValueError(f"integration: {c.integration!r} (None, 'PettingZoo', 'gymnasium')")
        if c.num_agents is None or c.num_agents < 1:
            raise ValueError(f"num_agents: {c.num_agents!r}; at least 1")
        self.grid_config = c
        self._world = None

    def _make(self):
        c = self.grid_config
        # POGEMA draws a fresh episode when no seed is given; so does this one.
        if c.seed is None:
            c = _config(c, {"seed": random.randrange(2**63)})
        obstacles = _obstacles(c)
        if c.agents_xy is not None and c.targets_xy is not None:
            starts = [tuple(p) for p in c.agents_xy][: c.num_agents]
            goals = [tuple(p) for p in c.targets_xy][: c.num_agents]
            if len(starts) < c.num_agents or len(goals) < c.num_agents:
                raise ValueError(f"agents_xy / targets_xy: fewer than num_agents = {c.num_agents}")
            for r, col in starts + goals:  # POGEMA clears a start's or goal's cell
                obstacles[r, col] = 0
        else:
            starts, goals = _dtzoo.placement(obstacles, c.num_agents, c.seed)
        self._episode = _Episode(obstacles, starts, goals, c.obs_radius)
        return _dtzoo.PogemaWorld(obstacles, starts, goals, c.max_episode_steps, c.on_target, c.obs_radius)

    def _observations(self, obs):
        """POGEMA's observations of the configuration's ``observation_type``."""
        kind = self.grid_config.observation_type
        if kind == "default":
            return list(obs)
        return self._episode.dicts(obs, self._world.positions(), kind == "MAPF")

    def reset(self, seed=None, options=None):
        """A new episode of the configuration (POGEMA ignores ``seed`` here too: its
        episode comes from ``grid_config.seed``)."""
        self._world = self._make()
        obs = self._world.reset()
        return self._observations(obs), [{"is_active": True} for _ in range(len(obs))]

    def step(self, actions):
        if self._world is None:
            raise RuntimeError("call reset() before step()")
        obs, rewards, terminated, truncated, active, metrics = self._world.step(actions)
        n = len(obs)
        infos = [{"is_active": a} for a in active.tolist()]
        if metrics is not None:
            infos[0]["metrics"] = metrics
        return self._observations(obs), rewards.tolist(), terminated.tolist(), [truncated] * n, infos

    def get_num_agents(self):
        return self.grid_config.num_agents

    @property
    def observation_space(self):
        """POGEMA's observation space (gymnasium's, so gymnasium must be installed)."""
        return self._spaces()[0]

    @property
    def action_space(self):
        """POGEMA's five actions, ``Discrete(5)``."""
        return self._spaces()[1]

    def _spaces(self):
        if getattr(self, "_made_spaces", None) is None:
            from .integrations import spaces

            self._made_spaces = spaces(self.grid_config)
        return self._made_spaces

    def get_agents_xy(self, ignore_borders=False):
        """The agents' cells; as in POGEMA, counted on its padded grid unless
        ``ignore_borders`` (its border is ``obs_radius`` cells wide)."""
        r = 0 if ignore_borders else self.grid_config.obs_radius
        return [(x + r, y + r) for x, y in self._world.positions()]


class _Episode:
    """What POGEMA's ``POMAPF`` and ``MAPF`` observations add to the planes: cells
    relative to each agent's start, and the whole map on POGEMA's padded grid (the map
    ``obs_radius`` cells in from the edge, walled in by one ring of obstacles, free
    beyond) with the agents' cells on it."""

    def __init__(self, obstacles, starts, goals, r):
        h, w = obstacles.shape
        padded = np.zeros((h + 2 * r, w + 2 * r))
        padded[r - 1, r - 1 : w + r + 1] = padded[h + r, r - 1 : w + r + 1] = 1.0
        padded[r - 1 : h + r + 1, r - 1] = padded[r - 1 : h + r + 1, w + r] = 1.0
        padded[r : h + r, r : w + r] = obstacles
        self.padded, self.r = padded, r
        self.starts = [(int(x), int(y)) for x, y in starts]
        self.goals = [(int(x), int(y)) for x, y in goals]

    def dicts(self, obs, positions, whole):
        r, padded = self.r, self.padded.copy() if whole else None
        out = []
        for i, ((x, y), (sx, sy), (gx, gy)) in enumerate(zip(positions, self.starts, self.goals)):
            o = {"obstacles": obs[i][0], "agents": obs[i][1], "xy": (x - sx, y - sy), "target_xy": (gx - sx, gy - sy)}
            if whole:
                o.update(global_obstacles=padded, global_xy=(x + r, y + r), global_target_xy=(gx + r, gy + r))
            out.append(o)
        return out


class VecEnv:
    """Many of POGEMA's environments stepped in one call, for the loops where Python's
    per-step overhead is the cost: ``step(actions)`` takes an ``[E, N]`` array and
    returns numpy arrays, ``observations [E, N, 3, F, F]`` (``float32``), ``rewards``,
    ``terminated`` and ``truncated`` ``[E, N]``, and ``infos``.

    Every configuration needs one agent count, ``obs_radius``, and the planes
    (``observation_type="default"``). An episode that ends is reset in the same call,
    as gymnasium's vector environments do: its row of observations is then its next
    episode's first, and ``infos["final_observation"][e]`` and
    ``infos["final_info"][e]["metrics"]`` hold how it ended (``infos["_final_info"]``
    says which ended). A configuration whose ``seed`` is ``None`` draws a new episode
    each time, as ``pogema_v0`` does; one with a seed replays it.

    ``dtype=np.uint8`` writes the observations' 0/1 cells as bytes, a quarter of the
    memory that POGEMA's ``float32`` takes (writing them is most of a step's cost).
    """

    def __init__(self, grid_configs, dtype=np.float32):
        if np.dtype(dtype) not in (np.dtype(np.float32), np.dtype(np.uint8)):
            raise ValueError(f"dtype: {np.dtype(dtype)} (float32 or uint8)")
        self._bytes = np.dtype(dtype) == np.dtype(np.uint8)
        self.envs = [PogemaEnv(c) for c in grid_configs]
        if not self.envs:
            raise ValueError("grid_configs: none given")
        if any(env.grid_config.observation_type != "default" for env in self.envs):
            raise ValueError("observation_type: VecEnv gives the planes only ('default')")
        self._worlds = None

    @property
    def num_envs(self):
        return len(self.envs)

    def reset(self, seed=None, options=None):
        """Every environment's next episode; the observations ``[E, N, 3, F, F]``."""
        self._worlds = _dtzoo.PogemaWorlds([env._make() for env in self.envs], self._bytes)
        return self._worlds.reset(), {}

    def step(self, actions):
        if self._worlds is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions)
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"actions: integers are needed, got {a.dtype}")
        obs, rewards, terminated, truncated, ended = self._worlds.step(a.astype(np.int64, copy=False))
        done = np.array([e is not None for e in ended])
        infos = {}
        if done.any():
            final_obs, final_info = np.empty(len(ended), dtype=object), np.empty(len(ended), dtype=object)
            for i, e in enumerate(ended):
                if e is not None:
                    final_obs[i], final_info[i] = e[0], {"metrics": e[1]}
                    if self.envs[i].grid_config.seed is None:
                        obs[i] = self._worlds.replace(i, self.envs[i]._make())
            infos = {"final_observation": final_obs, "_final_observation": done,
                     "final_info": final_info, "_final_info": done}
        truncated = np.repeat(np.array(truncated)[:, None], obs.shape[1], axis=1)
        return obs, rewards, terminated, truncated, infos


def pogema_v0(grid_config=None, **overrides):
    """POGEMA's ``pogema_v0`` on dtzoo's simulator (see :class:`PogemaEnv`); with
    ``integration="PettingZoo"`` or ``"gymnasium"``, POGEMA's wrappers of it."""
    env = PogemaEnv(grid_config, **overrides)
    from . import integrations

    if env.grid_config.integration == "PettingZoo":
        return integrations.ParallelEnv(env)
    if env.grid_config.integration == "gymnasium":
        return integrations.SingleAgentEnv(env)
    return env
