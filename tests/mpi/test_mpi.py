#!/usr/bin/env python3
"""Studies on several MPI ranks give the single process's outputs.

    python3 tests/mpi/test_mpi.py SPMOPT CASE [MPIEXEC]

CASE is one of:
  sweep     a sweep (a workspace, infeasible designs among its points) on 2 and 3 ranks, and a
            sweep resumed on 3 ranks after a run on 2 was stopped by SIGTERM;
  studies   an optimize study with NLopt and one with Ipopt on 2 ranks (their starts over the
            ranks), a Pareto study with every method on 2 and 3 ranks (NSGA-II's populations
            and the subproblems over the ranks), and an evaluate study whose workspace's parts
            are spread over 2 and 3 ranks;
  badconfig a config with an error: refused once (one message, from rank 0), every rank exits 2;
  kill      a worker rank killed (SIGKILL) mid-sweep, every rank stopped by SIGTERM, mpirun
            stopped by SIGINT: the job ends, the store is intact, and --resume on 3 ranks
            finishes with the single process's outputs;
  stop      an optimize study stopped by SIGTERM to rank 0 alone (it tells the workers to stop
            the starts they run) and a Pareto study by SIGTERM to every rank: exit 143, and
            --resume on 3 ranks finishes with the single process's outputs.

The outputs are compared byte for byte except what changes between two single-process runs
of one config into two folders (timings, memory, the folder's path): every CSV byte for byte,
the JSON files without those keys, report.html with times and paths masked. mpirun runs with
--oversubscribe (a 2-core machine runs 3 ranks) and, as root, with Open MPI's
OMPI_ALLOW_RUN_AS_ROOT variables.
"""
import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time

SPMOPT = os.path.abspath(sys.argv[1])
CASE = sys.argv[2]
MPIEXEC = sys.argv[3] if len(sys.argv) > 3 else "mpirun"
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1")
TMP = tempfile.mkdtemp(prefix="spm_mpi_")
# Keys whose values change between two identical single-process runs (times, memory, paths).
VOLATILE = re.compile(r"(^|_)(s|seconds|time|path|memory_MB|at)$|seconds|wall_time")


def fail(msg):
    sys.exit(f"test_mpi ({CASE}): FAILED (files in {TMP}): {msg}")


