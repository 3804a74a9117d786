"""A zoo model's agents acting on POGEMA's observations (see :class:`Agent`)."""
import numpy as np

from . import _dtzoo
from ._common import data_dir as _data_dir, option_value

# What the agents need of each observation: POGEMA's ``observation_type="MAPF"``.
_GLOBAL = ("obstacles", "global_obstacles", "global_xy", "global_target_xy")


class Agent:
    """A zoo model (``"medium"``, ``dtzoo zoo list`` names them) or a checkpoint folder
    acting as ``dtzoo eval`` makes it act: its card's ``preset`` (None: the recommended
    one) with ``dtzoo eval``'s acting flags as keywords over it
    (``Agent("medium", preset="paper", sample=True, seed=3)``).

    ``act(observations)`` takes POGEMA's observations of ``observation_type="MAPF"``
    (each agent's dict with ``global_obstacles``, ``global_xy``, ``global_target_xy``)
    and returns the agents' actions; ``reset_states()`` begins the next episode. Each
    step checks that the environment moved the agents as POGEMA's soft rules do
    (``collision_system="soft"``, ``on_target="nothing"``), and raises ``ValueError``
    where it did not. ``max_episode_steps`` is the episode's length the agents are told
    where an observation does not carry it (pogema-toolbox's preprocessing adds it:
    :func:`dtzoo.toolbox.register`).
    """

    def __init__(self, model="medium", preset=None, *, max_episode_steps=128, data_dir=None, **flags):
        argv = []
        for name, value in flags.items():
            argv += [f"--{name.replace('_', '-')}", option_value(value)]
        self._agent = _dtzoo.Agent(model, preset, argv, _data_dir(data_dir))
        self.max_episode_steps = max_episode_steps
        self._begun = False

    @property
    def label(self):
        """The preset and flags it plays, as ``dtzoo runs`` labels a run."""
        return self._agent.label

    def reset_states(self):
        """Forget the episode: the next ``act`` begins another."""
        self._begun = False

    def act(self, observations):
        if len(observations) == 0:
            raise ValueError("observations: none given")
        missing = [k for k in _GLOBAL if k not in observations[0]]
        if missing:
            raise ValueError(
                f"observations: no {', '.join(missing)}; the agents read POGEMA's "
                "observation_type='MAPF' (GridConfig(observation_type='MAPF'))"
            )
        r = np.asarray(observations[0]["obstacles"]).shape[0] // 2
        positions = [(int(x) - r, int(y) - r) for x, y in (o["global_xy"] for o in observations)]
        if not self._begun:
            self._begin(observations, r, positions)
        try:
            return self._agent.act(positions)
        except ValueError as e:
            raise ValueError(f"{e} (a new episode begins after reset_states())") from None

    def _begin(self, observations, r, starts):
        g = np.asarray(observations[0]["global_obstacles"])
        grid = (g[r : g.shape[0] - r, r : g.shape[1] - r] != 0).astype(np.uint8)
        goals = [(int(x) - r, int(y) - r) for x, y in (o["global_target_xy"] for o in observations)]
        steps = int(observations[0].get("max_episode_steps", self.max_episode_steps))
        self._agent.begin(grid, starts, goals, steps)
        self._begun = True
