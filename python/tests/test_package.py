"""The Python package against the command line it wraps: the same bits, the same JSON, the same
messages; and against SALib and OpenTURNS on the same points."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.dataset as pads
import pytest

import skidlab
from conftest import SENSITIVITY, SMALL, cli, cli_json


def sorted_table(t: pa.Table) -> pa.Table:
    return t.sort_by("run_id")


def same_column(a: pa.ChunkedArray, b: pa.ChunkedArray) -> bool:
    """The same values: floats bit for bit (NaN too), categories by value (a dictionary's
    unused entries aside), nulls in the same places."""
    if pa.types.is_dictionary(a.type):
        a, b = a.cast(a.type.value_type), b.cast(b.type.value_type)
    if a.type != b.type or a.null_count != b.null_count:
        return False
    if not a.is_null().equals(b.is_null()):
        return False
    if pa.types.is_floating(a.type):
        return same_bits(a.to_numpy(zero_copy_only=False), b.to_numpy(zero_copy_only=False))
    return a.equals(b)


def same_rows(a: pa.Table, b: pa.Table, skip=("wall_time_s",)) -> None:
    a, b = sorted_table(a), sorted_table(b)
    assert a.num_rows == b.num_rows and a.column_names == b.column_names
    for name in a.column_names:
        if name not in skip:
            assert same_column(a.column(name), b.column(name)), name


def same_bits(a, b) -> bool:
    """Equal as IEEE-754 bit patterns (NaN equal to the same NaN)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


# --- simulate ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "flags, kwargs",
    [
        (["--noise", "paper", "--seed", "7", "--horizon", "12", "--delay", "0.01"],
         dict(noise="paper", seed=7, horizon_s=12, delay_s=0.01)),
        (["--controller", "dfl", "--noise", "2", "--hold", "0.02", "--seed", "3", "--horizon", "10", "--t-skip", "2"],
         dict(controller="dfl", noise=2.0, hold_s=0.02, seed=3, horizon_s=10, t_skip_s=2)),
        (["--torque-limit", "none", "--failure", "persist:0.5", "--no-stop", "--horizon", "6", "--t-skip", "1", "--integrator", "rk4"],
         dict(torque_limit_nm=None, failure="persist:0.5", stop_on_failure=False, horizon_s=6, t_skip_s=1, integrator="rk4")),
    ],
)
def test_simulate_equals_cli_json_bit_for_bit(flags, kwargs):
    want = cli_json("simulate", "--json", *flags)
    got = skidlab.simulate(**kwargs)
    assert got.to_dict() == want  # JSON floats round-trip: equal values are equal bits
    for k in ("rms_error_m", "max_error_m", "margin_m"):
        if want[k] is not None:
            assert same_bits(getattr(got, k), want[k]), k
    # Its parameters and seed rerun it exactly.
    again = skidlab.simulate(parameters=got.parameters, seed=got.seed)
    assert again.to_dict() == want


def test_simulate_trace_is_an_arrow_table_ending_at_the_horizon():
    s = skidlab.simulate(noise="paper", seed=1, horizon_s=6, t_skip_s=1, trace=True)
    t = s.trace
    assert isinstance(t, pa.Table) and t.num_rows > 1000
    assert "t_s" in t.column_names
    assert t.column("t_s")[t.num_rows - 1].as_py() == pytest.approx(6.0)
    assert s.trace is not None and skidlab.simulate(horizon_s=6, t_skip_s=1).trace is None


def test_simulate_bad_argument_names_it():
    with pytest.raises(ValueError, match="reference"):
        skidlab.simulate(reference="spiral")
    with pytest.raises(ValueError, match="horizon_s"):
        skidlab.simulate(horizon_s=3)
    with pytest.raises(ValueError, match="hold_s"):
        skidlab.simulate(hold_s=0.0071)
    with pytest.raises(ValueError, match="seed"):
        skidlab.simulate(seed=-1)
    with pytest.raises(ValueError, match="delay_s"):
        skidlab.simulate(delay_s="soon")
    assert skidlab.simulate(seed=np.uint64(2**64 - 1), horizon_s=6, t_skip_s=1).seed == 2**64 - 1


# --- experiments and errors -------------------------------------------------------------------


