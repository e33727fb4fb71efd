"""Shared fixtures: the command-line binary the package is checked against, and small sweeps."""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _bin() -> str:
    b = os.environ.get("SKIDLAB_BIN") or str(REPO / "target" / "debug" / "skidlab")
    if not Path(b).exists():
        pytest.exit(f"no skidlab binary at {b}: `cargo build` first, or set SKIDLAB_BIN", returncode=2)
    return b


BIN = _bin()


def cli(*args, check=True, **kw):
    """Run the command line; returns the CompletedProcess (text)."""
    p = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, **kw)
    if check and p.returncode != 0:
        raise AssertionError(f"skidlab {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
    return p


def cli_json(*args):
    return json.loads(cli(*args).stdout)


SMALL = """
name = "py-small"
seed = 11
horizon_s = 8.0
replicates = 6
controllers = ["lyapunov", "dfl"]
[loop]
noise_scale = 1.0
hold_s = 0.01
[metrics]
t_skip_s = 2.0
[axes]
delay_s = { values = [0.0, 0.02] }
mass_error = { uniform = [-0.2, 0.2] }
"""

SENSITIVITY = """
name = "py-sa"
seed = 3
horizon_s = 6.0
controllers = ["lyapunov"]
[loop]
noise_scale = 1.0
hold_s = 0.01
[metrics]
t_skip_s = 2.0
[axes]
mass_error = { uniform = [-0.2, 0.2] }
d0_m = { uniform = [0.05, 0.25] }
[sensitivity]
base_samples = 128
"""


@pytest.fixture(scope="session")
def small(tmp_path_factory):
    """The SMALL experiment's file and a CLI sweep of it."""
    d = tmp_path_factory.mktemp("small")
    f = d / "small.toml"
    f.write_text(SMALL)
    cli("run", f, "--out", d / "cli", "--quiet")
    return f, d / "cli"


@pytest.fixture(scope="session")
def sa(tmp_path_factory):
    """The SENSITIVITY experiment's file and a CLI sweep of it."""
    d = tmp_path_factory.mktemp("sa")
    f = d / "sa.toml"
    f.write_text(SENSITIVITY)
    cli("run", f, "--out", d / "cli", "--quiet")
    return f, d / "cli"
