"""skidlab in Python: the paper's skid-steer robot and its two tracking laws, simulated in Rust.

Seeded, parallel robustness studies of trajectory-tracking controllers for a four-wheel
skid-steering robot (the Lyapunov/backstepping law of Jun, Hua and Benamar, and Caracciolo et
al.'s dynamic feedback linearization), under measurement noise, zero-order hold, control delay,
actuator limits and model errors.

Everything here is the command line's library, called in-process:

- :func:`simulate` -- one run; its metrics, and its trace as a ``pyarrow.Table``.
- :class:`Experiment` -- an experiment file (a path, TOML text or a dict), validated;
  :meth:`Experiment.plan` lists its runs.
- :func:`run` -- a sweep (or an adaptive sweep, or a search) on all cores into a directory
  that ``skidlab`` and any Parquet reader read; Ctrl-C stops it cleanly, ``resume=True``
  finishes it.
- :func:`open` -- a verified sweep: :meth:`Sweep.runs` (the rows), :meth:`Sweep.summarize`,
  :meth:`Sweep.check`, :meth:`Sweep.sensitivity`, :meth:`Sweep.rare_event`,
  :meth:`Sweep.worst_case`, :meth:`Sweep.compare`.
- :class:`Model` -- the simulator as a vectorised function ``Y = model(X)`` for SALib,
  OpenTURNS, ``scipy.stats`` or any optimiser.

Results are :class:`Result` objects: the same fields, with the same names, as the command's
``--format json`` output (``result.schema`` names its JSON Schema, e.g. ``skidlab.summarize/1``),
and the machine table of ``--format parquet`` as :meth:`Result.table`.

Errors are exceptions with the command line's message: :class:`ExperimentError` (the file, the
key and the fix), :class:`UsageError`, :class:`IntegrityError`, all subclasses of
:class:`SkidlabError`.
"""

from __future__ import annotations

import json as _json
import logging as _logging
import os as _os
import sys as _sys
import time as _time
from pathlib import Path as _Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

from . import _skidlab as _core
from ._skidlab import ExperimentError, IntegrityError, SkidlabError, UsageError

__all__ = [
    "simulate",
    "Simulation",
    "Experiment",
    "run",
    "open",
    "Sweep",
    "Model",
    "Result",
    "SkidlabError",
    "ExperimentError",
    "UsageError",
    "IntegrityError",
    "PAPER_NOISE",
    "version",
]

_log = _logging.getLogger("skidlab")

#: ``noise=PAPER_NOISE`` is the paper's measurement noise (a multiple 1 of its sigma vector).
PAPER_NOISE = 1.0

PathLike = Union[str, "_os.PathLike[str]"]


def version() -> str:
    """The library's version, git revision, compiler, target and SIMD lanes."""
    return _core.version()


class Result:
    """A command's typed result: the fields of its ``--format json`` output.

    Fields are attributes (``r.cells``) and items (``r["cells"]``); :meth:`to_dict` gives the
    whole JSON object and :meth:`table` the machine table (one row per record, full precision,
    nulls for what is missing) as a ``pyarrow.Table``, or ``None`` where the command has none.
    """

    __slots__ = ("_data", "_table")

    def __init__(self, data: Dict[str, Any], table: Any = None) -> None:
        self._data = data
        self._table = table

    @classmethod
    def _of(cls, pair):
        text, table = pair[0], pair[1]
        return cls(_json.loads(text), table)

    @property
    def schema(self) -> str:
        """The JSON Schema's name and version (``skidlab.<command>/<version>``)."""
        return self._data.get("schema", "")

    def __getattr__(self, name: str) -> Any:
        try:
            return self._data[name]
        except KeyError:
            raise AttributeError(
                f"{type(self).__name__} ({self.schema}) has no field {name!r}; "
                f"its fields: {', '.join(self._data)}"
            ) from None

    def __getitem__(self, name: str) -> Any:
        return self._data[name]

    def __contains__(self, name: str) -> bool:
        return name in self._data

    def __dir__(self) -> List[str]:
        return sorted(set(self._data) | set(super().__dir__()))

    def keys(self):
        """The field names."""
        return self._data.keys()

    def to_dict(self) -> Dict[str, Any]:
        """The whole result, as the command's JSON object (a copy)."""
        return _json.loads(_json.dumps(self._data))

    def table(self):
        """The machine table as a ``pyarrow.Table`` (``None`` if the command has none)."""
        return self._table

    def to_pandas(self):
        """The machine table as a ``pandas.DataFrame``."""
        if self._table is None:
            raise ValueError(f"{self.schema} has no table; use to_dict()")
        return self._table.to_pandas()

    def __repr__(self) -> str:
        keys = ", ".join(list(self._data)[:8])
        more = ", …" if len(self._data) > 8 else ""
        return f"<skidlab.Result {self.schema}: {keys}{more}>"


