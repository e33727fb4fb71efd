"""Execute a notebook with real Jupyter machinery (nbclient and an ipykernel), as a reader's
Jupyter would, and fail on the first cell that raises.

Usage (from any working directory):
    SKIDLAB_SWEEP=DIR python3 analysis/execute_notebook.py analysis/explore_sweep.ipynb

The kernel starts in the current working directory, not the notebook's, so this also checks
that the notebook's imports do not depend on where it is opened.
"""
from __future__ import annotations

import os
import sys

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError


def main() -> int:
    path = sys.argv[1]
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": os.getcwd()}})
    try:
        client.execute()
    except CellExecutionError as e:
        print(f"{path}: a cell failed:\n{e}", file=sys.stderr)
        return 1
    code = [c for c in nb.cells if c.cell_type == "code"]
    print(f"{path}: {len(code)} code cells ran in a python3 kernel from {os.getcwd()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
