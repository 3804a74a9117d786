#!/usr/bin/env python3
"""dtzoo's experts beside CBSH2-RTC and lacam3 on the same instances and limits.

Run by hand, with the two reference solvers built from their public sources outside
the project (book: experts.md, "Side by side"):

    python3 benches/side_by_side.py --dtzoo target/release/dtzoo \
        --cbsh2 /tmp/sota/cbsh2/cbs --lacam3 /tmp/sota/lacam3/build/main \
        --suite pogema-random:32:a8,16,24,32 --out /tmp/sbs

lacam3's -t reads whole seconds (std::stoi in its main.cpp); for lacam3@0.1 build it
with that call made std::stof (the only change: the budget is passed on as a double):

    sed -i 's/stoi(program.get<std::string>("time_limit_sec"))/stof(program.get<std::string>("time_limit_sec"))/' main.cpp

Each suite is exported once as instance JSON (for dtzoo) and as MovingAI map + scen
(for the others). Every instance is solved by each solver in its own process, one at
a time. Every plan of lacam3 and every plan of dtzoo goes through dtzoo's validator,
which also gives the sum of costs; CBSH2-RTC's optimum must equal dtzoo's CBS optimum
where both solve. Results go to OUT/results.jsonl (one line per solver and instance,
so an interrupted run resumes) and the tables to stdout as Markdown.
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# (name, what it runs). A budget of None means the run's --time-limit.
SOLVERS = {
    "cbs": ("dtzoo", "cbs", None),
    "cbsh2": ("cbsh2", None, None),
    "cbsh2-wdg": ("cbsh2", "wdg-only", None),
    "lacam-first": ("dtzoo", "lacam-first", None),
    "lacam@0.1": ("dtzoo", "lacam", 0.1),
    "lacam@1": ("dtzoo", "lacam", 1.0),
    # lacam3 on one thread, as dtzoo's LaCAM runs: its first plan alone, and its anytime
    # search for 0.1 s and 1 s. lacam3-mt@1 is its default, multi-threaded configuration.
    "lacam3-first": ("lacam3", "first", None),
    "lacam3@0.1": ("lacam3", "anytime", 0.1),
    "lacam3@1": ("lacam3", "anytime", 1.0),
    "lacam3-mt@1": ("lacam3", "threads", 1.0),
}


def sh(cmd, timeout):
    start = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, time.perf_counter() - start
    return p, time.perf_counter() - start


def validate(dtzoo, instance, solution_json):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(solution_json, f)
    p, _ = sh([dtzoo, "map", "validate", "--instance", str(instance), "--solution", f.name, "--json"], 60)
    Path(f.name).unlink()
    report = json.loads(p.stdout)
    if not report["valid"]:
        raise SystemExit(f"{instance}: invalid plan: {report.get('problem')}")
    return report["soc"]


def run_dtzoo(args, expert, budget, inst):
    p, wall = sh([args.dtzoo, "expert", "solve", "--expert", expert, "--instance", str(inst["json"]),
                  "--time-limit", str(budget), "--json"], budget + 30)
    if p is None or p.returncode != 0:
        return {"solved": False, "wall_s": wall}
    s = json.loads(p.stdout)
    return {"solved": True, "soc": validate(args.dtzoo, inst["json"], s), "ms": s["runtime_ms"], "wall_s": wall}


def run_cbsh2(args, variant, budget, inst):
    out = Path(tempfile.mkdtemp()) / "stats.csv"
    cmd = [args.cbsh2, "-m", str(inst["map"]), "-a", str(inst["scen"]), "-k", str(inst["agents"]),
           "-t", str(budget), "-o", str(out), "-s", "0"]
    if variant == "wdg-only":
        cmd += ["--rectangleReasoning", "None", "--corridorReasoning", "None", "--targetReasoning", "0"]
    p, wall = sh(cmd, budget + 30)
    if p is None or not out.exists():
        return {"solved": False, "wall_s": wall}
    header, row = out.read_text().splitlines()[:2]
    stats = dict(zip(header.split(","), row.split(",")))
    cost = int(float(stats["solution cost"]))
    if cost < 0:
        return {"solved": False, "wall_s": wall}
    return {"solved": True, "soc": cost, "ms": float(stats["runtime"]) * 1000, "wall_s": wall}


def lacam3_paths(text, agents):
    """The plan of lacam3's result file as dtzoo paths ([row, col] per step per agent)."""
    lines = text.split("solution=\n", 1)[1].splitlines()
    paths = [[] for _ in range(agents)]
    for line in lines:
        if ":" not in line:
            break
        cells = line.split(":", 1)[1].strip().rstrip(",")
        for a, xy in enumerate(cells[1:-1].split("),(")):
            x, y = map(int, xy.split(","))
            paths[a].append([y, x])
    return paths