class Simulation(Result):
    """One run's result: ``skidlab simulate --json``'s fields, and the trace if asked for.

    The metrics are attributes (``sim.rms_error_m``, ``sim.failed``, …) and
    :attr:`metrics` as a dict; :attr:`parameters` and :attr:`seed` rerun it exactly
    (``simulate(parameters=sim.parameters, seed=sim.seed)``).
    """

    __slots__ = ("trace",)

    _NOT_METRICS = ("schema", "controller", "reference", "seed", "parameters")

    def __init__(self, data, trace=None):
        super().__init__(data, None)
        #: The per-step trace as a ``pyarrow.Table`` (``trace=True``), else ``None``.
        self.trace = trace

    @property
    def seed(self) -> int:
        return int(self._data["seed"])

    @property
    def metrics(self) -> Dict[str, Any]:
        """The metrics, named as the run rows name them (unit suffix included)."""
        return {k: v for k, v in self._data.items() if k not in self._NOT_METRICS}

    def __repr__(self) -> str:
        rms = self._data.get("rms_error_m")
        return (
            f"<skidlab.Simulation {self._data['controller']} on {self._data['reference']}, "
            f"seed {self._data['seed']}: rms_error_m={rms}, failed={self._data['failed']}>"
        )


def _number(name: str, v: Any) -> float:
    """A float argument, or a ValueError naming it."""
    if isinstance(v, bool):
        raise ValueError(f"{name}: a number, got {v!r}")
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: a number, got {v!r}") from None


def _seed(v: Any) -> int:
    """A seed: a whole number from 0 to 2^64 - 1 (numpy's too), or a ValueError naming it."""
    import numbers

    if isinstance(v, bool) or not isinstance(v, numbers.Integral) or not 0 <= int(v) < 2**64:
        raise ValueError(f"seed: a whole number from 0 to 2^64 - 1, got {v!r}")
    return int(v)


def simulate(
    controller: str = "lyapunov",
    reference: str = "lissajous",
    *,
    noise: Union[None, float, str] = None,
    delay_s: float = 0.0,
    hold_s: float = 0.005,
    seed: int = 0,
    trace: bool = False,
    horizon_s: float = 40.0,
    step_s: float = 0.005,
    t_skip_s: Optional[float] = None,
    torque_limit_nm: Union[None, float, str] = "robot",
    friction: str = "coulomb",
    robot: str = "default",
    plant: str = "full",
    integrator: str = "dp5",
    failure: Optional[str] = None,
    stop_on_failure: bool = True,
    parameters: Optional[Dict[str, Any]] = None,
) -> Simulation:
    """Simulate one run, as ``skidlab simulate`` does, and return its metrics.

    Args:
        controller: a registered law, with its default gains (``lyapunov``, ``dfl``).
        reference: a reference kind with its defaults (``lissajous``, ``fourier``, …).
        noise: measurement noise: ``None`` (none), ``"paper"`` or a multiple of the paper's
            sigma vector.
        delay_s: control delay, s (a multiple of ``step_s``).
        hold_s: zero-order-hold period, s (a multiple of ``step_s``).
        seed: seed of the measurement-noise stream.
        trace: also return the per-step trace (:attr:`Simulation.trace`).
        horizon_s, step_s: simulated horizon and integration step, s.
        t_skip_s: start of the scoring window, s (default the paper's 5 s).
        torque_limit_nm: per-side torque limit, N·m; ``None`` for none; ``"robot"`` keeps the
            robot's.
        friction: ``coulomb`` or ``smooth:<epsilon m/s>``.
        robot: ``default`` or ``alternative`` friction coefficients and torque limit.
        plant: ``full`` or ``reduced`` model as the plant.
        integrator: ``dp5`` or ``rk4``.
        failure: the failure rule: ``exceed`` (default), ``persist:SECONDS`` or
            ``window:FROM:TO``.
        stop_on_failure: stop at the first failure (default) or simulate to the horizon.
        parameters: a previous result's :attr:`Simulation.parameters` (the other run
            arguments are then ignored): reruns it bit for bit.

    The same arguments give the same bits as ``skidlab simulate`` with the same flags.
    """
    spec: Dict[str, Any] = {
        "controller": controller,
        "reference": reference,
        "noise": noise if noise is None or isinstance(noise, str) else _number("noise", noise),
        "delay_s": _number("delay_s", delay_s),
        "hold_s": _number("hold_s", hold_s),
        "horizon_s": _number("horizon_s", horizon_s),
        "step_s": _number("step_s", step_s),
        "t_skip_s": None if t_skip_s is None else _number("t_skip_s", t_skip_s),
        "friction": friction,
        "robot": robot,
        "plant": plant,
        "integrator": integrator,
        "failure": failure,
        "stop_on_failure": bool(stop_on_failure),
    }
    if torque_limit_nm != "robot":
        spec["torque_limit_nm"] = None if torque_limit_nm is None else _number("torque_limit_nm", torque_limit_nm)
    params = None if parameters is None else _json.dumps(parameters)
    text, table = _core.simulate(spec, _seed(seed), bool(trace), params)
    return Simulation(_json.loads(text), table)


