#!/usr/bin/env python3
"""dtzoo's simulator against POGEMA 1.4.0 on the built-in suites' own instances: for
some instances of each of POGEMA's suites (warehouse seeds, where an agent's goal may
be its start; MovingAI cuts; puzzles), POGEMA plays a mix of goal-seeking and random
joint actions from its own placement, and `dtzoo env replay` replays them on dtzoo's
export of the same instance. Positions at every step and the final metrics must agree.
Exit 1 on any difference."""
import argparse
import json
import os
import random
import subprocess
import sys
import tempfile

from pogema import GridConfig, pogema_v0

MOVES = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)]
# Episodes checked per suite, spread evenly over its instances in name order (the 24 of
# the warehouse hold two where an agent starts on its goal).
CASES = {
    "warehouse": 24,
    "movingai": 8,
    "puzzles": 24,
    "mazes": 8,
}


def act(rng, pos, goal, greedy):
    if rng.random() > greedy:
        return rng.randrange(5)
    d = [(abs(pos[0] + dr - goal[0]) + abs(pos[1] + dc - goal[1]), rng.random(), a) for a, (dr, dc) in enumerate(MOVES)]
    return min(d)[2]


def play(instance, seed, rng):
    """POGEMA on the instance's own map and placement seed; the actions and its trace."""
    gc = GridConfig(map="\n".join(instance["map"]), num_agents=len(instance["starts"]), seed=seed,
                    max_episode_steps=instance["max_steps"], obs_radius=5, on_target="nothing",
                    collision_system="soft")
    env = pogema_v0(grid_config=gc)
    env.reset()
    starts = [list(map(int, p)) for p in env.get_agents_xy(ignore_borders=True)]
    goals = [tuple(map(int, p)) for p in env.get_targets_xy(ignore_borders=True)]
    if starts != instance["starts"] or [list(g) for g in goals] != instance["goals"]:
        return None, None, None
    greedy = rng.choice([0.5, 0.8, 0.95])
    positions, actions, metrics = [starts], [], {}
    for _ in range(instance["max_steps"]):
        joint = [act(rng, positions[-1][i], goals[i], greedy) for i in range(len(goals))]
        actions.append(joint)
        _, _, term, trunc, info = env.step(joint)
        positions.append([list(map(int, p)) for p in env.get_agents_xy(ignore_borders=True)])
        if all(term) or all(trunc):
            metrics = info[0].get("metrics", {})
            break
    return actions, positions, metrics


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dtzoo", required=True)
    ap.add_argument("--shared", required=True, help="the shared/ folder with benchmarks/pogema")
    a = ap.parse_args()
    passed, problems = 0, []
    rng = random.Random(7)
    with tempfile.TemporaryDirectory() as tmp:
        for suite, count in CASES.items():
            out = os.path.join(tmp, suite)
            subprocess.run([a.dtzoo, "suite", "export", f"pogema-{suite}", "--out", out], check=True,
                           stdout=subprocess.DEVNULL)
            maps = load_maps(os.path.join(a.shared, "benchmarks", "pogema", f"{suite}-maps.yaml"))
            names = sorted(os.listdir(out))
            for name in names[:: max(1, len(names) // count)][:count]:
                path = os.path.join(out, name)
                instance = json.load(open(path))
                stem = name[: -len(".json")].rsplit("-a", 1)[0]
                seed = 0
                if "-s" in stem and stem.rsplit("-s", 1)[1].isdigit():
                    stem, s = stem.rsplit("-s", 1)
                    seed = int(s)
                instance["map"] = maps[stem]
                actions, want, metrics = play(instance, seed, rng)
                if actions is None:
                    problems.append(f"{suite}/{name}: POGEMA places the agents elsewhere")
                    continue
                apath = os.path.join(tmp, "actions.json")
                json.dump({"actions": actions}, open(apath, "w"))
                got = subprocess.run([a.dtzoo, "env", "replay", "--instance", path, "--actions", apath, "--json"],
                                     capture_output=True, text=True, check=True)
                got = json.loads(got.stdout)
                if [[list(p) for p in step] for step in got["positions"]] != want:
                    problems.append(f"{suite}/{name}: positions differ")
                    continue
                bad = [k for k in ("CSR", "ISR", "SoC", "makespan", "ep_length")
                       if k in metrics and abs(float(got["metrics"].get(k, -1e9)) - float(metrics[k])) > 1e-6]
                if bad:
                    problems.append(f"{suite}/{name}: metrics {bad}: {got['metrics']} vs POGEMA {metrics}")
                    continue
                passed += 1
    total = passed + len(problems)
    print(f"POGEMA's suites replayed: {passed} of {total} episodes step for step as POGEMA 1.4.0 plays them")
    for p in problems[:20]:
        print("  " + p, file=sys.stderr)
    sys.exit(0 if not problems and total > 0 else 1)


def load_maps(path):
    """POGEMA's maps.yaml (`"name": |-` then indented rows), with its marks kept."""
    maps, name = {}, None
    for line in open(path):
        line = line.rstrip("\n")
        if line and not line.startswith(" "):
            name = line.split(":")[0].strip().strip('"')
            maps[name] = []
        elif name and line.strip():
            maps[name].append(line.strip())
    return maps


if __name__ == "__main__":
    main()
