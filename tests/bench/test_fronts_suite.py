#!/usr/bin/env python3
"""The fronts suite benchmark (bench/fronts_suite.py) on a known front.

    python3 tests/bench/test_fronts_suite.py SPMOPT

A small two-objective study (a pose held at rest, two cheap methods) is given a hand-made
reference front: a staircase of K points whose hypervolume against the study's reference point
is known in closed form. The benchmark must print a table row per method and one for all of them
merged, read the reference front's hypervolume as the closed form, and give each method the share
that this test computes itself from all_evaluations.csv (its own non-dominated filter and area).
"""
import csv
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
REL = 1e-12  # the closed form and the sums differ by rounding only


def fail(msg):
    sys.exit(f"test_fronts_suite: FAILED: {msg}")


def study(ref_front=None, ref_point=None):
    st = {"kind": "pareto", "name": "known_front",
          "variables": {"alpha1_deg": [60, 110], "alpha2_deg": [60, 110]},
          "objectives": [{"metric": "peak_torque_Nm", "sense": "min"},
                         {"metric": "mean_inverse_cond", "sense": "max"}],
          "constraints": [{"metric": "serial_margin", "min": 0.1}],
          "threads": 2,
          "methods": [{"name": "nsga2", "population": 12, "generations": 4, "seed": 3},
                      {"name": "epsilon_constraint", "points": 5,
                       "algorithm": {"name": "nlopt:LN_COBYLA", "max_evals": 20}, "seed": 1}]}
    if ref_front:
        st["reference_front"] = ref_front
        st["reference_point"] = ref_point
    return {"study": st,
            "design": {"alpha1_deg": 90, "alpha2_deg": 90, "beta_deg": 45, "gamma_deg": 30,
                       "radius_m": 0.2, "proximal_density_kg_per_m": 1.0,
                       "distal_density_kg_per_m": 1.0, "platform_density_kg_per_m3": 2700},
            "trajectory": {"kind": "harmonic_zxz", "t_start_s": 0, "t_end_s": 0.2, "dt_s": 0.1,
                           "psi": {"offset_rad": 0.3, "terms": []},
                           "phi": {"offset_rad": 0.4, "terms": []},
                           "delta": {"offset_rad": -0.2, "terms": []}}}


def area(points, ref):
    """Area dominated by minimized 2-objective points, bounded by ref (independent of the bench)."""
    best, total = ref[1], 0.0
    pts = sorted(p for p in points if p[0] < ref[0] and p[1] < ref[1])
    xs = [p[0] for p in pts] + [ref[0]]
    for i, (x, y) in enumerate(pts):
        best = min(best, y)
        total += (xs[i + 1] - x) * (ref[1] - best)
    return total


def main():
    spmopt = os.path.abspath(sys.argv[1])
    tmp = tempfile.mkdtemp(prefix="spm-test-fronts-")
    # The problem's hash, from a run without a reference front.
    first = os.path.join(tmp, "first.json")
    with open(first, "w") as f:
        json.dump(study(), f)
    r = subprocess.run([spmopt, "run", first, "--out", os.path.join(tmp, "o1"), "--quiet"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"the study without a reference front: {r.stderr}")
    with open(os.path.join(tmp, "o1", "front.json")) as f:
        f1 = json.load(f)
    torque = [p["objectives"][0] for p in f1["front"]]
    inv = [p["objectives"][1] for p in f1["front"]]
    # A staircase beyond the study's front (lower torque, higher 1/kappa: it dominates it), K
    # points from (t0, c0) to (t1, c1); reference point (T, C). Minimized: x = torque, y = -c.
    K = 9
    t0, t1 = 0.5 * min(torque), 0.9 * max(torque)
    c1, c0 = min(1.0, 1.1 * max(inv)), 0.8 * min(inv)
    T, C = 1.2 * max(torque), 0.5 * min(inv)
    pts = [(t0 + (t1 - t0) * k / (K - 1), c1 - (c1 - c0) * (1 - k / (K - 1)) ** 2) for k in range(K)]
    # Closed form: for torques in [x_k, x_k+1) the best 1/kappa is c_k (c grows with x), so the
    # area is the sum of (x_k+1 - x_k) (c_k - C), with x_K = T.
    exact = 0.0
    for k in range(K):
        nxt = pts[k + 1][0] if k + 1 < K else T
        exact += (nxt - pts[k][0]) * (pts[k][1] - C)
    suite = os.path.join(tmp, "suite")
    os.makedirs(suite)
    with open(os.path.join(suite, "known_front_front.csv"), "w") as f:
        f.write(f"# problem_hash: {f1['problem_hash']}\n# a staircase with a closed-form area\n")
        f.write("peak_torque_Nm,mean_inverse_cond\n")
        for x, c in pts:
            f.write(f"{x!r},{c!r}\n")
    with open(os.path.join(suite, "known_front.json"), "w") as f:
        json.dump(study("known_front_front.csv", [T, C]), f)
    table = os.path.join(tmp, "table.json")
    r = subprocess.run([sys.executable, os.path.join(ROOT, "bench", "fronts_suite.py"),
                        "--build", os.path.dirname(spmopt), "--suite", suite, "--json", table],
                       capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"the benchmark: {r.stdout}\n{r.stderr}")
    lines = [l for l in r.stdout.splitlines() if l.startswith("| known_front |")]
    with open(table) as f:
        s = json.load(f)["studies"][0]
    methods = [m["method"] for m in s["methods"]]
    if methods != ["nsga2", "epsilon_constraint (nlopt:LN_COBYLA)", "all merged"]:
        fail(f"the table's methods: {methods}")
    if len(lines) != 3:
        fail(f"printed rows: {lines}")
    if s["check"] is None or not s["check"] <= 1e-9:
        fail(f"the benchmark's own recomputation: check = {s['check']}")
    if abs(s["reference_hypervolume"] - exact) > REL * exact:
        fail(f"the reference hypervolume {s['reference_hypervolume']} is not {exact}")
    # Each method's share, from its feasible evaluations.
    per = {}
    with open(os.path.join(tmp, "o1", "all_evaluations.csv")) as f:
        for row in csv.DictReader(f):
            if row["feasible"] == "true":
                per.setdefault(row["method"], []).append(
                    (float(row["peak_torque_Nm"]), -float(row["mean_inverse_cond"])))
    merged = []
    for m in s["methods"]:
        if m["method"] == "all merged":
            pts_m = merged
        else:
            pts_m = per.get(m["method"], [])
            merged += pts_m
        want = area(pts_m, (T, -C)) / exact
        if m["share"] is None or abs(m["share"] - want) > 1e-9:
            fail(f"{m['method']}: share {m['share']}, recomputed {want}")
        if not 0 < want < 1:
            fail(f"{m['method']}: share {want} should be strictly between 0 and 1 here")
        print(f"{m['method']}: share {m['share']:.6f} (recomputed {want:.6f})")
    print(f"reference hypervolume {s['reference_hypervolume']!r}, closed form {exact!r}: ok")


if __name__ == "__main__":
    main()
