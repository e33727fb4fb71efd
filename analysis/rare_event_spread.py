"""The spread of single subset estimates against the δ each one prints, from a `[rare_event]`
run with repetitions, as a Markdown table (the criterion: within ±30 % of the mean printed δ, and 17 of 20 intervals holding the pooled mean).

    skidlab summarize DIR --format json | python3 analysis/rare_event_spread.py

Per grid point × controller with K repetitions: the mean of the K estimates, their empirical
coefficient of variation (the spread of one estimate), the mean δ they printed (the
genealogy's) and Au & Beck's, each as a ratio to the empirical one; the same on the variance
scale, √(mean (δ p̂)²)/mean p̂, where the genealogy's estimator is unbiased; how many printed
intervals hold the pooled mean; and the plain Monte Carlo runs that the empirical δ would
need. Every number is recomputed here from the cells (standard library only) and checked
against skidlab's own `pooled` rows, so the table is an independent reading of the run.
"""
import json
import math
import statistics
import sys


def close(a, b, what):
    if a is None or b is None:
        if a is not b:
            sys.exit(f"{what}: skidlab says {b}, recomputed {a}")
        return
    if abs(a - b) > 1e-9 * max(abs(a), abs(b)):
        sys.exit(f"{what}: skidlab says {b}, recomputed {a}")


def main(summary):
    groups = {}
    for c in summary["cells"]:
        groups.setdefault((c["controller"], json.dumps(c["grid"], sort_keys=True)), []).append(c)
    pooled = {(p["controller"], json.dumps(p["grid"], sort_keys=True)): p for p in summary["pooled"]}
    print("| cell | K | mean p̂ | δ empirical | mean δ printed (ratio) | √mean (δp̂)² / p̄ (ratio) | mean Au & Beck δ (ratio) | intervals holding p̄ | runs per estimate | plain MC runs for δ empirical |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for key, cells in groups.items():
        grid = ", ".join(f"{k}={v}" for k, v in json.loads(key[1]).items()) or "-"
        name = f"{key[0]} at {grid}"
        k = len(cells)
        runs = statistics.mean(c["runs"] for c in cells)
        if not all(c["reached"] for c in cells):
            bounds = [c["upper_bound"] for c in cells if c["upper_bound"] is not None]
            deepest = min(c["upper_bound_threshold_m"] for c in cells if c["upper_bound_threshold_m"] is not None)
            spread = statistics.stdev(bounds) / statistics.mean(bounds) if len(bounds) > 1 else float("nan")
            close(statistics.mean(bounds), pooled[key]["upper_bound_mean"], f"{name}: mean bound")
            print(f"| {name} | {k} | not reached by {k - sum(c['reached'] for c in cells)} of {k}: bounds P(g ≤ b) mean {statistics.mean(bounds):.2e}, spread {spread:.2f}, range [{min(bounds):.1e}, {max(bounds):.1e}], deepest b = {deepest:.3f} m | | | | | | {runs:.0f} | |")
            continue
        p = [c["probability"] for c in cells]
        mean, sd = statistics.mean(p), statistics.stdev(p)
        emp = sd / mean
        printed = statistics.mean(c["cov"] for c in cells)
        rms = math.sqrt(statistics.mean((c["cov"] * c["probability"]) ** 2 for c in cells)) / mean
        au_beck = statistics.mean(c["cov_au_beck"] for c in cells)
        covered = sum(1 for c in cells if c["probability_lo"] is not None and c["probability_lo"] <= mean <= c["probability_hi"])
        mc = (1 - mean) / (mean * emp**2)
        q = pooled[key]
        close(mean, q["probability"], f"{name}: mean")
        close(emp, q["empirical_cov"], f"{name}: empirical δ")
        close(printed, q["mean_cov"], f"{name}: mean δ")
        close(au_beck, q["mean_cov_au_beck"], f"{name}: Au & Beck δ")
        if covered != q["covered"]:
            sys.exit(f"{name}: covered {covered} vs {q['covered']}")
        ok = lambda r: "✓" if 0.7 <= r <= 1.3 else "✗"  # within ±30 %
        print(
            f"| {name} | {k} | {mean:.3e} | {emp:.3f} [{q['empirical_cov_lo']:.2f}, {q['empirical_cov_hi']:.2f}] "
            f"| {printed:.3f} ({emp / printed:.2f} {ok(emp / printed)}) | {rms:.3f} ({emp / rms:.2f} {ok(emp / rms)}) "
            f"| {au_beck:.3f} ({emp / au_beck:.2f} {ok(emp / au_beck)}) | {covered} of {k} | {runs:.0f} | {mc:.2e} |"
        )


if __name__ == "__main__":
    main(json.load(sys.stdin))
