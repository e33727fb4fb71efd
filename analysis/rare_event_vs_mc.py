"""Subset simulation against brute force: K independent subset estimates of one cell beside a
plain Monte Carlo estimate of the same cell, as a Markdown table.

    python3 analysis/rare_event_vs_mc.py MC_SUMMARY.json SUBSET_SUMMARY.json...

MC_SUMMARY.json is `skidlab summarize DIR --format json` of the Monte Carlo sweep; each
SUBSET_SUMMARY.json is `skidlab summarize DIR --format json` of one `[rare_event]` run (its
first cell). Standard library only.
"""
import json
import math
import statistics
import sys


def main(mc_path, subset_paths):
    mc = json.load(open(mc_path))["groups"][0]
    p_mc, lo, hi = mc["failure_rate"], mc["failure_rate_lo"], mc["failure_rate_hi"]
    est = [json.load(open(p))["cells"][0] for p in subset_paths]
    unreached = [path for path, e in zip(subset_paths, est) if not e["reached"]]
    if unreached:
        sys.exit(f"no failure probability (g <= 0 not reached) in: {', '.join(unreached)}")
    p = [e["probability"] for e in est]
    k = len(p)
    mean, sd = statistics.mean(p), statistics.stdev(p)
    se = sd / math.sqrt(k)
    # `cov` is the genealogy's δ since summarize.rare_event/2 (Au & Beck's in `cov_au_beck`);
    # before, `cov` was Au & Beck's.
    cov_hat = statistics.mean(e["cov"] for e in est)
    au_beck = [e.get("cov_au_beck", e["cov"]) for e in est]
    cov_ab = statistics.mean(au_beck)
    runs = statistics.mean(e["runs"] for e in est)
    emp_cov = sd / mean
    mc_equiv = (1 - mean) / (mean * emp_cov**2)
    print("| estimate | p | 95 % interval | runs |")
    print("|---|---:|---:|---:|")
    print(f"| plain Monte Carlo | {p_mc:.4e} | [{lo:.4e}, {hi:.4e}] (Wilson) | {mc['runs']} |")
    print(
        f"| mean of {k} subset estimates | {mean:.4e} | [{mean - 1.96 * se:.4e}, {mean + 1.96 * se:.4e}] (mean ± 1.96 se) | {runs:.0f} each |"
    )
    print()
    print(f"- difference: {(mean - p_mc) / math.sqrt(se**2 + ((hi - lo) / 3.92) ** 2):+.2f} combined standard errors")
    print(f"- mean inside the Monte Carlo interval: {'yes' if lo <= mean <= hi else 'no'}; Monte Carlo value inside the subset mean's interval: {'yes' if abs(mean - p_mc) <= 1.96 * se else 'no'}")
    print(f"- coefficient of variation of one estimate: empirical {emp_cov:.3f}; mean printed δ {cov_hat:.3f} (ratio {emp_cov / cov_hat:.2f}); Au & Beck's {cov_ab:.3f} (ratio {emp_cov / cov_ab:.2f})")
    # The printed interval against the known answer: how many hold the Monte Carlo value.
    held = sum(e["probability_lo"] <= p_mc <= e["probability_hi"] for e in est if e.get("probability_lo") is not None)
    print(f"- printed 95 % intervals holding the Monte Carlo value: {held} of {k}")
    print(f"- plain Monte Carlo runs for that coefficient of variation: {mc_equiv:.0f} (subset simulation: {runs:.0f})")
    print(f"- range of the {k} estimates: [{min(p):.4e}, {max(p):.4e}]")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