class Experiment:
    """A validated experiment: what ``skidlab run FILE`` runs.

    ``Experiment(source)`` takes a path to a TOML file, TOML text, or a dict (the file's
    tables as nested dicts); ``Experiment()`` is the built-in default. Invalid input raises
    :class:`ExperimentError` with the command line's message (the file, the key and the fix).
    """

    def __init__(self, source: Union[None, PathLike, Dict[str, Any]] = None, *, name: Optional[str] = None) -> None:
        if source is None:
            text, where = _core.default_experiment(), "<built-in default>"
        elif isinstance(source, dict):
            text, where = _core.toml_of_json(_json.dumps(source)), name or "<dict>"
        elif isinstance(source, _os.PathLike) or (
            isinstance(source, str)
            and "\n" not in source
            and "=" not in source
            and (source.strip().endswith(".toml") or _Path(source).is_file())
        ):
            path = _Path(source)
            try:
                text = path.read_text(encoding="utf-8")
            except OSError as e:
                raise ExperimentError(f"{path}: cannot read the experiment file: {e}") from None
            where = str(path)
        elif isinstance(source, str):
            text, where = source, name or "<string>"
        else:
            raise TypeError(f"Experiment(): a path, TOML text or a dict, not {type(source).__name__}")
        #: The experiment's TOML text (what the manifest of its sweep records).
        self.text: str = text
        #: Where it came from (a path, ``<string>``, ``<dict>`` or ``<built-in default>``).
        self.source: str = where
        json_text, _, self.hash, self.total_runs = _core.plan(text, where, 0, 1)
        self._name = _json.loads(json_text).get("experiment")

    @property
    def name(self) -> str:
        """The experiment's name."""
        return self._name

    def plan(self, list: int = 20, threads: Optional[int] = None) -> Result:
        """``skidlab plan --format json``: the layout, axes and runs; :meth:`Result.table` lists
        the first ``list`` runs (their ids, seeds and axis values)."""
        threads = threads or _os.cpu_count() or 1
        text, table, _, _ = _core.plan(self.text, self.source, int(list), int(threads))
        return Result(_json.loads(text), table)

    def __repr__(self) -> str:
        return f"<skidlab.Experiment {self.name!r} from {self.source}: {self.total_runs} runs, identity {self.hash}>"


def _experiment(e: Union[Experiment, PathLike, Dict[str, Any], None]) -> Experiment:
    return e if isinstance(e, Experiment) else Experiment(e)


def _in_notebook() -> bool:
    """Running in a Jupyter kernel (not a plain IPython terminal or a script)."""
    ip = _sys.modules.get("IPython")
    shell = ip.get_ipython() if ip is not None and hasattr(ip, "get_ipython") else None
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


