"""sinscal: bench calibration of strapdown inertial navigation systems.

The library's API from Python: plans and units, the simulator, the
telescopic Kalman filter calibration, covariance analysis, strapdown
navigation, log compensation and the calibration's export. Numbers are SI
(rad, m/s, s, m/s^2, dimensionless scale factors); files keep the
library's own formats, and ``Calibration.to_dict()`` is the structure of
``calibration.json``. A unit's model has 27, 31 or 46 parameters (its
term set: the presets ``nav-31``, ``mems-46``, ... or a unit file's
``terms``); everything that lists parameters follows the unit's set.

    >>> import sinscal
    >>> sim = sinscal.simulate(plan=None, unit="nav", seed=7)   # doctest: +SKIP
    >>> cal = sinscal.calibrate(plan=sim.plan, imu=sim)         # doctest: +SKIP

Errors of the library (a bad plan or unit file, a log line, a failed
calibration) raise :class:`SinscalError`, a ``ValueError`` carrying the
library's message (file, line, field); bad arrays from Python raise
``ValueError`` naming the argument and the row. The calls release the
GIL while the library works.

The annotations and docstrings here are the package's types and
documentation (no stub shadows this file); ``_sinscal.pyi`` types the
compiled module.
"""

from __future__ import annotations

import copy
import json
import os
import warnings
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _sinscal as _core
from ._sinscal import TOOL, Plan, SinscalError, Unit, __version__

__all__ = [
    "__version__",
    "TOOL",
    "Plan",
    "Unit",
    "SinscalError",
    "SelfCheckFailed",
    "PARAMETERS",
    "NAMES",
    "EXTENDED_PARAMETERS",
    "TERM_SETS",
    "LOG_FORMATS",
    "parameters",
    "LOG_COLUMNS",
    "Log",
    "Simulation",
    "Calibration",
    "load_plan",
    "load_unit",
    "read_log",
    "read_calibration",
    "simulate",
    "calibrate",
    "analyze",
    "navigate",
    "apply",
    "noise",
    "export",
    "design",
]

#: The numbers of parameters a unit's model may have (its term set).
TERM_SETS = (27, 31, 46)
#: The 27 parameters of the base model in the library's order: (name, SI unit).
PARAMETERS: List[Tuple[str, str]] = [tuple(p) for p in _core.parameters(27)]
#: The 27 parameter names of the base model in the library's order.
NAMES: List[str] = [n for n, _ in PARAMETERS]
#: All 46 parameters (the 27, then the extended terms): (name, SI unit).
EXTENDED_PARAMETERS: List[Tuple[str, str]] = [tuple(p) for p in _core.parameters(46)]
#: The log formats of ``format=`` (as the command line's ``--format``).
LOG_FORMATS = ("csv", "bin", "psins")
#: The IMU log's columns (``dt`` may follow).
LOG_COLUMNS = ("t", "dtheta_x", "dtheta_y", "dtheta_z", "dv_x", "dv_y", "dv_z")
NAV_COLUMNS = ("t", "op", "v_e", "v_n", "x_e", "x_n", "q0", "q1", "q2", "q3")


def parameters(terms: Union[int, "Unit"] = 27) -> List[Tuple[str, str]]:
    """The parameters of a term set in the library's order: (name, SI
    unit). ``terms``: 27, 31 or 46, or a :class:`Unit` (its set)."""
    if isinstance(terms, Unit):
        terms = terms.terms
    if isinstance(terms, bool) or not isinstance(terms, (int, np.integer)):
        raise ValueError(f"argument 'terms': expected 27, 31, 46 or a Unit, got {terms!r}")
    return [tuple(p) for p in _core.parameters(int(terms))]


def _pandas():
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the machine
        raise ImportError("this call needs pandas: pip install pandas") from e
    return pd


def _is_path(x: Any) -> bool:
    return isinstance(x, (str, os.PathLike))


