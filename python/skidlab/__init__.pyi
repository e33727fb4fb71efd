"""Type stubs of the skidlab package (see the module docstring of skidlab/__init__.py)."""

import os
from typing import Any, Dict, Iterator, KeysView, List, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt
import pyarrow as pa

PathLike = Union[str, os.PathLike[str]]
ExperimentSource = Union["Experiment", PathLike, Dict[str, Any], None]

PAPER_NOISE: float

class SkidlabError(Exception): ...
class ExperimentError(SkidlabError): ...
class UsageError(SkidlabError): ...
class IntegrityError(SkidlabError): ...

def version() -> str: ...

class Result:
    """A command's typed result: the fields of its ``--format json`` output."""
    @property
    def schema(self) -> str: ...
    def __getattr__(self, name: str) -> Any: ...
    def __getitem__(self, name: str) -> Any: ...
    def __contains__(self, name: str) -> bool: ...
    def keys(self) -> KeysView[str]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def table(self) -> Optional[pa.Table]: ...
    def to_pandas(self) -> Any: ...

class Simulation(Result):
    """One run: ``skidlab simulate --json``'s fields, and the trace if asked for."""
    trace: Optional[pa.Table]
    controller: str
    reference: str
    parameters: Dict[str, Any]
    rms_error_m: Optional[float]
    max_error_m: Optional[float]
    final_error_m: Optional[float]
    failed: bool
    failure_reason: Optional[str]
    failure_time_s: Optional[float]
    failed_at_start: bool
    margin_m: Optional[float]
    peak_torque_nm: Optional[float]
    mean_abs_torque_nm: Optional[float]
    saturated_fraction: Optional[float]
    icr_outside_fraction: Optional[float]
    simulated_s: Optional[float]
    @property
    def seed(self) -> int: ...
    @property
    def metrics(self) -> Dict[str, Any]: ...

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
) -> Simulation: ...

class Experiment:
    """A validated experiment: a TOML path, TOML text, a dict, or the built-in default."""
    text: str
    source: str
    hash: str
    total_runs: int
    def __init__(self, source: Union[None, PathLike, Dict[str, Any]] = None, *, name: Optional[str] = None) -> None: ...
    @property
    def name(self) -> str: ...
    def plan(self, list: int = 20, threads: Optional[int] = None) -> Result: ...

def run(
    experiment: ExperimentSource = None,
    out: Optional[PathLike] = None,
    *,
    threads: Optional[int] = None,
    resume: bool = False,
    chunk_runs: Optional[int] = None,
    progress: bool = True,
) -> Result: ...

class Sweep:
    """A sweep's directories, read verified."""
    dirs: List[str]
    dedupe: bool
    def __init__(self, dirs: Union[PathLike, Sequence[PathLike]], dedupe: bool = False) -> None: ...
    def runs(self) -> pa.Table: ...
    def summarize(
        self,
        by: Optional[Sequence[str]] = None,
        boundary: Optional[str] = None,
        *,
        threshold: float = 0.05,
        confidence: float = 0.95,
        pool: bool = False,
        descending: bool = False,
    ) -> Result: ...
    def check(self, fast: bool = False) -> Result: ...
    def sensitivity(self, resamples: int = 1000, confidence: float = 0.95, given_data: bool = False) -> Result: ...
    def rare_event(self) -> Result: ...
    def worst_case(self) -> Result: ...
    def compare(self, other: Union["Sweep", PathLike], by: Optional[Sequence[str]] = None, confidence: float = 0.95) -> Result: ...

def open(dirs: Union[PathLike, Sequence[PathLike]], dedupe: bool = False) -> Sweep: ...

class Model:
    """The simulator as a vectorised function ``Y = model(X)`` (n × d → n × k)."""
    base: Experiment
    factors: List[str]
    outputs: List[str]
    noise: Union[None, int, str]
    controller: Optional[str]
    threads: Optional[int]
    def __init__(
        self,
        base: ExperimentSource = None,
        factors: Union[Sequence[str], Dict[str, Any]] = (),
        outputs: Sequence[str] = ("rms_error_m",),
        noise: Union[None, int, str] = None,
        controller: Optional[str] = None,
        threads: Optional[int] = None,
    ) -> None: ...
    @property
    def d(self) -> int: ...
    @property
    def k(self) -> int: ...
    def seeds(self, n: int, start: int = 0) -> npt.NDArray[np.uint64]: ...
    def __call__(self, X: npt.ArrayLike, seeds: Optional[npt.ArrayLike] = None) -> npt.NDArray[np.float64]: ...
    def scipy(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def simulate(self, x: npt.ArrayLike, seed: Optional[int] = None, *, index: Optional[int] = None, trace: bool = False) -> Simulation: ...