def _progress_callback(progress: bool, what: str):
    """A live bar in Jupyter (tqdm's if installed, else an HTML progress element), tqdm's bar
    in a terminal, or a log line (logger ``skidlab``) every 10 % in scripts."""
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm  # type: ignore
    except ImportError:
        tqdm = None
    if tqdm is not None:
        bar = {"bar": None}

        def tick(done: int, total: int) -> None:
            if bar["bar"] is None:
                bar["bar"] = tqdm(total=total, desc=what, unit="run")
            b = bar["bar"]
            if b.total != total:
                b.total = total
            b.update(done - b.n)
            if total and done >= total:
                b.close()

        return tick
    t0 = _time.monotonic()
    if _in_notebook():
        from IPython.display import HTML, display  # type: ignore

        def html(done: int, total: int) -> "HTML":
            rate = done / max(_time.monotonic() - t0, 1e-9)
            return HTML(
                f"<progress value='{done}' max='{max(total, 1)}' style='width:40em'></progress> "
                f"<code>{what}: {done} / {total} runs, {rate:.0f} runs/s</code>"
            )

        handle = {"h": None, "last": 0.0}

        def show(done: int, total: int) -> None:
            now = _time.monotonic()
            if handle["h"] is None:
                handle["h"] = display(html(done, total), display_id=True)
            elif now - handle["last"] > 0.25 or done >= total:
                handle["h"].update(html(done, total))
            handle["last"] = now

        return show
    state = {"next": 0.0}

    def log(done: int, total: int) -> None:
        if total and done / total >= state["next"]:
            rate = done / max(_time.monotonic() - t0, 1e-9)
            _log.info("%s: %d of %d runs (%.0f %%), %.0f runs/s", what, done, total, 100 * done / total, rate)
            state["next"] = (int(10 * done / total) + 1) / 10

    return log


def run(
    experiment: Union[Experiment, PathLike, Dict[str, Any], None] = None,
    out: Optional[PathLike] = None,
    *,
    threads: Optional[int] = None,
    resume: bool = False,
    chunk_runs: Optional[int] = None,
    progress: bool = True,
) -> Result:
    """Run an experiment into ``out`` on all cores (``threads`` to limit), as ``skidlab run``.

    The directory is a sweep that ``skidlab summarize``, :func:`open`, pandas, polars and
    DuckDB read. The GIL is released while simulating. A KeyboardInterrupt (Ctrl-C) stops the
    run between parts -- every finished part stays on disk -- and is raised again;
    ``run(..., resume=True)`` finishes it, bit for bit as an uninterrupted run. Returns
    ``skidlab run --format json``'s result; for an ``[adaptive]`` experiment (whose command
    prints a line per round instead) ``{"experiment", "out", "rounds", "decided"}``, and
    :meth:`Sweep.summarize` then gives its cells.
    """
    e = _experiment(experiment)
    out = _Path(out) if out is not None else _Path("out") / e.name
    cb = _progress_callback(progress, f"skidlab run {e.name}")
    text = _core.run(e.text, e.source, str(out), threads, bool(resume), chunk_runs, cb)
    return Result(_json.loads(text))


def _dirs(d: Union[PathLike, Sequence[PathLike]]) -> List[str]:
    if isinstance(d, (str, _os.PathLike)):
        return [str(d)]
    return [str(x) for x in d]


def _warn(notes: Iterable[str]) -> None:
    import warnings

    for n in notes:
        warnings.warn(n, stacklevel=3)


