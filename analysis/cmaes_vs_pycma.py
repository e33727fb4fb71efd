"""Reference numbers for skidlab's CMA-ES (src/rare/cmaes.rs): evaluations to reach f < 1e-8
with pycma's `purecma` (Hansen's reference implementation of the tutorial's algorithm), median
over 21 seeds, on the problems of the Rust test `evaluations_to_target_match_pycma`.

    pip install cma==4.6.0 && python3 analysis/cmaes_vs_pycma.py
"""
import random
import statistics

from cma.more_algorithms import purecma


def sphere(x):
    return sum(v * v for v in x)


def ellipsoid(x):
    n = len(x)
    return sum(10 ** (6 * i / (n - 1)) * v * v for i, v in enumerate(x))


def rosenbrock(x):
    return sum(100 * (x[i + 1] - x[i] ** 2) ** 2 + (1 - x[i]) ** 2 for i in range(len(x) - 1))


CASES = [("sphere", sphere, 10, 0.5), ("ellipsoid", ellipsoid, 10, 0.5),
         ("rosenbrock", rosenbrock, 5, 0.0), ("sphere", sphere, 3, 0.5)]

for name, f, n, x0 in CASES:
    evals = []
    for s in range(21):
        random.seed(1000 + s)
        es = purecma.CMAES(n * [x0], 0.5, ftarget=1e-8, maxfevals=200000)
        while not es.stop():
            xs = es.ask()
            es.tell(xs, [f(x) for x in xs])
        assert es.best.f < 1e-8, (name, n, s, es.best.f)
        evals.append(es.counteval)
    print(f"{name:10s} {n:2d}-d: median {statistics.median(evals):7.1f}  "
          f"(min {min(evals)}, max {max(evals)})")
