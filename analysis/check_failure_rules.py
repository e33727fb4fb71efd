#!/usr/bin/env python3
"""The failure rules' margins against a direct numpy computation of their STL robustness.

For each rule (`exceed`, `persist:P`, `window:A:B`) and a few runs that fail in different ways
(a start-up transient, a loss of tracking under delay, none at all), runs
`skidlab simulate --no-stop --failure RULE --json --trace run.csv` and recomputes from the
trace's error columns, with numpy and nothing of skidlab's:

- exceed:  g = e_fail - max e(t) over t in [t_skip, T]                (always[t_skip,T] e < e_fail)
- persist: g = e_fail - max_t min_{s in [t, t+P]} e(s), windows in [t_skip, T]
                                                 (always[t_skip,T-P] eventually[0,P] e < e_fail)
- window:  g = e_fail - max e(t) over t in [A, B]                     (always[A,B] e < e_fail)

and checks, bit for bit, skidlab's `margin_m`; that `failed` holds exactly when g < 0; the time
the failure was detected; and `failed_at_start` (the failing window begins at the rule's first
instant). The error is sqrt(err_x^2 + err_y^2), as the loop computes it.

usage: check_failure_rules.py path/to/skidlab
"""
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

RUNS = [
    # (what, flags): a start-up transient (an initial offset the law has not removed by t_skip),
    # DFL losing track under delay, and a clean run.
    ("transient", ["--controller", "lyapunov", "--horizon", "12", "--t-skip", "0.5"]),
    ("delay", ["--controller", "dfl", "--noise", "paper", "--delay", "0.05", "--hold", "0.01",
               "--horizon", "20", "--t-skip", "2"]),
    ("noise", ["--controller", "lyapunov", "--noise", "8", "--delay", "0.05", "--hold", "0.02",
               "--horizon", "30", "--t-skip", "10"]),
    ("clean", ["--controller", "lyapunov", "--noise", "paper", "--horizon", "12", "--t-skip", "2"]),
]
RULES = ["exceed", "persist:0.2", "persist:0.5", "persist:2", "window:1:6", "window:0:0.5"]


def robustness(e, h, steps, skip, e_fail, rule):
    """(margin, failed, detected at [s] or None, failing window starts at the first instant)."""
    name, *args = rule.split(":")
    if name == "window":
        a, b = map(float, args)
        lo, hi, k = max(0, math.ceil(a / h - 1e-9)), min(steps, math.floor(b / h + 1e-9)), 0
    else:
        lo, hi = skip, steps
        k = round(float(args[0]) / h) if name == "persist" else 0
    x = e[lo:hi + 1]
    mins = sliding_window_view(x, k + 1).min(axis=1)  # windows starting at lo, lo+1, ...
    g = e_fail - mins.max()
    fails = np.nonzero(mins > e_fail)[0]
    if len(fails) == 0:
        return g, False, None, False
    first = fails[0]
    return g, True, (lo + first + k) * h, first == 0


def main(exe):
    checked = 0
    with tempfile.TemporaryDirectory() as d:
        for what, flags in RUNS:
            for rule in RULES:
                trace = Path(d) / f"{what}-{rule.replace(':', '_')}.csv"
                out = subprocess.run([exe, "simulate", *flags, "--no-stop", "--failure", rule, "--json",
                                      "--trace", str(trace)], check=True, capture_output=True, text=True)
                run = json.loads(out.stdout)
                m = run["parameters"]["metrics"]
                h = run["parameters"]["sampling"]["step_s"]
                steps = round(m["horizon_s"] / h)
                skip = max(0, math.ceil(m["t_skip_s"] / h - 1e-9))
                cols = np.genfromtxt(trace, delimiter=",", names=True)
                assert len(cols) == steps + 1, (what, rule, len(cols), steps)
                ex, ey = cols["err_x_m"], cols["err_y_m"]
                e = np.sqrt(ex * ex + ey * ey)
                g, failed, at, first = robustness(e, h, steps, skip, m["e_fail_m"], rule)
                tag = f"{what} {rule}"
                assert run["margin_m"] is not None and float(run["margin_m"]) == g, (tag, run["margin_m"], g)
                assert run["failed"] == failed and (g < 0) == failed, (tag, run["failed"], g)
                if failed:
                    assert abs(run["failure_time_s"] - at) < 1e-9, (tag, run["failure_time_s"], at)
                    assert run["failed_at_start"] == first, (tag, run["failed_at_start"], first)
                else:
                    assert run["failure_time_s"] is None and not run["failed_at_start"], tag
                print(f"  {tag:<24} g = {g:+.6f} m  failed {str(failed):<5}"
                      + (f" at {at:.3f} s{' (at the start)' if first else ''}" if failed else ""))
                checked += 1
    kinds = {(w, r.split(':')[0]) for w, _ in RUNS for r in RULES}
    print(f"failure rules: {checked} margins equal their numpy robustness bit for bit ({len(kinds)} run × rule kinds)")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "skidlab")
