"""CMA-ES against random search at the same budget: for each box of experiments/worst_case_*.toml
and each law, the worst margin g found over 10 optimiser seeds, how often CMA-ES reaches a
smaller g, and the runs each needed to find a first failure. Prints a Markdown report.

    cargo build --release && python3 analysis/worst_case_study.py [--budget N] [--extra 'tol_x = 0.01']
"""
import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXE = ROOT / "target" / "release" / "skidlab"
BOXES = ["model", "friction", "initial", "all"]
SEEDS = range(1, 11)


def search(text, method, seed, budget, extra, tmp):
    t = text.replace('method = "cmaes"', f'method = "{method}"').replace("seed = 1\n", f"seed = {seed}\n")
    t = t.replace("budget_runs = 400", f"budget_runs = {budget}\n{extra}")
    f = tmp / f"{method}-{seed}.toml"
    f.write_text(t)
    out = tmp / f"{method}-{seed}"
    t0 = time.time()
    subprocess.run([EXE, "run", f, "--out", out, "-q"], check=True, capture_output=True)
    wall = time.time() - t0
    s = json.loads(subprocess.run([EXE, "summarize", out, "--format", "json"], check=True,
                                  capture_output=True, text=True).stdout)
    return {c["controller"]: c for c in s["cells"]}, wall


def g(v):
    """A margin from the summary: null is a state that became non-finite (g = -inf)."""
    return float("-inf") if v is None else float(v)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=int, default=400)
    ap.add_argument("--extra", default="")
    a = ap.parse_args()
    print(f"Budget {a.budget} runs per law and search, seeds {SEEDS.start}–{SEEDS.stop - 1}"
          + (f", `{a.extra}`" if a.extra else "") + ".\n")
    print("| box | law | CMA-ES median worst g [m] | random median worst g [m] | CMA-ES smaller g | "
          "failure found (CMA-ES / random) | median runs to first failure (CMA-ES / random) |")
    print("|---|---|---|---|---|---|---|")
    walls = []
    for box in BOXES:
        text = (ROOT / "experiments" / f"worst_case_{box}.toml").read_text()
        res = {"cmaes": [], "random": []}
        with tempfile.TemporaryDirectory() as d:
            for method in res:
                for seed in SEEDS:
                    r, wall = search(text, method, seed, a.budget, a.extra, pathlib.Path(d))
                    res[method].append(r)
                    walls.append(wall)
        for law in res["cmaes"][0]:
            c = [g(r[law]["best_g_m"]) for r in res["cmaes"]]
            r = [g(x[law]["best_g_m"]) for x in res["random"]]
            wins = sum(x < y for x, y in zip(c, r))
            ties = sum(x == y for x, y in zip(c, r))
            fc = [x[law]["runs_to_failure"] for x in res["cmaes"]]
            fr = [x[law]["runs_to_failure"] for x in res["random"]]
            found = f"{sum(v is not None for v in fc)}/10 / {sum(v is not None for v in fr)}/10"
            med = lambda v: (f"{statistics.median([x for x in v if x is not None]):.0f}"
                             if any(x is not None for x in v) else "-")
            print(f"| {box} | {law} | {statistics.median(c):.4f} | {statistics.median(r):.4f} | "
                  f"{wins}/10" + (f" ({ties} ties)" if ties else "") + f" | {found} | {med(fc)} / {med(fr)} |")
    print(f"\nWall time per search (2 laws × {a.budget} runs, 2 cores): median "
          f"{statistics.median(walls):.2f} s.")


if __name__ == "__main__":
    main()
