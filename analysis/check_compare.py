#!/usr/bin/env python3
"""`skidlab compare` against scipy and statsmodels on the same rows.

Runs one experiment twice (delay 0 vs 20 ms: the same seeds, so paired) and once more with
another master seed (independent), and checks every cell of `skidlab compare --format json`:

- the cell counts and rates equal those computed from the rows with pyarrow;
- paired cells: the discordant counts from the rows, and the interval equal to Newcombe's
  (1998b) method 10 for paired data, written out here on statsmodels' Wilson intervals, to
  1e-9; the paired RMS interval equal to scipy's
  t interval of the differences;
- independent cells: Newcombe's interval equal to statsmodels'
  `confint_proportions_2indep(method='newcomb')`, to 1e-9.

usage: check_compare.py path/to/skidlab
"""
import itertools
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds
from scipy import stats
from statsmodels.stats.proportion import confint_proportions_2indep, proportion_confint

EXP = """
name = "cmp"
seed = {seed}
horizon_s = 10.0
replicates = 60
controllers = ["lyapunov", "dfl"]
[loop]
noise_scale = 1.0
hold_s = 0.01
delay_s = {delay}
[metrics]
t_skip_s = 2.0
"""


def run(exe, tmp, name, seed, delay):
    f = tmp / f"{name}.toml"
    f.write_text(EXP.format(seed=seed, delay=delay))
    subprocess.run([exe, "run", str(f), "--out", str(tmp / name), "--quiet"], check=True)
    return ds.dataset(tmp / name / "runs", format="parquet").to_table().to_pandas()


def compare(exe, tmp, a, b, level):
    out = subprocess.run([exe, "compare", str(tmp / a), str(tmp / b), "--format", "json", "--confidence", str(level)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)["cells"]


def close(x, y, tol=1e-9):
    return (x is None and (y is None or np.isnan(y))) or abs(x - y) <= tol


def main():
    exe = sys.argv[1]
    tmp = Path(tempfile.mkdtemp())
    rows = {"a": run(exe, tmp, "a", 5, 0.0), "b": run(exe, tmp, "b", 5, 0.02), "c": run(exe, tmp, "c", 6, 0.02)}
    checked = 0
    for (other, method), level in itertools.product((("b", "paired"), ("c", "independent")), (0.95, 0.9)):
        for cell in compare(exe, tmp, "a", other, level):
            law = cell["cell"]["controller"]
            ra = rows["a"][rows["a"].controller == law].sort_values(["replicate", "seed"])
            rb = rows[other][rows[other].controller == law].sort_values(["replicate", "seed"])
            if cell["method"] != method:
                sys.exit(f"{law} a vs {other}: method {cell['method']}, want {method}")
            ka, kb, n = int(ra.failed.sum()), int(rb.failed.sum()), len(ra)
            if (cell["runs_a"], cell["runs_b"]) != (n, len(rb)) or not close(cell["failure_rate_a"], ka / n):
                sys.exit(f"{law}: counts differ from the rows")
            if method == "paired":
                fa, fb = ra.failed.to_numpy(), rb.failed.to_numpy()
                a_only, b_only = int((fa & ~fb).sum()), int((~fa & fb).sum())
                if (cell["failed_a_only"], cell["failed_b_only"]) != (a_only, b_only):
                    sys.exit(f"{law}: discordant pairs {cell['failed_a_only']},{cell['failed_b_only']} vs rows {a_only},{b_only}")
                # Newcombe (1998b) method 10, written out here from the paper (Altman et al. 2000,
                # p. 52) on statsmodels' Wilson intervals: B's rate first, A's second.
                both, neither = int((fa & fb).sum()), int((~fa & ~fb).sum())
                lb, ub = proportion_confint(both + b_only, n, alpha=1 - level, method="wilson")
                la, ua = proportion_confint(both + a_only, n, alpha=1 - level, method="wilson")
                pb, pa = (both + b_only) / n, (both + a_only) / n
                cross = both * neither - b_only * a_only
                c = cross - n / 2 if cross > n / 2 else (cross if cross < 0 else 0.0)
                margins = (both + b_only) * (a_only + neither) * (both + a_only) * (b_only + neither)
                phi = c / np.sqrt(margins) if margins > 0 else 0.0
                lo = max(-1.0, (pb - pa) - np.sqrt(max(0.0, (pb - lb) ** 2 - 2 * phi * (pb - lb) * (ua - pa) + (ua - pa) ** 2)))
                hi = min(1.0, (pb - pa) + np.sqrt(max(0.0, (pa - la) ** 2 - 2 * phi * (pa - la) * (ub - pb) + (ub - pb) ** 2)))
                if a_only + b_only == 0 and not hi > lo:
                    sys.exit(f"{law}: no discordant pair, and the paired interval collapsed to [{lo}, {hi}]")
                ok = ~fa & ~fb
                d = (rb.rms_error_m.to_numpy() - ra.rms_error_m.to_numpy())[ok]
                if len(d) >= 2:
                    t = stats.t.ppf(0.5 + level / 2, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
                    if not (close(cell["rms_diff_lo_m"], d.mean() - t) and close(cell["rms_diff_hi_m"], d.mean() + t)):
                        sys.exit(f"{law}: paired RMS interval differs from scipy's t interval")
            else:
                lo, hi = confint_proportions_2indep(kb, len(rb), ka, n, method="newcomb", compare="diff", alpha=1 - level)
                # Welch's interval with fractional degrees of freedom, as scipy computes it.
                xa = ra.rms_error_m.to_numpy()[~ra.failed.to_numpy()]
                xb = rb.rms_error_m.to_numpy()[~rb.failed.to_numpy()]
                if len(xa) >= 2 and len(xb) >= 2:
                    ci = stats.ttest_ind(xb, xa, equal_var=False).confidence_interval(level)
                    if not (close(cell["rms_diff_lo_m"], ci.low) and close(cell["rms_diff_hi_m"], ci.high)):
                        sys.exit(f"{law} a vs {other}: Welch interval [{cell['rms_diff_lo_m']}, {cell['rms_diff_hi_m']}] vs scipy's [{ci.low}, {ci.high}]")
            if not (close(cell["failure_rate_diff_lo"], lo) and close(cell["failure_rate_diff_hi"], hi)):
                sys.exit(f"{law} a vs {other} ({method}): interval [{cell['failure_rate_diff_lo']}, {cell['failure_rate_diff_hi']}] vs [{lo}, {hi}]")
            checked += 1
    print(f"compare: {checked} cells at 95 % and 90 % equal Newcombe's paired interval (on statsmodels' Wilson), statsmodels' Newcombe interval and scipy's t and Welch intervals (1e-9)")


if __name__ == "__main__":
    main()
