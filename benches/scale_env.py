#!/usr/bin/env python3
"""The simulator's cost from 8 agents to a million, beside POGEMA where POGEMA goes.

    python benches/scale_env.py --dtzoo target/release/dtzoo [--out book/src/figures]

For each size of the sweep (agents on a square random map with 20 % obstacles, about a
quarter of the cells holding an agent from 4K agents up, as MAPF-GPT's million-agent
run has it), runs `dtzoo env bench --json` (one core, POGEMA's soft rules, step plus
every agent's F = 10 observation) and, in a child process of its own up to
--pogema-max-agents, POGEMA 1.4's `pogema_v0` on the same map size, density and agent
count with random joint actions. Writes `scale-env.csv` (one row per size) and
`scale-env.svg` (rates and memory per agent against agents, log-log) into --out.
Needs `pip install pogema` for the POGEMA column; without it that column is empty.
"""
import argparse
import csv
import json
import os
import resource
import subprocess
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# (agents, side): 20x20 for the small counts, then about 4 cells per agent.
SWEEP = [(8, 20), (64, 20), (512, 46), (4096, 128), (32768, 362), (262144, 1024), (1048576, 2048)]


def pogema_worker(agents, size, density, seed, agent_steps):
    """One POGEMA run in this process: set-up time, rate with observations, peak memory."""
    from pogema_ratio import pogema_run as run

    result = run(agents, size, density, max(3, agent_steps // agents), seed)
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(result))


def pogema_run(agents, size, a):
    cmd = [sys.executable, __file__, "--pogema-worker", str(agents), str(size), "--density", str(a.density),
           "--seed", str(a.seed)]
    try:
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=a.pogema_timeout)
    except subprocess.TimeoutExpired:
        return {"note": f"over {a.pogema_timeout} s"}
    except subprocess.CalledProcessError as e:
        return {"note": (e.stderr.strip().splitlines() or ["failed"])[-1][:80]}
    return json.loads(out.stdout)


