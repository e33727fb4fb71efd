"""Every command's machine outputs, read as a script would: each `--format json` output
validates against the JSON Schema its `schema` key names (schemas/, draft 2020-12, by the
`jsonschema` package), and `--format csv` (Python's csv module) and `--format parquet`
(pyarrow) hold the same table, value for value.

Usage: python3 analysis/check_outputs.py path/to/skidlab
"""

import csv
import io
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import jsonschema
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parent.parent
EXE = sys.argv[1]

PLAIN = """
name = "out-a"
seed = 1
horizon_s = 4.0
controllers = ["lyapunov", "dfl"]
replicates = 4
[metrics]
t_skip_s = 1.0
[axes]
torque_limit_nm = [50.0, inf]
mass_error = { uniform = [-0.2, 0.2] }
"""

SENS = """
name = "out-sa"
seed = 3
horizon_s = 4.0
controllers = ["lyapunov"]
[metrics]
t_skip_s = 1.0
[axes]
mass_error = { uniform = [-0.2, 0.2] }
d0_m = { uniform = [0.05, 0.25] }
[sensitivity]
base_samples = 16
"""

RARE = """
name = "out-re"
seed = 4
horizon_s = 6.0
controllers = ["lyapunov"]
[loop]
hold_s = 0.01
delay_s = 0.03
[metrics]
t_skip_s = 2.0
[axes]
noise_scale = { values = [2.0, 2.5] }
[rare_event]
samples_per_level = 100
max_levels = 2
"""

ADAPTIVE = """
name = "out-ad"
seed = 5
horizon_s = 4.0
controllers = ["lyapunov"]
[metrics]
t_skip_s = 1.0
[axes]
delay_s = [0.0, 0.04, 0.08]
[adaptive]
decide = { threshold = 0.5, confidence = 0.9 }
round_replicates = 4
max_replicates = 8
refine = { axis = "delay_s", tolerance = 0.02 }
"""

WORST = """
name = "out-wc"
seed = 3
horizon_s = 4.0
controllers = ["lyapunov"]
[metrics]
t_skip_s = 1.0
[axes]
mass_error = { uniform = [-0.3, 0.3] }
[worst_case]
budget_runs = 12
"""


def run(*args, ok=(0,)):
    p = subprocess.run([EXE, *map(str, args)], capture_output=True, text=True)
    if p.returncode not in ok:
        sys.exit(f"skidlab {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return p.stdout


def validate(text, what):
    doc = json.loads(text)
    name = doc.get("schema")
    if not name:
        sys.exit(f"{what}: no `schema` key")
    stem, version = name.split("/")
    schema = json.loads((ROOT / "schemas" / f"{stem}.v{version}.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    errors = sorted(jsonschema.Draft202012Validator(schema).iter_errors(doc), key=str)
    if errors:
        e = errors[0]
        sys.exit(f"{what}: {len(errors)} violation(s) of {name}; first at {list(e.absolute_path)}: {e.message}")
    return doc


def same(a, b):
    """A CSV field against a Parquet value: empty is null; numbers to the bit."""
    if b is None:
        return a == ""
    if isinstance(b, bool):
        return a == ("true" if b else "false")
    if isinstance(b, float):
        return a != "" and float(a) == b and not math.isnan(b)
    if isinstance(b, int):
        return a != "" and int(a) == b
    return a == b


def tables_agree(args, tmp, what):
    text = run(*args, "--format", "csv")
    rows = list(csv.reader(io.StringIO(text)))
    out = tmp / f"{what.replace(' ', '_')}.parquet"
    run(*args, "--format", "parquet", "--out", out)
    t = pq.read_table(out)
    if rows[0] != t.column_names:
        sys.exit(f"{what}: CSV header {rows[0]} is not Parquet's {t.column_names}")
    cols = t.to_pylist()
    if len(rows) - 1 != len(cols):
        sys.exit(f"{what}: {len(rows) - 1} CSV rows, {len(cols)} Parquet rows")
    for i, (r, p) in enumerate(zip(rows[1:], cols)):
        for name, field in zip(rows[0], r):
            if not same(field, p[name]):
                sys.exit(f"{what}: row {i} column {name}: CSV {field!r}, Parquet {p[name]!r}")
    return len(cols)


def main():
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        dirs = {}
        for name, text in [("a", PLAIN), ("b", PLAIN.replace("seed = 1", "seed = 2")),
                           ("sa", SENS), ("re", RARE), ("wc", WORST), ("ad", ADAPTIVE)]:
            (tmp / f"{name}.toml").write_text(text)
            run("run", tmp / f"{name}.toml", "--out", tmp / name, "-q")
            dirs[name] = tmp / name
        checked = 0
        for name, args, tables in [
            ("run", ["run", tmp / "a.toml", "--out", tmp / "a-json", "-q"], False),
            ("run search", ["run", tmp / "wc.toml", "--out", tmp / "wc-json", "-q"], False),
            ("plan", ["plan", tmp / "a.toml", "--list", "5", "-j", "2"], True),
            ("plan adaptive", ["plan", ROOT / "experiments" / "margins_delay.toml", "-j", "2"], False),
            ("plan worst_case", ["plan", tmp / "wc.toml", "-j", "2"], False),
            ("summarize", ["summarize", dirs["a"]], True),
            ("summarize --boundary", ["summarize", dirs["a"], "--boundary", "torque_limit_nm"], True),
            ("summarize adaptive", ["summarize", dirs["ad"]], True),
            ("summarize rare_event", ["summarize", dirs["re"]], True),
            ("summarize worst_case", ["summarize", dirs["wc"]], True),
            ("compare", ["compare", dirs["a"], dirs["b"]], True),
            ("sensitivity", ["sensitivity", dirs["sa"], "--resamples", "100"], True),
            ("sensitivity --given-data", ["sensitivity", dirs["a"], "--given-data", "--resamples", "100"], True),
            ("check", ["check", dirs["a"]], False),
            ("check search", ["check", dirs["re"]], False),
            ("simulate", ["simulate", "--horizon", "3", "--t-skip", "1"], False),
            ("paper", ["paper"], True),
            ("bench", ["bench", "--runs", "2", "--sweep-runs", "4", "--repeat", "1", "-j", "2"], False),
            ("replay", ["replay", dirs["a"], "3"], False),
        ]:
            validate(run(*args, "--format", "json"), name)
            n = tables_agree(args, tmp, name) if tables else 0
            print(f"{name}: JSON valid against its schema" + (f", CSV = Parquet ({n} rows)" if tables else ""))
            checked += 1
        print(f"check_outputs: {checked} outputs valid")


main()
