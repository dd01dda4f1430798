#!/usr/bin/env python3
"""The fronts suite benchmark: every method of every study of the suite against its dense reference.

    python3 bench/fronts_suite.py [--build build] [--suite DIR] [--studies a,b] [--json FILE]

The suite (bench/fronts/README.md) is configs/paper_pareto.json and every bench/fronts/*.json:
Pareto studies that differ in objectives, bounds, radius, densities, payload, trajectory and
constraints, each naming its dense reference front (`reference_front`) and a fixed
`reference_point`. Each study is run once with its own method blocks (their budgets are the
stated ones: the study's `max_evals`, points, population and generations) and the table gives,
per method and for all methods merged: the share of the reference front's hypervolume, the
model evaluations (all_evaluations.csv's rows), how many of them also computed the exact
gradient, the cost in model evaluations (front.json's evaluation_cost: a gradient evaluation
counts as optim::kGradientEvaluationCost = 9, its measured cost) and the wall time (each
method's own seconds; for the merged row the whole run's).

Each share is also recomputed here from all_evaluations.csv by independent code (the feasible
evaluations' non-dominated set, its exact hypervolume for two objectives against the same
reference point, over the reference front's, read from its CSV): the `check` column is the
largest difference, and the script fails when it exceeds 1e-9. The reference point is the
study config's `reference_point` (the suite's configs all give one), not spmopt's. Three-objective
studies are not recomputed (`check` is "-"). Two method blocks of one study with the same name
and algorithm would share a row of all_evaluations.csv's `method` column, and are refused. A
benchmark, not a timed test: tests/bench/test_fronts_suite.py runs it on a known front.
"""
import argparse
import csv
import glob
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CHECK_TOL = 1e-9  # the shares are ratios of the same sums: only rounding may differ


def suite_configs(suite_dir, names):
    """The suite's study configs, the default study first when the suite is the repository's."""
    paths = []
    if suite_dir is None:
        paths.append(os.path.join(ROOT, "configs", "paper_pareto.json"))
        suite_dir = os.path.join(HERE, "fronts")
    paths += sorted(glob.glob(os.path.join(suite_dir, "*.json")))
    if names:
        want = set(names)
        paths = [p for p in paths if os.path.splitext(os.path.basename(p))[0] in want]
        missing = want - {os.path.splitext(os.path.basename(p))[0] for p in paths}
        if missing:
            sys.exit(f"fronts_suite: no study named {', '.join(sorted(missing))}")
    return paths


def minimized(values, senses):
    """Objectives as minimized ones (a maximized objective negated)."""
    return [v if s == "min" else -v for v, s in zip(values, senses)]


def hypervolume_2d(points, ref):
    """The exact area dominated by `points` (minimized) and bounded by `ref`."""
    pts = sorted({tuple(p) for p in points if p[0] < ref[0] and p[1] < ref[1]})
    area, best_y = 0.0, ref[1]
    for i, (x, y) in enumerate(pts):
        if y >= best_y:
            continue
        nxt = ref[0]
        for x2, y2 in pts[i + 1:]:
            if y2 < y:
                nxt = x2
                break
        area += (nxt - x) * (ref[1] - y)
        best_y = y
    return area


def filter_2d(points):
    """Non-dominated points of a 2-objective set in O(n log n) (a sort and a sweep)."""
    out, best = [], float("inf")
    for p in sorted(points):
        if p[1] < best:
            out.append(p)
            best = p[1]
    return out


def recompute_shares(out_dir, cfg, front):
    """Each method's and the merged share of the reference front's hypervolume, from the files."""
    objs = cfg["study"]["objectives"]
    names, senses = [o["metric"] for o in objs], [o["sense"] for o in objs]
    ref = minimized(cfg["study"].get("reference_point", front["reference_point"]), senses)
    base = os.path.dirname(os.path.abspath(cfg["_path"]))
    with open(os.path.join(base, cfg["study"]["reference_front"])) as f:
        rows = [r for r in csv.DictReader(line for line in f if not line.startswith("#"))]
    ref_front = filter_2d([minimized([float(r[n]) for n in names], senses) for r in rows])
    hv_ref = hypervolume_2d(ref_front, ref)
    per = {}
    with open(os.path.join(out_dir, "all_evaluations.csv")) as f:
        for r in csv.DictReader(f):
            if r["feasible"] != "true":
                continue
            try:
                p = minimized([float(r[n]) for n in names], senses)
            except ValueError:
                continue
            per.setdefault(r["method"], []).append(p)
    shares = {m: hypervolume_2d(filter_2d(p), ref) / hv_ref for m, p in per.items()}
    merged = [p for ps in per.values() for p in ps]
    shares["merged"] = hypervolume_2d(filter_2d(merged), ref) / hv_ref
    return shares, hv_ref


