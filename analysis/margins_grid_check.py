"""Check that a uniform grid and the adaptive search give the same bracket for one boundary.

Usage: python3 analysis/margins_grid_check.py GRID.csv ADAPTIVE.json CONTROLLER HOLD_S

GRID.csv is `skidlab summarize GRID_DIR --format csv` of experiments/margins_delay_grid.toml
(failure_rate_lo/hi are 95 % Wilson intervals); ADAPTIVE.json is `skidlab summarize
ADAPTIVE_DIR --format json` of the margins_delay.toml sweep, whose `adaptive.boundaries` holds
the search's brackets. A grid point is decided below (above) the threshold when its Wilson
interval lies wholly below (above) it, as a fixed-n design decides; the grid's bracket is the
last point decided below before the first decided above. Prints a Markdown table; exits 1 if
the brackets differ. Standard library only."""
import csv
import json
import sys


def main():
    grid_csv, adaptive_json, controller, hold = sys.argv[1:5]
    summary = json.load(open(adaptive_json))["adaptive"]
    threshold = summary["settings"]["rule"]["decide"]["threshold"]
    pct = f"{100 * threshold:.1f}%"
    rows = [r for r in csv.DictReader(open(grid_csv)) if r["controller"] == controller]
    rows.sort(key=lambda r: float(r["delay_s"]))
    grid, last_below, runs = None, None, 0
    for r in rows:
        runs += int(r["runs"])
        lo, hi = float(r["failure_rate_lo"]), float(r["failure_rate_hi"])
        if hi < threshold:
            last_below = float(r["delay_s"])
        elif lo > threshold and last_below is not None and grid is None:
            grid = (last_below, float(r["delay_s"]))
    search = [
        (b["below"], b["above"], b["runs"])
        for b in summary["boundaries"]
        if b["controller"] == controller and float(b["hold_s"]) == float(hold)
    ]
    print(f"{controller}, {1000 * float(hold):g} ms hold, threshold {pct}:\n")
    print(f"| design | last delay decided below [s] | first decided above [s] | runs |")
    print("|---|---:|---:|---:|")
    print(f"| uniform grid, 1 ms steps, fixed n, Wilson 95 % | {grid[0]} | {grid[1]} | {runs} |")
    for lo, hi, n in search:
        print(f"| adaptive search, anytime-valid 95 % | {lo} | {hi} | {n} |")
    same = any(lo == grid[0] and hi == grid[1] for lo, hi, _ in search)
    print("\nsame bracket" if same else "\nBRACKETS DIFFER")
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
