#!/usr/bin/env python3
"""dtzoo's built-in POGEMA suites against POGEMA itself: every instance of
`dtzoo suite export pogema-SUITE` (random, mazes, warehouse, movingai, puzzles) must
have the grid, starts, goals and step budget that POGEMA 1.4.0 gives (its placements
exported by shared/tools/pogema_export.py from the same maps, with each suite's
configuration: agent counts, placement seeds, steps). Exit 1 on any difference."""
import argparse
import json
import os
import subprocess
import sys
import tempfile


def load(folder):
    out = {}
    for name in sorted(os.listdir(folder)):
        if name.endswith(".json"):
            with open(os.path.join(folder, name)) as f:
                out[name] = json.load(f)
    return out


# Each suite's configuration (shared/benchmarks/pogema/*-config.yaml): agents, seeds, steps.
SUITES = {
    "random": ("8,16,24,32,48,64", None, 128),
    "mazes": ("8,16,24,32,48,64", None, 128),
    "warehouse": ("32,64,96,128,160,192", "0:128", 128),
    "movingai": ("64,128,192,256", None, 256),
    "puzzles": ("2,3,4", "0:10", 128),
}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dtzoo", required=True)
    ap.add_argument("--shared", required=True, help="the shared/ folder with tools/ and benchmarks/")
    ap.add_argument("--python", default=sys.executable, help="a Python with pogema installed")
    a = ap.parse_args()
    total, equal, problems = 0, 0, []
    with tempfile.TemporaryDirectory() as tmp:
        for suite, (agents, seeds, steps) in SUITES.items():
            ours, theirs = os.path.join(tmp, "dtzoo", suite), os.path.join(tmp, "pogema", suite)
            subprocess.run([a.dtzoo, "suite", "export", f"pogema-{suite}", "--out", ours], check=True,
                           stdout=subprocess.DEVNULL)
            maps = os.path.join(a.shared, "benchmarks", "pogema", f"{suite}-maps.yaml")
            export = [a.python, os.path.join(a.shared, "tools", "pogema_export.py"), "--maps", maps,
                      "--agents", agents, "--max-steps", str(steps), "--out", theirs]
            if seeds:
                export += ["--placement-seeds", seeds]
            subprocess.run(export, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            mine, pogema = load(ours), load(theirs)
            before = equal
            for name in sorted(set(mine) | set(pogema)):
                total += 1
                m, p = mine.get(name), pogema.get(name)
                if m is None or p is None:
                    problems.append(f"{suite}/{name}: only in {'POGEMA' if m is None else 'dtzoo'}")
                    continue
                diff = [k for k in ("grid", "starts", "goals", "max_steps") if m.get(k) != p.get(k)]
                if diff:
                    problems.append(f"{suite}/{name}: {', '.join(diff)} differ")
                else:
                    equal += 1
            print(f"  {suite}: {equal - before} of {len(set(mine) | set(pogema))} equal")
    print(f"POGEMA placements: {equal} of {total} instances equal to POGEMA 1.4.0's (grid, starts, goals, budget)")
    for p in problems[:20]:
        print("  " + p, file=sys.stderr)
    sys.exit(0 if equal == total and total > 0 else 1)


if __name__ == "__main__":
    main()