class Sweep:
    """A sweep's directories (one, or its shards): every read verifies its parts first, as
    the command line does, and raises :class:`IntegrityError` for a damaged one."""

    def __init__(self, dirs: Union[PathLike, Sequence[PathLike]], dedupe: bool = False) -> None:
        self.dirs: List[str] = _dirs(dirs)
        self.dedupe = dedupe
        for d in self.dirs:
            if not _Path(d).is_dir():
                raise UsageError(f"{d}: not a directory (give the output directory of `skidlab run`)")

    def runs(self):
        """The verified run rows, one per run, as a ``pyarrow.Table`` (``.to_pandas()``,
        ``polars.from_arrow(...)``)."""
        table, notes = _core.runs(self.dirs, self.dedupe)
        _warn(notes)
        return table

    def summarize(
        self,
        by: Optional[Sequence[str]] = None,
        boundary: Optional[str] = None,
        *,
        threshold: float = 0.05,
        confidence: float = 0.95,
        pool: bool = False,
        descending: bool = False,
    ) -> Result:
        """``skidlab summarize --format json``: per group, the RMS error and failure rate with
        their intervals; with ``boundary``, the robustness boundary along that axis per
        condition (``pool=True``: pooled over the other axes). For a search directory, its
        summary (:meth:`rare_event`, :meth:`worst_case`)."""
        found = _core.search_summary(self.dirs)
        if found is not None:
            if by or boundary or pool or descending:
                raise UsageError("by/boundary/pool/descending shape a sweep's tables; a [rare_event] or [worst_case] directory has its own")
            text, table, _, strays = found
            _warn(strays)
            return Result(_json.loads(text), table)
        text, table, notes = _core.summarize(
            self.dirs, list(by or []), boundary, float(threshold), float(confidence), bool(pool), bool(descending), self.dedupe
        )
        _warn(notes)
        return Result(_json.loads(text), table)

    def check(self, fast: bool = False) -> Result:
        """``skidlab check --format json``: complete, intact, what is missing (``fast``: sizes
        and footers only, no hashing)."""
        return Result(_json.loads(_core.check(self.dirs, bool(fast), self.dedupe)))

    def sensitivity(self, resamples: int = 1000, confidence: float = 0.95, given_data: bool = False) -> Result:
        """``skidlab sensitivity --format json``: Sobol' indices of a ``[sensitivity]`` sweep
        (``given_data=True``: binned first-order indices of any sweep's random axes)."""
        return Result._of(_core.sensitivity(self.dirs, int(resamples), float(confidence), bool(given_data)))

    def _search(self, kind: str) -> Result:
        found = _core.search_summary(self.dirs)
        if found is None or found[2] != kind:
            raise UsageError(f"{', '.join(self.dirs)}: not a [{kind}] directory")
        text, table, _, strays = found
        _warn(strays)
        return Result(_json.loads(text), table)

    def rare_event(self) -> Result:
        """A ``[rare_event]`` directory's estimates (``skidlab summarize``'s JSON), verified."""
        return self._search("rare_event")

    def worst_case(self) -> Result:
        """A ``[worst_case]`` directory's worst points (``skidlab summarize``'s JSON), verified."""
        return self._search("worst_case")

    def compare(self, other: Union["Sweep", PathLike], by: Optional[Sequence[str]] = None, confidence: float = 0.95) -> Result:
        """``skidlab compare SELF OTHER --format json``: OTHER − SELF per cell, with Welch and
        Newcombe intervals."""
        b = other.dirs[0] if isinstance(other, Sweep) else str(other)
        if len(self.dirs) != 1:
            raise UsageError("compare: one directory per side")
        return Result._of(_core.compare(self.dirs[0], b, list(by or []), float(confidence)))

    def __repr__(self) -> str:
        return f"<skidlab.Sweep {', '.join(self.dirs)}>"


def open(dirs: Union[PathLike, Sequence[PathLike]], dedupe: bool = False) -> Sweep:  # noqa: A001
    """A sweep's directory (or a list of its shards' directories), read verified."""
    return Sweep(dirs, dedupe)


