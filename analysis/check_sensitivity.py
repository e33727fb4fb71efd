#!/usr/bin/env python3
"""skidlab's Sobol' indices against scipy's and SALib's, on the same rows.

Runs a small [sensitivity] sweep with the given skidlab binary, reads its rows with pyarrow,
regroups them into each cell's Saltelli matrices (by `sa_matrix` and `sa_base`), and checks,
for every controller and output (RMS error, max error, failure indicator):

- the first- and total-order indices of `skidlab sensitivity --format json` equal
  `scipy.stats.sobol_indices(func={'f_A', 'f_B', 'f_AB'}, n=N, method='saltelli_2010')`
  to 1e-12;
- SALib's `sobol.analyze` on the same rows in SALib's order (A, AB_1..AB_F, B per base row):
  its total-order indices equal skidlab's to 1e-10; its first-order indices equal skidlab's
  once the centring term is added (SALib centres every output on the mean of all N(F+2) rows,
  scipy and skidlab on the mean of A and B): S1_SALib = S1 + (mean_AB - mean_all) mean(f_AB - f_A) / V.
- the design itself: AB:<factor> rows take that factor from B and every other one from A.

Then, on an i.i.d. sweep with three random axes and no design, `sensitivity --given-data`:
its bin counts follow SALib's rule, its first-order indices equal SALib's
`delta.sobol_first` on the same rows and bins to 1e-12, and its interval half-widths are within
25 % of SALib's `delta.sobol_first_conf` (both z times a bootstrap standard deviation, from
different resamples). (SALib 1.6's `delta.analyze` reports S1 of one bootstrap resample of the
rows, not of the rows themselves, so its estimator function is called directly.)

usage: check_sensitivity.py path/to/skidlab
"""
import json
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds
from scipy.stats import sobol_indices
from SALib.analyze import delta as salib_delta
from SALib.analyze import sobol as salib_sobol

EXPERIMENT = """
name = "sa-check"
seed = 3
horizon_s = 6.0
controllers = ["lyapunov", "dfl"]
[loop]
noise_scale = 1.0
hold_s = 0.01
[metrics]
t_skip_s = 2.0
[axes]
mass_error = { uniform = [-0.2, 0.2] }
inertia_error = { uniform = [-0.3, 0.3] }
d0_m = { uniform = [0.05, 0.25] }
[sensitivity]
base_samples = 64
"""


GIVEN_DATA = """
name = "gd-check"
seed = 4
horizon_s = 6.0
replicates = 300
controllers = ["lyapunov", "dfl"]
[loop]
noise_scale = 1.0
hold_s = 0.01
delay_s = 0.02
[metrics]
t_skip_s = 2.0
[axes]
mass_error = { uniform = [-0.3, 0.3] }
inertia_error = { uniform = [-0.3, 0.3] }
d0_m = { uniform = [0.05, 0.25] }
"""


def check_given_data(exe, tmp):
    (tmp / "gd.toml").write_text(GIVEN_DATA)
    subprocess.run([exe, "run", str(tmp / "gd.toml"), "--out", str(tmp / "gd"), "--quiet"], check=True)
    report = json.loads(subprocess.run(
        [exe, "sensitivity", str(tmp / "gd"), "--given-data", "--format", "json"],
        check=True, capture_output=True, text=True,
    ).stdout)
    factors = report["factors"]
    rows = ds.dataset(tmp / "gd" / "runs", format="parquet").to_table().to_pandas()
    checked = 0
    for cell in report["cells"]:
        g = rows[rows["controller"] == cell["controller"]].sort_values("run_id")
        y = g[cell["metric"]].to_numpy(dtype=float)
        keep = np.isfinite(y)
        if keep.sum() != cell["rows"]:
            sys.exit(f"{cell['controller']} {cell['metric']}: {keep.sum()} finite rows, skidlab used {cell['rows']}")
        x, y = g[factors].to_numpy(dtype=float)[keep], y[keep]
        # SALib's bins for N rows, as delta.analyze computes them.
        n = len(y)
        m_bins = int(np.round(min(int(np.ceil(n ** (2.0 / (7.0 + np.tanh((1500.0 - n) / 500.0))))), 48)))
        if m_bins != cell["bins"]:
            sys.exit(f"{cell['controller']} {cell['metric']}: {cell['bins']} bins, SALib's rule gives {m_bins}")
        edges = np.linspace(0, n, m_bins + 1)
        np.random.seed(1)
        s1 = np.array([salib_delta.sobol_first(y, x[:, i], edges) for i in range(len(factors))])
        conf = np.array([salib_delta.sobol_first_conf(y, x[:, i], edges, 1000, 0.95, n) for i in range(len(factors))])
        ours = np.array([np.nan if f["first"] is None else f["first"] for f in cell["factors"]], dtype=float)
        half = np.array([(f["first_hi"] - f["first_lo"]) / 2 for f in cell["factors"]])
        if np.ptp(y) == 0:  # no variance: SALib says 0, skidlab undefined (null)
            if not np.all(np.isnan(ours)):
                sys.exit(f"{cell['controller']} {cell['metric']}: an output with no variance must have undefined indices, got {ours}")
            checked += 1
            continue
        if not np.allclose(ours, s1, rtol=0, atol=1e-12):
            sys.exit(f"{cell['controller']} {cell['metric']}: given-data S1 {ours} vs SALib's sobol_first {s1}")
        if not np.all(np.abs(half - conf) <= 0.25 * conf + 1e-12):
            sys.exit(f"{cell['controller']} {cell['metric']}: interval half-widths {half} vs SALib's S1_conf {conf}")
        checked += 1
    if checked < 6:
        sys.exit(f"only {checked} given-data cells could be compared")
    print(f"sensitivity --given-data: {checked} cells' S1 equal SALib's delta.sobol_first (1e-12), half-widths within 25 % of its sobol_first_conf")


