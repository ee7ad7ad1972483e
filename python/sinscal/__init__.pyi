"""Type stubs of the sinscal package. Units are SI throughout: time s,
angle rad, angle increment rad, velocity m/s, velocity increment m/s,
acceleration and accelerometer bias m/s^2, gyro bias rad/s, scale factors
and misalignments dimensionless (1), proof-mass offsets m, noise densities
m/s/sqrt(s) and rad/sqrt(s)."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
#: "sinscal <version>", as written into every output file.
TOOL: str
#: 27, 31, 46: the numbers of parameters a unit's model may have.
TERM_SETS: Tuple[int, ...]
#: The 27 parameters of the base model in the library's order: (name, SI unit).
PARAMETERS: List[Tuple[str, str]]
NAMES: List[str]
#: All 46 parameters (the 27, then the extended terms): (name, SI unit).
EXTENDED_PARAMETERS: List[Tuple[str, str]]
#: "csv", "bin", "psins": the values of ``format=``.
LOG_FORMATS: Tuple[str, ...]
#: t, dtheta_x, dtheta_y, dtheta_z, dv_x, dv_y, dv_z (a dt column may follow).
LOG_COLUMNS: Tuple[str, ...]
NAV_COLUMNS: Tuple[str, ...]

PathLike = Union[str, "os.PathLike[str]"]
F64 = npt.NDArray[np.float64]

class SinscalError(ValueError):
    """An error of the library: its message names the file, line and field."""

class Plan:
    """A validated calibration plan (operations, bench, rates)."""
    @staticmethod
    def from_path(path: PathLike) -> Plan:
        """Reads and validates a plan TOML file; raises SinscalError."""
    @staticmethod
    def from_toml(text: str, name: str = "<string>") -> Plan:
        """Parses plan TOML text; ``name`` stands for the file in messages."""
    @staticmethod
    def default() -> Plan:
        """The built-in 14-operation plan."""
    @property
    def name(self) -> str: ...
    @property
    def sample_rate_hz(self) -> float:
        """IMU sample rate (Hz)."""
    @property
    def output_rate_hz(self) -> float:
        """Navigation output rate (Hz)."""
    @property
    def has_times(self) -> bool:
        """Whether every operation has its absolute start time (s)."""
    @property
    def operations(self) -> List[str]:
        """Operation names, in order."""
    @property
    def reference_on_axes(self) -> bool:
        """Whether the unit's reference point lies on every turn axis."""
    @property
    def end_s(self) -> float:
        """End of the last operation (s)."""
    @property
    def steps(self) -> List[List[Dict[str, Any]]]:
        """Per operation, its steps (a turn, then a rest): {"frame": "enu" |
        "body", "axis" [x, y, z], "enu_axis" [E, N, U], "angle_deg",
        "duration_s" (s), "rest_s" (s), "shape": "trapezoid" |
        "raised-cosine"}."""
    def to_toml(self) -> str:
        """The plan as TOML (as ``sinscal simulate`` writes plan.toml)."""

class Unit:
    """A unit's statistical description: prior σ, noise, alignment (SI)."""
    @staticmethod
    def load(arg: str) -> Unit:
        """A preset name (nav, mems, ideal, nav-31, nav-46, mems-31,
        mems-46) or a unit file path."""
    @staticmethod
    def from_toml(text: str, name: str = "<string>") -> Unit: ...
    @staticmethod
    def presets() -> List[str]: ...
    @property
    def name(self) -> str: ...
    @property
    def prior_sigma(self) -> Dict[str, float]:
        """Prior σ of the unit's parameters (27, 31 or 46) by name (SI)."""
    @property
    def terms(self) -> int:
        """The number of parameters of the unit's model: 27, 31 or 46."""
    @property
    def parameters(self) -> List[str]:
        """The unit's parameter names, in the library's order."""
    @property
    def extended_groups(self) -> List[str]:
        """The extended groups beyond the 27 (unit-file ``terms`` keys: k2,
        tau_ga, as, asg, gs)."""
    @property
    def vrw(self) -> float:
        """Velocity random walk (m/s/sqrt(s))."""
    @property
    def arw(self) -> float:
        """Angle random walk (rad/sqrt(s))."""
    @property
    def alignment(self) -> str:
        """"self-align" or "bench-heading"."""
    @property
    def noise(self) -> bool:
        """Whether the simulator adds sensor noise and vibration."""