def dtzoo_run(agents, size, a):
    steps = max(5, min(10_000, 640_000 // agents))
    cmd = [a.dtzoo, "env", "bench", "--agents", str(agents), "--size", str(size), "--density", str(a.density),
           "--seed", str(a.seed), "--steps", str(steps), "--min-time", str(a.min_time), "--json"]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)


SERIES = [
    ("dtzoo step", "#1f77b4", "", lambda r: r["dtzoo_step_per_s"], 0),
    ("dtzoo step + obs", "#ff7f0e", "", lambda r: r["dtzoo_obs_per_s"], 0),
    ("POGEMA step + obs", "#2ca02c", "6,4", lambda r: r["pogema_per_s"], 0),
    ("dtzoo", "#ff7f0e", "", lambda r: r["dtzoo_bytes_per_agent"], 1),
    ("POGEMA", "#2ca02c", "6,4", lambda r: r["pogema_bytes_per_agent"], 1),
]
TITLES = ["agent-steps per second (one core)", "peak memory per agent (bytes)"]


def svg(rows, path, series=SERIES, titles=TITLES):
    """Two log-log panels against agents: `series` are (name, colour, dash, value of a
    row, panel); by default agent-steps per second, and peak memory per agent."""
    import math

    w, h, m = 420, 300, 56
    xs = [r["agents"] for r in rows]
    lx = (math.log10(min(xs)), math.log10(max(xs)))
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * w}" height="{h}" '
           'font-family="DejaVu Sans, sans-serif" font-size="11">',
           f'<rect width="{2 * w}" height="{h}" fill="white"/>']
    for panel in (0, 1):
        ox = panel * w
        vals = [f(r) for _, _, _, f, p in series if p == panel for r in rows if f(r)]
        ly = (math.floor(math.log10(min(vals))), math.ceil(math.log10(max(vals))))
        px = lambda x: ox + m + (math.log10(x) - lx[0]) / (lx[1] - lx[0]) * (w - 1.5 * m)
        py = lambda y: h - m - (math.log10(y) - ly[0]) / (ly[1] - ly[0]) * (h - 1.7 * m)
        out.append(f'<text x="{ox + w / 2}" y="16" text-anchor="middle" font-size="13">{titles[panel]}</text>')
        out.append(f'<rect x="{ox + m}" y="{0.7 * m}" width="{w - 1.5 * m}" height="{h - 1.7 * m}" '
                   'fill="none" stroke="#999"/>')
        for e in range(ly[0], ly[1] + 1):
            y = py(10 ** e)
            out.append(f'<line x1="{ox + m}" x2="{ox + w - 0.5 * m}" y1="{y}" y2="{y}" stroke="#eee"/>')
            out.append(f'<text x="{ox + m - 4}" y="{y + 4}" text-anchor="end">1e{e}</text>')
        for x in xs:
            out.append(f'<text x="{px(x)}" y="{h - m + 14}" text-anchor="middle">{label(x)}</text>')
        out.append(f'<text x="{ox + m + (w - 1.5 * m) / 2}" y="{h - m + 30}" text-anchor="middle">agents</text>')
        k = 0
        for name, colour, dash, f, p in series:
            if p != panel:
                continue
            pts = [(px(r["agents"]), py(f(r))) for r in rows if f(r)]
            if not pts:
                continue
            line = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
            out.append(f'<polyline points="{line}" fill="none" stroke="{colour}" stroke-width="2" '
                       f'stroke-dasharray="{dash}"/>')
            out += [f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3" fill="{colour}"/>' for x, y in pts]
            # Legends where the lines are not: the middle of the rates, the top right of memory.
            lx0 = ox + (m + 8 if panel == 0 else w - 0.5 * m - 110)
            ly0 = (h / 2 - 14 if panel == 0 else 0.7 * m + 14) + 14 * k
            out.append(f'<line x1="{lx0}" x2="{lx0 + 20}" y1="{ly0 - 4}" y2="{ly0 - 4}" stroke="{colour}" '
                       f'stroke-width="2" stroke-dasharray="{dash}"/>')
            out.append(f'<text x="{lx0 + 24}" y="{ly0}">{name}</text>')
            k += 1
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def label(n):
    return f"{n // 1048576}M" if n >= 1048576 else f"{n // 1024}K" if n >= 1024 else str(n)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dtzoo")
    ap.add_argument("--out", default="book/src/figures")
    ap.add_argument("--density", type=float, default=0.2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--min-time", type=float, default=1.0, help="seconds dtzoo times each loop")
    ap.add_argument("--pogema-max-agents", type=int, default=1048576)
    ap.add_argument("--pogema-timeout", type=int, default=300, help="seconds for one POGEMA size")
    ap.add_argument("--pogema-agent-steps", type=int, default=200_000)
    ap.add_argument("--pogema-worker", nargs=2, type=int, metavar=("AGENTS", "SIZE"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.pogema_worker:
        return pogema_worker(*a.pogema_worker, a.density, a.seed, a.pogema_agent_steps)
    if not a.dtzoo:
        ap.error("--dtzoo is required")
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for agents, size in SWEEP:
        d = dtzoo_run(agents, size, a)
        p = pogema_run(agents, size, a) if agents <= a.pogema_max_agents else {"note": "not run"}
        row = {
            "agents": agents, "size": size, "cells": size * size,
            "dtzoo_step_per_s": round(d["agent_steps_per_s"]),
            "dtzoo_obs_per_s": round(d["agent_steps_per_s_with_obs"]),
            "dtzoo_instance_us_per_agent": round(1e6 * d["instance_s"] / agents, 3),
            "dtzoo_setup_us_per_agent": round(1e6 * d["setup_s"] / agents, 3),
            "dtzoo_peak_mb": round(d["peak_rss_mb"], 1),
            "dtzoo_bytes_per_agent": round(d["peak_rss_mb"] * 2**20 / agents),
            "collisions_per_agent_step": round(d["collisions_per_step"] / agents, 4),
            "pogema_per_s": round(p["agent_steps_per_s"]) if "agent_steps_per_s" in p else None,
            "pogema_setup_us_per_agent": round(1e6 * p["setup_s"] / agents, 1) if "setup_s" in p else None,
            "pogema_peak_mb": round(p["peak_rss_mb"], 1) if "peak_rss_mb" in p else None,
            "pogema_bytes_per_agent": round(p["peak_rss_mb"] * 2**20 / agents) if "peak_rss_mb" in p else None,
            "pogema_note": p.get("note", ""),
        }
        row["ratio_obs"] = round(row["dtzoo_obs_per_s"] / row["pogema_per_s"], 1) if row["pogema_per_s"] else None
        rows.append(row)
        print(json.dumps(row), flush=True)
    with open(os.path.join(a.out, "scale-env.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    svg(rows, os.path.join(a.out, "scale-env.svg"))


if __name__ == "__main__":
    main()