def load_plan(source: Union[str, "os.PathLike[str]", Plan, None] = None) -> Plan:
    """A validated plan: ``None`` is the built-in default plan; a path reads
    the TOML file; a string holding TOML text (a newline in it) is parsed.
    Errors name the file (``<string>`` for text), line and field."""
    if source is None:
        return Plan.default()
    if isinstance(source, Plan):
        return source
    if isinstance(source, str) and "\n" in source and not os.path.exists(source):
        return Plan.from_toml(source)
    if _is_path(source):
        return Plan.from_path(os.fspath(source))
    raise ValueError(
        f"argument 'plan': expected None, a Plan, a path or TOML text, got {type(source).__name__}"
    )


def load_unit(source: Union[str, "os.PathLike[str]", Unit] = "nav") -> Unit:
    """A unit or prior: a preset name (``nav``, ``mems``, ``ideal``, and
    with the extended terms ``nav-31``, ``nav-46``, ``mems-31``,
    ``mems-46``), the path of a unit file (its ``terms`` select the
    extended groups), or a unit file's TOML text (a newline in it)."""
    if isinstance(source, Unit):
        return source
    if isinstance(source, str) and "\n" in source and not os.path.exists(source):
        return Unit.from_toml(source)
    if _is_path(source):
        return Unit.load(os.fspath(source))
    raise ValueError(
        f"argument 'unit': expected a Unit, a preset name, a path or TOML text, got {type(source).__name__}"
    )


class Log:
    """IMU samples: ``t`` (N,) end of each interval (s), ``dtheta`` (N, 3)
    angle increments (rad), ``dv`` (N, 3) velocity increments (m/s), body
    axes, ``dt`` (N,) interval lengths (s)."""

    def __init__(self, t: np.ndarray, dtheta: np.ndarray, dv: np.ndarray, dt: Optional[np.ndarray]):
        self.t = t
        self.dtheta = dtheta
        self.dv = dv
        self.dt = dt

    def __len__(self) -> int:
        return len(self.t)

    def arrays(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, Optional[np.ndarray]]:
        """(t, dtheta, dv, dt)."""
        return self.t, self.dtheta, self.dv, self.dt

    def to_dataframe(self) -> Any:
        """The log as a DataFrame with the log file's column names
        (``t, dtheta_x, ..., dv_z, dt``); needs pandas."""
        pd = _pandas()
        cols: Dict[str, np.ndarray] = {"t": self.t}
        for j, a in enumerate("xyz"):
            cols[f"dtheta_{a}"] = self.dtheta[:, j]
        for j, a in enumerate("xyz"):
            cols[f"dv_{a}"] = self.dv[:, j]
        if self.dt is not None:
            cols["dt"] = self.dt
        return pd.DataFrame(cols, copy=True)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({len(self)} samples)"


class Simulation(Log):
    """A simulated calibration run: the log, the truth and the plan with the
    absolute start times the simulator used (pass it to :func:`calibrate`)."""

    def __init__(
        self,
        arrays: Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        truth_json: str,
        plan: Plan,
        seed: int,
    ):
        super().__init__(*arrays)
        #: truth.json as a dict (the structure ``sinscal simulate`` writes).
        self.truth_file: Dict[str, Any] = json.loads(truth_json)
        #: The true parameter values by name (SI): the unit's 27, 31 or 46.
        self.truth: Dict[str, float] = {p["name"]: p["value"] for p in self.truth_file["parameters"]}
        self.plan = plan
        self.seed = seed

    def to_dataframe(self) -> Any:
        df = super().to_dataframe()
        df.attrs["truth"] = dict(self.truth)
        df.attrs["plan_toml"] = self.plan.to_toml()
        return df


