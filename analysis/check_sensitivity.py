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
            ab = mats[f"AB:{f}"]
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
            f_ab = np.array([val(mats[f"AB:{f}"]) for f in factors])
            res = sobol_indices(
                func={"f_A": f_a[None, :].copy(), "f_B": f_b[None, :].copy(), "f_AB": f_ab[:, None, :].copy()},
                n=n, method="saltelli_2010",
            )
            ours_s1 = np.array([x["first"] for x in cell["factors"]])
            ours_st = np.array([x["total"] for x in cell["factors"]])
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
            elif np.any(si["S1"]) or np.any(ours_s1):
                sys.exit(f"{law} {metric}: a constant output must have zero indices")
            checked += 1
    if checked < 4:
        sys.exit(f"only {checked} cells could be compared")
    print(f"sensitivity: {checked} cells' S1/ST equal scipy's saltelli_2010 (1e-12) and SALib's (1e-10, centring reconciled)")


if __name__ == "__main__":
    main()
