#!/usr/bin/env python3
"""Make the dense reference front of a study of the fronts suite (bench/fronts/README.md).

    python3 bench/fronts/make_reference.py [--build build] NAME [NAME ...]

For each NAME, bench/fronts/NAME.json's problem (design, gravity, trajectory, variables,
objectives, constraints: everything the problem hash covers) is solved once with far larger
budgets than any method of the suite gets (DENSE_METHODS below: two NSGA-II runs of 50,000
evaluations or more each with different seeds, a derivative-free epsilon-constraint method at
201 levels with two starts, and for two objectives nnc with SLSQP at 201 points with three starts).
The config that does it is written to bench/fronts/dense/NAME_dense.json (kept in the repository:
how the front was made), run with build/spmopt, and its merged front's objective columns are
written to bench/fronts/NAME_front.csv with the problem hash and the run's figures as comments.
The study config's `reference_point` is then set to the reference front's nadir padded by 10% of
its range (each objective in its natural sense), so that the point is fixed and visible.

Run it again only when a study's problem changes: the study then refuses the old front (its hash
no longer matches) and says so.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def dense_methods(objectives):
    """The reference's methods: global search twice, then two kinds of scalarized refinement."""
    three = len(objectives) == 3
    pop = 300 if three else 200
    methods = [
        {"name": "nsga2", "population": pop, "generations": 250, "seed": 7},
        {"name": "nsga2", "population": pop, "generations": 250, "seed": 8},
        {"name": "epsilon_constraint", "points": 231 if three else 201,
         "algorithm": {"name": "nlopt:LN_COBYLA", "max_evals": 150},
         "starts_per_point": 2, "seed": 7},
    ]
    # nnc's normal constraints weigh every objective with both signs: with three objectives a
    # maximum-type metric (peak torque) among them has no smooth form, so only the derivative-free
    # variant runs there.
    if three:
        methods.append({"name": "nnc", "points": 231,
                        "algorithm": {"name": "nlopt:LN_COBYLA", "max_evals": 150},
                        "starts_per_point": 1, "seed": 7})
    else:
        methods.append({"name": "nnc", "points": 201,
                        "algorithm": {"name": "nlopt:LD_SLSQP", "max_evals": 60},
                        "starts_per_point": 3, "seed": 7})
    return methods


def padded_nadir(rows, objectives):
    """The reference front's nadir padded by 10% of its range, in each objective's sense."""
    ref = []
    for j, o in enumerate(objectives):
        col = [r[j] for r in rows]
        lo, hi = min(col), max(col)
        span = hi - lo if hi > lo else max(abs(hi), 1.0)
        ref.append(hi + 0.1 * span if o["sense"] == "min" else lo - 0.1 * span)
    return ref


def make(build, name):
    study_path = os.path.join(HERE, name + ".json")
    with open(study_path) as f:
        cfg = json.load(f)
    st = cfg["study"]
    dense = json.loads(json.dumps(cfg))
    dense["comment"] = (f"How bench/fronts/{name}_front.csv was made: the problem of "
                        f"bench/fronts/{name}.json solved once with far larger budgets than the "
                        "suite's methods (bench/fronts/make_reference.py). Its merged front is "
                        "the reference.")
    ds = dense["study"]
    ds["name"] = name + "_reference"
    ds.pop("reference_front", None)
    ds.pop("reference_point", None)
    ds.pop("method", None)
    ds["methods"] = dense_methods(st["objectives"])
    if dense["trajectory"].get("file"):
        dense["trajectory"]["file"] = os.path.join("..", dense["trajectory"]["file"])
    os.makedirs(os.path.join(HERE, "dense"), exist_ok=True)
    dense_path = os.path.join(HERE, "dense", name + "_dense.json")
    with open(dense_path, "w") as f:
        json.dump(dense, f, indent=2)
        f.write("\n")
    out = tempfile.mkdtemp(prefix=f"spm-ref-{name}-")
    t0 = time.monotonic()
    r = subprocess.run([os.path.join(build, "spmopt"), "run", dense_path, "--out", out,
                        "--force", "--quiet"], capture_output=True, text=True)
    wall = time.monotonic() - t0
    if r.returncode != 0:
        sys.exit(f"make_reference: {name}: spmopt failed ({r.returncode}):\n{r.stderr}")
    with open(os.path.join(out, "front.json")) as f:
        front = json.load(f)
    names = [o["metric"] for o in st["objectives"]]
    rows = []
    with open(os.path.join(out, "front.csv")) as f:
        for row in csv.DictReader(f):
            rows.append([float(row[n]) for n in names])
    evals = sum(m["evaluations"] for m in front["methods"])
    csv_path = os.path.join(HERE, name + "_front.csv")
    with open(csv_path, "w") as f:
        f.write(f"# problem_hash: {front['problem_hash']}\n")
        f.write(f"# The dense reference front of bench/fronts/{name}.json: the merged front of "
                f"bench/fronts/dense/{name}_dense.json ({len(rows)} designs of {evals} "
                f"evaluations, {wall:.0f} s on {os.cpu_count()} cores, spmopt "
                f"{front['tool']['version']}); made by bench/fronts/make_reference.py.\n")
        for m in front["methods"]:
            f.write(f"# {m['method']}: {m['evaluations']} evaluations, {m['front_points']} "
                    f"front points, {m['hypervolume_ratio_to_merged']} of the merged "
                    "hypervolume\n")
        f.write(",".join(names) + "\n")
        for row in rows:
            f.write(",".join(repr(x) for x in row) + "\n")
    st["reference_point"] = padded_nadir(rows, st["objectives"])
    with open(study_path, "w") as f:
        json.dump(cfg, f, indent=2)
        f.write("\n")
    print(f"{name}: {len(rows)} front points from {evals} evaluations in {wall:.0f} s; "
          f"reference point {st['reference_point']}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("names", nargs="+")
    args = ap.parse_args()
    for n in args.names:
        make(os.path.abspath(args.build), n)


if __name__ == "__main__":
    main()
