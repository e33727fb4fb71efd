"""Read a skidlab search directory (`[rare_event]` or `[worst_case]`) and recompute what its
state file says from the rows: the helpers of analysis/explore_search.ipynb.

A search directory holds `_rare_event.json` or `_worst_case.json` (settings, the parts'
hashes, each cell's result) and its rows in `runs/part-*.parquet`, one row per simulated run
with the search's columns (`ss_level`, `ss_chain`, `ss_step`, `ss_parent`; `margin_m`, the
failure margin g, positive when safe).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import polars as pl

import sweep_tables as st

STATE_FILES = {"rare_event": "_rare_event.json", "worst_case": "_worst_case.json"}


def number(v) -> float:
    """A JSON number skidlab wrote, where non-finite values are the strings "inf", "-inf", "NaN"."""
    return float(v) if isinstance(v, str) else v


def state(d: str) -> tuple[str, dict]:
    """The search's kind ("rare_event" or "worst_case") and its state file."""
    for kind, name in STATE_FILES.items():
        p = Path(d) / name
        if p.is_file():
            return kind, json.loads(p.read_text())
    raise FileNotFoundError(
        f"{d!r} is not a skidlab search directory (no {' or '.join(STATE_FILES.values())}); "
        "a plain sweep (with _manifest-*.json) is read by explore_sweep.ipynb")


def rows(d: str) -> pl.DataFrame:
    return st.load_polars([d])


