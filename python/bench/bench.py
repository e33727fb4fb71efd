"""The package's two speed claims, measured side by side with what they stand beside.

1. `skidlab.Model` on paper-length points (40 s horizon, the paper's noise) against the CLI's
   `skidlab run` of the same runs: runs per second of each, and their ratio.
2. `skidlab.open(DIR).runs()` (every part hashed, then decoded on all cores) against
   `pyarrow.dataset(DIR/runs).to_table()` (no verification) on a sweep of many rows.

Usage: python3 python/bench/bench.py target/release/skidlab [--points 10000] [--rows 1000000]
(a release build of the CLI, and the package installed with `pip install ./python`). Each timing
is the best of --repeat runs; the machine's other load shows as spread between repeats.
"""

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.dataset as pads

import skidlab

POINTS = """
name = "bench-model"
seed = 21
replicates = {n}
controllers = ["lyapunov"]
[loop]
noise_scale = 1.0
hold_s = 0.01
[axes]
mass_error = {{ uniform = [-0.3, 0.3] }}
d0_m = {{ uniform = [0.06, 0.36] }}
"""

ROWS = """
name = "bench-rows"
seed = 22
replicates = {n}
horizon_s = 1.0
controllers = ["lyapunov", "dfl"]
[metrics]
t_skip_s = 0.5
[axes]
mass_error = {{ uniform = [-0.3, 0.3] }}
"""


def best(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), max(times), out


def model_vs_cli(bin_, n, repeat, tmp):
    exp = tmp / "points.toml"
    exp.write_text(POINTS.format(n=n))
    dirs = iter(range(10**6))

    def cli():
        subprocess.run([bin_, "run", exp, "--out", tmp / f"cli{next(dirs)}", "--quiet"], check=True, capture_output=True)

    t_cli, t_cli_max, _ = best(cli, repeat)
    rows = pads.dataset(tmp / "cli0" / "runs").to_table().sort_by("run_id")
    X = np.column_stack([rows.column(c).to_numpy() for c in ("mass_error", "d0_m")])
    seeds = rows.column("seed").to_numpy()
    model = skidlab.Model(exp, factors=["mass_error", "d0_m"], outputs=["rms_error_m", "failed"], noise="column")
    t_py, t_py_max, Y = best(lambda: model(X, seeds), repeat)
    assert np.array_equal(Y[:, 0].view(np.uint64), rows.column("rms_error_m").to_numpy().view(np.uint64))
    print(f"Model, {n} paper-length points: {n / t_py:,.0f} runs/s (best of {repeat}; worst {n / t_py_max:,.0f})")
    print(f"skidlab run, the same runs:     {n / t_cli:,.0f} runs/s (best of {repeat}; worst {n / t_cli_max:,.0f})")
    print(f"  time of Model / time of skidlab run: {t_py / t_cli:.3f} (at most 1.1 is the target)")


def runs_vs_pyarrow(bin_, rows, repeat, tmp):
    exp = tmp / "rows.toml"
    exp.write_text(ROWS.format(n=rows // 2))
    out = tmp / "rows"
    subprocess.run([bin_, "run", exp, "--out", out, "--quiet"], check=True, capture_output=True)
    t_pa, t_pa_max, a = best(lambda: pads.dataset(out / "runs").to_table(), repeat)
    t_sk, t_sk_max, b = best(lambda: skidlab.open(out).runs(), repeat)
    assert a.num_rows == b.num_rows == rows
    mb = sum(p.stat().st_size for p in (out / "runs").glob("*.parquet")) / 1e6
    print(f"{rows:,} rows ({mb:.0f} MB of Parquet, {a.num_columns} columns):")
    print(f"  pyarrow.dataset(...).to_table(): {t_pa:.3f} s (worst {t_pa_max:.3f})")
    print(f"  skidlab.open(DIR).runs():        {t_sk:.3f} s (worst {t_sk_max:.3f}), every part hashed first")
    print(f"  time of runs() / time of pyarrow: {t_sk / t_pa:.2f} (at most 1.5 is the target)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bin")
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        model_vs_cli(a.bin, a.points, a.repeat, Path(d))
        runs_vs_pyarrow(a.bin, a.rows, a.repeat, Path(d))


if __name__ == "__main__":
    main()
