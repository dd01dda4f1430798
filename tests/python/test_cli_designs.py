"""Picking a design and taking it further, through the command: --design from a front or a
result, `spmopt compare`, `spmopt export` (pytest, in ctest's Python.module)."""
import csv
import json
import math
import os
import subprocess

import numpy as np
import pytest

SPMOPT = os.environ["SPMOPT"]

DESIGN = {"alpha1_deg": 80, "alpha2_deg": 95, "beta_deg": 40, "gamma_deg": 35, "radius_m": 0.15,
          "proximal_density_kg_per_m": 0.432, "distal_density_kg_per_m": 0.5,
          "platform_density_kg_per_m3": 2700, "working_mode": [1, -1, 1]}
TRAJ = {"kind": "harmonic_zxz", "t_start_s": 0.0, "t_end_s": 3.0, "dt_s": 0.02,
        "psi": {"fn": "sin", "amplitude_rad": 0.3, "omega_rad_per_s": 1.2, "phase_rad": 0.2},
        "phi": {"fn": "sin", "amplitude_rad": 0.3, "omega_rad_per_s": 0.9, "phase_rad": 0.0},
        "delta": {"fn": "sin", "amplitude_rad": -0.2, "omega_rad_per_s": 0.7, "phase_rad": 0.4}}


def spmopt(*args, check=True):
    return subprocess.run([SPMOPT] + [str(a) for a in args], capture_output=True, text=True,
                          check=check)


@pytest.fixture(scope="module")
def front(tmp_path_factory):
    """A small Pareto study's folder (NSGA-II on three variables) and its config."""
    d = tmp_path_factory.mktemp("front")
    cfg = {"study": {"kind": "pareto", "name": "pick", "threads": 2,
                     "variables": {"alpha1_deg": [50, 110], "alpha2_deg": [60, 110],
                                   "beta_deg": [20, 70]},
                     "objectives": [{"metric": "peak_torque_Nm", "sense": "min"},
                                    {"metric": "mean_inverse_cond", "sense": "max"}],
                     "methods": [{"name": "nsga2", "population": 16, "generations": 5,
                                  "seed": 4}]},
           "design": DESIGN, "trajectory": TRAJ, "gravity_m_per_s2": [0, 0, -9.81]}
    (d / "pareto.json").write_text(json.dumps(cfg))
    spmopt("run", d / "pareto.json", "--out", d / "out", "--quiet")
    ev = dict(cfg, study={"kind": "evaluate", "name": "pick_eval"})
    (d / "evaluate.json").write_text(json.dumps(ev))
    return d


def rows(path):
    return list(csv.DictReader(open(path)))


def test_a_front_row_is_that_design_again(front):
    """--design front.csv:K and front.json:K evaluate front design K: its objectives come back
    to the last digit (the same model evaluation; the CSV's 17 digits give the doubles back)."""
    fr = rows(front / "out" / "front.csv")
    k = len(fr) // 2
    for src in (f"{front}/out/front.csv:{k}", f"{front}/out/front.json:{k}"):
        out = front / ("eval_" + src.rsplit("/", 1)[1].replace(":", "_"))
        spmopt("run", front / "evaluate.json", "--design", src, "--out", out, "--quiet")
        s = json.load(open(out / "summary.json"))
        assert s["config"]["design"]["working_mode"] == [1, -1, 1]
        for key in ("alpha1_deg", "alpha2_deg", "beta_deg"):
            assert s["config"]["design"][key] == float(fr[k][key]), (src, key)
        assert s["metrics"]["peak_torque_Nm"] == float(fr[k]["peak_torque_Nm"]), src
        assert s["metrics"]["mean_inverse_cond"] == float(fr[k]["mean_inverse_cond"]), src


def test_compare_writes_the_designs_side_by_side(front):
    fr = rows(front / "out" / "front.csv")
    out = front / "cmp"
    r = spmopt("compare", front / "evaluate.json", "config", f"{front}/out/front.csv:0",
               f"{front}/out/front.json:0", "--out", out)
    assert "3 designs compared" in r.stdout
    c = rows(out / "compare.csv")
    assert [x["source"] for x in c] == ["config", f"{front}/out/front.csv:0",
                                        f"{front}/out/front.json:0"]
    assert float(c[1]["peak_torque_Nm"]) == float(fr[0]["peak_torque_Nm"])
    assert {k: v for k, v in c[1].items() if k != "source"} == \
        {k: v for k, v in c[2].items() if k != "source"} | {"design": "2"}
    j = json.load(open(out / "compare.json"))
    assert len(j["designs"]) == 3 and j["designs"][0]["design"]["alpha1_deg"] == 80
    html = open(out / "report.html").read()
    assert "3 designs compared" in html and "<svg" in html
    # A source that names no design is refused, naming it, before anything is written.
    bad = spmopt("compare", front / "evaluate.json", f"{front}/out/front.csv:100000",
                 "--out", front / "cmp_bad", check=False)
    assert bad.returncode == 2 and "has no row 100000" in bad.stderr
    assert not (front / "cmp_bad").exists()


def test_export_gives_the_joint_axes_and_arcs(front):
    out = front / "geom"
    spmopt("export", front / "evaluate.json", "--out", out)
    g = json.load(open(out / "design_geometry.json"))
    R = g["radius_m"]
    assert R == 0.15 and g["units"]["length"] == "m"
    beta = math.radians(40)
    for leg in g["legs"]:
        for ax in ("u", "w", "v"):
            assert abs(np.linalg.norm(leg[ax]) - 1) < 1e-12
        # The base axes on their cone: 40 deg from -z (SPEC.md section 2).
        assert abs(leg["u"][2] + math.cos(beta)) < 1e-12
        for name, alpha in (("proximal", 80), ("distal", 95)):
            link = leg[name]
            a, b, n = (np.array(link[k]) for k in ("from_m", "to_m", "plane_normal"))
            assert abs(np.linalg.norm(a) - R) < 1e-12 and abs(np.linalg.norm(b) - R) < 1e-12
            assert abs(link["arc_deg"] - alpha) < 1e-9
            assert abs(n @ a) < 1e-12 and abs(n @ b) < 1e-12
        np.testing.assert_allclose(leg["proximal"]["to_m"], leg["distal"]["from_m"], atol=0)
    c = rows(out / "design_geometry.csv")
    assert len(c) == 6 and c[0]["link"] == "proximal" and c[1]["axis_to"] == "v_1"
    assert float(c[1]["arc_deg"]) == g["legs"][0]["distal"]["arc_deg"]