def spmopt(args, ranks=None, check=True, timeout=600):
    cmd = ([MPIEXEC, "--oversubscribe", "-n", str(ranks)] if ranks else []) + [SPMOPT] + args
    p = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=timeout)
    if check and p.returncode != 0:
        fail(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    return p


def write_config(name, cfg):
    path = os.path.join(TMP, name + ".json")
    with open(path, "w") as f:
        json.dump(cfg, f)
    return path


def base(study, dt=0.02):
    return {
        "study": study,
        "design": {"alpha1_deg": 90, "alpha2_deg": 90, "beta_deg": 45, "gamma_deg": 30,
                   "radius_m": 0.15, "proximal_density_kg_per_m": 0.432,
                   "distal_density_kg_per_m": 0.432, "platform_density_kg_per_m3": 2700,
                   "working_mode": [1, 1, 1]},
        "gravity_m_per_s2": [0, 0, -9.81],
        "trajectory": {"kind": "harmonic_zxz", "t_start_s": 0.0, "t_end_s": 6.5, "dt_s": dt,
                       "psi": {"fn": "sin", "amplitude_rad": 0.56, "omega_rad_per_s": 1.2,
                               "phase_rad": -59.9},
                       "phi": {"fn": "cos", "amplitude_rad": -0.4, "omega_rad_per_s": 0.4,
                               "phase_rad": -20.0},
                       "delta": {"fn": "sin", "amplitude_rad": -0.36, "omega_rad_per_s": 0.6,
                                 "phase_rad": -30.0}}}


def sweep_config(steps, dt=0.02, workspace=True):
    # alpha1 from 30 deg: some designs cannot follow the motion (no IK root, singular).
    cfg = base({"kind": "sweep", "name": "mpi_sweep",
                "vary": {"alpha1_deg": {"from": 30, "to": 120, "steps": steps[0]},
                         "beta_deg": {"from": 15, "to": 80, "steps": steps[1]}},
                "threads": 1}, dt)
    if workspace:
        cfg["workspace"] = {"tilt_max_deg": 30, "torsion_deg": [-30, 30], "samples": 200}
    return cfg


def strip(j):
    if isinstance(j, dict):
        return {k: strip(v) for k, v in j.items() if not VOLATILE.search(k)}
    if isinstance(j, list):
        return [strip(v) for v in j]
    return j


def tokens(path, folder, resumed=False):
    text = open(path).read().replace(folder, "OUT")
    if resumed:  # the report's account of the store's runs (the first run or a resume)
        text = re.sub(r"This is run \d+[.,][^<]*</p>", "This is run N.</p>", text)
    return re.findall(r"[0-9][0-9.e+-]*|[A-Za-z_]+|[^\sA-Za-z0-9_]", text)


def short_decimal(t):
    """A decimal of at most 4 significant digits: how the reports print seconds (a timing can
    come out the same in two runs by chance, so the two references do not find them all). Every
    result in a report is also in the JSON and CSV outputs, compared exactly."""
    return re.fullmatch(r"0\.0*[1-9][0-9]{0,3}|[1-9][0-9]{0,3}\.[0-9]*", t) is not None and \
        len(t.replace(".", "").lstrip("0")) <= 4


def volatile_tokens(a, b, name):
    """The positions of report tokens that differ between two single-process runs."""
    ta, tb = tokens(os.path.join(a, name), a), tokens(os.path.join(b, name), b)
    if len(ta) != len(tb):
        fail(f"two single-process runs give reports of different lengths ({name})")
    return {i for i, (x, y) in enumerate(zip(ta, tb)) if x != y}


def store_rows(folder):
    """The store's evaluations by (task, seq), every column but the row's id, time and
    checksum (which covers the time)."""
    db = sqlite3.connect(f"file:{folder}/study.sqlite?mode=ro", uri=True)
    cur = db.execute("SELECT * FROM evaluations")
    names = [c[0] for c in cur.description]
    keep = [i for i, n in enumerate(names) if n not in ("id", "seconds", "recorded_at", "checksum")]
    rows = {}
    for r in cur.fetchall():
        rec = dict(zip(names, r))
        rows[(rec["task"], rec["seq"])] = tuple(r[i] for i in keep)
    db.close()
    return rows


def compare(a, b, what, volatile=None, resumed=False):
    # SQLite's write-ahead log of the store: left beside it when a connection to the store was
    # still open elsewhere as the run closed it (seen once in about 20 interrupted runs, after
    # mpirun's SIGINT); the store itself is checked by integrity_check() below.
    def listing(d):
        return sorted(f for f in os.listdir(d) if not f.endswith(("-wal", "-shm")))

    fa, fb = listing(a), listing(b)
    if fa != fb:
        fail(f"{what}: the folders hold different files: {fa} against {fb}")
    for name in fa:
        pa, pb = os.path.join(a, name), os.path.join(b, name)
        if name.endswith(".csv"):
            if open(pa, "rb").read() != open(pb, "rb").read():
                fail(f"{what}: {name} differs")
        elif name.endswith(".json"):
            ja, jb = strip(json.load(open(pa))), strip(json.load(open(pb)))
            if resumed:  # the store's record of the runs (resumed, run, evaluations reused)
                ja.pop("store", None)
                jb.pop("store", None)
            if ja != jb:
                fail(f"{what}: {name} differs beyond timings and paths")
        elif name.endswith(".html"):
            ta, tb = tokens(pa, a, resumed), tokens(pb, b, resumed)
            skip = (volatile or {}).get(name, set())
            if len(ta) != len(tb) or any(x != y and not short_decimal(x)
                                         for i, (x, y) in enumerate(zip(ta, tb)) if i not in skip):
                fail(f"{what}: {name} differs beyond timings and paths")
    if "study.sqlite" in fa:  # what a worker computed is stored as the single process stores it
        ra, rb = store_rows(a), store_rows(b)
        if ra.keys() != rb.keys():
            fail(f"{what}: the stores hold different evaluations ({len(ra)} against {len(rb)})")
        bad = [k for k in ra if ra[k] != rb[k]]
        if bad:
            fail(f"{what}: {len(bad)} stored evaluations differ, the first {bad[0]}:\n"
                 f"{ra[bad[0]]}\n{rb[bad[0]]}")
    return [f for f in fa if f.endswith((".csv", ".json", ".html"))]


def single_runs(cfg_path, what, threads=None):
    """Two single-process runs: the first folder, and the report tokens that differ."""
    ref, again = os.path.join(TMP, what + "_1"), os.path.join(TMP, what + "_1b")
    extra = ["--threads", str(threads)] if threads else []
    for out in (ref, again):
        spmopt(["run", cfg_path, "--out", out, "--quiet"] + extra)
    compare(ref, again, "two single-process runs", {"report.html": volatile_tokens(ref, again, "report.html")})
    return ref, {"report.html": volatile_tokens(ref, again, "report.html")}


def single_and_ranks(cfg_path, ranks_list, what):
    ref, volatile = single_runs(cfg_path, what)
    for n in ranks_list:
        out = os.path.join(TMP, f"{what}_{n}")
        spmopt(["run", cfg_path, "--out", out, "--quiet"], ranks=n)
        files = compare(ref, out, f"{what} on {n} ranks", volatile)
        print(f"{what}: {n} ranks give the single process's {', '.join(files)}")
    return ref


def case_sweep():
    cfg = write_config("sweep", sweep_config([13, 11]))
    ref = single_and_ranks(cfg, [2, 3], "sweep")
    summary = json.load(open(os.path.join(ref, "summary.json")))
    if not 0 < summary["feasible_points"] < summary["points"]:
        fail(f"the sweep should mix feasible and infeasible points: {summary['feasible_points']}"
             f" of {summary['points']} feasible")


def case_studies():
    nlopt = base({"kind": "optimize", "name": "mpi_nlopt",
                  "variables": {"alpha1_deg": [60, 110], "beta_deg": [20, 70]},
                  "objective": {"metric": "rms_torque_Nm", "sense": "min"},
                  "constraints": [{"metric": "serial_margin", "min": 0.1}],
                  "algorithm": {"name": "nlopt:LN_COBYLA", "max_evals": 60, "starts": 3,
                                "seed": 2},
                  "threads": 2}, 0.05)
    ipopt = base({"kind": "optimize", "name": "mpi_ipopt",
                  "variables": {"alpha1_deg": [60, 110], "beta_deg": [20, 70]},
                  "objective": {"metric": "rms_torque_Nm", "sense": "min"},
                  "constraints": [{"metric": "serial_margin", "min": 0.1}],
                  "algorithm": {"name": "ipopt", "max_evals": 30, "starts": 2, "seed": 2},
                  "threads": 2}, 0.05)
    pareto = base({"kind": "pareto", "name": "mpi_pareto",
                   "variables": {"alpha1_deg": [60, 110], "alpha2_deg": [60, 110]},
                   "objectives": [{"metric": "peak_torque_Nm", "sense": "min"},
                                  {"metric": "mean_inverse_cond", "sense": "max"}],
                   "constraints": [{"metric": "serial_margin", "min": 0.1}],
                   "threads": 2,
                   "methods": [
                       {"name": "hybrid", "evaluations": 300, "seed": 1},
                       {"name": "nnc", "points": 5,
                        "algorithm": {"name": "nlopt:LD_SLSQP", "max_evals": 10}, "seed": 1},
                       {"name": "nnc", "points": 3,
                        "algorithm": {"name": "ipopt", "max_evals": 10}, "seed": 1},
                       {"name": "epsilon_constraint", "points": 5,
                        "algorithm": {"name": "nlopt:LN_COBYLA", "max_evals": 15}, "seed": 1},
                       {"name": "nsga2", "population": 12, "generations": 4, "seed": 3}]},
                  0.05)
    # An evaluate study with a workspace of several parts (16384 orientations each), the last
    # one short, and orientations out of reach: its parts over the ranks, added in order.
    evaluate = base({"kind": "evaluate", "name": "mpi_evaluate", "threads": 1}, 0.05)
    evaluate["design"]["alpha2_deg"] = 70
    evaluate["workspace"] = {"tilt_max_deg": 60, "torsion_deg": [-40, 40], "samples": 40000}
    for name, cfg, ranks in (("nlopt", nlopt, [2]), ("ipopt", ipopt, [2]),
                             ("pareto", pareto, [2, 3]), ("evaluate", evaluate, [2, 3])):
        single_and_ranks(write_config(name, cfg), ranks, name)
    # The workspace's parts on 2 threads of one process: the same outputs as on one.
    ref, volatile = single_runs(os.path.join(TMP, "evaluate.json"), "evaluate_2threads", threads=2)
    compare(os.path.join(TMP, "evaluate_1"), ref, "evaluate on 2 threads", volatile)
    print("evaluate: 2 threads give 1 thread's outputs")
    summary = json.load(open(os.path.join(TMP, "evaluate_1", "summary.json")))
    share = summary["metrics"]["workspace_reachable_share"]
    if not 0 < share < 1:
        fail(f"the evaluate study's workspace should be partly out of reach: share {share}")


def case_badconfig():
    cfg = sweep_config([3, 3])
    cfg["study"]["vary"]["beta_deg"]["steps"] = -4
    path = write_config("bad", cfg)
    for n in (2, 3):
        p = spmopt(["run", path, "--out", os.path.join(TMP, "bad")], ranks=n, check=False)
        if p.returncode != 2:
            fail(f"a bad config on {n} ranks exited {p.returncode}, not 2:\n{p.stderr}")
        refusals = p.stderr.count("spmopt: invalid config")
        if refusals != 1 or "/study/vary/beta_deg/steps" not in p.stderr:
            fail(f"a bad config on {n} ranks should be refused once, naming its key:\n{p.stderr}")
        if os.path.exists(os.path.join(TMP, "bad", "study.sqlite")):
            fail("a refused config left a store")
    print("badconfig: refused once by rank 0, every rank exited 2")


def rank_pids(mpirun_pid):
    """{rank: pid} of the processes mpirun started."""
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = open(f"/proc/{d}/stat").read()
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            if ppid != mpirun_pid:
                continue
            env = open(f"/proc/{d}/environ", "rb").read().split(b"\0")
        except OSError:
            continue
        for e in env:
            if e.startswith(b"OMPI_COMM_WORLD_RANK="):
                out[int(e.split(b"=")[1])] = int(d)
    return out


def stored_points(folder):
    try:
        db = sqlite3.connect(f"file:{folder}/study.sqlite?mode=ro", uri=True, timeout=1)
        n = db.execute("SELECT count(*) FROM evaluations").fetchone()[0]
        db.close()
        return n
    except sqlite3.Error:
        return 0


def store_counts(folder):
    """(evaluations, finished tasks) in a study's store."""
    db = sqlite3.connect(f"file:{folder}/study.sqlite?mode=ro", uri=True)
    n = db.execute("SELECT count(*) FROM evaluations").fetchone()[0]
    t = db.execute("SELECT count(*) FROM tasks").fetchone()[0]
    db.close()
    return n, t


def interrupted_then_resumed(cfg_path, ref, volatile, out, interrupt, what="sweep"):
    """Starts the study on 2 ranks into `out`, calls interrupt(mpirun, pids) once some points
    are stored, then resumes it on 3 ranks and compares it with `ref`."""
    cmd = [MPIEXEC, "--oversubscribe", "-n", "2", SPMOPT, "run", cfg_path, "--out", out,
           "--quiet"]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    t0 = time.time()
    while stored_points(out) == 0:
        if p.poll() is not None or time.time() - t0 > 120:
            fail(f"the sweep ended (or hung) before any point was stored: {p.communicate()}")
        time.sleep(0.02)
    pids = {}
    while len(pids) < 2 and time.time() - t0 < 120:
        pids = rank_pids(p.pid)
    interrupt(p, pids)
    _, err = p.communicate(timeout=120)
    if p.returncode == 0:
        fail("the interrupted sweep exited 0")
    stored = stored_points(out)
    if what != "sweep":  # an optimize or Pareto study: its evaluations and tasks as the reference's
        total, tasks = store_counts(ref)
        done = store_counts(out)[1]
        if not 0 < stored < total or done >= tasks:
            fail(f"the interruption should leave part of the {what} stored: {stored} of {total} "
                 f"evaluations, {done} of {tasks} tasks finished")
        r = spmopt(["run", cfg_path, "--out", out, "--resume"], ranks=3)
        if "resuming the study" not in r.stdout:
            fail(f"--resume did not resume:\n{r.stdout}")
        compare(ref, out, f"the resumed {what}", volatile, resumed=True)
        db = sqlite3.connect(f"file:{out}/study.sqlite?mode=ro", uri=True)
        ok = db.execute("PRAGMA integrity_check").fetchone()[0]
        db.close()
        if ok != "ok" or store_counts(out) != (total, tasks):
            fail(f"the resumed store: integrity_check says {ok!r}, {store_counts(out)} "
                 f"(evaluations, tasks) where the single process stored {(total, tasks)}")
        return p.returncode, stored, total
    total = json.load(open(os.path.join(ref, "summary.json")))["points"]
    if not 0 < stored < total:
        fail(f"the interruption should leave part of the sweep stored: {stored} of {total}")
    r = spmopt(["run", cfg_path, "--out", out, "--resume"], ranks=3)
    if "resuming the study" not in r.stdout:
        fail(f"--resume did not resume:\n{r.stdout}")
    compare(ref, out, "the resumed sweep", volatile, resumed=True)
    db = sqlite3.connect(f"file:{out}/study.sqlite?mode=ro", uri=True)
    ok = db.execute("PRAGMA integrity_check").fetchone()[0]
    n = db.execute("SELECT count(DISTINCT seq) FROM evaluations WHERE task = 'sweep'").fetchone()[0]
    db.close()
    if ok != "ok" or n != total:
        fail(f"the resumed store: integrity_check says {ok!r}, {n} of {total} points")
    return p.returncode, stored, total


def case_kill():
    # Long enough (about 2 s on 2 cores) to be stopped midway; all cores on every rank.
    cfg = sweep_config([80, 50], dt=0.001, workspace=False)
    cfg["study"]["threads"] = 0
    cfg = write_config("kill", cfg)
    ref, volatile = single_runs(cfg, "kill")
    rc, stored, total = interrupted_then_resumed(
        cfg, ref, volatile, os.path.join(TMP, "killed"),
        lambda p, pids: os.kill(pids[1], signal.SIGKILL))
    print(f"kill: rank 1 killed with {stored} of {total} points stored (mpirun exited {rc}); "
          "resumed on 3 ranks: the single process's outputs")
    # What Slurm does at a time limit: SIGTERM to every process of the job step.
    rc, stored, total = interrupted_then_resumed(
        cfg, ref, volatile, os.path.join(TMP, "terminated"),
        lambda p, pids: [os.kill(pid, signal.SIGTERM) for pid in pids.values()])
    if rc != 143:
        fail(f"a sweep on 2 ranks stopped by SIGTERM exited {rc}, not 143")
    print(f"kill: SIGTERM to every rank with {stored} of {total} points stored: exit 143; "
          "resumed on 3 ranks: the single process's outputs")
    # Ctrl-C: mpirun stops the job (and exits 1, Open MPI's own code).
    rc, stored, total = interrupted_then_resumed(
        cfg, ref, volatile, os.path.join(TMP, "interrupted"),
        lambda p, pids: p.send_signal(signal.SIGINT))
    print(f"kill: SIGINT to mpirun with {stored} of {total} points stored: mpirun exited {rc}; "
          "resumed on 3 ranks: the single process's outputs")


def case_stop():
    # Starts and subproblems run on every rank; a stop reaches those out on the workers.
    opt = base({"kind": "optimize", "name": "mpi_stop_optimize",
                "variables": {"alpha1_deg": [60, 110], "beta_deg": [20, 70]},
                "objective": {"metric": "rms_torque_Nm", "sense": "min"},
                "constraints": [{"metric": "serial_margin", "min": 0.1}],
                "algorithm": {"name": "nlopt:LN_COBYLA", "max_evals": 150, "starts": 12,
                              "seed": 5},
                "threads": 1}, 0.001)
    cfg = write_config("stop_optimize", opt)
    ref, volatile = single_runs(cfg, "stop_optimize")
    # SIGTERM to rank 0 alone: it stops handing out starts and tells the workers to stop theirs.
    rc, stored, total = interrupted_then_resumed(
        cfg, ref, volatile, os.path.join(TMP, "stop_optimize_0"),
        lambda p, pids: os.kill(pids[0], signal.SIGTERM), "optimize study")
    if rc != 143:
        fail(f"an optimize study on 2 ranks stopped by SIGTERM to rank 0 exited {rc}, not 143")
    print(f"stop: optimize study, SIGTERM to rank 0 with {stored} of {total} evaluations stored: "
          "exit 143; resumed on 3 ranks: the single process's outputs")
    par = base({"kind": "pareto", "name": "mpi_stop_pareto",
                "variables": {"alpha1_deg": [60, 110], "alpha2_deg": [60, 110]},
                "objectives": [{"metric": "peak_torque_Nm", "sense": "min"},
                               {"metric": "mean_inverse_cond", "sense": "max"}],
                "constraints": [{"metric": "serial_margin", "min": 0.1}],
                "threads": 1,
                "methods": [{"name": "epsilon_constraint", "points": 12,
                             "algorithm": {"name": "nlopt:LN_COBYLA", "max_evals": 60},
                             "seed": 1}]}, 0.002)
    cfg = write_config("stop_pareto", par)
    ref, volatile = single_runs(cfg, "stop_pareto")
    rc, stored, total = interrupted_then_resumed(
        cfg, ref, volatile, os.path.join(TMP, "stop_pareto_all"),
        lambda p, pids: [os.kill(pid, signal.SIGTERM) for pid in pids.values()], "Pareto study")
    if rc != 143:
        fail(f"a Pareto study on 2 ranks stopped by SIGTERM exited {rc}, not 143")
    print(f"stop: Pareto study, SIGTERM to every rank with {stored} of {total} evaluations "
          "stored: exit 143; resumed on 3 ranks: the single process's outputs")


{"sweep": case_sweep, "studies": case_studies, "badconfig": case_badconfig,
 "kill": case_kill, "stop": case_stop}[CASE]()
print(f"test_mpi ({CASE}): passed")
