#!/usr/bin/env python3
"""The reports in a real browser (headless Chromium through chromedriver and Selenium).

    python3 tests/browser/test_reports.py SPMOPT ARTIFACTS

Runs a small Pareto study, a sweep, an evaluate and an optimize study, opens each report.html
from its file (offline: nothing is fetched), checks that the page has no error in the browser
console, and keeps a screenshot per report kind in ARTIFACTS. On the Pareto report it hovers a
front point (the tooltip names its design), clicks one (the torque view shows that design's
name and its objective's value from front.csv, its curves drawn), shift-clicks a second (both
side by side) and clicks a point of a design-variable chart (the same design is picked). On the
sweep report it hovers a heat-map cell (its value from sweep.csv under the cursor).
"""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys

SPMOPT, ARTIFACTS = sys.argv[1], sys.argv[2]
os.makedirs(ARTIFACTS, exist_ok=True)
TMP = tempfile.mkdtemp(prefix="spm_browser_")


def fail(msg):
    print(f"test_reports: FAILED (files in {TMP}): {msg}")
    sys.exit(1)


DESIGN = {"alpha1_deg": 80, "alpha2_deg": 95, "beta_deg": 40, "gamma_deg": 35, "radius_m": 0.15,
          "proximal_density_kg_per_m": 0.432, "distal_density_kg_per_m": 0.432,
          "platform_density_kg_per_m3": 2700, "working_mode": [1, 1, 1]}
TRAJ = {"kind": "harmonic_zxz", "t_start_s": 0.0, "t_end_s": 4.0, "dt_s": 0.02,
        "psi": {"fn": "sin", "amplitude_rad": 0.4, "omega_rad_per_s": 1.2, "phase_rad": 0.3},
        "phi": {"fn": "sin", "amplitude_rad": 0.3, "omega_rad_per_s": 0.8, "phase_rad": 0.0},
        "delta": {"fn": "sin", "amplitude_rad": -0.3, "omega_rad_per_s": 0.6, "phase_rad": 0.5}}
STUDIES = {
    "pareto": {"kind": "pareto", "name": "browser_pareto", "threads": 2,
               "variables": {"alpha1_deg": [50, 110], "beta_deg": [20, 70]},
               "objectives": [{"metric": "peak_torque_Nm", "sense": "min"},
                              {"metric": "mean_inverse_cond", "sense": "max"}],
               "constraints": [{"metric": "serial_margin", "min": 0.1}],
               "methods": [{"name": "nsga2", "population": 24, "generations": 8, "seed": 2}]},
    "sweep": {"kind": "sweep", "name": "browser_sweep", "threads": 2,
              "vary": {"alpha1_deg": {"from": 30, "to": 120, "steps": 12},
                       "beta_deg": {"from": 15, "to": 80, "steps": 10}}},
    "evaluate": {"kind": "evaluate", "name": "browser_evaluate"},
    "optimize": {"kind": "optimize", "name": "browser_optimize", "threads": 2,
                 "variables": {"alpha1_deg": [60, 110], "beta_deg": [20, 70]},
                 "objective": {"metric": "rms_torque_Nm", "sense": "min"},
                 "algorithm": {"name": "nlopt:LN_COBYLA", "max_evals": 40, "starts": 2}},
}


def run_study(kind):
    cfg = {"study": STUDIES[kind], "design": DESIGN, "trajectory": TRAJ,
           "gravity_m_per_s2": [0, 0, -9.81]}
    path = os.path.join(TMP, kind + ".json")
    with open(path, "w") as f:
        json.dump(cfg, f)
    out = os.path.join(TMP, kind)
    subprocess.run([SPMOPT, "run", path, "--out", out, "--quiet"], check=True)
    return out


def browser():
    o = Options()
    o.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1400,1000", "--force-device-scale-factor=1"):
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"),
                            options=o)


def console_errors(d):
    return [e for e in d.get_log("browser") if e["level"] == "SEVERE"]


def open_report(d, folder):
    t0 = time.time()
    d.get("file://" + os.path.join(folder, "report.html"))
    opened = time.time() - t0
    errors = console_errors(d)  # reading the log empties it
    if errors:
        fail(f"{folder}/report.html: errors in the browser console: {errors}")
    return opened


