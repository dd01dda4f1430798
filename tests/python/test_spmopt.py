"""The Python module against the command: the same numbers, the same files (pytest, from ctest
as Python.module; SPMOPT names the spmopt binary, PYTHONPATH holds build/python)."""
import json
import os
import re
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

import spmopt

SPMOPT = os.environ["SPMOPT"]
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

# A design of this project's own, not the paper's: R = 0.15 m, real densities, other angles.
OWN = {"alpha1_deg": 75, "alpha2_deg": 95, "beta_deg": 40, "gamma_deg": 35, "radius_m": 0.15,
       "proximal_density_kg_per_m": 0.432, "distal_density_kg_per_m": 0.5,
       "platform_density_kg_per_m3": 2700, "working_mode": [1, 1, 1]}
# Through the home pose (phi = 0 at t = 0): the tilt starts at zero.
HOME = {"kind": "harmonic_zxz", "t_start_s": 0.0, "t_end_s": 3.0, "dt_s": 0.01,
        "psi": {"fn": "sin", "amplitude_rad": 0.3, "omega_rad_per_s": 2.0, "phase_rad": 0.0},
        "phi": {"fn": "sin", "amplitude_rad": 0.35, "omega_rad_per_s": 1.5, "phase_rad": 0.0},
        "delta": {"fn": "sin", "amplitude_rad": -0.2, "omega_rad_per_s": 1.0, "phase_rad": 0.0}}


def cli(args, cwd):
    return subprocess.run([SPMOPT] + args, cwd=cwd, capture_output=True, text=True, check=True)


def csv_columns(path):
    df = pd.read_csv(path, float_precision="round_trip")  # the exact doubles back
    return {c: df[c].to_numpy() for c in df.columns}


def test_paper_baseline_is_the_commands_evaluate_study(tmp_path):
    """configs/paper_baseline.json by the command and by evaluate(): every metric and every
    time-series column the same (the CSV's 17 significant digits give doubles back exactly)."""
    cfg = json.load(open(os.path.join(ROOT, "configs", "paper_baseline.json")))
    cli(["run", os.path.join(ROOT, "configs", "paper_baseline.json"), "--out",
         str(tmp_path / "cli"), "--quiet"], tmp_path)
    summary = json.load(open(tmp_path / "cli" / "summary.json"))
    r = spmopt.evaluate(spmopt.design(cfg["design"]), cfg["trajectory"], timeseries=True,
                        gravity=cfg.get("gravity_m_per_s2"), workspace=cfg.get("workspace"))
    assert r["feasible"] and r["infeasible"] is None and r["fault"] == ""
    assert r["metrics"] == summary["metrics"]
    series = csv_columns(tmp_path / "cli" / "timeseries.csv")
    assert set(series) == set(r["timeseries"])
    for c, v in series.items():
        np.testing.assert_array_equal(r["timeseries"][c], v, err_msg=c)


def test_timeseries_are_views_of_one_buffer():
    """No copies where a view will do: every column views the evaluation's own buffers."""
    r = spmopt.evaluate(OWN, HOME, timeseries=True)
    ts = r["timeseries"]
    assert len(ts["t_s"]) == 301
    for c, a in ts.items():
        assert not a.flags.owndata, c
    # The three torques are the columns of one (n, 3) buffer of the evaluation's.
    ptr = {c: ts[c].__array_interface__["data"][0] for c in ("tau1_Nm", "tau2_Nm", "tau3_Nm")}
    assert ptr["tau2_Nm"] - ptr["tau1_Nm"] == 8 and ptr["tau3_Nm"] - ptr["tau1_Nm"] == 16
    assert ts["tau1_Nm"].strides == (24,)
    # tau = tau_acc + tau_vel + tau_grav (SPEC.md's split), on every sample of the view.
    # The split is undefined (NaN) at the home pose itself, where the tilt is zero.
    defined = np.isfinite(ts["tau_acc1_Nm"])
    assert not defined[0] and defined[1:].all()
    for i in (1, 2, 3):
        np.testing.assert_allclose(ts[f"tau{i}_Nm"][defined],
                                   (ts[f"tau_acc{i}_Nm"] + ts[f"tau_vel{i}_Nm"] +
                                    ts[f"tau_grav{i}_Nm"])[defined], rtol=1e-12, atol=1e-12)
    del r, ts["tau2_Nm"]
    a = ts["tau1_Nm"]
    del ts
    assert np.isfinite(a).all()  # the buffer outlives the dict that held it


def test_a_batch_is_the_single_evaluations():
    """evaluate_many equals evaluate on each design, feasible or not, bit for bit."""
    a1 = np.array([30, 45, 60, 75, 90, 105, 120])
    beta = np.array([20, 40, 45, 60, 30, 50, 70])
    m = spmopt.evaluate_many(OWN, HOME, {"alpha1_deg": a1, "beta_deg": beta}, threads=2)
    assert m["feasible"].dtype == bool and not m["feasible"].all() and m["feasible"].any()
    for k in range(len(a1)):
        r = spmopt.evaluate(dict(OWN, alpha1_deg=float(a1[k]), beta_deg=float(beta[k])), HOME)
        assert bool(m["feasible"][k]) == r["feasible"], k
        if r["feasible"]:
            for name, v in r["metrics"].items():
                if name in m and v is not None:
                    assert m[name][k] == v, (k, name)
                    assert not np.ma.is_masked(m[name][k])
        else:
            inf = r["infeasible"]
            assert m["reason"][k] == inf["reason"]
            assert m["t_s"][k] == inf["t_s"]
            assert m["leg"][k] == (inf["leg"] or 0)
            assert np.ma.is_masked(m["peak_torque_Nm"][k])  # never a number for it
    # The same batch as a plain 2-D array with its columns' keys.
    m2 = spmopt.evaluate_many(OWN, HOME, np.stack([a1, beta], axis=1),
                              keys=["alpha1_deg", "beta_deg"], threads=1)
    assert (m2["feasible"] == m["feasible"]).all()
    assert (np.ma.getdata(m2["peak_torque_Nm"]) == np.ma.getdata(m["peak_torque_Nm"])).all()
    for name, v in m.items():  # NaN-free
        if isinstance(v, np.ndarray) and v.dtype == float:
            assert np.isfinite(np.ma.getdata(v)).all(), name


