#!/usr/bin/env python3
"""An expert's plans against ../shared/tools/validate_solution.py.

    python tests/oracles/validate_expert.py --dtzoo target/release/dtzoo --expert lacam-first \
        --instances DIR [--time-limit 10]

Runs `dtzoo expert bench --out` on every instance of DIR, then checks every plan it
wrote with the independent validator (which also recomputes soc and makespan). Prints
'N valid, M invalid, K unsolved' and exits 0 only when every instance was solved and
every plan is valid.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.environ.get("DTZOO_SHARED", os.path.join(HERE, "..", "..", "..", "shared"))
sys.path.insert(0, os.path.join(SHARED, "tools"))
import validate_solution  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dtzoo", required=True)
    ap.add_argument("--expert", required=True)
    ap.add_argument("--instances", required=True)
    ap.add_argument("--time-limit", default="10")
    ap.add_argument("--jobs", default="1")
    a = ap.parse_args()
    out = tempfile.mkdtemp(prefix="plans-")
    run = subprocess.run([a.dtzoo, "expert", "bench", "--expert", a.expert, "--instances", a.instances,
                          "--time-limit", a.time_limit, "--jobs", a.jobs, "--out", out, "--json"],
                         capture_output=True, text=True, check=True)
    report = json.loads(run.stdout)
    valid = invalid = 0
    for name in sorted(os.listdir(a.instances)):
        if not name.endswith(".json"):
            continue
        plan = os.path.join(out, name[: -len(".json")] + ".sol.json")
        if not os.path.exists(plan):
            continue
        inst = json.load(open(os.path.join(a.instances, name)))
        res = validate_solution.check(inst, json.load(open(plan)))
        if isinstance(res, str):
            invalid += 1
            print(f"{name}: {res}")
        else:
            valid += 1
    unsolved = len(report["failures"])
    for f in report["failures"]:
        print(f"{f['instance']}: {f['error']}")
    print(f"{valid} valid, {invalid} invalid, {unsolved} unsolved")
    sys.exit(0 if invalid == 0 and unsolved == 0 else 1)


if __name__ == "__main__":
    main()
