#!/usr/bin/env python3
"""dtzoo.pogema_v0 beside pogema.pogema_v0, from Python, in one run on one core.

    pip install ./python pogema && python benches/python_env.py [--agents 8 64 256]

Both get the same configuration (soft collisions, on_target 'nothing', 20 % obstacles,
a map of about 4 cells per agent) and the same random joint actions; prints agent-steps
per second of each through POGEMA's API (observations, rewards, flags and infos built
every step) and the ratio; then, with ``--envs E`` (default 16), the same for
``dtzoo.VecEnv`` stepping E copies of the configuration (other seeds) in one call,
with POGEMA's ``float32`` observations and with ``uint8`` ones.
"""
import argparse
import gc
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import pogema

import dtzoo


def rate(make, agents, steps, seed):
    env = make()
    env.reset()
    actions = np.random.default_rng(seed).integers(0, 5, size=(steps, agents)).tolist()
    gc.freeze()  # the action lists are not garbage: keep the collector off them, for both
    started = time.perf_counter()
    for joint in actions:
        _, _, term, trunc, _ = env.step(joint)
        if all(term) or all(trunc):
            env.reset()
    return steps * agents / (time.perf_counter() - started)


def vec_rate(configs, agents, steps, seed, dtype=np.float32):
    env = dtzoo.VecEnv(configs, dtype=dtype)
    env.reset()
    rng = np.random.default_rng(seed)
    actions = [rng.integers(0, 5, size=(len(configs), agents)) for _ in range(steps)]
    started = time.perf_counter()
    for joint in actions:
        env.step(joint)
    return steps * agents * len(configs) / (time.perf_counter() - started)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agents", type=int, nargs="+", default=[8, 64, 256])
    ap.add_argument("--agent-steps", type=int, default=400_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--envs", type=int, default=16)
    a = ap.parse_args()
    for n in a.agents:
        size = max(16, int((4 * n) ** 0.5))
        config = pogema.GridConfig(size=size, density=0.2, num_agents=n, seed=a.seed, obs_radius=5,
                               max_episode_steps=10**9, on_target="nothing", collision_system="soft")
        steps = max(10, a.agent_steps // n)
        theirs = rate(lambda: pogema.pogema_v0(grid_config=config), n, max(10, steps // 20), a.seed)
        ours = rate(lambda: dtzoo.pogema_v0(config), n, steps, a.seed)
        configs = [pogema.GridConfig(**{**config.dict(), "seed": a.seed + i}) for i in range(a.envs)]
        vec = vec_rate(configs, n, max(10, steps // a.envs), a.seed)
        vec_bytes = vec_rate(configs, n, max(10, steps // a.envs), a.seed, np.uint8)
        print(json.dumps({"agents": n, "size": size, "pogema_agent_steps_per_s": round(theirs),
                          "dtzoo_agent_steps_per_s": round(ours), "ratio": round(ours / theirs, 1),
                          "envs": a.envs, "vec_agent_steps_per_s": round(vec), "vec_ratio": round(vec / theirs, 1),
                          "vec_uint8_agent_steps_per_s": round(vec_bytes), "vec_uint8_ratio": round(vec_bytes / theirs, 1)}),
              flush=True)


if __name__ == "__main__":
    main()