def test_bad_designs_raise_value_error_naming_the_key():
    with pytest.raises(ValueError, match=r"/design/beta_deg"):
        spmopt.design(dict(OWN, beta_deg=-5))
    with pytest.raises(ValueError, match=r"/design/radius_m: required key is missing"):
        spmopt.design({k: v for k, v in OWN.items() if k != "radius_m"})
    with pytest.raises(ValueError, match=r"/trajectory/dt_s"):
        spmopt.evaluate(OWN, dict(HOME, dt_s=-1))
    with pytest.raises(ValueError, match="not a numeric design key"):
        spmopt.evaluate_many(OWN, HOME, {"alpha_deg": [90]})
    with pytest.raises(ValueError, match="differ in length"):
        spmopt.evaluate_many(OWN, HOME, {"alpha1_deg": [90, 80], "beta_deg": [45]})
    # A row out of a key's range is flagged with its fault, not raised: the others are kept.
    m = spmopt.evaluate_many(OWN, HOME, {"radius_m": [0.15, -1.0]})
    assert m["feasible"].tolist() == [True, False]
    assert m["fault"][0] == ""
    assert re.match(r"invalid_design: /design/radius_m: -1(\.0)? is out of range", m["fault"][1])


def test_the_gil_is_released():
    """A threaded caller is not serialized: while evaluate() runs in one thread (a workspace of
    a million orientations: about 0.2 s), the main thread goes on running Python. With the GIL
    held for the
    call, the main thread would stop for all of it: its longest pause would be the call's
    length; released, its pauses are its sleeps (a millisecond, some more on a loaded
    machine)."""
    workspace = {"tilt_max_deg": 40, "torsion_deg": [-30, 30], "samples": 1000000}
    done = threading.Event()

    def work():
        spmopt.evaluate(OWN, HOME, workspace=workspace)
        done.set()

    t0 = time.perf_counter()
    th = threading.Thread(target=work)
    th.start()
    last, longest, ticks = t0, 0.0, 0
    while not done.is_set():
        time.sleep(0.001)
        now = time.perf_counter()
        longest, last, ticks = max(longest, now - last), now, ticks + 1
    th.join()
    elapsed = time.perf_counter() - t0
    assert elapsed > 0.05, elapsed  # long enough to tell (0.2 s here)
    assert ticks >= 5 and longest < 0.5 * elapsed, (ticks, longest, elapsed)


def test_run_gives_the_commands_files_and_the_store_reads_into_a_dataframe(tmp_path):
    """run() on a config dict writes what `spmopt run` writes for it: every CSV byte for byte;
    read_store gives the store's evaluations, equal to sweep.csv's columns."""
    cfg = {"study": {"kind": "sweep", "name": "py_sweep", "threads": 1,
                     "vary": {"alpha1_deg": {"from": 40, "to": 110, "steps": 6},
                              "beta_deg": {"from": 20, "to": 70, "steps": 5}}},
           "design": OWN, "trajectory": dict(HOME, dt_s=0.02)}
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(cfg))
    cli(["run", str(path), "--out", str(tmp_path / "cli"), "--quiet"], tmp_path)
    res = spmopt.run(cfg, out=str(tmp_path / "py"))
    assert res.exit_code == 0 and "sweep.csv" in res.files
    for name in os.listdir(tmp_path / "cli"):
        if name.endswith(".csv"):
            assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "py" / name).read_bytes()
    assert res.json("summary.json")["points"] == 30
    df = res.store()
    assert len(df) == 30 and set(df["task"]) == {"sweep"}
    sweep = res.csv("sweep.csv")
    df = df.sort_values("seq").reset_index(drop=True)
    np.testing.assert_array_equal(df["alpha1_deg"], sweep["alpha1_deg"])
    ok = sweep["feasible"].astype(bool).to_numpy()  # sweep.csv leaves the others' cells empty
    assert 0 < ok.sum() < len(ok)
    np.testing.assert_array_equal(df["peak_torque_Nm"][ok], sweep["peak_torque_Nm"][ok])
    assert (df["follows_trajectory"].to_numpy() == ok).all()
    assert df["peak_torque_Nm"][~ok].isna().all() and df["samples"][~ok].notna().all()
    assert sorted(os.listdir(tmp_path / "py")) == sorted(os.listdir(tmp_path / "cli"))
    # A bad config dict is refused with its key, before anything is written.
    with pytest.raises(ValueError, match=r"/study/vary/beta_deg/steps"):
        bad = json.loads(json.dumps(cfg))
        bad["study"]["vary"]["beta_deg"]["steps"] = 0
        spmopt.run(bad, out=str(tmp_path / "bad"))
    assert not (tmp_path / "bad").exists() and not (tmp_path / ".bad.config.json").exists()


def test_the_example_runs(tmp_path):
    """examples/designer_start.py, as a designer would start from it (in a folder of its own:
    it writes out/)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(spmopt.__file__)))
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=here)
    r = subprocess.run([sys.executable, os.path.join(ROOT, "examples", "designer_start.py")],
                       cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "paper design: peak torque" in r.stdout and "picked:" in r.stdout
    assert (tmp_path / "out" / "designer_start" / "report.html").exists()