def _imu(imu: Any, arg: str = "imu"):
    """What the Rust side takes: a path string or (t, dtheta, dv, dt|None)."""
    if imu is None:
        raise ValueError(f"argument '{arg}': required (a log path, arrays or a DataFrame)")
    if _is_path(imu):
        return os.fspath(imu)
    if isinstance(imu, Log):
        return imu.arrays()
    if isinstance(imu, dict):
        missing = [k for k in ("t", "dtheta", "dv") if k not in imu]
        if missing:
            raise ValueError(f"argument '{arg}': dict lacks the keys {missing} (expected t, dtheta, dv[, dt])")
        return imu["t"], imu["dtheta"], imu["dv"], imu.get("dt")
    if isinstance(imu, (tuple, list)):
        if len(imu) == 3:
            return imu[0], imu[1], imu[2], None
        if len(imu) == 4:
            return tuple(imu)
        raise ValueError(f"argument '{arg}': expected (t, dtheta, dv[, dt]), got a sequence of {len(imu)}")
    if hasattr(imu, "columns") and hasattr(imu, "to_numpy"):
        cols = [str(c) for c in imu.columns]
        missing = [c for c in LOG_COLUMNS if c not in cols]
        if missing:
            raise ValueError(
                f"argument '{arg}': DataFrame lacks the columns {missing} (expected {', '.join(LOG_COLUMNS)}[, dt])"
            )
        # Column by column: no stacking copy (the Rust side reads strided data).
        t = imu["t"].to_numpy()
        dtheta = [imu[c].to_numpy() for c in LOG_COLUMNS[1:4]]
        dv = [imu[c].to_numpy() for c in LOG_COLUMNS[4:7]]
        dt = imu["dt"].to_numpy() if "dt" in cols else None
        return t, dtheta, dv, dt
    raise ValueError(
        f"argument '{arg}': expected a log path, a tuple (t, dtheta, dv[, dt]) of numpy arrays or a DataFrame, got {type(imu).__name__}"
    )


def _log_args(format: Optional[str], log_spec: Any) -> Tuple[Optional[str], Optional[str]]:
    """``format`` and ``log_spec`` as the Rust side takes them."""
    if format is not None and not isinstance(format, str):
        raise ValueError(f"argument 'format': expected one of {', '.join(LOG_FORMATS)}, got {type(format).__name__}")
    if log_spec is not None and not _is_path(log_spec):
        raise ValueError(
            f"argument 'log_spec': expected the path of a log description (TOML), got {type(log_spec).__name__}"
        )
    return format, None if log_spec is None else os.fspath(log_spec)


def _rate(sample_rate_hz: Optional[float]) -> Optional[float]:
    return None if sample_rate_hz is None else float(sample_rate_hz)


def read_log(
    path: Union[str, "os.PathLike[str]"],
    *,
    format: Optional[str] = None,
    log_spec: Union[None, str, "os.PathLike[str]"] = None,
    sample_rate_hz: Optional[float] = None,
) -> Log:
    """Reads an IMU log into arrays, as ``sinscal convert`` reads it; ``dt``
    is each sample's interval as the library derives it.

    ``format``: ``"csv"``, ``"bin"`` (sinscal binary) or ``"psins"`` (PSINS
    float32); default: the log description's, else detected (the binary
    magic, a .bin or .psins name, else CSV). ``log_spec``: a log
    description (TOML: format, sample rate, CSV column map and units;
    default ``<log>.toml`` beside the log when it exists).
    ``sample_rate_hz``: the nominal rate (a PSINS log needs it, from here or
    its description)."""
    fmt, spec = _log_args(format, log_spec)
    return Log(*_core.read_log(os.fspath(path), _rate(sample_rate_hz), fmt, spec))


def simulate(plan: Any = None, unit: Any = "nav", seed: int = 0, *, dataframe: bool = False) -> Any:
    """Simulates a calibration experiment.

    ``plan``: a Plan, path, TOML text or None (the default plan); ``unit``: a
    Unit, preset name or unit file; ``seed``: the random seed (the same seed
    gives the same numbers as ``sinscal simulate --seed``).

    Returns a :class:`Simulation` (t, dtheta, dv, dt arrays, ``truth`` dict of
    the unit's 27, 31 or 46 values in SI, ``truth_file``, the timed
    ``plan``), or with
    ``dataframe=True`` its DataFrame (truth and plan in ``df.attrs``).
    """
    arrays, truth, timed = _core.simulate(load_plan(plan), load_unit(unit), int(seed))
    sim = Simulation(arrays, truth, timed, int(seed))
    return sim.to_dataframe() if dataframe else sim