def run_lacam3(args, mode, budget, inst):
    out = Path(tempfile.mkdtemp()) / "result.txt"
    cmd = [args.lacam3, "-m", str(inst["map"]), "-i", str(inst["scen"]), "-N", str(inst["agents"]),
           "-t", str(budget), "-o", str(out), "-v", "0"]
    if mode != "threads":
        cmd.append("--no-multi-thread")
    if mode == "first":
        cmd.append("--no-star")
    p, wall = sh(cmd, budget + 30)
    if p is None or not out.exists():
        return {"solved": False, "wall_s": wall}
    text = out.read_text()
    fields = dict(line.split("=", 1) for line in text.splitlines() if "=" in line and ":" not in line)
    if fields.get("solved") != "1":
        return {"solved": False, "wall_s": wall}
    plan = {"paths": lacam3_paths(text, inst["agents"])}
    plan["soc"] = int(fields["soc"])
    plan["makespan"] = int(fields["makespan"])
    soc = validate(args.dtzoo, inst["json"], plan)
    return {"solved": True, "soc": soc, "ms": float(fields["comp_time"]),
            "first_ms": float(fields["comp_time_initial_solution"]), "wall_s": wall}


def export(args, spec):
    folder = args.out / spec.strip("/").replace("/", "_").replace(":", "_").replace(",", "-")
    for fmt in ["json", "movingai"]:
        if not (folder / fmt).exists():
            sh([args.dtzoo, "suite", "export", spec, "--format", fmt, "--out", str(folder / fmt)], 600)
    instances = []
    for j in sorted((folder / "json").glob("*.json")):
        agents = len(json.loads(j.read_text())["starts"])
        mai = folder / "movingai" / j.stem
        instances.append({"name": j.stem, "suite": Path(spec.split(":")[0]).name, "agents": agents, "json": j,
                          "map": mai.with_suffix(".map"), "scen": mai.with_suffix(".scen")})
    return instances


def solve(args, solver, inst):
    kind, what, budget = SOLVERS[solver]
    budget = budget or args.time_limit
    if kind == "dtzoo":
        return run_dtzoo(args, what, budget, inst)
    if kind == "cbsh2":
        return run_cbsh2(args, what, budget, inst)
    return run_lacam3(args, what, budget, inst)


def table(rows, solvers):
    by = {}
    for r in rows:
        by.setdefault((r["suite"], r["agents"]), {}).setdefault(r["solver"], []).append(r)
    print("| suite | agents | " + " | ".join(solvers) + " |")
    print("|---|---|" + "---|" * len(solvers))
    for (suite, agents), cells in sorted(by.items()):
        out = []
        for s in solvers:
            rs = cells.get(s, [])
            ok = [r for r in rs if r["solved"]]
            ms = statistics.median(r["ms"] for r in ok) if ok else float("nan")
            out.append(f"{len(ok)}/{len(rs)}, {ms:.1f} ms" if rs else "")
        print(f"| {suite} | {agents} | " + " | ".join(out) + " |")


