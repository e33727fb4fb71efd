#!/usr/bin/env python3
"""What a Sobol' or Latin hypercube design buys over i.i.d. draws, measured honestly.

For a 5-factor sweep (mass and inertia error, d0, the plant's rolling and lateral friction;
both laws on the Lissajous, 10 ms hold, no measurement noise so that only the design's
factors vary), runs each design at N = 2^8 ... 2^MAX replicates with 20 independent master
seeds (independent scrambles), and reports the RMSE over the seeds of two estimates: Lyapunov's
mean RMS error (a smooth output) and DFL's failure rate (a discontinuous one). The reference
value is the mean of the 20 Sobol' estimates at the largest N. The convergence rate is the
slope of log RMSE against log N (i.i.d. Monte Carlo: -1/2).

usage: qmc_convergence.py path/to/skidlab [MAX_LOG2_N] [--noise]   (writes a Markdown table)
"""
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds

TEMPLATE = """
name = "qmc-{design}-{n}-{seed}"
seed = {seed}
horizon_s = 20.0
replicates = {n}
design = "{design}"
controllers = ["lyapunov", "dfl"]
[loop]
noise_scale = {noise}
hold_s = 0.01
[metrics]
t_skip_s = 5.0
[axes]
mass_error = {{ uniform = [-0.3, 0.3] }}
inertia_error = {{ uniform = [-0.2, 0.2] }}
d0_m = {{ uniform = [0.06, 0.36] }}
plant_rolling_friction = {{ uniform = [0.05, 0.12] }}
plant_lateral_friction = {{ uniform = [0.5, 0.7] }}
"""

SEEDS = 20


def estimate(exe, tmp, design, n, seed, noise):
    f = tmp / f"{design}-{n}-{seed}.toml"
    f.write_text(TEMPLATE.format(design=design, n=n, seed=seed, noise=noise))
    out = tmp / f"{design}-{n}-{seed}"
    subprocess.run([exe, "run", str(f), "--out", str(out), "--quiet"], check=True, capture_output=True)
    t = ds.dataset(out / "runs", format="parquet").to_table(columns=["controller", "rms_error_m", "failed"]).to_pandas()
    lyap = t[t.controller == "lyapunov"]
    dfl = t[t.controller == "dfl"]
    subprocess.run(["rm", "-rf", str(out)], check=True)
    return lyap.rms_error_m.mean(), dfl.failed.mean()


def main():
    exe = sys.argv[1]
    top = int(sys.argv[2]) if len(sys.argv) > 2 and not sys.argv[2].startswith("-") else 14
    noise = 1.0 if "--noise" in sys.argv else 0.0
    ns = [1 << k for k in range(8, top + 1)]
    tmp = Path(tempfile.mkdtemp())
    est = {}
    for design in ("iid", "lhs", "sobol"):
        for n in ns:
            est[design, n] = np.array([estimate(exe, tmp, design, n, 1000 + s, noise) for s in range(SEEDS)])
            print(f"{design} N={n} done", file=sys.stderr)
    truth = est["sobol", ns[-1]].mean(axis=0)
    print(f"noise_scale = {noise}; reference (mean of {SEEDS} Sobol' estimates at N = {ns[-1]}): "
          f"Lyapunov mean RMS error {truth[0]:.6f} m, DFL failure rate {truth[1]:.4f}\n")
    print("| N | " + " | ".join(f"{d} RMSE(mean RMS) [m]" for d in ("iid", "lhs", "sobol")) + " | "
          + " | ".join(f"{d} RMSE(failure rate)" for d in ("iid", "lhs", "sobol")) + " |")
    print("|---:|" + "---:|" * 6)
    rmse = {}
    for n in ns[:-1] if len(ns) > 1 else ns:
        row = []
        for k in (0, 1):
            for d in ("iid", "lhs", "sobol"):
                e = np.sqrt(np.mean((est[d, n][:, k] - truth[k]) ** 2))
                rmse[d, k, n] = e
                row.append(f"{e:.2e}")
        print(f"| {n} | " + " | ".join(row) + " |")
    print()
    for k, what in ((0, "Lyapunov's mean RMS error"), (1, "DFL's failure rate")):
        rates = []
        for d in ("iid", "lhs", "sobol"):
            xs = [n for n in ns[:-1]]
            slope = np.polyfit(np.log(xs), np.log([rmse[d, k, n] for n in xs]), 1)[0]
            rates.append(f"{d} N^{slope:.2f}")
        print(f"- {what}: RMSE ∝ " + ", ".join(rates))


if __name__ == "__main__":
    main()
