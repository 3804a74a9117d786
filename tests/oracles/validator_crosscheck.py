#!/usr/bin/env python3
"""dtzoo's solution validator against ../shared/tools/validate_solution.py.

    python tests/oracles/validator_crosscheck.py --dtzoo target/release/dtzoo [--cases 300]

Makes instances with `dtzoo map gen`, plans them with a small prioritised space-time
BFS (valid plans), then breaks copies of the plans in every way a plan can be wrong
(a jump, a wall, a wrong start or goal, a vertex or swap conflict, a wrong soc or
makespan, a missing path). Both validators judge every candidate; their verdicts
(valid or not) and recomputed costs must agree. Prints 'N agreed, M disagreed'.
"""
import argparse
import json
import os
import random
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.environ.get("DTZOO_SHARED", os.path.join(HERE, "..", "..", "..", "shared"))
sys.path.insert(0, os.path.join(SHARED, "tools"))
import validate_solution  # noqa: E402

MOVES = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)]


def free(grid, r, c):
    return 0 <= r < len(grid) and 0 <= c < len(grid[0]) and grid[r][c] == "."


def plan(inst, horizon):
    """Prioritised planning: each agent avoids the cells and edges of those before it."""
    grid, paths = inst["grid"], []
    for start, goal in zip(map(tuple, inst["starts"]), map(tuple, inst["goals"])):
        at = lambda p, t: p[min(t, len(p) - 1)]
        busy = lambda cell, t: any(at(p, t) == cell for p in paths)
        swap = lambda a, b, t: any(at(p, t - 1) == b and at(p, t) == a for p in paths)
        last_use = max([t for p in paths for t in range(len(p)) if p[t] == goal] + [-1])
        frontier, seen = [(start,)], {(start, 0)}
        found = None
        for t in range(1, horizon):
            nxt = []
            for path in frontier:
                r, c = path[-1]
                for dr, dc in MOVES:
                    q = (r + dr, c + dc)
                    if free(grid, *q) and (q, t) not in seen and not busy(q, t) and not swap(path[-1], q, t):
                        seen.add((q, t))
                        nxt.append(path + (q,))
            frontier = nxt
            done = [p for p in frontier if p[-1] == goal and t > last_use
                    and not any(busy(goal, u) for u in range(t, horizon))]
            if done:
                found = list(done[0])
                break
        if found is None:
            if start == goal and not any(busy(goal, u) for u in range(horizon)):
                found = [start]
            else:
                return None
        paths.append(found)
    return [[list(p) for p in path] for path in paths]


def costs(paths, goals):
    arrivals = [validate_solution.arrival([tuple(p) for p in path], tuple(g)) for path, g in zip(paths, goals)]
    return sum(arrivals), max(arrivals)


def broken(rng, inst, paths):
    """A copy of a valid plan with one thing wrong (or nothing, kind 'none')."""
    paths = json.loads(json.dumps(paths))
    kind = rng.choice(["none", "jump", "wall", "start", "goal", "collide", "soc", "makespan", "missing", "pad"])
    i = rng.randrange(len(paths))
    grid = inst["grid"]
    if kind == "jump" and len(paths[i]) > 2:
        t = rng.randrange(1, len(paths[i]) - 1)
        paths[i][t] = [paths[i][t][0] + 2, paths[i][t][1]]
    elif kind == "wall":
        walls = [[r, c] for r in range(len(grid)) for c in range(len(grid[0])) if grid[r][c] != "."]
        if walls:
            paths[i].insert(1, rng.choice(walls))
    elif kind == "start":
        paths[i].insert(0, [paths[i][0][0], paths[i][0][1] + 1])
    elif kind == "goal":
        paths[i].append([paths[i][-1][0] + 1, paths[i][-1][1]])
    elif kind == "collide" and len(paths) > 1:
        j = (i + 1) % len(paths)
        paths[j] = paths[i][: rng.randrange(1, len(paths[i]) + 1)] + [paths[j][-1]]
    elif kind == "missing":
        paths.pop(i)
    elif kind == "pad":
        paths[i] = paths[i] + [paths[i][-1]] * rng.randrange(1, 4)
    soc, mk = costs(paths, inst["goals"]) if len(paths) == len(inst["goals"]) else (0, 0)
    if kind == "soc":
        soc += rng.choice([-1, 1])
    if kind == "makespan":
        mk += 1
    return {"expert": "crosscheck", "paths": paths, "soc": soc, "makespan": mk, "runtime_ms": 0.0}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dtzoo", required=True)
    ap.add_argument("--cases", type=int, default=300)
    a = ap.parse_args()
    rng = random.Random(0)
    tmp = tempfile.mkdtemp(prefix="validator-")
    agreed = disagreed = planned = valid = 0
    for case in range(a.cases):
        ipath = os.path.join(tmp, f"{case}.json")
        size, agents = rng.choice([5, 6, 8, 10]), rng.choice([1, 2, 3, 4, 6])
        kind = rng.choice(["random", "maze"])
        gen = subprocess.run([a.dtzoo, "map", "gen", "--kind", kind, "--size", str(size), "--density", "0.2",
                              "--agents", str(agents), "--seed", str(case), "--out", ipath], capture_output=True, text=True)
        if gen.returncode != 0:
            continue
        inst = json.load(open(ipath))
        paths = plan(inst, 4 * size)
        if paths is None:
            continue
        planned += 1
        for k in range(4):
            sol = broken(rng, inst, paths) if k else {"paths": paths, "soc": costs(paths, inst["goals"])[0],
                                                      "makespan": costs(paths, inst["goals"])[1]}
            spath = os.path.join(tmp, f"{case}-{k}.sol.json")
            json.dump(sol, open(spath, "w"))
            ref = validate_solution.check(inst, sol)
            ref_ok = not isinstance(ref, str)
            valid += ref_ok
            out = subprocess.run([a.dtzoo, "map", "validate", "--instance", ipath, "--solution", spath, "--json"],
                                 capture_output=True, text=True)
            ours = json.loads(out.stdout) if out.stdout.strip() else {"valid": None}
            same = ours.get("valid") == ref_ok and (not ref_ok or (ours["soc"], ours["makespan"]) == (ref[1], ref[2]))
            if same:
                agreed += 1
            else:
                disagreed += 1
                print(f"case {case}-{k}: dtzoo {ours} / reference {ref}")
    print(f"{agreed} agreed, {disagreed} disagreed ({planned} instances planned, {valid} valid candidates)")
    sys.exit(0 if disagreed == 0 and agreed > 0 else 1)


if __name__ == "__main__":
    main()