def main():
    exe = sys.argv[1]
    tmp = Path(tempfile.mkdtemp())
    (tmp / "sa.toml").write_text(EXPERIMENT)
    subprocess.run([exe, "run", str(tmp / "sa.toml"), "--out", str(tmp / "out"), "--quiet"], check=True)
    out = subprocess.run(
        [exe, "sensitivity", str(tmp / "out"), "--format", "json", "--resamples", "0"],
        check=True, capture_output=True, text=True,
    ).stdout
    report = json.loads(out)
    factors, n = report["factors"], report["base_samples"]
    rows = ds.dataset(tmp / "out" / "runs", format="parquet").to_table().to_pandas()
    rows["sa_matrix"] = rows["sa_matrix"].astype(str)
    axes = [f for f in factors if f != "noise"]
    checked = 0
    for law, g in rows.groupby("controller", observed=True):
        mats = {m: d.sort_values("sa_base") for m, d in g.groupby("sa_matrix")}
        a, b = mats["A"], mats["B"]
        for i, f in enumerate(factors):
            ab = mats[report["factor_matrices"][i]]
            for k in axes:
                src = b if k == f else a
                if not np.array_equal(ab[k].to_numpy(), src[k].to_numpy()):
                    sys.exit(f"{law}: AB:{f}'s {k} is not {'B' if k == f else 'A'}'s")
            want_seed = b if f == "noise" else a
            if not np.array_equal(ab["seed"].to_numpy(), want_seed["seed"].to_numpy()):
                sys.exit(f"{law}: AB:{f}'s noise seeds are not the right matrix's")
        for metric in ("rms_error_m", "max_error_m", "failed"):
            cell = next(c for c in report["cells"] if c["controller"] == law and c["metric"] == metric)
            val = lambda d: d[metric].to_numpy(dtype=float)
            keep = np.all([np.isfinite(val(m)) for m in mats.values()], axis=0)
            if keep.sum() != n:
                continue  # scipy needs all N rows (a power of two); such cells are skipped
            f_a, f_b = val(a), val(b)
            f_ab = np.array([val(mats[m]) for m in report["factor_matrices"]])
            res = sobol_indices(
                func={"f_A": f_a[None, :].copy(), "f_B": f_b[None, :].copy(), "f_AB": f_ab[:, None, :].copy()},
                n=n, method="saltelli_2010",
            )
            # null (undefined: the output has no variance; scipy and SALib return 0 there) as NaN.
            ours_s1 = np.array([np.nan if x["first"] is None else x["first"] for x in cell["factors"]], dtype=float)
            ours_st = np.array([np.nan if x["total"] is None else x["total"] for x in cell["factors"]], dtype=float)
            if np.var(np.r_[f_a, f_b]) == 0:
                if not (np.all(np.isnan(ours_s1)) and np.all(np.isnan(ours_st))):
                    sys.exit(f"{law} {metric}: an output with no variance must have undefined indices, got {ours_s1} {ours_st}")
                checked += 1
                continue
            if not (np.allclose(ours_s1, res.first_order, rtol=0, atol=1e-12)
                    and np.allclose(ours_st, res.total_order, rtol=0, atol=1e-12)):
                sys.exit(f"{law} {metric}: skidlab {ours_s1} {ours_st} vs scipy {res.first_order} {res.total_order}")
            # SALib's order: per base row, A, AB_1..AB_F, B.
            y = np.column_stack([f_a, *f_ab, f_b]).ravel()
            problem = {"num_vars": len(factors), "names": factors, "bounds": [[0.0, 1.0]] * len(factors)}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                si = salib_sobol.analyze(problem, y, calc_second_order=False, num_resamples=10, seed=1)
            var = np.var(np.r_[f_a, f_b])
            if var > 0:
                shift = (np.mean(np.r_[f_a, f_b]) - np.mean(y)) * np.mean(f_ab - f_a, axis=1) / var
                if not (np.allclose(si["ST"], ours_st, rtol=0, atol=1e-10)
                        and np.allclose(si["S1"], ours_s1 + shift, rtol=0, atol=1e-10)):
                    sys.exit(f"{law} {metric}: SALib S1 {si['S1']} ST {si['ST']} vs skidlab {ours_s1 + shift} {ours_st}")

            checked += 1
    if checked < 4:
        sys.exit(f"only {checked} cells could be compared")
    print(f"sensitivity: {checked} cells' S1/ST equal scipy's saltelli_2010 (1e-12) and SALib's (1e-10, centring reconciled)")
    check_given_data(exe, tmp)


if __name__ == "__main__":
    main()