PlanLike = Union[Plan, PathLike, None]
UnitLike = Union[Unit, PathLike]
ImuLike = Union[
    PathLike,
    "Log",
    Tuple[F64, F64, F64],
    Tuple[F64, F64, F64, Optional[F64]],
    Dict[str, Any],
    Any,  # a pandas DataFrame with the LOG_COLUMNS (and optionally dt)
]

def load_plan(source: PlanLike = None) -> Plan:
    """None: the default plan; a path: the file; text with a newline: TOML."""

def load_unit(source: UnitLike = "nav") -> Unit:
    """A Unit, a preset name, a unit file path, or unit TOML text."""

def parameters(terms: Union[int, Unit] = 27) -> List[Tuple[str, str]]:
    """(name, SI unit) of a term set (27, 31, 46, or a Unit's)."""

class Log:
    """IMU samples over (t - dt, t], body axes."""
    #: End of each sample interval (s), shape (N,).
    t: F64
    #: Angle increments (rad), shape (N, 3).
    dtheta: F64
    #: Velocity increments (m/s), shape (N, 3).
    dv: F64
    #: Interval lengths (s), shape (N,).
    dt: Optional[F64]
    def __len__(self) -> int: ...
    def arrays(self) -> Tuple[F64, F64, F64, Optional[F64]]: ...
    def to_dataframe(self) -> Any:
        """DataFrame with the log's columns (and dt); needs pandas."""

class Simulation(Log):
    """A simulated run: log, truth, timed plan."""
    #: The true parameter values by name (SI): the unit's 27, 31 or 46.
    truth: Dict[str, float]
    #: truth.json as a dict.
    truth_file: Dict[str, Any]
    #: The plan with the absolute start times the simulator used.
    plan: Plan
    seed: int

def read_log(
    path: PathLike,
    *,
    format: Optional[str] = None,
    log_spec: Optional[PathLike] = None,
    sample_rate_hz: Optional[float] = None,
) -> Log:
    """Reads an IMU log (as ``sinscal convert``): ``format`` "csv", "bin" or
    "psins" (default: the description's, else detected); ``log_spec`` a log
    description TOML (default ``<log>.toml`` beside the log);
    ``sample_rate_hz`` the nominal rate (Hz). Raises SinscalError naming
    file, line and field."""

def simulate(plan: PlanLike = None, unit: UnitLike = "nav", seed: int = 0, *, dataframe: bool = False) -> Any:
    """Simulates the plan with a unit whose errors are drawn from its prior
    by ``seed`` (as ``sinscal simulate``). Returns a Simulation, or with
    ``dataframe=True`` a DataFrame (truth, plan_toml in ``.attrs``)."""

class Calibration:
    """calibration.json with numpy views; SI, library order."""
    names: List[str]
    #: Number of parameters: 27, 31 or 46 (the prior's term set).
    terms: int
    units: Dict[str, str]
    #: Estimates by name (SI).
    estimates: Dict[str, float]
    #: Posterior σ by name (SI).
    sigma: Dict[str, Optional[float]]
    #: Prior σ by name (SI).
    prior_sigma: Dict[str, Optional[float]]
    estimate_array: F64
    sigma_array: F64
    #: n x n correlation matrix, n = terms (dimensionless).
    correlation: Optional[F64]
    iterations: Optional[int]
    linearization: Optional[Dict[str, Any]]
    #: δg (m/s^2): {"unit", "estimate", "sigma", "prior_sigma"}.
    site_gravity_error: Optional[Dict[str, Any]]
    #: Weakest directions of the posterior (ratio posterior/prior σ).
    weakest: Optional[List[Dict[str, Any]]]
    #: Innovation statistics of the last pass: per-operation NIS (dimensionless),
    #: worst normalized innovations, χ² test at 1 % (None when read from a file).
    innovation: Optional[Any]
    #: (t (M,) s from the first operation's start, σ (M, n) SI, columns as names).
    sigma_history: Optional[Tuple[F64, F64]]
    def to_dict(self) -> Dict[str, Any]:
        """calibration.json's structure (a deep copy)."""
    def to_json(self) -> str: ...
    def write(self, path: PathLike) -> None: ...
    def to_dataframe(self) -> Any:
        """Index: names; columns unit, estimate, sigma, prior_sigma, estimated."""
    def export(self, format: str = "json") -> str:
        """The compensation in matrix form (see :func:`export`)."""

