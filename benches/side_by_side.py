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
so an interrupted run resumes; `--repeat N` times each solved instance N times and
keeps the median) and to stdout, as Markdown, a table of solved counts and
median times, and the book's two tables (experts.md, "Side by side"): CBS beside
CBSH2-RTC, LaCAM beside lacam3. With suites that are folders of MovingAI maps and their
random scenarios, a table by map and agent count (first plans solved and their median
times, SoC after the first plan, 1 s and 10 s), and with --figure PATH its CSV and plot
(book: scale.md, "The experts at MovingAI's size"). --report prints the tables of what
OUT holds without solving anything.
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
    "lacam@10": ("dtzoo", "lacam", 10.0),
    # lacam3 on one thread, as dtzoo's LaCAM runs: its first plan alone, and its anytime
    # search for 0.1 s and 1 s. lacam3-mt@1 is its default, multi-threaded configuration.
    "lacam3-first": ("lacam3", "first", None),
    "lacam3@0.1": ("lacam3", "anytime", 0.1),
    "lacam3@1": ("lacam3", "anytime", 1.0),
    "lacam3@10": ("lacam3", "anytime", 10.0),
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


def solve_once(args, solver, inst):
    kind, what, budget = SOLVERS[solver]
    budget = budget or args.time_limit
    if kind == "dtzoo":
        return run_dtzoo(args, what, budget, inst)
    if kind == "cbsh2":
        return run_cbsh2(args, what, budget, inst)
    return run_lacam3(args, what, budget, inst)


def solve(args, solver, inst):
    """One run, or for a solved instance --repeat runs and the median of their times
    (this machine's timings vary by a third from run to run)."""
    r = solve_once(args, solver, inst)
    if r["solved"] and args.repeat > 1:
        times = [r["ms"]] + [solve_once(args, solver, inst).get("ms") for _ in range(args.repeat - 1)]
        times = [t for t in times if t is not None]
        r["ms"], r["runs"] = statistics.median(times), len(times)
    return r


def ms(v):
    return "–" if v is None else (f"{v / 1000:.1f} s" if v >= 1000 else f"{v:.1f} ms")


def groups(rows):
    """Instance names by (suite, agents), POGEMA's random before its mazes before the rest."""
    out = {}
    for r in rows:
        out.setdefault((r["suite"], r["agents"]), set()).add(r["name"])
    rank = {"pogema-random": 0, "pogema-mazes": 1}
    return sorted(out.items(), key=lambda kv: (rank.get(kv[0][0], 2), kv[0][0], kv[0][1]))


def solved_table(index, rows, solvers):
    """Solved and median ms of the solved, every solver."""
    print("| suite | agents | " + " | ".join(solvers) + " |")
    print("|---|---|" + "---|" * len(solvers))
    for (suite, agents), names in groups(rows):
        cells = []
        for s in solvers:
            mine = [index[(s, n)] for n in names if (s, n) in index]
            ok = [r["ms"] for r in mine if r["solved"]]
            cells.append(f"{len(ok)}/{len(mine)}, {ms(statistics.median(ok) if ok else None)}" if mine else "")
        print(f"| {suite} | {agents} | " + " | ".join(cells) + " |")


def cbs_table(index, rows):
    """CBS beside CBSH2-RTC: solved, medians, and both medians where both solve."""
    solvers = ["cbs", "cbsh2", "cbsh2-wdg"]
    print("| suite | agents | CBS | CBSH2-RTC | CBSH2-RTC, WDG alone | both solve: medians |")
    print("|---|---|---|---|---|---|")
    for (suite, agents), names in groups(rows):
        cells = []
        for s in solvers:
            ok = [index[(s, n)]["ms"] for n in names if index.get((s, n), {}).get("solved")]
            total = sum((s, n) in index for n in names)
            cells.append(f"{len(ok)}/{total}, {ms(statistics.median(ok) if ok else None)}")
        both = [n for n in names if all(index.get((s, n), {}).get("solved") for s in solvers[:2])]
        if both:
            a, b = (statistics.median(index[(s, n)]["ms"] for n in both) for s in solvers[:2])
            cells.append(f"{len(both)}: {ms(a)} / {ms(b)} → {a / b:.2f}")
        else:
            cells.append("–")
        print(f"| {suite.replace('pogema-', '')} | {agents} | " + " | ".join(cells) + " |")