def run_study(build, path, out, threads):
    cmd = [os.path.join(build, "spmopt"), "run", path, "--out", out, "--force", "--quiet"]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    t = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t
    if r.returncode != 0:
        sys.exit(f"fronts_suite: {' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
    return wall, r.stderr


def pct(x):
    return "-" if x is None else f"{100 * x:.2f}%"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--suite", help="a folder of study configs instead of the repository's suite")
    ap.add_argument("--studies", help="comma-separated study file names (without .json)")
    ap.add_argument("--threads", type=int, help="passed to spmopt run")
    ap.add_argument("--json", help="also write the table to this file")
    args = ap.parse_args()
    build = os.path.abspath(args.build)
    paths = suite_configs(args.suite, args.studies.split(",") if args.studies else [])
    table, worst = [], 0.0
    tmp = tempfile.mkdtemp(prefix="spm-fronts-")
    for path in paths:
        name = os.path.splitext(os.path.basename(path))[0]
        with open(path) as f:
            cfg = json.load(f)
        cfg["_path"] = path
        if "reference_front" not in cfg.get("study", {}):
            sys.exit(f"fronts_suite: {path} names no reference_front")
        out = os.path.join(tmp, name)
        wall, log = run_study(build, path, out, args.threads)
        with open(os.path.join(out, "front.json")) as f:
            front = json.load(f)
        names = [m["method"] for m in front["methods"]]
        if len(set(names)) != len(names):
            sys.exit(f"fronts_suite: {name}: two methods named alike ({names}): their evaluations "
                     "cannot be told apart in all_evaluations.csv")
        rf = front.get("reference_front") or {}
        if rf.get("warning") or rf.get("merged_share") is None:
            sys.exit(f"fronts_suite: {name}: the reference front does not measure the study: "
                     f"{rf.get('warning')}")
        check = None
        if len(cfg["study"]["objectives"]) == 2:
            shares, hv_ref = recompute_shares(out, cfg, front)
            check = abs(hv_ref - rf["hypervolume"]) / rf["hypervolume"]
        rows = []
        for m in front["methods"]:
            share = m.get("hypervolume_share_of_reference")
            if check is not None and share is not None:
                check = max(check, abs(shares.get(m["method"], 0.0) - share))
            rows.append({"method": m["method"], "share": share, "evaluations": m["evaluations"],
                         "gradient_evaluations": m["gradient_evaluations"],
                         "cost": m["evaluation_cost"],
                         "seconds": m["seconds"], "front_points": m["front_points"],
                         "warning": m.get("warning")})
        merged = rf["merged_share"]
        if check is not None:
            check = max(check, abs(shares["merged"] - merged))
            worst = max(worst, check)
        rows.append({"method": "all merged", "share": merged,
                     "evaluations": sum(r["evaluations"] for r in rows),
                     "gradient_evaluations": sum(r["gradient_evaluations"] for r in rows),
                     "cost": sum(r["cost"] for r in rows),
                     "seconds": wall, "front_points": len(front["front"]), "warning": None})
        table.append({"study": name, "config": os.path.relpath(path, ROOT),
                      "objectives": [o["metric"] for o in cfg["study"]["objectives"]],
                      "reference_points": rf["points"], "reference_hypervolume": rf["hypervolume"],
                      "reference_point": front["reference_point"], "check": check,
                      "methods": rows})
    print("| study | method | share of the reference | evaluations (with gradient) | cost "
          "| wall time (s) | check |")
    print("|---|---|---|---|---|---|---|")
    for s in table:
        for r in s["methods"]:
            note = f" ({r['warning'][:60]}...)" if r["warning"] else ""
            chk = "-" if s["check"] is None else f"{s['check']:.1e}"
            print(f"| {s['study']} | {r['method']}{note} | {pct(r['share'])} | {r['evaluations']} "
                  f"({r['gradient_evaluations']}) | {r['cost']} | {r['seconds']:.2f} | {chk} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"studies": table}, f, indent=2)
    if worst > CHECK_TOL:
        sys.exit(f"fronts_suite: a share differs from its recomputation by {worst:.3g}")


if __name__ == "__main__":
    main()
