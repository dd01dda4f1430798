"""spmopt: inverse dynamics and design studies of spherical 3-RRR parallel manipulators.

The same code as the `spmopt` command (its core, optim and studies libraries), with the names and
units of the JSON config keys and the CSV headers:

    import spmopt
    d = spmopt.design(spmopt.PAPER_DESIGN | {"radius_m": 0.15})   # validated, ValueError naming the key
    r = spmopt.evaluate(d, spmopt.PAPER_TRAJECTORY, timeseries=True)
    r["metrics"]["peak_torque_Nm"], r["timeseries"]["tau1_Nm"]
    m = spmopt.evaluate_many(d, spmopt.PAPER_TRAJECTORY, {"alpha1_deg": [60, 75, 90]})
    res = spmopt.run("configs/paper_pareto.json", out="out/pp", force=True)
    df = spmopt.read_store("out/pp/study.sqlite")

Long computations release the GIL (other Python threads run meanwhile); evaluate_many runs its
designs in parallel on TBB's threads.
"""
import copy
import json
import os
import sqlite3

import numpy as np

from . import _spmopt

__version__ = _spmopt.version

#: The seed paper's design block (unit radius and densities, as the paper's dimensionless case).
PAPER_DESIGN = {"alpha1_deg": 90, "alpha2_deg": 90, "beta_deg": 45, "gamma_deg": 30,
                "radius_m": 1.0, "proximal_density_kg_per_m": 1.0,
                "distal_density_kg_per_m": 1.0, "platform_density_kg_per_m3": 1.0,
                "working_mode": [1, 1, 1]}
#: The seed paper's trajectory block (ZXZ harmonic motion over 6.5 s).
PAPER_TRAJECTORY = {"kind": "harmonic_zxz", "t_start_s": 0.0, "t_end_s": 6.5, "dt_s": 0.01,
                    "psi": {"fn": "sin", "amplitude_rad": 0.56, "omega_rad_per_s": 1.2,
                            "phase_rad": -59.9},
                    "phi": {"fn": "cos", "amplitude_rad": -0.4, "omega_rad_per_s": 0.4,
                            "phase_rad": -20.0},
                    "delta": {"fn": "sin", "amplitude_rad": -0.36, "omega_rad_per_s": 0.6,
                              "phase_rad": -30.0}}
#: The numeric design keys (config units), those evaluate_many can vary.
DESIGN_KEYS = list(_spmopt.design_keys())


def _doc(design, trajectory, gravity=None, workspace=None, evaluation=None):
    d = {"study": {"kind": "evaluate", "name": "python"}, "design": dict(design),
         "trajectory": dict(trajectory)}
    if gravity is not None:
        d["gravity_m_per_s2"] = list(gravity)
    if workspace is not None:
        d["workspace"] = dict(workspace)
    if evaluation is not None:
        d["evaluation"] = dict(evaluation)
    return d


def _text(doc):
    return json.dumps(doc, allow_nan=False)


def design(block, base_dir="."):
    """A validated design block: `block` is a dict of the config's `design` keys (alpha1_deg,
    ..., working_mode). Checked as `spmopt validate` checks a config (same rules, same
    messages); raises ValueError naming each bad key by its JSON path (/design/beta_deg)."""
    resolved = json.loads(_spmopt.check_config(_text(_doc(block, PAPER_TRAJECTORY)), base_dir))
    return resolved["design"]


def evaluate(design, trajectory=PAPER_TRAJECTORY, timeseries=False, gravity=None,
             workspace=None, evaluation=None, base_dir="."):
    """Evaluates one design on a trajectory (a dict of the config's `trajectory` block; a csv
    kind's file relative to base_dir), with the optional `gravity_m_per_s2`, `workspace` and
    `evaluation` blocks of a config.

    Returns a dict: feasible (follows the whole trajectory), infeasible (None, or reason, t_s,
    leg (1-based), message), fault, metrics (summary.json's metrics: peak_torque_Nm, ...) and,
    with timeseries=True, timeseries: the columns of timeseries.csv (t_s, psi_rad, ...,
    tau1_Nm, ..., cond_J, link_clearance_deg) as numpy arrays, views of one buffer (no copy)
    over the feasible samples."""
    out, series = _spmopt.evaluate(_text(_doc(design, trajectory, gravity, workspace, evaluation)),
                                   base_dir, bool(timeseries))
    r = json.loads(out)
    if timeseries:
        r["timeseries"] = series
    return r