def lacam_table(index, rows):
    """LaCAM beside lacam3: first plans' median ms, and mean SoC ratios at equal budgets."""
    pairs = [("lacam-first", "lacam3-first"), ("lacam@0.1", "lacam3@0.1"), ("lacam@1", "lacam3@1"),
             ("lacam@1", "lacam3-mt@1")]
    print("| suite | agents | first plan, dtzoo / lacam3 (median ms) | first plan SoC | 0.1 s SoC "
          "| 1 s SoC | 1 s SoC against lacam3-mt |")
    print("|---|---|---|---|---|---|---|")
    for (suite, agents), names in groups(rows):
        def median_ms(s):
            ok = [index[(s, n)]["ms"] for n in names if index.get((s, n), {}).get("solved")]
            return statistics.median(ok) if ok else float("nan")
        cells = [f"{median_ms('lacam-first'):.1f} / {median_ms('lacam3-first'):.1f}"]
        for mine, theirs in pairs:
            both = [(index[(theirs, n)]["soc"], index[(mine, n)]["soc"]) for n in names
                    if index.get((mine, n), {}).get("solved") and index.get((theirs, n), {}).get("solved")]
            cells.append(f"{sum(y / x for x, y in both) / len(both):.3f}" if both else "–")
        print(f"| {suite.replace('pogema-', '')} | {agents} | " + " | ".join(cells) + " |")


def map_of(name):
    """The MovingAI map of an instance exported from a scenario folder."""
    return name.rsplit("-random-", 1)[0] if "-random-" in name else name


def first_ms(r):
    return r.get("first_ms", r["ms"])


def by_map(rows):
    """Instance names by (map, agents), maps in name order."""
    out = {}
    for r in rows:
        out.setdefault((map_of(r["name"]), r["agents"]), set()).add(r["name"])
    return sorted(out.items(), key=lambda kv: (kv[0][0].lower(), kv[0][1]))


def movingai_rows(index, rows):
    """One row per map and agent count: solved, first plans' times and SoC ratios."""
    def solved(s, names):
        return [n for n in names if index.get((s, n), {}).get("solved")]

    def tried(s, names):
        return sum((s, n) in index for n in names)

    def ratio(mine, theirs, names):
        both = [n for n in solved(mine, names) if index.get((theirs, n), {}).get("solved")]
        return sum(index[(mine, n)]["soc"] / index[(theirs, n)]["soc"] for n in both) / len(both) if both else None

    out = []
    for (name, agents), names in by_map(rows):
        r = {"map": name, "agents": agents}
        for s in ["lacam-first", "lacam3-first", "lacam@1", "lacam3@1", "lacam@10", "lacam3@10"]:
            r[f"{s} solved"], r[f"{s} tried"] = len(solved(s, names)), tried(s, names)
        for s in ["lacam-first", "lacam3-first"]:
            ok = [first_ms(index[(s, n)]) for n in solved(s, names)]
            r[f"{s} median ms"] = statistics.median(ok) if ok else None
        for budget in ["first", "@1", "@10"]:
            mine, theirs = ("lacam-first", "lacam3-first") if budget == "first" else (f"lacam{budget}", f"lacam3{budget}")
            r[f"soc {budget}"] = ratio(mine, theirs, names)
        out.append(r)
    return out