def test_experiment_from_path_text_and_dict_is_one_experiment(tmp_path):
    f = tmp_path / "e.toml"
    f.write_text(SMALL)
    a, b = skidlab.Experiment(f), skidlab.Experiment(SMALL)
    c = skidlab.Experiment({"name": "py-small", "seed": 11, "horizon_s": 8.0, "replicates": 6,
                            "controllers": ["lyapunov", "dfl"],
                            "loop": {"noise_scale": 1.0, "hold_s": 0.01}, "metrics": {"t_skip_s": 2.0},
                            "axes": {"delay_s": {"values": [0.0, 0.02]}, "mass_error": {"uniform": [-0.2, 0.2]}}})
    assert a.hash == b.hash == c.hash and a.total_runs == 24
    plan = a.plan(list=5).to_dict()
    want = cli_json("plan", f, "--format", "json", "--list", "5", "--threads", str(os.cpu_count()))
    for p in (plan, want):  # a time measured on this machine, each call its own
        p.pop("estimate_s")
    assert plan == want
    assert a.plan(list=5).table().num_rows == 5


def test_bad_experiment_raises_experiment_error_with_the_cli_message(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('name = "bad"\nseed = 1\nreplicates = 0\n')
    p = cli("run", f, "--out", tmp_path / "o", check=False)
    assert p.returncode == 2
    with pytest.raises(skidlab.ExperimentError) as e:
        skidlab.Experiment(f)
    msg = str(e.value)
    assert "replicates" in msg and str(f) in msg
    assert f"error: {msg}" in p.stderr
    assert issubclass(skidlab.ExperimentError, skidlab.SkidlabError)
    with pytest.raises(skidlab.ExperimentError, match="<string>"):
        skidlab.Experiment('name = "x"\nseed = 1\n[axes]\nmass_eror = { values = [0.1] }\n')


# --- run, open, runs, summarize, check ---------------------------------------------------------


def test_run_then_runs_equals_the_cli_sweep_bit_for_bit(small, tmp_path):
    f, cli_dir = small
    r = skidlab.run(f, tmp_path / "py", progress=False)
    assert r.schema == "skidlab.run/1" and r.complete
    got = skidlab.open(tmp_path / "py").runs()
    want = pads.dataset(cli_dir / "runs").to_table()
    assert got.num_rows == 24
    # wall_time_s is the only column that is not a function of the plan.
    same_rows(got, want)
    # And open() of the CLI's own directory reads exactly pyarrow's rows, wall time included.
    same_rows(skidlab.open(cli_dir).runs(), want, skip=())


def test_summarize_and_check_equal_the_cli_json(small):
    f, d = small
    s = skidlab.open(d)
    assert s.summarize().to_dict() == cli_json("summarize", d, "--format", "json")
    assert s.summarize(by=["controller"], boundary="delay_s", confidence=0.9).to_dict() == cli_json(
        "summarize", d, "--format", "json", "--by", "controller", "--boundary", "delay_s", "--confidence", "0.9")
    assert s.check().to_dict() == cli_json("check", d, "--format", "json")
    table = s.summarize().table()
    assert table.num_rows == len(s.summarize().groups)


def test_a_damaged_part_raises_integrity_error(small, tmp_path):
    import shutil

    f, d = small
    copy = tmp_path / "copy"
    shutil.copytree(d, copy)
    part = sorted((copy / "runs").glob("*.parquet"))[0]
    b = bytearray(part.read_bytes())
    b[len(b) // 2] ^= 0x01
    part.write_bytes(bytes(b))
    with pytest.raises(skidlab.IntegrityError, match="failed verification"):
        skidlab.open(copy).runs()
    with pytest.raises(skidlab.UsageError):
        skidlab.open(tmp_path / "nowhere")


def test_compare_equals_the_cli_json(small, tmp_path):
    f, d = small
    other = tmp_path / "other.toml"
    other.write_text(SMALL.replace("seed = 11", "seed = 12").replace('name = "py-small"', 'name = "py-small-2"'))
    skidlab.run(other, tmp_path / "b", progress=False)
    got = skidlab.open(d).compare(tmp_path / "b")
    assert got.to_dict() == cli_json("compare", d, tmp_path / "b", "--format", "json")


# --- Model -------------------------------------------------------------------------------------


def test_model_outputs_equal_a_sweep_of_the_same_points(sa):
    f, d = sa
    rows = pads.dataset(d / "runs").to_table().sort_by("run_id")
    factors = ["mass_error", "d0_m"]
    outputs = ["rms_error_m", "max_error_m", "margin_m", "failed"]
    X = np.column_stack([rows.column(c).to_numpy() for c in factors])
    seeds = rows.column("seed").to_numpy()
    m = skidlab.Model(f, factors=factors, outputs=outputs, noise="column")
    Y = m(X, seeds)
    assert Y.shape == (rows.num_rows, 4)
    for j, c in enumerate(outputs):
        want = rows.column(c).to_numpy(zero_copy_only=False).astype(np.float64)
        assert same_bits(Y[:, j], want), c
    # Any point alone, with its trace, is its row; its parameters rerun it in the CLI.
    alone = m.simulate(X[5], seed=int(seeds[5]), trace=True)
    assert same_bits(alone.rms_error_m, Y[5, 0]) and alone.trace.num_rows > 100
    j = Path(f).parent / "point5.json"
    j.write_text(json.dumps(alone.to_dict()))
    assert cli_json("simulate", "--from-json", j, "--json") == alone.to_dict()
    # A point's result depends on nothing but the point: not on n, its neighbours or threads.
    one = skidlab.Model(f, factors=factors, outputs=outputs, noise="column", threads=1)
    assert same_bits(one(X[7:20], seeds[7:20]), Y[7:20])


def test_model_noise_modes():
    base = {"name": "m", "seed": 5, "horizon_s": 6.0, "metrics": {"t_skip_s": 1.0}, "loop": {"noise_scale": 2.0},
            "controllers": ["lyapunov"]}
    X = np.array([[0.0], [0.1], [0.0]])
    quiet = skidlab.Model(base, factors=["mass_error"], noise=None)(X)
    # No noise: the same point twice is the same number, and it equals a noise-free simulate.
    assert same_bits(quiet[0], quiet[2])
    want = skidlab.simulate(noise=None, horizon_s=6, t_skip_s=1, hold_s=0.005).rms_error_m
    assert same_bits(quiet[0, 0], want)
    noisy = skidlab.Model(base, factors=["mass_error"], noise=9)
    y = noisy(X)
    assert not same_bits(y[0], y[2])  # points 0 and 2 draw their own noise
    assert same_bits(noisy(X), y)  # deterministic by index and seed
    assert same_bits(noisy.simulate(X[2], index=2).rms_error_m, y[2, 0])
    assert same_bits(skidlab.Model(base, factors=["mass_error"]).simulate([0.1]).rms_error_m, quiet[1, 0])
    with pytest.raises(ValueError, match="factors"):
        skidlab.Model(base, factors=["mass_eror"])(X)
    with pytest.raises(ValueError, match="outputs"):
        skidlab.Model(base, factors=["mass_error"], outputs=["rms"])(X)
    with pytest.raises(ValueError, match="columns"):
        skidlab.Model(base, factors=["mass_error", "d0_m"])(X)
    # A value a run cannot take is an error naming the row, not a silent NaN.
    with pytest.raises(ValueError, match="X row 1: .*d0"):
        skidlab.Model(base, factors=["d0_m"])(np.array([[0.2], [-0.1]]))
    with pytest.raises(ValueError, match="X row 0"):
        skidlab.Model(base, factors=["mass_error"])(np.array([[np.nan]]))
    with pytest.raises(ValueError, match="threads"):
        skidlab.Model(base, factors=["mass_error"], threads=0)(X)
    assert skidlab.Model(base, factors=["mass_error"])(np.empty((0, 1))).shape == (0, 1)


def _salib_order(rows, factors):
    """The sweep's A, B and AB_i rows in SALib's Saltelli layout (calc_second_order=False):
    per base row j: A_j, AB_{j,1} … AB_{j,d}, B_j."""
    t = rows.to_pandas()
    names = ["A"] + [f"AB:{f}" for f in factors] + ["B"]
    order = []
    n = int(t["sa_base"].max()) + 1
    key = {(m, int(j)): i for i, (m, j) in enumerate(zip(t["sa_matrix"].astype(str), t["sa_base"]))}
    for j in range(n):
        order.extend(key[(m, j)] for m in names)
    return t.iloc[order], n


def test_salib_and_openturns_on_model_agree_with_skidlab_sensitivity(sa):
    from SALib.analyze import sobol as salib_sobol
    import openturns as ot

    f, d = sa
    factors = ["mass_error", "d0_m"]
    rows = pads.dataset(d / "runs").to_table()
    t, n = _salib_order(rows, factors)
    model = skidlab.Model(f, factors=factors, outputs=["rms_error_m"], noise="column")
    X = t[factors].to_numpy()
    Y = model(X, t["seed"].to_numpy(dtype=np.uint64))[:, 0]
    assert same_bits(Y, t["rms_error_m"].to_numpy())  # the model is the sweep, point for point
    ours = cli_json("sensitivity", d, "--format", "json", "--resamples", "0")
    cell = next(c for c in ours["cells"] if c["metric"] == "rms_error_m")
    s1 = {i["factor"]: i["first"] for i in cell["factors"]}
    st = {i["factor"]: i["total"] for i in cell["factors"]}
    problem = {"num_vars": 2, "names": factors, "bounds": [[-0.2, 0.2], [0.05, 0.25]]}
    sal = salib_sobol.analyze(problem, Y, calc_second_order=False, print_to_console=False, num_resamples=10, seed=1)
    # SALib centres every output on the mean of all N(F + 2) rows, skidlab (and scipy) on the
    # mean of A and B: S1_SALib = S1 + (mean_AB − mean_all)·mean(f_AB_i − f_A)/V (as
    # analysis/check_sensitivity.py reconciles them); ST is the same estimator.
    grid = Y.reshape(n, len(factors) + 2)
    f_a, f_b, f_ab = grid[:, 0], grid[:, -1], grid[:, 1:-1].T
    var = np.var(np.r_[f_a, f_b])
    shift = (np.mean(np.r_[f_a, f_b]) - np.mean(Y)) * np.mean(f_ab - f_a, axis=1) / var
    for k, name in enumerate(factors):
        assert sal["S1"][k] == pytest.approx(s1[name] + shift[k], abs=1e-10), name
        assert sal["ST"][k] == pytest.approx(st[name], abs=1e-10), name
    # OpenTURNS: its own layout (A, B, then E_i = A with column i from B), the same runs.
    by = {m: t[t["sa_matrix"].astype(str) == m].sort_values("sa_base") for m in ["A", "B"] + [f"AB:{f}" for f in factors]}
    design = np.vstack([by["A"][factors], by["B"][factors]] + [by[f"AB:{f}"][factors] for f in factors])
    seeds = np.concatenate([by["A"]["seed"], by["B"]["seed"]] + [by[f"AB:{f}"]["seed"] for f in factors]).astype(np.uint64)
    out = model(design, seeds)
    first = list(ot.MauntzKucherenkoSensitivityAlgorithm(ot.Sample(design), ot.Sample(out), n).getFirstOrderIndices())
    total = list(ot.JansenSensitivityAlgorithm(ot.Sample(design), ot.Sample(out), n).getTotalOrderIndices())
    # OpenTURNS's Jansen total index is skidlab's estimator with its own normalising variance:
    # the ratio of the two is one constant for every factor (to rounding), and close to 1.
    ratio = np.array(total) / np.array([st[f] for f in factors])
    assert np.ptp(ratio) < 1e-9 and abs(ratio[0] - 1) < 0.02, ratio
    # Its Mauntz–Kucherenko first order is Saltelli 2010's numerator with its own centring
    # and variance: equal to about 1 % of V at N = 128.
    for k, name in enumerate(factors):
        assert first[k] == pytest.approx(s1[name], abs=0.01), (name, first[k], s1[name])


# --- Ctrl-C ------------------------------------------------------------------------------------


def test_keyboard_interrupt_leaves_a_directory_that_resume_completes(tmp_path):
    exp = SMALL.replace("replicates = 6", "replicates = 400").replace("horizon_s = 8.0", "horizon_s = 10.0")
    f = tmp_path / "long.toml"
    f.write_text(exp)
    out = tmp_path / "py"
    # Python keeps SIGINT ignored if it starts ignored (as a shell's background job without job
    # control starts), and then no KeyboardInterrupt ever comes; the test is of the package's
    # answer to one, so the child puts Python's own handler back first.
    script = (
        "import signal, sys, skidlab\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "try:\n"
        f"    skidlab.run({str(f)!r}, {str(out)!r}, threads=1, chunk_runs=64, progress=False)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True); sys.exit(130)\n"
        "print('finished')\n"
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "runs").glob("*.parquet"))) < 2:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    stdout, _ = p.communicate(timeout=120)
    assert p.returncode == 130 and "interrupted" in stdout, stdout
    parts = list((out / "runs").glob("*.parquet"))
    assert 2 <= len(parts) < 1600 // 64, len(parts)
    cli("run", f, "--out", out, "--resume", "--quiet")
    cli("run", f, "--out", tmp_path / "whole", "--quiet")
    a, b = skidlab.open(out).runs(), skidlab.open(tmp_path / "whole").runs()
    assert a.num_rows == 1600
    same_rows(a, b)


