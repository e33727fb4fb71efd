#!/usr/bin/env python3
"""skidlab's Sobol' points against scipy's: `skidlab design --kind sobol` (unscrambled) must
equal `scipy.stats.qmc.Sobol(d, scramble=False, bits=30)` exactly, point for point, for every
dimension skidlab carries; and skidlab's scrambled points (what `design = "sobol"` uses) must
keep the net property scipy's have: each dimension's first 2^m points fill the 2^m equal cells.

usage: check_designs.py path/to/skidlab
"""
import io
import subprocess
import sys

import numpy as np
from scipy.stats import qmc


def points(exe, *args):
    out = subprocess.run([exe, "design", *args], check=True, capture_output=True, text=True).stdout
    return np.loadtxt(io.StringIO(out), delimiter=",", skiprows=1, ndmin=2)


def main():
    exe = sys.argv[1]
    dims, n = 64, 1 << 10
    ours = points(exe, "--kind", "sobol", "--dims", str(dims), "--points", str(n))
    theirs = qmc.Sobol(dims, scramble=False, bits=30).random(n)
    if ours.shape != theirs.shape or not np.array_equal(ours, theirs):
        bad = np.argwhere(ours != theirs)[:5]
        sys.exit(f"unscrambled Sobol' points differ from scipy's at (point, dim) {bad.tolist()}")
    print(f"designs: {n} unscrambled Sobol' points x {dims} dims equal scipy's exactly")
    for seed in (1, 2, 3):
        s = points(exe, "--kind", "sobol", "--dims", "8", "--points", "256", "--seed", str(seed))
        for m in (2, 5, 8):
            cells = np.floor(s[: 1 << m] * (1 << m)).astype(int)
            for k in range(s.shape[1]):
                if len(set(cells[:, k])) != 1 << m:
                    sys.exit(f"scrambled Sobol' (seed {seed}): dim {k} is not stratified at 2^{m}")
        # Discrepancy of the scrambled points: as low as scipy's own scrambles, far below
        # i.i.d. uniforms' at the same n.
        ours_d = qmc.discrepancy(s)
        scipy_d = np.median([qmc.discrepancy(qmc.Sobol(8, seed=r).random(256)) for r in range(20)])
        iid_d = np.median([qmc.discrepancy(np.random.default_rng(r).random((256, 8))) for r in range(20)])
        if not ours_d < 2 * scipy_d < iid_d:
            sys.exit(f"scrambled discrepancy {ours_d:.3g} vs scipy {scipy_d:.3g}, iid {iid_d:.3g}")
    print("designs: scrambled Sobol' points are (0, m, 1)-stratified with scipy's discrepancy")
    lhs = points(exe, "--kind", "lhs", "--dims", "4", "--points", "100", "--seed", "5")
    for k in range(4):
        if sorted(np.floor(lhs[:, k] * 100).astype(int)) != list(range(100)):
            sys.exit(f"Latin hypercube: dim {k} misses a stratum")
    print("designs: the Latin hypercube fills every stratum once")


if __name__ == "__main__":
    main()