def soc_table(rows, pairs):
    """Mean SoC ratio of dtzoo's run to lacam3's, over the instances both solved.

    A pair is (lacam3 solver, its cost field, dtzoo solver); dtzoo's field is "soc"."""
    index = {(r["solver"], r["name"]): r for r in rows}
    groups = {}
    for r in rows:
        groups.setdefault((r["suite"], r["agents"]), set()).add(r["name"])
    print("| suite | agents | " + " | ".join(f"{b} / {a} {f}" for a, f, b in pairs) + " |")
    print("|---|---|" + "---|" * len(pairs))
    for (suite, agents), names in sorted(groups.items()):
        out = []
        for a, field, b in pairs:
            both = [(index[(a, n)][field], index[(b, n)]["soc"]) for n in names
                    if index.get((a, n), {}).get(field) and index.get((b, n), {}).get("solved")]
            ratio = sum(y / x for x, y in both) / len(both) if both else float("nan")
            out.append(f"{ratio:.4f} ({len(both)})")
        print(f"| {suite} | {agents} | " + " | ".join(out) + " |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dtzoo", required=True)
    ap.add_argument("--cbsh2", help="CBSH2-RTC's cbs binary")
    ap.add_argument("--lacam3", help="lacam3's main binary")
    ap.add_argument("--suite", action="append", required=True, help="a dtzoo suite spec, repeatable")
    ap.add_argument("--solvers", default=",".join(SOLVERS), help="comma-separated, of: " + ", ".join(SOLVERS))
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds an instance (CBS, first plans)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    solvers = args.solvers.split(",")
    for s in solvers:
        kind = SOLVERS[s][0]
        if kind != "dtzoo" and not getattr(args, kind):
            raise SystemExit(f"{s} needs --{kind}")
    results = args.out / "results.jsonl"
    done = {}
    if results.exists():
        for line in results.read_text().splitlines():
            r = json.loads(line)
            done[(r["solver"], r["name"])] = r
    with results.open("a") as log:
        for spec in args.suite:
            for inst in export(args, spec):
                for s in solvers:
                    if (s, inst["name"]) in done:
                        continue
                    r = {"solver": s, "name": inst["name"], "suite": inst["suite"], "agents": inst["agents"],
                         **solve(args, s, inst)}
                    done[(s, inst["name"])] = r
                    log.write(json.dumps(r) + "\n")
                    log.flush()
                    print(f"{s:13} {inst['name']:44} {'ok' if r['solved'] else '--'}", file=sys.stderr)
    names = {inst["name"] for spec in args.suite for inst in export(args, spec)}
    rows = [r for r in done.values() if r["name"] in names and r["solver"] in solvers]
    for r in rows:
        if r["solver"] == "cbsh2" and r["solved"]:
            mine = done.get(("cbs", r["name"]))
            if mine and mine["solved"] and mine["soc"] != r["soc"]:
                raise SystemExit(f"{r['name']}: CBS's optimum {mine['soc']} != CBSH2-RTC's {r['soc']}")
    print("Solved and median ms of the solved:\n")
    table(rows, solvers)
    pairs = [p for p in [("lacam3@0.1", "soc", "lacam@0.1"), ("lacam3@1", "soc", "lacam@1"),
                         ("lacam3-first", "soc", "lacam-first"), ("lacam3-mt@1", "soc", "lacam@1")]
             if p[0] in solvers and p[2] in solvers]
    if pairs:
        print("\nSoC, dtzoo over lacam3 (mean ratio, instances both solved):\n")
        soc_table(rows, pairs)
    firsts = {}
    for r in rows:
        if r["solver"] in ("lacam3@1", "lacam3-mt@1") and r["solved"]:
            firsts.setdefault((r["solver"], r["suite"], r["agents"]), []).append(r["first_ms"])
    if firsts:
        print("\nlacam3's first plan within its anytime runs, median ms:\n")
        for (s, suite, agents), v in sorted(firsts.items()):
            print(f"- {s} {suite} {agents}: {statistics.median(v):.1f} ms")

if __name__ == "__main__":
    main()