def read_calibration(path: PathLike) -> Calibration: ...

def calibrate(
    plan: PlanLike = None,
    imu: ImuLike = None,
    prior: UnitLike = "nav",
    iterate: Optional[int] = None,
    *,
    gravity_measurement: bool = True,
    alignment: Optional[str] = None,
    history_stride: Optional[int] = None,
    format: Optional[str] = None,
    log_spec: Optional[PathLike] = None,
) -> Calibration:
    """The telescopic Kalman filter calibration (as ``sinscal calibrate``).
    Arrays: t (N,) s, dtheta (N, 3) rad, dv (N, 3) m/s, dt (N,) s, float64;
    without dt each interval is the time since the previous sample, as the
    file readers derive it. Bad arrays raise ValueError naming the argument
    and row; library errors raise SinscalError. A log file is read as
    ``sinscal calibrate`` reads it (``format``, ``log_spec`` as for
    read_log). Estimates the prior's 27, 31 or 46 parameters. Releases the
    GIL."""

def analyze(
    plan: PlanLike = None,
    unit: UnitLike = "nav",
    tau: Union[None, float, Sequence[float]] = None,
    *,
    gravity_measurement: bool = True,
) -> List[Dict[str, Any]]:
    """Covariance analysis per post-turn time tau (s): [{"tau", "parameters":
    [{"name", "unit", "prior_sigma", "posterior_sigma"}], "weakest"}]."""

def navigate(
    plan: PlanLike = None,
    imu: ImuLike = None,
    alignment: str = "self-align",
    *,
    dataframe: bool = False,
    format: Optional[str] = None,
    log_spec: Optional[PathLike] = None,
) -> Any:
    """Navigation outputs: {"t" s, "op" (from 1), "v_e", "v_n" m/s, "x_e",
    "x_n" m, "q" (N, 4) q_b^n scalar first}, or a DataFrame (NAV_COLUMNS)."""

def apply(
    calibration: Union[Calibration, Dict[str, Any], PathLike],
    imu: ImuLike,
    *,
    format: Optional[str] = None,
    log_spec: Optional[PathLike] = None,
    sample_rate_hz: Optional[float] = None,
    force: bool = False,
    plan: PlanLike = None,
) -> Log:
    """The log compensated with the calibration's estimates (as ``sinscal apply``;
    with ``plan`` as ``apply --plan``: the size effect's ω̇ from the plan);
    estimates beyond 10 prior σ raise SinscalError unless ``force``."""

def export(
    calibration: Union[Calibration, Dict[str, Any], PathLike],
    format: Optional[str] = None,
    path: Optional[PathLike] = None,
    *,
    force: bool = False,
) -> str:
    """The compensation in matrix form as ``sinscal export`` writes it
    (estimates beyond 10 prior σ raise SinscalError unless ``force``):
    "json", "yaml" or "psins" (default: by ``path``'s extension .json,
    .yaml/.yml, .m, else JSON); written atomically to ``path`` when given."""

def noise(
    imu: ImuLike,
    plan: PlanLike = None,
    *,
    per_octave: int = 1,
    sample_rate_hz: Optional[float] = None,
    format: Optional[str] = None,
    log_spec: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """Allan deviation (rad/s, m/s^2 against tau in s) of the six sensors
    with 95 % intervals and the fitted noise terms (as ``sinscal noise``);
    with ``plan``, the rest segments of a calibration log."""

def design(
    unit: Any = "nav",
    bench: Optional[str] = None,
    budget_s: Optional[float] = None,
    *,
    objective: str = "worst",
    exclude: Sequence[str] = (),
    seed: int = 1,
    restarts: int = 1,
    max_vs_default: float = 1.08,
) -> Dict[str, Any]:
    """The plan that determines the parameters best within ``budget_s``
    seconds of bench time (default: the default plan's duration).
    ``bench``: TOML path or text (today's bench when None); ``objective``:
    "worst", "d-optimal" or "weighted" over σ/prior; ``exclude``: group keys
    left out (e.g. ["s_a"]). Returns {"plan": Plan, "design": design.json
    dict, SI}."""
    ...