class Model:
    """The simulator as a vectorised function ``Y = model(X)``, for SALib, OpenTURNS,
    ``scipy.stats.sobol_indices`` or ``scipy.optimize``.

    Each row of ``X`` (shape ``n × d``, one column per factor, in ``factors``' order) is a run
    of ``base``'s law ``controller`` (default its first) at its first grid point, with those
    axis values; ``Y`` (``n × k``) holds its ``outputs`` columns, named as the run rows name
    them (``rms_error_m``, ``max_error_m``, ``margin_m``, ``failed`` as 0/1, …). The n runs are
    simulated on all cores in lock-step SIMD batches, as a sweep's are; a row's result does not
    depend on the others, on ``n`` or on the threads. A row with a value no run can take (a
    negative d0, say) raises ``ValueError`` naming the row; a run that fails or diverges is
    data (``failed`` = 1, its margin, NaN metrics where a state became non-finite).

    ``noise`` says where each run's measurement noise comes from:

    - ``None`` (default): no measurement noise; the model is a deterministic function of X.
    - an int ``s``: the noise of point ``i`` is seeded by ``(s, i)`` -- independent noise per
      point, the same for the same s and i (the run seed is :meth:`seeds`'s).
    - ``"column"``: the call takes ``model(X, seeds)``, a ``uint64`` seed per row (a sweep's
      ``seed`` column, which a float column of X could not hold exactly): with a sweep's
      factor columns and seeds, ``model`` gives that sweep's rows bit for bit.
    """

    def __init__(
        self,
        base: Union[Experiment, PathLike, Dict[str, Any], None] = None,
        factors: Union[Sequence[str], Dict[str, Any]] = (),
        outputs: Sequence[str] = ("rms_error_m",),
        noise: Union[None, int, str] = None,
        controller: Optional[str] = None,
        threads: Optional[int] = None,
    ) -> None:
        self.base = _experiment(base)
        #: Factor names, in X's column order (a dict's keys, e.g. a SALib problem's bounds).
        self.factors: List[str] = list(factors.keys()) if isinstance(factors, dict) else list(factors)
        if not self.factors:
            raise ValueError("factors: name at least one axis (e.g. ['mass_error', 'd0_m'])")
        self.outputs: List[str] = list(outputs)
        if isinstance(noise, str) and noise != "column":
            raise ValueError(f"noise: None, a seed, or \"column\"; got {noise!r}")
        if isinstance(noise, bool) or not (noise is None or isinstance(noise, (int, str))):
            raise ValueError(f"noise: None, a seed, or \"column\"; got {noise!r}")
        if isinstance(noise, int):
            _seed(noise)
        self.noise = noise
        self.controller = controller
        self.threads = threads

    @property
    def d(self) -> int:
        """Number of factors (X's columns)."""
        return len(self.factors)

    @property
    def k(self) -> int:
        """Number of outputs (Y's columns)."""
        return len(self.outputs)

    def seeds(self, n: int, start: int = 0):
        """The noise seeds of points ``start … start + n − 1`` for ``noise = s``."""
        import numpy as np

        if not isinstance(self.noise, int) or isinstance(self.noise, bool):
            raise ValueError("seeds(): only for a model with noise = an int seed")
        return _core_seeds(self.noise, start, n)

    def __call__(self, X, seeds=None):
        import numpy as np

        X = np.ascontiguousarray(np.asarray(X, dtype=np.float64))
        if X.ndim == 1:
            X = X.reshape(1, -1) if self.d > 1 or X.size == 1 else X.reshape(-1, 1)
        if X.ndim != 2:
            raise ValueError(f"X: a 2-D array n × {self.d}, got shape {X.shape}")
        if self.noise == "column":
            if seeds is None:
                raise ValueError("seeds: noise=\"column\" takes model(X, seeds), one uint64 seed per row")
            seeds = np.ascontiguousarray(np.asarray(seeds, dtype=np.uint64))
        elif seeds is not None:
            raise ValueError("seeds: only with noise=\"column\"")
        elif self.noise is not None:
            seeds = self.seeds(X.shape[0])
        return _core.model(
            self.base.text, self.base.source, self.controller, self.factors, self.outputs, X, seeds, self.noise is None, self.threads
        )

    def scipy(self, x):
        """The model in scipy's layout, ``(d, n) → (k, n)``: ``scipy.stats.sobol_indices(
        func=model.scipy, n=…, dists=…)`` takes it as it is (scipy passes points as columns)."""
        import numpy as np

        return self(np.asarray(x).T).T

    def simulate(self, x, seed: Optional[int] = None, *, index: Optional[int] = None, trace: bool = False) -> Simulation:
        """One point alone, as :func:`simulate` returns a run: its metrics (the same bits as its
        row of ``model(X)``), its trace if asked, and the ``parameters`` and ``seed`` that
        ``skidlab simulate --from-json`` reruns it from.

        The point's noise: ``noise=None`` has none; ``noise=s`` takes point ``index``'s seed
        (``model.seeds``); ``noise="column"`` takes ``seed``.
        """
        import numpy as np

        x = [float(v) for v in np.asarray(x, dtype=np.float64).ravel()]
        if self.noise is None:
            if seed is not None or index is not None:
                raise ValueError("seed/index: a model with noise=None has no noise to seed")
            run_seed = 0
        elif self.noise == "column":
            if seed is None or index is not None:
                raise ValueError("seed: noise=\"column\" takes the point's seed (and no index)")
            run_seed = _seed(seed)
        else:
            if index is None or seed is not None:
                raise ValueError("index: noise=<seed> takes the point's index in X (and no seed)")
            run_seed = int(self.seeds(1, start=int(index))[0])
        text, table = _core.model_point(
            self.base.text, self.base.source, self.controller, self.factors, x, run_seed, self.noise is None, bool(trace)
        )
        return Simulation(_json.loads(text), table)

    def __repr__(self) -> str:
        return f"<skidlab.Model of {self.base.name!r}: ({', '.join(self.factors)}) → ({', '.join(self.outputs)}), noise={self.noise!r}>"


def _core_seeds(seed: int, start: int, n: int):
    import numpy as np

    return np.asarray(_core.point_seeds(int(seed), int(start), int(n)), dtype=np.uint64)