def screenshot(d, kind):
    h = d.execute_script("return document.body.scrollHeight")
    d.set_window_size(1400, min(max(h, 1000), 12000))
    d.save_screenshot(os.path.join(ARTIFACTS, f"report_{kind}.png"))
    d.set_window_size(1400, 1000)


def click_point(d, chart_expr, i, shift=False):
    """Clicks point i of the Chart.js scatter `chart_expr` where the browser shows it, and waits
    for the explorer's state to change (a click the browser dropped, as the page was laid out
    again after the last one, is clicked again: three tries)."""
    before = d.execute_script("return JSON.stringify(spmExplore.state())")
    for _ in range(3):
        click_once(d, chart_expr, i, shift)
        t0 = time.time()
        while time.time() - t0 < 2:
            if d.execute_script("return JSON.stringify(spmExplore.state())") != before:
                return
            time.sleep(0.05)


def click_once(d, chart_expr, i, shift):
    time.sleep(0.1)  # the layout settles after the last render
    canvas, x, y = d.execute_script(
        f"const c = {chart_expr}; c.canvas.scrollIntoView({{block: 'center'}});"
        f"const e = c.getDatasetMeta(0).data[{i}]; return [c.canvas, e.x, e.y];")
    w, h = canvas.size["width"], canvas.size["height"]
    a = ActionChains(d).move_to_element_with_offset(canvas, int(x - w / 2), int(y - h / 2))
    if shift:
        a = a.key_down(Keys.SHIFT).click().key_up(Keys.SHIFT)
    else:
        a = a.click()
    a.perform()


def hover_point(d, chart_expr, i):
    canvas, x, y = d.execute_script(
        f"const c = {chart_expr}; c.canvas.scrollIntoView({{block: 'center'}});"
        f"const e = c.getDatasetMeta(0).data[{i}]; return [c.canvas, e.x, e.y];")
    w, h = canvas.size["width"], canvas.size["height"]
    ActionChains(d).move_to_element_with_offset(canvas, int(x - w / 2), int(y - h / 2)).perform()
    t0, hit = time.time(), None
    while hit is None and time.time() - t0 < 5:  # the tooltip follows the pointer's event
        hit = d.execute_script(
            f"const t = {chart_expr}.tooltip; return t.getActiveElements().length ? "
            "[t.getActiveElements()[0].index, t.body.map(b => b.lines).flat()] : null;")
        time.sleep(0.05)
    return hit


def point_apart(d, chart_expr, other_than=None, from_middle=False):
    """The first point of the Chart.js scatter `chart_expr` (from index 0, or from its middle)
    at least 12 pixels from every other, not `other_than`; -1 when none is."""
    return d.execute_script(f"""
        const pts = {chart_expr}.getDatasetMeta(0).data, n = pts.length;
        const skip = {-1 if other_than is None else int(other_than)};
        for (let s = 0; s < n; ++s) {{
          const i = {'(Math.floor(n / 2) + s) % n' if from_middle else 's'};
          let alone = i !== skip;
          for (let j = 0; j < n && alone; ++j)
            if (j !== i && Math.hypot(pts[i].x - pts[j].x, pts[i].y - pts[j].y) < 12) alone = false;
          if (alone) return i;
        }}
        return -1;""")


