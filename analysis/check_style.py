"""CI check: analysis/skidlab_style.py says what the CLI's figures say.

Reads the Rust sources the style module mirrors (the palette and markers in
src/analysis/plot/style.rs, the labels in src/columns.rs and src/analysis/plot/labels.rs) and
fails, naming the difference, where the Python tables disagree with them.

    python3 analysis/check_style.py [REPO]
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

repo = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent)
sys.path.insert(0, str(repo / "analysis"))
import skidlab_style as sty  # noqa: E402

failures = []

style = (repo / "src/analysis/plot/style.rs").read_text()
palette = re.search(r"pub const OKABE_ITO: \[RGBColor; 8\] = \[(.*?)\];", style, re.S).group(1)
rust_colours = ["#%02X%02X%02X" % tuple(int(x) for x in m) for m in
                re.findall(r"RGBColor\((\d+),\s*(\d+),\s*(\d+)\)", palette)]
if rust_colours != sty.OKABE_ITO:
    failures.append(f"palette: Rust {rust_colours}, Python {sty.OKABE_ITO}")
fixed = re.search(r'const FIXED: \[&str; \d+\] = \[(.*?)\];', style).group(1)
if re.findall(r'"([^"]+)"', fixed) != sty.FIXED:
    failures.append(f"fixed slots: Rust {fixed}, Python {sty.FIXED}")
markers = re.search(r"let markers = \[(.*?)\];", style, re.S).group(1)
names = re.findall(r"Marker::(\w+)", markers)
want = {"Circle": "o", "Triangle": "^", "Square": "s", "Cross": "x"}
if [want[n] for n in names] != sty.MARKERS:
    failures.append(f"markers: Rust {names}, Python {sty.MARKERS}")

labels = {}
columns = (repo / "src/columns.rs").read_text()
# A catalogue row names its column by a string, or by a handle of `columns::col`.
handles = dict(re.findall(r'pub const (\w+): &str = "([^"]+)";', columns))
for block in columns.split("Column {")[1:]:
    name = re.search(r'name:\s*(?:"([^"]+)"|col::(\w+))', block)
    label = re.search(r'label:\s*Some\(Label \{\s*text:\s*"([^"]*)",\s*unit:\s*"([^"]*)",'
                      r'\s*factor:\s*([0-9.e+-]+),', block)
    if name and label:
        column = name.group(1) or handles[name.group(2)]
        labels[column] = (label.group(1), label.group(2), float(label.group(3)))
derived = (repo / "src/analysis/plot/labels.rs").read_text()
for m in re.finditer(r'\(\s*"([^"]+)",\s*Label \{\s*text:\s*"([^"]*)",\s*unit:\s*"([^"]*)",'
                     r'\s*factor:\s*([0-9.e+-]+),', derived):
    labels[m.group(1)] = (m.group(2), m.group(3), float(m.group(4)))
if len(labels) < 15:
    failures.append(f"only {len(labels)} labels found in the Rust sources: has their layout changed?")
for col in sorted(set(labels) | set(sty.LABELS)):
    if labels.get(col) != sty.LABELS.get(col):
        failures.append(f"label of {col}: Rust {labels.get(col)}, Python {sty.LABELS.get(col)}")

# The rendering rules, on the cases the Rust tests pin (labels.rs tests).
for col, shown in [("delay_s", "delay [ms]"), ("noise_scale", "noise scale (× paper σ)"),
                   ("rolling_friction", "rolling friction"), ("failure_rate", "failure rate [%]"),
                   ("no_such_column", "no_such_column")]:
    if sty.axis_label(col) != shown:
        failures.append(f"axis_label({col!r}) = {sty.axis_label(col)!r}, expected {shown!r}")
if sty.controller_style("kanayama", ["lyapunov", "dfl", "kanayama"]) != (sty.OKABE_ITO[2], "s"):
    failures.append("a third law does not take the third slot")

if failures:
    print("analysis/skidlab_style.py disagrees with the CLI:\n  " + "\n  ".join(failures))
    sys.exit(1)
print(f"style: palette, {len(sty.MARKERS)} markers and {len(labels)} labels agree with the CLI")
