#!/usr/bin/env python3
"""dtzoo's simulator against POGEMA itself, in one run, on one core.

    python benches/pogema_ratio.py --dtzoo target/release/dtzoo [--agents 64 --size 20 --density 0.2]

Times POGEMA's step (soft collisions, on_target='nothing'; POGEMA builds every agent's
observation in each step) with random joint actions, then runs
`dtzoo env bench --json` on the same map size, density and agent count, and prints one
JSON object with both rates and the ratio of dtzoo's rate with observations to
POGEMA's. Needs `pip install pogema`.
"""
import argparse
import json
import os
import subprocess
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from pogema import GridConfig, pogema_v0


def pogema_run(agents, size, density, steps, seed):
    """POGEMA's set-up time and its rate with random joint actions, in this process."""
    started = time.perf_counter()
    gc = GridConfig(size=size, density=density, num_agents=agents, seed=seed, max_episode_steps=10**9,
                    obs_radius=5, on_target="nothing", collision_system="soft")
    env = pogema_v0(grid_config=gc)
    env.reset()
    setup = time.perf_counter() - started
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 5, size=(steps, agents)).tolist()
    start = time.perf_counter()
    for joint in actions:
        _, _, term, trunc, _ = env.step(joint)
        if all(term) or all(trunc):
            env.reset()
    elapsed = time.perf_counter() - start
    return {"agent_steps_per_s": steps * agents / elapsed, "setup_s": setup}


def pogema_rate(agents, size, density, steps, seed):
    return pogema_run(agents, size, density, steps, seed)["agent_steps_per_s"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dtzoo", required=True)
    ap.add_argument("--agents", type=int, default=64)
    ap.add_argument("--size", type=int, default=20)
    ap.add_argument("--density", type=float, default=0.2)
    ap.add_argument("--steps", type=int, default=2000, help="POGEMA steps to time")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    pogema = pogema_rate(a.agents, a.size, a.density, a.steps, a.seed)
    out = subprocess.run([a.dtzoo, "env", "bench", "--agents", str(a.agents), "--size", str(a.size),
                          "--density", str(a.density), "--json"], check=True, capture_output=True, text=True)
    ours = json.loads(out.stdout)
    print(json.dumps({
        "agents": a.agents, "size": a.size, "density": a.density,
        "pogema_agent_steps_per_s": round(pogema),
        "dtzoo_agent_steps_per_s": round(ours["agent_steps_per_s"]),
        "dtzoo_agent_steps_per_s_with_obs": round(ours["agent_steps_per_s_with_obs"]),
        "ratio_with_obs": round(ours["agent_steps_per_s_with_obs"] / pogema, 1),
        "ratio_step_only": round(ours["agent_steps_per_s"] / pogema, 1),
    }, indent=2))


if __name__ == "__main__":
    main()