def cell_rows(s: dict, c: dict, df: pl.DataFrame) -> pl.DataFrame:
    """A cell's rows: its controller and grid point, and with `[rare_event]` repetitions its
    repetition (`replicate div max_runs`, N · max_levels unless thinned)."""
    cell = df.filter((pl.col("controller") == c["controller"]) & (pl.col("grid_index") == c["grid_index"]))
    if "settings" in s and "samples_per_level" in s["settings"]:
        block = max_runs(s["settings"])
        cell = cell.filter(pl.col("replicate") // block == c.get("repetition", 0))
    return cell


def moves_per_sample(settings: dict) -> int:
    """K: chain moves per recorded sample (1, and absent from the state file, unless thinned)."""
    return settings.get("moves_per_sample", 1)


def max_runs(settings: dict) -> int:
    """The runs one estimate can use, its block of `replicate`: N at level 0 and N·K at each
    later level (src/rare/subset.rs, `SubsetSettings::max_runs`)."""
    n, k = settings["samples_per_level"], moves_per_sample(settings)
    return n + (settings["max_levels"] - 1) * n * k


def level_samples(level: dict, cell: pl.DataFrame, k: int = 1) -> list[float]:
    """A level's N samples as the algorithm saw them, rebuilt from the rows: at level 0 the
    rows' margins; at level ℓ ≥ 1 each chain's state after each K-th step (K =
    `moves_per_sample`, 1 unless thinned), where a step's row (the
    proposed move) becomes the state if its margin is within the level's event
    (`g ≤ threshold`) and a rejected step repeats the state, the chain starting at the row its
    first step names as `ss_parent`. Checks on the way that each step's `ss_parent` is the
    chain's state before it. A NaN margin counts as −∞ (a run that could not be scored fails)."""
    g_of = {r: (-math.inf if math.isnan(g) else g) for r, g in zip(cell["run_id"], cell["margin_m"])}
    return [g_of[r] for r in sample_runs(level, cell, k)]


def rare_event_levels(s: dict, df: pl.DataFrame) -> pl.DataFrame:
    """Per cell and level: the state file's threshold and conditional probability beside the
    fraction counted from the level's samples rebuilt from the rows (`g ≤ next threshold`, 0 at
    the last level), and, on each cell's last level, p̂ beside the product of the counts."""
    out = []
    for c in s["cells"]:
        cell = cell_rows(s, c, df)
        p = 1.0
        for lv in c["result"]["levels"]:
            g = level_samples(lv, cell, moves_per_sample(s["settings"]))
            b = number(lv["next_threshold"])
            frac = sum(1 for x in g if x <= b) / len(g) if g else math.nan
            p *= frac
            out.append({
                "controller": c["controller"], "grid_index": c["grid_index"], "level": lv["level"],
                "samples": len(g), "threshold": number(lv["threshold"]), "next_threshold": b,
                "conditional_probability": lv["conditional_probability"], "counted": frac,
                "probability": None, "product_of_counted": None,
            })
        out[-1]["probability"] = c["result"]["probability"]
        out[-1]["product_of_counted"] = p
    return pl.DataFrame(out)


def ancestors(cell: pl.DataFrame) -> dict[int, int]:
    """Each row's level-0 ancestor: itself at level 0, else its `ss_parent`'s (a move's row
    descends from the state it moved from, and a chain's states all descend from its seed)."""
    parent = dict(zip(cell["run_id"], cell["ss_parent"]))
    root: dict[int, int] = {}
    for run in cell.sort("ss_level")["run_id"]:
        p = parent[run]
        root[run] = run if p is None else root[p]
    return root


def rare_event_genealogy(s: dict, df: pl.DataFrame) -> pl.DataFrame:
    """Per cell: the genealogy's δ of its estimate recomputed from the rows, beside the state
    file's. The last level's samples (rebuilt as in `level_samples`) with `g ≤ next threshold`
    are counted per level-0 ancestor, c_j, and δ̂ = √(Σ (c_j/C)² − 1/N), N the samples per
    level (src/rare/estimate.rs)."""
    n = s["settings"]["samples_per_level"]
    out = []
    for c in s["cells"]:
        r = c["result"]
        if r is None or "genealogy" not in r:
            continue
        cell = cell_rows(s, c, df)
        root = ancestors(cell)
        last = r["levels"][-1]
        b = number(last["next_threshold"])
        g_of = {x: (-math.inf if math.isnan(g) else g) for x, g in zip(cell["run_id"], cell["margin_m"])}
        counts: dict[int, int] = {}
        for run in sample_runs(last, cell, moves_per_sample(s["settings"])):
            if g_of[run] <= b:
                counts[root[run]] = counts.get(root[run], 0) + 1
        total = sum(counts.values())
        delta = math.sqrt(max(sum((k / total) ** 2 for k in counts.values()) - 1 / n, 0.0)) if total else math.inf
        out.append({
            "controller": c["controller"], "grid_index": c["grid_index"], "repetition": c.get("repetition", 0),
            "genealogy_cov": number(r["genealogy"]["cov"]), "recomputed_cov": delta,
            "ancestors": r["genealogy"]["ancestors"], "recomputed_ancestors": len(counts),
        })
    return pl.DataFrame(out)


def sample_runs(level: dict, cell: pl.DataFrame, k: int = 1) -> list[int]:
    """The run ids of a level's N samples (the chain states after each K-th step; see
    `level_samples`)."""
    g_of = {r: (-math.inf if math.isnan(g) else g) for r, g in zip(cell["run_id"], cell["margin_m"])}
    rows = cell.filter(pl.col("ss_level") == level["level"]).sort(["ss_chain", "ss_step"])
    if level["level"] == 0:
        return list(rows["run_id"])
    b = number(level["threshold"])
    out = []
    for _, chain in rows.group_by("ss_chain", maintain_order=True):
        state = None
        for run, parent, step in zip(chain["run_id"], chain["ss_parent"], chain["ss_step"]):
            if state is None:
                state = parent
            elif parent != state:
                raise AssertionError(f"run {run}: ss_parent {parent}, but the chain's state is run {state}")
            if g_of[run] <= b:
                state = run
            if (step + 1) % k == 0:
                out.append(state)
    return out


def worst_case_cells(s: dict, df: pl.DataFrame) -> pl.DataFrame:
    """Per cell: the state file's worst margin and its run beside the smallest margin of the
    cell's rows and the row that holds it."""
    out = []
    for c in s["cells"]:
        r = c["result"]
        cell = df.filter((pl.col("controller") == c["controller"]) & (pl.col("grid_index") == c["grid_index"]))
        worst = cell.sort("margin_m").head(1)
        out.append({
            "controller": c["controller"], "grid_index": c["grid_index"], "runs": cell.height,
            "best_g": number(r["best_g"]), "min_margin_of_rows": worst["margin_m"][0],
            "best_run_id": r["best_run_id"], "run_id_of_min": worst["run_id"][0],
            "runs_to_failure": r.get("runs_to_failure"),
        })
    return pl.DataFrame(out)