class SelfCheckFailed(SinscalError):
    """A calibration that failed its self-check (the innovation test, or one
    pass outside the one-pass envelope), raised by :func:`calibrate` with
    ``strict=True``. ``calibration`` is the result as it was (not to be
    trusted), ``failed`` the list of ``{"check", "message"}``."""

    def __init__(self, message: str, calibration: "Calibration"):
        super().__init__(message)
        self.calibration = calibration
        self.failed: List[Dict[str, str]] = calibration.failed_checks


class Calibration:
    """The result of :func:`calibrate`: ``calibration.json`` as the library
    writes it, with numpy views of the numbers (SI, library order)."""

    def __init__(
        self,
        data: Dict[str, Any],
        history: Optional[Tuple[np.ndarray, np.ndarray]] = None,
        innovation: Optional[Dict[str, Any]] = None,
    ):
        self._data = data
        params = data["parameters"]
        #: Parameter names in the library's order.
        self.names: List[str] = [p["name"] for p in params]
        #: SI unit of each parameter.
        self.units: Dict[str, str] = {p["name"]: p["unit"] for p in params}
        #: Estimates by name (SI).
        self.estimates: Dict[str, float] = {p["name"]: p["estimate"] for p in params}
        #: Posterior σ by name (SI).
        self.sigma: Dict[str, float] = {p["name"]: p.get("sigma") for p in params}
        #: Prior σ by name (SI).
        self.prior_sigma: Dict[str, float] = {p["name"]: p.get("prior_sigma") for p in params}
        self.estimate_array = np.array([p["estimate"] for p in params], dtype=np.float64)
        self.sigma_array = np.array(
            [np.nan if p.get("sigma") is None else p["sigma"] for p in params], dtype=np.float64
        )
        corr = data.get("correlation")
        #: Number of parameters (the prior's term set: 27, 31 or 46).
        self.terms: int = len(params)
        #: n x n correlation of the parameters (n = ``terms``; None for the
        #: original algorithm).
        self.correlation = None if corr is None else np.array(corr, dtype=np.float64)
        self.iterations: Optional[int] = data.get("iterations")
        #: {"envelope", "prior_ratio", "prior_worst", "estimate_ratio",
        #: "estimate_worst", "passes_enough", "implausible_first"}: whether the
        #: passes taken were enough for the linear model (False: one pass
        #: outside the envelope).
        self.linearization: Optional[Dict[str, Any]] = data.get("linearization")
        #: {"unit", "estimate", "sigma", "prior_sigma"} of δg, when measured.
        self.site_gravity_error: Optional[Dict[str, Any]] = data.get("site_gravity_error")
        #: Weakest directions: [{"ratio", "combination": [{"name", "coefficient"}]}].
        self.weakest = data.get("weakest")
        #: Innovation statistics of the last pass (not part of calibration.json):
        #: {"per_operation": [{"op" (from 1), "nis", "dof", "max_normalized"}],
        #: "worst": [{"op", "t_nav" (s), "measurement", "normalized"}], "test":
        #: the χ² tests per operation and overall, one family at 1 % significance (each at 1 %/m)}.
        self.innovation: Optional[Dict[str, Any]] = innovation
        check = data.get("self_check")
        #: Whether the self-check passed (the innovation test and the
        #: one-pass envelope; None for a file that does not record it).
        self.checks_passed: Optional[bool] = None if check is None else bool(check["passed"])
        #: What failed: [{"check": "innovation_test" | "linearization", "message"}].
        self.failed_checks: List[Dict[str, str]] = [] if check is None else list(check["failed"])
        #: (t (M,) s, σ (M, n) SI, columns as ``names``) when asked for with
        #: ``history_stride``.
        self.sigma_history: Optional[Tuple[np.ndarray, np.ndarray]] = history

    def to_dict(self) -> Dict[str, Any]:
        """A deep copy of calibration.json's structure."""
        return copy.deepcopy(self._data)

    def to_json(self) -> str:
        """calibration.json's text (as the library writes it)."""
        return _core.parse_calibration(json.dumps(self._data))

    def write(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Writes calibration.json (readable by ``sinscal apply``),
        atomically: the file appears whole or not at all."""
        _write_atomic(path, self.to_json())

    def export(self, format: str = "json") -> str:
        """The compensation in matrix form (as ``sinscal export``): see
        :func:`export`."""
        return export(self, format)

    def to_dataframe(self) -> Any:
        """One row per parameter: unit, estimate, sigma, prior_sigma,
        estimated (index: names); needs pandas."""
        pd = _pandas()
        rows = self._data["parameters"]
        return pd.DataFrame(
            {
                "unit": [p["unit"] for p in rows],
                "estimate": [p["estimate"] for p in rows],
                "sigma": [p.get("sigma") for p in rows],
                "prior_sigma": [p.get("prior_sigma") for p in rows],
                "estimated": [p.get("estimated", True) for p in rows],
            },
            index=pd.Index(self.names, name="name"),
        )

    def __repr__(self) -> str:
        return f"Calibration({len(self.names)} parameters, iterations={self.iterations})"


def _write_atomic(path: Union[str, "os.PathLike[str]"], text: str) -> None:
    """Writes ``text`` to a temporary file beside ``path``, then renames it
    over ``path`` (never a half-written file)."""
    import tempfile

    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_calibration(path: Union[str, "os.PathLike[str]"]) -> Calibration:
    """Reads and validates a calibration.json."""
    return Calibration(json.loads(_core.read_calibration(os.fspath(path))))


def calibrate(
    plan: Any = None,
    imu: Any = None,
    prior: Any = "nav",
    iterate: Optional[int] = None,
    *,
    gravity_measurement: bool = True,
    alignment: Optional[str] = None,
    history_stride: Optional[int] = None,
    format: Optional[str] = None,
    log_spec: Union[None, str, "os.PathLike[str]"] = None,
    strict: bool = False,
) -> Calibration:
    """Calibrates the prior's parameters (27, 31 or 46, as its term set)
    with the telescopic Kalman filter, as ``sinscal calibrate`` does.

    ``plan``: Plan, path, TOML text or None (default plan); without operation
    times they are found in the log. ``imu``: a log path (any format, read
    as the command line reads it), a :class:`Log`/:class:`Simulation`, a
    tuple ``(t, dtheta, dv[, dt])`` of float64 arrays (s, rad, m/s; dtheta
    and dv of shape (N, 3)), a dict with those keys, or a DataFrame with
    the log's columns. ``prior``: a Unit, preset or unit file.
    ``iterate``: compensate and recalibrate, up to this many passes in
    all, until the estimate converges; 1 = exactly one pass. None (the
    default): as ``sinscal calibrate`` without ``--iterate``, one pass when
    the prior and the first estimate lie inside the one-pass envelope
    (errors up to twice the nav preset's), else up to 10 passes. A single
    pass outside the envelope gives a warning (``linearization`` of the
    result: its estimate and σ are not to be trusted).
    ``alignment``: ``"self-align"`` or ``"bench-heading"`` (default: the
    prior's). ``history_stride``: also record σ every that many output
    intervals (one pass only) in ``sigma_history``. ``format``,
    ``log_spec``: how a log file is read (see :func:`read_log`; a PSINS
    log without a rate takes the plan's).
    A failed self-check (the innovation test, the one-pass envelope) is a
    warning, recorded in ``checks_passed`` and ``failed_checks`` of the
    result (the command line's exit code 3); ``strict=True`` raises
    :class:`SelfCheckFailed` instead.
    """
    if iterate is not None and (isinstance(iterate, bool) or int(iterate) < 1):
        raise ValueError(f"argument 'iterate': expected a positive integer or None, got {iterate!r}")
    if history_stride is not None and int(history_stride) < 1:
        raise ValueError(f"argument 'history_stride': expected a positive integer, got {history_stride!r}")
    text, innovation, history = _core.calibrate(
        load_plan(plan),
        load_unit(prior),
        _imu(imu),
        None if iterate is None else int(iterate),
        bool(gravity_measurement),
        alignment,
        None if history_stride is None else int(history_stride),
        *_log_args(format, log_spec),
    )
    result = Calibration(json.loads(text), history, json.loads(innovation))
    lin = result.linearization
    if lin is not None and not lin.get("passes_enough", True):
        if lin.get("implausible_first"):
            how = ("it was not iterated on: a first estimate exceeds 10 prior σ, which no "
                   "working unit gives (a spike, a wrong plan or unit?)")
        elif history_stride is not None:
            how = "the σ history (history_stride) is of one pass: calibrate without it to iterate"
        else:
            how = ("leave iterate=None (iterated by itself outside the envelope; a log from a "
                   "pipe is read once) or give iterate=N")
        warnings.warn(
            f"one pass only: the prior σ of {lin['prior_worst']} is {lin['prior_ratio']:.1f} and "
            f"the estimate of {lin['estimate_worst']} {lin['estimate_ratio']:.1f} times the nav "
            f"preset's (over 3 for the estimate; one pass is validated up to {lin['envelope']}): "
            f"the estimate and its σ are not to be trusted; {how}",
            stacklevel=2,
        )
    for c in result.failed_checks:
        if c["check"] != "linearization":
            warnings.warn(c["message"], stacklevel=2)
    if strict and not result.checks_passed:
        raise SelfCheckFailed(
            "the calibration failed its self-check (strict=True): "
            + "; ".join(c["message"] for c in result.failed_checks),
            result,
        )
    return result


def analyze(
    plan: Any = None,
    unit: Any = "nav",
    tau: Union[None, float, Sequence[float]] = None,
    *,
    gravity_measurement: bool = True,
) -> List[Dict[str, Any]]:
    """Covariance analysis of a plan without data: one dict per post-turn
    time ``tau`` (s; the plan's own when None) with ``tau``, ``parameters``
    ([{"name", "unit", "prior_sigma", "posterior_sigma"}], SI) and
    ``weakest`` — the ``runs`` of ``sinscal analyze --json``."""
    if tau is not None and np.isscalar(tau):
        tau = [tau]
    taus = None if tau is None else [float(x) for x in tau]
    if taus is not None:
        for i, x in enumerate(taus):
            if not np.isfinite(x) or x <= 0:
                raise ValueError(f"argument 'tau', item {i}: {x} is not a positive finite time (s)")
    text = _core.analyze(load_plan(plan), load_unit(unit), taus, bool(gravity_measurement))
    return json.loads(text)["runs"]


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
    """Designs the plan that determines the parameters best within a bench
    time of ``budget_s`` seconds (default: the default plan's duration), as
    ``sinscal design``. ``bench``: a bench description (a TOML path or text;
    today's bench when None). ``objective``: "worst", "d-optimal" or
    "weighted" over σ/prior; ``exclude``: parameter groups left out of it
    (e.g. ["s_a"]). Returns {"plan": the designed Plan, "design": the
    design.json dict (SI)}."""
    if budget_s is not None and (not np.isfinite(budget_s) or budget_s <= 0):
        raise ValueError(f"argument 'budget_s': {budget_s} is not a positive finite time (s)")
    text, doc = _core.design(
        load_unit(unit), bench, None if budget_s is None else float(budget_s), str(objective),
        [str(g) for g in exclude], int(seed), int(restarts), float(max_vs_default),
    )
    return {"plan": load_plan(text), "design": json.loads(doc)}


def navigate(
    plan: Any = None,
    imu: Any = None,
    alignment: str = "self-align",
    *,
    dataframe: bool = False,
    format: Optional[str] = None,
    log_spec: Union[None, str, "os.PathLike[str]"] = None,
    prior: Any = "mems",
) -> Any:
    """Aligns and navigates every operation of the log: the output records
    (at the plan's output rate) as a dict of arrays ``t`` (s), ``op`` (from
    1), ``v_e``, ``v_n`` (m/s), ``x_e``, ``x_n`` (m), ``q`` (N, 4) attitude
    quaternion q_b^n, scalar first — or, with ``dataframe=True``, the
    DataFrame of ``sinscal navigate``'s CSV columns. ``format``,
    ``log_spec``: how a log file is read (see :func:`read_log`). The plan
    is checked against the log as ``sinscal navigate`` checks it (up axes,
    headings, turns), with the bounds of ``prior`` (a Unit, preset or unit
    file; the loosest preset, ``mems``, by default); a mismatch raises."""
    t, op, v_e, v_n, x_e, x_n, q = _core.navigate(
        load_plan(plan), _imu(imu), alignment, *_log_args(format, log_spec), load_unit(prior)
    )
    if dataframe:
        pd = _pandas()
        cols = {"t": t, "op": op, "v_e": v_e, "v_n": v_n, "x_e": x_e, "x_n": x_n}
        for j in range(4):
            cols[f"q{j}"] = q[:, j]
        return pd.DataFrame(cols, copy=True)
    return {"t": t, "op": op, "v_e": v_e, "v_n": v_n, "x_e": x_e, "x_n": x_n, "q": q}


def _calibration_text(calibration: Any) -> Tuple[str, str]:
    """(calibration.json text, name for messages) of a Calibration, its
    dict or a path."""
    if isinstance(calibration, Calibration):
        text, name = json.dumps(calibration.to_dict()), "<Calibration>"
    elif isinstance(calibration, dict):
        text, name = json.dumps(calibration), "<dict>"
    elif _is_path(calibration):
        text, name = _core.read_calibration(os.fspath(calibration)), os.fspath(calibration)
    else:
        raise ValueError(
            f"argument 'calibration': expected a Calibration, a dict or a path, got {type(calibration).__name__}"
        )
    return text, name


def _check_plausible(text: str, name: str, force: bool) -> None:
    """As ``sinscal apply``/``export``: estimates no working unit gives are
    refused, or with ``force`` a warning."""
    why = _core.implausible(text, name)
    if why is None:
        return
    if force:
        warnings.warn(f"force=True: {why}", stacklevel=3)
    else:
        raise SinscalError(f"{why}; check the file, or pass force=True to use it anyway")


def apply(
    calibration: Any,
    imu: Any,
    *,
    format: Optional[str] = None,
    log_spec: Union[None, str, "os.PathLike[str]"] = None,
    sample_rate_hz: Optional[float] = None,
    force: bool = False,
    plan: Any = None,
) -> Log:
    """The log an error-free unit would have written (as ``sinscal apply``;
    every term the calibration carries, 27, 31 or 46, is inverted):
    ``calibration`` is a :class:`Calibration`, its dict, or a calibration.json
    path; ``imu`` as for :func:`calibrate`; ``format``, ``log_spec``,
    ``sample_rate_hz``: how a log file is read (see :func:`read_log`).
    ``plan`` (a Plan, path or TOML text; as ``apply --plan``): the size
    effect's ω̇ is the plan's nominal one, so no gyro noise reaches the
    compensated accelerometers; without it, the change of the rate tracked
    at 5 Hz. A plan without operation times is timed on the log.
    Estimates beyond 10 prior σ raise :class:`SinscalError` (a wrong unit or
    a failed calibration), or with ``force=True`` a warning."""
    text, name = _calibration_text(calibration)
    _check_plausible(text, name, force)
    return Log(
        *_core.apply(
            text,
            _imu(imu),
            name,
            _rate(sample_rate_hz),
            *_log_args(format, log_spec),
            None if plan is None else load_plan(plan),
        )
    )


#: Export formats by file extension, as ``sinscal export`` chooses them.
_EXPORT_EXTENSIONS = {".json": "json", ".yaml": "yaml", ".yml": "yaml", ".m": "psins"}


def export(
    calibration: Any,
    format: Optional[str] = None,
    path: Union[None, str, "os.PathLike[str]"] = None,
    *,
    force: bool = False,
) -> str:
    """The compensation of a calibration in matrix form, as ``sinscal
    export`` writes it: ``format`` ``"json"`` or ``"yaml"`` (gyro and
    accelerometer matrices and biases, lever arms, the extended terms;
    docs/formats.md) or ``"psins"`` (a text file laid out like PSINS's
    calibration file). ``calibration``: a :class:`Calibration`, its dict or
    a calibration.json path. With ``path`` the text is also written there
    (atomically), the format by its extension (.json, .yaml/.yml, .m) when
    not given; without either, JSON. Returns the text. Estimates beyond 10
    prior σ raise :class:`SinscalError`, or with ``force=True`` a warning."""
    if format is None and path is not None:
        ext = os.path.splitext(os.fspath(path))[1].lower()
        format = _EXPORT_EXTENSIONS.get(ext)
        if format is None:
            raise ValueError(
                f"argument 'path': {os.fspath(path)}: expected a name ending in .json, .yaml, .yml or .m, or a format"
            )
    text, name = _calibration_text(calibration)
    _check_plausible(text, name, force)
    out = _core.export(text, "json" if format is None else str(format), name)
    if path is not None:
        _write_atomic(path, out)
    return out


def noise(
    imu: Any,
    plan: Any = None,
    *,
    per_octave: int = 1,
    sample_rate_hz: Optional[float] = None,
    format: Optional[str] = None,
    log_spec: Union[None, str, "os.PathLike[str]"] = None,
    vibration_sigma_m_s: Optional[float] = None,
) -> Dict[str, Any]:
    """Noise identification (as ``sinscal noise``): the overlapping Allan
    deviation of the six sensors with 95 % χ² intervals and the fit of the
    noise terms (quantization, white = ARW/VRW, bias instability, random
    walk, ramp; SI units in each term's ``unit``). ``imu``: a static log, or
    with ``plan`` a calibration log whose rest segments are analysed.

    Returns the document ``sinscal noise --json`` prints (docs/formats.md):
    {"tool", "log", "confidence", "tau0_s", "samples", "segments": [{"name",
    "start_s", "end_s", "samples"}], "vibration_sigma_m_s", "sensors":
    [{"name", "kind", "unit" (of σ: rad/s or m/s^2), "tau" (s), "adev",
    "adev_lo", "adev_hi", "edf" (numpy arrays), "fit": {"terms": {key:
    {"value", "sigma", "fitted", "unit"}}, "chi2", "dof", "tau_min_s",
    "tau_max_s"} or None, "sensor_quantization"}], "warnings",
    "unit_fragment" (a unit file's [noise] TOML)}. ``sample_rate_hz``
    (without ``plan``), ``format``, ``log_spec``: how a log file is read
    (see :func:`read_log`). ``vibration_sigma_m_s``: the bench's vibration
    velocity σ (m/s; default: the plan's), whose share is kept out of the
    accelerometers' quantization in ``unit_fragment``."""
    if isinstance(per_octave, bool) or int(per_octave) < 1:
        raise ValueError(f"argument 'per_octave': expected a positive integer, got {per_octave!r}")
    doc = json.loads(
        _core.noise(
            _imu(imu),
            None if plan is None else load_plan(plan),
            int(per_octave),
            _rate(sample_rate_hz),
            *_log_args(format, log_spec),
            None if vibration_sigma_m_s is None else float(vibration_sigma_m_s),
        )
    )
    for s in doc["sensors"]:
        for k in ("tau", "adev", "adev_lo", "adev_hi", "edf"):
            s[k] = np.asarray(s[k], dtype=np.float64)
    return doc
