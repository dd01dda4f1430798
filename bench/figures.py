#!/usr/bin/env python3
"""Every speed figure of the tool in one run, beside its target, with the machine it ran on.

Run through scripts/bench.sh (which builds first). It runs bench/bench_core (the per-sample,
per-trajectory and gradient figures, CPU time, one thread) and times the studies the targets
name: the default Pareto study (./run.sh's), the same with one thread (each method's cost per
evaluation), and a 60 x 60 sweep with one and two threads. Figures are printed as the ratios
the targets are stated in, as a Markdown table; --json FILE also writes them as JSON.
Benchmarks measure, tests check results: nothing here fails on a missed target (the exit code
is 0 unless a command fails), the "met" column says.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def sh(cmd):
    return subprocess.run(cmd, capture_output=True, text=True, check=False).stdout


def machine():
    info = {}
    for line in sh(["lscpu"]).splitlines():
        k, _, v = line.partition(":")
        info[k.strip()] = v.strip()
    flags = info.get("Flags", "").split()
    isa = "avx512" if "avx512f" in flags else "avx2" if "avx2" in flags else "sse2"
    mem = ""
    try:
        with open("/proc/meminfo") as f:
            kb = int(f.readline().split()[1])
            mem = f"{kb / 1024 / 1024:.1f} GiB"
    except OSError:
        pass
    rev = sh(["git", "-C", ROOT, "describe", "--always", "--dirty"]).strip()
    return {
        "cpu": info.get("Model name", platform.processor()),
        "cpus": info.get("CPU(s)", str(os.cpu_count())),
        "threads_per_core": info.get("Thread(s) per core", "?"),
        "best_isa": isa,
        "memory": mem,
        "kernel": platform.release(),
        "revision": rev,
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def load():
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def bench_core(build, extra):
    exe = os.path.join(build, "bench", "bench_core")
    out = subprocess.run([exe, "--benchmark_format=json"] + extra, capture_output=True,
                         text=True, check=True).stdout
    # Nanoseconds: per sample where the benchmark counts samples (its time_per_sample counter, an
    # inverted rate, in seconds), else per iteration (CPU time).
    # With --benchmark_repetitions, each benchmark's median.
    scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}
    runs = json.loads(out)["benchmarks"]
    if any(b.get("run_type") == "aggregate" for b in runs):
        runs = [b for b in runs if b.get("aggregate_name") == "median"]
    return {b.get("run_name", b["name"]): b["time_per_sample"] * 1e9 if "time_per_sample" in b
            else b["cpu_time"] * scale[b["time_unit"]] for b in runs}


def run_study(build, config, out, threads=None):
    cmd = [os.path.join(build, "spmopt"), "run", config, "--out", out, "--force", "--quiet"]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    t = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.monotonic() - t
    if r.returncode != 0:
        sys.exit(f"bench: {' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
    return wall


def per_eval_ms(front):
    """Each method's milliseconds per model evaluation (its own seconds / its evaluations)."""
    return {m["method"]: 1e3 * m["seconds"] / max(1, m["evaluations"]) for m in front["methods"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--no-sweep", action="store_true", help="skip the 60 x 60 sweeps (three runs each with 1 and 2 threads, about 15 s)")
    ap.add_argument("--benchmark-args", default="",
                    help="extra bench_core arguments, e.g. --benchmark_repetitions=3")
    args = ap.parse_args()
    m = machine()
    rows = []  # (figure, target, value text, met or None, command)

    def row(fig, target, text, met, cmd):
        rows.append({"figure": fig, "target": target, "value": text, "met": met, "command": cmd})

    load0 = load()
    b = bench_core(args.build, args.benchmark_args.split())
    bc = "build/bench/bench_core (CPU time, 1 thread)"
    v1, v2 = b["BM_VectorizedSampleTorqueAndCond"], b["BM_VectorizedSampleWithSplit"]
    row("sample, torque + condition number (vectorized)", "<= 100 ns (aim 60)", f"{v1:.1f} ns",
        v1 <= 100, bc + ": BM_VectorizedSampleTorqueAndCond")
    row("sample, with the split (vectorized)", "<= 150 ns", f"{v2:.1f} ns", v2 <= 150,
        bc + ": BM_VectorizedSampleWithSplit")
    s1, s2 = b["BM_SampleTorqueAndCond"], b["BM_SampleWithSplit"]
    row("the same, scalar reference path", "", f"{s1:.0f} ns, {s2:.0f} ns "
        f"({s1 / v1:.1f}x, {s2 / v2:.1f}x the vectorized)", None,
        bc + ": BM_SampleTorqueAndCond, BM_SampleWithSplit")
    tr, trs = b["BM_PaperTrajectory"], b["BM_PaperTrajectoryWithSplit"]
    row("paper trajectory: metrics (with the split)", "", f"{tr / 1e3:.0f} us ({trs / 1e3:.0f} us)"
        f", {1e9 / trs:.0f} designs/s", None, bc + ": BM_PaperTrajectory, ...WithSplit")
    g = b["BM_PaperTrajectoryGradient"]
    row("8-direction gradient of every metric / one evaluation with the split", "<= 4x",
        f"{g / 1e6:.2f} ms / {trs / 1e3:.0f} us = {g / trs:.1f}x", g / trs <= 4,
        bc + ": BM_PaperTrajectoryGradient / BM_PaperTrajectoryWithSplit")
    gc, gs = (b.get("BM_PaperTrajectoryGradientNoClearance"),
              b.get("BM_PaperTrajectoryGradientNoClearanceNoSplit"))
    if gc and gs:
        row("  the same without the clearance, and without the split too", "",
            f"{gc / 1e6:.2f} ms ({gc / trs:.1f}x), {gs / 1e6:.2f} ms ({gs / trs:.1f}x), the "
            f"scalar evaluation {b['BM_PaperTrajectoryWithSplitScalar'] / 1e3:.0f} us", None,
            bc + ": BM_PaperTrajectoryGradientNoClearance, ...NoSplit (GradientRequest), "
            "BM_PaperTrajectoryWithSplitScalar")

    tmp = tempfile.mkdtemp(prefix="spm-bench-")
    cfg = os.path.join(ROOT, "configs", "paper_pareto.json")
    wall = run_study(args.build, cfg, os.path.join(tmp, "pareto"))
    with open(os.path.join(tmp, "pareto", "front.json")) as f:
        front = json.load(f)
    cmd = "spmopt run configs/paper_pareto.json --force (the default study, ./run.sh)"
    row("default study, wall time", "<= 10 s", f"{wall:.2f} s", wall <= 10, cmd)
    ref = front.get("reference_front")
    if ref and ref.get("merged_share") is not None:
        share = ref["merged_share"]
        row("its merged front / the dense reference front (hypervolume)", ">= 99.8%",
            f"{100 * share:.3f}% of {ref['points']} points' {ref['hypervolume']:.6g}",
            share >= 0.998, cmd + "; front.json reference_front")
        for mm in front["methods"]:
            s = mm.get("hypervolume_share_of_reference")
            row(f"  share of the reference: {mm['method']}", "",
                "not shown: " + str(mm["warning"]) if s is None else f"{100 * s:.2f}%", None,
                f"{mm['evaluations']} evaluations, {mm['seconds']:.2f} s")
    wall1 = run_study(args.build, cfg, os.path.join(tmp, "pareto1"), threads=1)
    with open(os.path.join(tmp, "pareto1", "front.json")) as f:
        pe = per_eval_ms(json.load(f))
    slsqp = next((v for k, v in pe.items() if "SLSQP" in k), None)
    ipopt = next((v for k, v in pe.items() if "ipopt" in k), None)
    cmd1 = "spmopt run configs/paper_pareto.json --threads 1: each method's seconds / evaluations"
    row("default study, one thread, wall time", "", f"{wall1:.2f} s", None, cmd1)
    for k, v in pe.items():
        row(f"  cost per evaluation: {k}", "", f"{v:.3f} ms", None, cmd1)
    nsga = next((v for k, v in pe.items() if k == "nsga2"), None)
    if nsga:
        row("NSGA-II population: cost per evaluation (1 thread) / the benchmark's trajectory",
            "<= 1.3x", f"{nsga * 1e3:.0f} us / {trs / 1e3:.0f} us = {nsga * 1e6 / trs:.2f}x",
            nsga * 1e6 / trs <= 1.3, cmd1 + "; " + bc + ": BM_PaperTrajectoryWithSplit")
    if slsqp and ipopt:
        row("Ipopt per evaluation / SLSQP per evaluation (same problem)", "<= 2x",
            f"{ipopt:.2f} / {slsqp:.2f} ms = {ipopt / slsqp:.2f}x", ipopt / slsqp <= 2, cmd1)

    # Gradient solvers on one epigraph problem: cost per evaluation (their starts' seconds over
    # their evaluations, one thread).
    base_cfg = os.path.join(ROOT, "bench", "optimize_peak_torque.json")
    with open(base_cfg) as f:
        ocfg = json.load(f)
    per = {}
    for alg in ["nlopt:LD_SLSQP", "nlopt:LD_MMA", "ipopt"]:
        ocfg["study"]["algorithm"]["name"] = alg
        path = os.path.join(tmp, alg.replace(":", "_") + ".json")
        with open(path, "w") as f:
            json.dump(ocfg, f)
        run_study(args.build, path, os.path.join(tmp, "opt_" + alg.replace(":", "_")), threads=1)
        with open(os.path.join(tmp, "opt_" + alg.replace(":", "_"), "result.json")) as f:
            res = json.load(f)
        secs = sum(s["seconds"] for s in res["starts"])
        evals = sum(s["evaluations"] for s in res["starts"])
        per[alg] = 1e3 * secs / max(1, evals)
    cmdo = "spmopt run bench/optimize_peak_torque.json --threads 1, algorithm replaced"
    for alg in ["nlopt:LD_MMA", "ipopt"]:
        r = per[alg] / per["nlopt:LD_SLSQP"]
        row(f"epigraph problem: {alg} per evaluation / LD_SLSQP's", "<= 2x",
            f"{per[alg]:.2f} / {per['nlopt:LD_SLSQP']:.2f} ms = {r:.2f}x", r <= 2, cmdo)

    if not args.no_sweep:
        sw = os.path.join(ROOT, "bench", "sweep_60x60.json")
        # Three runs of each, alternating (a neighbour's load on a shared machine hits both): the
        # medians of the wall times and of the evaluation loops.
        walls, loops = {1: [], 2: []}, {1: [], 2: []}
        for _ in range(3):
            for th in (1, 2):
                walls[th].append(run_study(args.build, sw, os.path.join(tmp, f"sweep{th}"),
                                           threads=th))
                with open(os.path.join(tmp, f"sweep{th}", "summary.json")) as f:
                    loops[th].append(json.load(f)["wall_time_s"])
        t1, t2 = statistics.median(walls[1]), statistics.median(walls[2])
        cmdw = "spmopt run bench/sweep_60x60.json --threads 1 | 2 (medians of 3 runs)"
        row("60 x 60 sweep, 2 threads / 1 thread", ">= 1.85x",
            f"{t1:.2f} s / {t2:.2f} s = {t1 / t2:.2f}x", t1 / t2 >= 1.85, cmdw)
        # The evaluation loop alone (summary.json's wall_time_s): the sweep without its fixed
        # costs (start, sweep.csv, the report's plots, the store's close).
        l1, l2 = statistics.median(loops[1]), statistics.median(loops[2])
        with open(os.path.join(tmp, "sweep1", "summary.json")) as f:
            points = json.load(f)["points"]
        row("  its evaluation loop alone (summary.json wall_time_s), 2 threads / 1", ">= 1.85x",
            f"{l1:.3f} s / {l2:.3f} s = {l1 / l2:.2f}x", l1 / l2 >= 1.85, cmdw)
        per = t1 / points * 1e9
        base = b.get("BM_SweepDesign")
        name = "BM_SweepDesign (the same work per design)"
        if base is None:
            base, name = trs, "BM_PaperTrajectoryWithSplit (without the workspace GCI)"
        row("sweep's cost per design (1 thread) / the benchmark's", "<= 1.3x",
            f"{per / 1e3:.0f} us / {base / 1e3:.0f} us = {per / base:.2f}x", per / base <= 1.3,
            cmdw + "; " + bc + ": " + name)
        pl = l1 / points * 1e9
        row("  its evaluation loop's cost per design / the benchmark's", "<= 1.3x",
            f"{pl / 1e3:.0f} us / {base / 1e3:.0f} us = {pl / base:.2f}x", pl / base <= 1.3,
            cmdw + "; summary.json wall_time_s")

    print(f"# spmopt speed figures, {m['date']}, revision {m['revision']}")
    print(f"Machine: {m['cpu']}, {m['cpus']} CPUs ({m['threads_per_core']} thread(s) per core), "
          f"best instruction set {m['best_isa']}, {m['memory']}, Linux {m['kernel']}; "
          f"load average {load0} at the start, {load()} at the end.\n")
    print("| figure | target | measured | met | command |")
    print("|---|---|---|---|---|")
    for r in rows:
        met = "" if r["met"] is None else ("yes" if r["met"] else "**no**")
        print(f"| {r['figure']} | {r['target']} | {r['value']} | {met} | {r['command']} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": m, "load": [load0, load()], "figures": rows,
                       "bench_core_ns": b}, f, indent=1)


if __name__ == "__main__":
    main()