def movingai_table(rows):
    def count(r, s):
        return f"{r[s + ' solved']}/{r[s + ' tried']}" if r[s + " tried"] else "–"

    def soc(v):
        return "–" if v is None else f"{v:.3f}"

    print("| map | agents | first plan solved, dtzoo / lacam3 | first plan median, dtzoo / lacam3 | "
          "first SoC | 1 s solved | 1 s SoC | 10 s solved | 10 s SoC |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        a, b = r["lacam-first median ms"], r["lacam3-first median ms"]
        speed = f" ({b / a:.1f}×)" if a and b else ""
        print(f"| {r['map']} | {r['agents']} | {count(r, 'lacam-first')} / {count(r, 'lacam3-first')} | "
              f"{ms(a)} / {ms(b)}{speed} | {soc(r['soc first'])} | "
              f"{count(r, 'lacam@1')} / {count(r, 'lacam3@1')} | {soc(r['soc @1'])} | "
              f"{count(r, 'lacam@10')} / {count(r, 'lacam3@10')} | {soc(r['soc @10'])} |")


def movingai_figure(rows, path):
    """The table as CSV, and a figure: per map, lacam3's first-plan time over dtzoo's and
    dtzoo's own, against agents."""
    import csv
    sys.path.insert(0, str(Path(__file__).parent))
    from scale_env import svg

    with open(path.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    maps = sorted({r["map"] for r in rows}, key=str.lower)
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf"]
    counts = sorted({r["agents"] for r in rows})
    cell = {(r["map"], r["agents"]): r for r in rows}

    def value(m, f):
        return lambda row: f(cell[(m, row["agents"])]) if (m, row["agents"]) in cell else None

    def speed(r):
        a, b = r["lacam-first median ms"], r["lacam3-first median ms"]
        return b / a if a and b else None

    def seconds(r):
        a = r["lacam-first median ms"]
        return a / 1000 if a else None

    series = [(m, colours[i % len(colours)], "", value(m, speed), 0) for i, m in enumerate(maps)]
    series += [(m, colours[i % len(colours)], "4 3", value(m, seconds), 1) for i, m in enumerate(maps)]
    svg([{"agents": n} for n in counts], path.with_suffix(".svg"), series,
        ("first plan: lacam3's median time over dtzoo's", "dtzoo's first plan, median seconds"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dtzoo", required=True)
    ap.add_argument("--cbsh2", help="CBSH2-RTC's cbs binary")
    ap.add_argument("--lacam3", help="lacam3's main binary")
    ap.add_argument("--suite", action="append", required=True, help="a dtzoo suite spec, repeatable")
    ap.add_argument("--solvers", default=",".join(SOLVERS), help="comma-separated, of: " + ", ".join(SOLVERS))
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds an instance (CBS, first plans)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs of each solved instance, the median time kept (SoC from the first)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--report", action="store_true", help="solve nothing: the tables of what OUT holds")
    ap.add_argument("--figure", type=Path, help="with MovingAI suites: write the per-map table to PATH.csv and PATH.svg")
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
                    if (s, inst["name"]) in done or args.report:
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
    index = {(r["solver"], r["name"]): r for r in rows}
    print("Solved and median ms of the solved:\n")
    solved_table(index, rows, solvers)
    if {"cbs", "cbsh2", "cbsh2-wdg"} <= set(solvers):
        print("\nCBS beside CBSH2-RTC:\n")
        cbs_table(index, rows)
    if {"lacam-first", "lacam3-first", "lacam@0.1", "lacam3@0.1", "lacam@1", "lacam3@1", "lacam3-mt@1"} <= set(solvers):
        print("\nLaCAM beside lacam3 (SoC: the mean of dtzoo's over lacam3's, instances both solve):\n")
        lacam_table(index, rows)
    if {"lacam-first", "lacam3-first"} <= set(solvers) and any("-random-" in r["name"] for r in rows):
        print("\nOn MovingAI's maps (SoC: the mean of dtzoo's over lacam3's where both solve):\n")
        table = movingai_rows(index, [r for r in rows if "-random-" in r["name"]])
        movingai_table(table)
        if args.figure:
            movingai_figure(table, args.figure)


if __name__ == "__main__":
    main()