def check_pareto(d, out):
    front = list(csv.DictReader(open(os.path.join(out, "front.csv"))))
    if len(front) < 3:
        fail(f"the Pareto study's front has {len(front)} points: too few to click")
    n = d.execute_script("return window.spmExplore ? spmExplore.points.length : -1")
    if n != len(front):
        fail(f"the explorer holds {n} front points, front.csv {len(front)}")
    # A point apart from the others (a click there hits it alone), from the front's middle.
    k = point_apart(d, "spmExplore.front", from_middle=True)
    if k < 0:
        fail("no front point stands apart to be clicked")
    hit = hover_point(d, "spmExplore.front", k)
    if not hit or hit[0] != k or not any(l.startswith("alpha1_deg: ") for l in hit[1]):
        fail(f"hovering front point {k} shows no tooltip with its design: {hit}")
    want = float(front[k]["alpha1_deg"])
    got = float([l for l in hit[1] if l.startswith("alpha1_deg: ")][0].split(": ")[1])
    if abs(got - want) > 1e-5 * max(1, abs(want)):
        fail(f"the tooltip of point {k} says alpha1_deg {got}, front.csv {want}")
    click_point(d, "spmExplore.front", k)
    detail = d.find_element(By.ID, "spm-detail").text
    if f"front design #{k}" not in detail:
        fail(f"clicking front point {k}: the torque view does not name it:\n{detail}")
    row = [r for r in d.find_elements(By.CSS_SELECTOR, "#spm-detail-table tr")
           if r.text.startswith("peak_torque_Nm")]
    value = float(row[0].text.split()[1]) if row else float("nan")
    want = float(front[k]["peak_torque_Nm"])
    if not abs(value - want) <= 1e-5 * abs(want):
        fail(f"the torque view of design #{k} shows peak_torque_Nm {value}, front.csv {want}")
    labels = d.execute_script("return spmExplore.charts.length && "
                              "Chart.getChart('spm-torque').data.datasets.map(s => s.label)")
    if labels[:3] != [f"#{k} tau1_Nm", f"#{k} tau2_Nm", f"#{k} tau3_Nm"]:
        fail(f"the torque chart does not draw design #{k}'s torques: {labels}")
    j = point_apart(d, "spmExplore.front", other_than=k)
    if j < 0:
        fail("no second front point stands apart to be shift-clicked")
    click_point(d, "spmExplore.front", j, shift=True)
    detail = d.find_element(By.ID, "spm-detail").text
    if f"front design #{k} against front design #{j}" not in detail:
        fail(f"shift-clicking point {j} after {k} does not compare them:\n{detail}")
    # A design-variable chart picks the same design: a point of it apart from the others.
    q = point_apart(d, "spmExplore.charts[1]",
                    other_than=d.execute_script("return spmExplore.state().A"))
    if q < 0:
        fail("no point of the design-variable chart stands apart to be clicked")
    click_point(d, "spmExplore.charts[1]", q)
    if d.execute_script("return spmExplore.state().A") != q:
        fail(f"clicking point {q} of the design-variable chart did not pick that design")
    errors = console_errors(d)
    if errors:
        fail(f"errors in the browser console after the clicks: {errors}")
    print(f"pareto: hover, click, shift-click and the linked chart work on a {len(front)}-point "
          "front")


def check_sweep(d, out):
    rows = list(csv.DictReader(open(os.path.join(out, "sweep.csv"))))
    ids = d.execute_script("return Array.from(document.querySelectorAll('canvas.spm-heat'))"
                           ".map(c => c.id)")
    if not ids:
        fail("the sweep report has no explorable heat map")
    hm = ids[0]
    meta = d.execute_script(f"return JSON.parse(document.getElementById('{hm}-data').textContent)")
    # A cell off the diagonal (x and y indices differ), so that swapped axes would show.
    ny = len(meta["y"])
    i = next(q for q, v in enumerate(meta["v"]) if v is not None and q // ny != q % ny)
    hit = hover_point(d, f"Chart.getChart('{hm}')", i)
    if not hit or hit[0] != i:
        fail(f"hovering heat-map cell {i} shows no tooltip: {hit}")
    text = " ".join(hit[1])
    x, y = meta["x"][i // len(meta["y"])], meta["y"][i % len(meta["y"])]
    want = [r for r in rows if abs(float(r[meta["x_key"]]) - x) < 1e-9 and
            abs(float(r[meta["y_key"]]) - y) < 1e-9]
    if len(want) != 1:
        fail(f"heat-map cell {i} ({x}, {y}) is not one row of sweep.csv")
    v = float(want[0][meta["metric"]])
    got = float(text.split(meta["metric"] + ": ")[1].split()[0])
    if not abs(got - v) <= 1e-5 * abs(v):
        fail(f"heat-map cell {i} shows {meta['metric']} {got}, sweep.csv {v}")
    print(f"sweep: the heat map shows the value under the cursor ({meta['metric']} {got})")


d = browser()
try:
    for kind in ("pareto", "sweep", "evaluate", "optimize"):
        out = run_study(kind)
        opened = open_report(d, out)
        size = os.path.getsize(os.path.join(out, "report.html"))
        print(f"{kind}: report.html {size / 1e6:.2f} MB opened in {opened:.2f} s")
        if kind == "pareto":
            check_pareto(d, out)
        if kind == "sweep":
            check_sweep(d, out)
        screenshot(d, kind)
finally:
    d.quit()
print("test_reports: passed")
