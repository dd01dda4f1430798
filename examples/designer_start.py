#!/usr/bin/env python3
"""Where a designer starts: evaluate the paper's design, sweep one key and plot it, run a small
Pareto study and pick a design from its front.

    ./run.sh   # once: builds build/python
    PYTHONPATH=build/python /usr/bin/python3 examples/designer_start.py

(run from the repository's root; matplotlib is used when installed, Debian python3-matplotlib).
"""
import os

import numpy as np

import spmopt

# 1. The paper's design on the paper's trajectory, with R = 0.15 m and aluminium-like links.
design = spmopt.design(spmopt.PAPER_DESIGN | {"radius_m": 0.15,
                                              "proximal_density_kg_per_m": 0.432,
                                              "distal_density_kg_per_m": 0.432,
                                              "platform_density_kg_per_m3": 2700})
r = spmopt.evaluate(design, spmopt.PAPER_TRAJECTORY, timeseries=True,
                    gravity=[0, 0, -9.81])
print(f"paper design: peak torque {r['metrics']['peak_torque_Nm']:.4g} N m, "
      f"RMS {r['metrics']['rms_torque_Nm']:.4g} N m, worst condition number "
      f"{r['metrics']['max_cond']:.4g}")

# 2. One key swept: the proximal arc alpha1 from 40 to 120 deg, 81 designs in parallel.
alpha1 = np.linspace(40, 120, 81)
m = spmopt.evaluate_many(design, spmopt.PAPER_TRAJECTORY, {"alpha1_deg": alpha1},
                         gravity=[0, 0, -9.81])
ok = m["feasible"]
print(f"alpha1 sweep: {ok.sum()} of {len(ok)} designs follow the trajectory; the others: "
      f"{sorted(set(m['reason'][~ok]))}")
best = np.ma.argmin(m["peak_torque_Nm"])
print(f"least peak torque at alpha1 = {alpha1[best]:.1f} deg: "
      f"{m['peak_torque_Nm'][best]:.4g} N m")
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(alpha1[ok], m["peak_torque_Nm"][ok], "o-")
    ax[0].set_xlabel("alpha1_deg")
    ax[0].set_ylabel("peak_torque_Nm")
    ts = r["timeseries"]
    for i in (1, 2, 3):
        ax[1].plot(ts["t_s"], ts[f"tau{i}_Nm"], label=f"tau{i}_Nm")
    ax[1].set_xlabel("t_s")
    ax[1].legend()
    os.makedirs("out", exist_ok=True)
    fig.savefig("out/designer_start.png", dpi=100)
    print("plot: out/designer_start.png")
except ImportError:
    print("(matplotlib not installed: no plot)")

# 3. A small Pareto study (peak torque against dexterity), then a design picked from its front.
study = {"study": {"kind": "pareto", "name": "designer_start", "threads": 0,
                   "variables": {"alpha1_deg": [50, 110], "alpha2_deg": [50, 110],
                                 "beta_deg": [20, 70]},
                   "objectives": [{"metric": "peak_torque_Nm", "sense": "min"},
                                  {"metric": "mean_inverse_cond", "sense": "max"}],
                   "constraints": [{"metric": "serial_margin", "min": 0.1}],
                   "methods": [{"name": "hybrid", "evaluations": 600, "seed": 1}]},
         "design": design, "gravity_m_per_s2": [0, 0, -9.81],
         "trajectory": spmopt.PAPER_TRAJECTORY | {"dt_s": 0.05}}
res = spmopt.run(study, out="out/designer_start", force=True)
front = res.csv("front.csv")
print(f"front: {len(front)} designs; report: {res.out}/report.html")
# The most dexterous design whose peak torque is within 20% of the least on the front.
light = front[front["peak_torque_Nm"] <= 1.2 * front["peak_torque_Nm"].min()]
pick = light.sort_values("mean_inverse_cond", ascending=False).iloc[0]
print("picked:", {k: round(float(pick[k]), 3) for k in
                  ("alpha1_deg", "alpha2_deg", "beta_deg", "peak_torque_Nm",
                   "mean_inverse_cond")})
store = res.store()
print(f"the study's store: {len(store)} evaluations, "
      f"{int(store['follows_trajectory'].sum())} follow the trajectory")