# --- searches, adaptive sweeps, progress ---------------------------------------------------------

WORST = """
name = "py-wc"
seed = 1
horizon_s = 6.0
controllers = ["lyapunov", "dfl"]
[loop]
hold_s = 0.005
delay_s = 0.03
[metrics]
t_skip_s = 2.0
[axes]
mass_error = { uniform = [-0.3, 0.3] }
inertia_error = { uniform = [-0.3, 0.3] }
[worst_case]
method = "cmaes"
budget_runs = 40
"""

RARE = """
name = "py-re"
seed = 5
horizon_s = 8.0
controllers = ["lyapunov"]
[loop]
hold_s = 0.02
delay_s = 0.05
noise_scale = 3.0
[metrics]
t_skip_s = 2.0
[rare_event]
method = "subset"
samples_per_level = 100
level_probability = 0.1
max_levels = 3
"""


@pytest.mark.parametrize("text, kind", [(WORST, "worst_case"), (RARE, "rare_event")])
def test_a_search_run_from_python_is_the_cli_search(tmp_path, text, kind):
    f = tmp_path / "s.toml"
    f.write_text(text)
    cli("run", f, "--out", tmp_path / "cli", "--quiet")
    r = skidlab.run(f, tmp_path / "py", progress=False)
    assert r.complete
    same_rows(skidlab.open(tmp_path / "py").runs(), pads.dataset(tmp_path / "cli" / "runs").to_table())
    got = getattr(skidlab.open(tmp_path / "py"), kind)().to_dict()
    want = cli_json("summarize", tmp_path / "py", "--format", "json")
    assert got == want
    assert skidlab.open(tmp_path / "py").summarize().to_dict() == want
    assert skidlab.open(tmp_path / "py").check().to_dict() == cli_json("check", tmp_path / "py", "--format", "json")
    other = "rare_event" if kind == "worst_case" else "worst_case"
    with pytest.raises(skidlab.UsageError, match=other):
        getattr(skidlab.open(tmp_path / "py"), other)()


