"""Execute a notebook's code cells in order, headless, as CI's check that they still run.

Usage:
    SKIDLAB_SWEEP=DIR python analysis/run_notebook.py analysis/explore_sweep.ipynb

No Jupyter needed: each code cell is compiled and run in one shared namespace from the
notebook's own directory (where Jupyter would start it). A cell's last expression is evaluated
like Jupyter's displayed value, so a broken table expression fails here too. Any exception
fails the run with the cell's number.
"""
from __future__ import annotations

import ast
import json
import os
import sys


def run(path: str) -> int:
    nb = json.load(open(path, encoding="utf-8"))
    os.chdir(os.path.dirname(os.path.abspath(path)))
    ns: dict = {"__name__": "__main__"}
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    for i, cell in enumerate(cells, 1):
        src = "".join(cell["source"])
        tree = ast.parse(src, filename=f"<cell {i}>")
        last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
        try:
            exec(compile(tree, f"<cell {i}>", "exec"), ns)
            if last is not None:
                value = eval(compile(ast.Expression(last.value), f"<cell {i}>", "eval"), ns)
                if value is not None:
                    print(value)
        except Exception:
            print(f"{path}: code cell {i} failed", file=sys.stderr)
            raise
    print(f"{path}: {len(cells)} code cells ran")
    return 0


if __name__ == "__main__":
    sys.exit(run(sys.argv[1]))
