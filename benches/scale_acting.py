#!/usr/bin/env python3
"""A zoo model's agents acting from 8 agents to a million: decisions per second, where a
step's time goes, memory per agent.

    python benches/scale_acting.py --dtzoo target/release/dtzoo [--model medium] [--out book/src/figures]

For each size of the sweep (agents on a square random map with 20 % obstacles, about a
quarter of the cells holding an agent from 4K agents up, each goal within 64 moves of
its start as MAPF-GPT-DDG's million-agent run places them), runs `dtzoo zoo bench
--json` in a process of its own (one core, the model's recommended preset): once with
the preset's history window (its key/value cache holds the whole context, 3K tokens per
agent) while that fits in memory, and once with `--window last:1` (the present step
alone: no cache kept between steps); at a million agents with goals within 16 moves, so
that the distance fields fit a 24 GB machine. Writes `scale-acting.csv` and
`scale-acting.svg` into --out.
"""
import argparse
import csv
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from scale_env import label, svg  # noqa: E402

SWEEP = [(8, 20), (64, 20), (512, 46), (4096, 128), (32768, 362), (262144, 1024), (1048576, 2048)]
# Agents up to which the preset's whole-context cache is tried (393 KB an agent for medium).
FULL_CONTEXT_MAX = 32768
# A million agents' distance fields, with goals within 64 moves, would take about 21 GB:
# there the goals are placed within 16 moves, so that the run fits a 24 GB machine.
MILLION_GOALS_WITHIN = 16


def goals_within(a, agents):
    return min(a.goals_within, MILLION_GOALS_WITHIN) if agents >= 1048576 else a.goals_within


def bench(a, agents, size, steps, extra):
    cmd = [a.dtzoo, "zoo", "bench", a.model, "--agents", str(agents), "--size", str(size),
           "--goals-within", str(goals_within(a, agents)), "--steps", str(steps), "--seed", str(a.seed),
           "--json", *extra]
    try:
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=a.timeout)
    except subprocess.TimeoutExpired:
        return {"note": f"over {a.timeout} s"}
    except subprocess.CalledProcessError as e:
        return {"note": (e.stderr.strip().splitlines() or [f"exit {e.returncode}"])[-1][:80]}
    return json.loads(out.stdout)


def columns(prefix, r, agents):
    if "times" not in r and "decisions_per_s" not in r:
        return {f"{prefix}_note": r.get("note", "not run")}
    step, first = r["per_step"], r["first_step"]
    total = step["model_s"] + step["observe_and_levers_s"] + step["simulator_s"]
    return {
        f"{prefix}_decisions_per_s": round(r["decisions_per_s"]),
        f"{prefix}_step_s": round(total, 4),
        f"{prefix}_model_share": round(step["model_s"] / total, 3),
        f"{prefix}_levers_share": round(step["observe_and_levers_s"] / total, 3),
        f"{prefix}_simulator_share": round(step["simulator_s"] / total, 3),
        f"{prefix}_first_step_s": round(sum(first.values()), 3),
        f"{prefix}_setup_s": round(r["setup_s"] + r["instance_s"], 3),
        f"{prefix}_peak_mb": round(r["peak_rss_mb"], 1),
        f"{prefix}_bytes_per_agent": round(r["peak_rss_mb"] * 2**20 / agents),
        f"{prefix}_note": "",
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dtzoo", required=True)
    ap.add_argument("--model", default="medium")
    ap.add_argument("--out", default="book/src/figures")
    ap.add_argument("--goals-within", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-agents", type=int, default=1048576)
    ap.add_argument("--timeout", type=int, default=1800, help="seconds for one size and window")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for agents, size in SWEEP:
        if agents > a.max_agents:
            break
        row = {"agents": agents, "size": size, "goals_within": goals_within(a, agents)}
        full = bench(a, agents, size, 16, []) if agents <= FULL_CONTEXT_MAX else {"note": "cache over memory"}
        row.update(columns("preset", full, agents))
        row.update(columns("last1", bench(a, agents, size, 4, ["--window", "last:1"]), agents))
        rows.append(row)
        print(json.dumps(row), flush=True)
    fields = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("agents", "size", "goals_within"), k))
    with open(os.path.join(a.out, "scale-acting.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    series = [
        ("the preset's window", "#1f77b4", "", lambda r: r.get("preset_decisions_per_s"), 0),
        ("last:1", "#ff7f0e", "6,4", lambda r: r.get("last1_decisions_per_s"), 0),
        ("the preset's window", "#1f77b4", "", lambda r: r.get("preset_bytes_per_agent"), 1),
        ("last:1", "#ff7f0e", "6,4", lambda r: r.get("last1_bytes_per_agent"), 1),
    ]
    titles = [f"{a.model}'s decisions per second (one core)", "peak memory per agent (bytes)"]
    svg(rows, os.path.join(a.out, "scale-acting.svg"), series, titles)
    print("agents:", ", ".join(label(r["agents"]) for r in rows))


if __name__ == "__main__":
    main()