def test_an_adaptive_run_from_python_equals_the_cli(tmp_path):
    text = """
name = "py-adaptive"
seed = 3
horizon_s = 6.0
controllers = ["dfl"]
[loop]
noise_scale = 1.0
[metrics]
t_skip_s = 2.0
[axes]
delay_s = { values = [0.0, 0.02, 0.04, 0.06] }
[adaptive]
round_replicates = 8
max_replicates = 24
decide = { threshold = 0.5, confidence = 0.9 }
"""
    f = tmp_path / "a.toml"
    f.write_text(text)
    cli("run", f, "--out", tmp_path / "cli", "--quiet")
    r = skidlab.run(f, tmp_path / "py", progress=False)
    assert r.rounds >= 1
    same_rows(skidlab.open(tmp_path / "py").runs(), skidlab.open(tmp_path / "cli").runs())
    assert skidlab.open(tmp_path / "py").summarize().to_dict() == cli_json("summarize", tmp_path / "py", "--format", "json")


def test_run_logs_progress_in_scripts_and_refuses_a_foreign_directory(small, tmp_path, caplog):
    f, cli_dir = small
    with caplog.at_level("INFO", logger="skidlab"):
        skidlab.run(f, tmp_path / "py")
    lines = [r.getMessage() for r in caplog.records if r.name == "skidlab"]
    assert lines and "24 of 24 runs" in lines[-1], lines
    other = tmp_path / "other.toml"
    other.write_text(SMALL.replace('name = "py-small"', 'name = "someone-else"'))
    with pytest.raises(skidlab.SkidlabError) as e:
        skidlab.run(other, tmp_path / "py", progress=False)
    p = cli("run", other, "--out", tmp_path / "py", check=False)
    assert p.returncode != 0 and str(e.value).split(":")[0] in p.stderr


def test_scipy_sobol_indices_take_the_model_as_it_is():
    from scipy import stats

    base = {"name": "sp", "seed": 2, "horizon_s": 8.0, "metrics": {"t_skip_s": 2.0}, "controllers": ["lyapunov"],
            "loop": {"hold_s": 0.01}}
    m = skidlab.Model(base, factors=["mass_error", "d0_m"], outputs=["rms_error_m"], noise=None)
    dists = [stats.uniform(loc=-0.3, scale=0.6), stats.uniform(loc=0.06, scale=0.3)]
    res = stats.sobol_indices(func=m.scipy, n=64, dists=dists, rng=np.random.default_rng(4))
    # The vectorised model inside scipy's machinery is the model point by point.
    one_by_one = lambda x: np.array([[m.simulate(x[:, i]).rms_error_m for i in range(x.shape[1])]])
    ref = stats.sobol_indices(func=one_by_one, n=64, dists=dists, rng=np.random.default_rng(4))
    assert same_bits(res.first_order, ref.first_order) and same_bits(res.total_order, ref.total_order)
    assert res.first_order.shape == (2,) and np.all(np.isfinite(res.total_order))