def _as_designs(designs, keys=None):
    """(keys, array of shape (n, len(keys))) from a dict of arrays, a structured array, or a
    2-D array whose columns are `keys`."""
    if keys is not None:
        a = np.asarray(designs, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(keys):
            raise ValueError(f"evaluate_many: a 2-D array of {len(keys)} columns (one per key of "
                             f"{list(keys)}) was expected, not one of shape {a.shape}")
        return list(keys), a
    if isinstance(designs, dict):
        keys = list(designs)
        cols = [np.asarray(designs[k], dtype=float).reshape(-1) for k in keys]
        if len({c.shape[0] for c in cols}) > 1:
            raise ValueError("evaluate_many: the arrays of the designs differ in length: " +
                             ", ".join(f"{k}: {c.shape[0]}" for k, c in zip(keys, cols)))
        return keys, (np.stack(cols, axis=1) if cols else np.zeros((0, 0)))
    a = np.asarray(designs)
    if a.dtype.names:
        keys = list(a.dtype.names)
        return keys, np.stack([a[k].astype(float) for k in keys], axis=1)
    raise ValueError("evaluate_many: designs must be a dict {design key: values}, a "
                     "structured numpy array with design keys as field names, or a 2-D array "
                     "with keys=[its columns' design keys]")


def evaluate_many(base, trajectory, designs, threads=0, gravity=None, workspace=None,
                  evaluation=None, base_dir=".", keys=None):
    """Evaluates a batch: the design `base` with the keys of `designs` (a dict {design key:
    array}, a structured array, or a 2-D array with keys=[its columns' keys]; keys from
    DESIGN_KEYS, config units) set to each row, in
    parallel on `threads` threads (0: all cores), without the GIL.

    Returns a dict of numpy arrays, one entry per design: feasible (bool), reason (str: "" or
    no_ik_root, serial_singularity, ...), t_s and leg (1-based, 0 when the whole mechanism) of
    the first infeasible sample, fault (str: "" or why the model could not be evaluated:
    "invalid_design: /design/radius_m: -1 is out of range ..." for a row that is not a design,
    with the config's own message), and every metric column of the study store (peak_torque_Nm,
    ...). NaN-free: the metrics are numpy masked arrays, masked (their data 0, never NaN) where
    a metric is not defined and on every row that is not feasible (an infeasible design's
    metrics cover only the samples before it failed: evaluate() gives them, named so)."""
    keys, values = _as_designs(designs, keys)
    cols, data, faults, reasons = _spmopt.evaluate_many(
        _text(_doc(base, trajectory, gravity, workspace, evaluation)), base_dir, keys,
        np.ascontiguousarray(values, dtype=float), int(threads))
    at = {c: i for i, c in enumerate(cols)}
    out = {k: values[:, j].copy() for j, k in enumerate(keys)}
    fault = np.array(faults, dtype=object)
    out["fault"] = fault
    out["feasible"] = (data[:, at["follows_trajectory"]] == 1) & (fault == "")
    code = np.nan_to_num(data[:, at["infeasible_reason"]], nan=0).astype(int)
    out["reason"] = np.array([reasons[c] if c > 0 else "" for c in code], dtype=object)
    out["t_s"] = np.nan_to_num(data[:, at["infeasible_t_s"]], nan=0.0)
    out["leg"] = np.nan_to_num(data[:, at["infeasible_leg"]], nan=-1).astype(int) + 1
    skip = {"follows_trajectory", "infeasible_reason", "infeasible_t_s", "infeasible_leg"}
    for c, i in at.items():
        if c in skip:
            continue
        v = data[:, i]
        bad = ~np.isfinite(v) | ~out["feasible"]
        out[c] = np.ma.MaskedArray(np.where(bad, 0.0, v), mask=bad)
    return out


class StudyResult:
    """What run() produced: the exit code, the terminal text, the output folder and its result
    files (parsed: .json as dicts, .csv as pandas DataFrames when pandas is installed)."""

    def __init__(self, exit_code, log, out):
        self.exit_code, self.log, self.out = exit_code, log, out
        self.files = sorted(f for f in os.listdir(out) if not f.startswith("."))

    def json(self, name):
        with open(os.path.join(self.out, name)) as f:
            return json.load(f)

    def csv(self, name):
        import pandas as pd
        # round_trip: the 17 significant digits the files are written with give the doubles back
        return pd.read_csv(os.path.join(self.out, name), float_precision="round_trip")

    @property
    def result(self):
        """The study's main JSON output (summary.json, result.json or front.json)."""
        for name in ("result.json", "front.json", "summary.json"):
            if name in self.files:
                return self.json(name)
        return None

    def store(self):
        """The study's evaluations as a pandas DataFrame (read_store)."""
        return read_store(os.path.join(self.out, "study.sqlite"))

    def __repr__(self):
        return f"StudyResult(exit_code={self.exit_code}, out={self.out!r}, files={self.files})"


def run(config, out=None, threads=None, force=False, resume=False, quiet=True):
    """Runs any study, as `spmopt run` does, into `out` (default out/<study name>/): `config` is
    a path or a dict (a dict is written beside `out` first, as .<out's name>.config.json:
    relative paths in it, a trajectory CSV's, resolve against that folder). Returns a StudyResult; raises ValueError for a bad
    config (every problem, by JSON path) and RuntimeError when the study failed."""
    if isinstance(config, dict):
        doc = copy.deepcopy(config)
        _spmopt.check_config(_text(doc), os.getcwd())  # refused before anything is written
        name = doc.get("study", {}).get("name", "study")
        out = out or os.path.join("out", name)
        os.makedirs(out, exist_ok=True)
        path = os.path.join(os.path.dirname(os.path.abspath(out)),
                            "." + os.path.basename(os.path.abspath(out)) + ".config.json")
        with open(path, "w") as f:
            json.dump(doc, f, indent=2)
    else:
        path = str(config)
        if out is None:
            name = json.load(open(path)).get("study", {}).get("name") or \
                os.path.splitext(os.path.basename(path))[0]
            out = os.path.join("out", name)
    mode = "resume" if resume else "force" if force else "fresh"
    try:
        rc, log = _spmopt.run(path, out, mode, -1 if threads is None else int(threads), quiet)
    except ValueError:
        raise
    except Exception as e:  # the store refused, a folder that is not a study's, ...
        raise RuntimeError(str(e)) from None
    if rc not in (0,):
        raise RuntimeError(f"the study ended with exit code {rc}:\n{log}")
    return StudyResult(rc, log, out)


def read_store(path):
    """A study store (study.sqlite, docs/STORE.md) as a pandas DataFrame: one row per stored
    evaluation (in the order they were recorded), with the table's own columns (task, seq, the
    design keys by name, follows_trajectory, feasible, failure, infeasible_reason, fault,
    objective, seconds, recorded_at, ...) and every model value decoded from its exact blob,
    by the names the store recorded (meta "model_columns"): NaN where a metric is not defined,
    and every metric NaN on the rows of designs that do not follow the trajectory (as the
    table's named columns are NULL there).
    Only the rows of the store's own config are read (config_hash)."""
    import pandas as pd
    if not os.path.isfile(path):
        raise FileNotFoundError(path)
    # Read only, by a normal connection: a read-only one would leave SQLite's -wal and -shm
    # files beside the store (it cannot clean them up as it closes).
    db = sqlite3.connect(os.path.abspath(path))
    try:
        meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
        df = pd.read_sql_query("SELECT * FROM evaluations WHERE config_hash = ? ORDER BY id", db,
                               params=(meta["config_hash"],))
    finally:
        db.close()
    cols = meta["model_columns"].split(",")
    model = np.array([np.frombuffer(b, dtype="<f8") for b in df["model"]],
                     dtype=float).reshape(len(df), -1 if len(df) else len(cols))
    if model.shape[1] != len(cols):
        raise ValueError(f"{path}: model blobs of {model.shape[1]} values for {len(cols)} "
                         "recorded columns")
    df = df.drop(columns=[c for c in ("x", "model", "checksum") if c in df])
    follows = df["follows_trajectory"].to_numpy() == 1
    for j, c in enumerate(cols):
        if c in ("follows_trajectory", "infeasible_reason", "infeasible_t_s", "infeasible_leg"):
            continue  # the table's own columns say these (the reason by name)
        v = model[:, j].copy()
        if c not in _ALWAYS_DEFINED:
            v[~follows] = np.nan  # as the table's columns: no metric for a design that fails
        df[c] = v
    return df


# The model columns a design that does not follow the trajectory still has: its sample counts,
# the workspace's, and the pose where it failed.
_ALWAYS_DEFINED = {"samples", "split_samples", "workspace", "workspace_samples",
                   "infeasible_psi_rad", "infeasible_phi_rad", "infeasible_delta_rad"}
