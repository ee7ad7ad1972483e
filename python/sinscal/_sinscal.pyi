# Types of the compiled module sinscal._sinscal (python/src/). Its
# documentation is the Rust doc comments (help() shows them); the public
# API and its documentation are sinscal/__init__.py. Checked against the
# module by tests/test_stubs.py.

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
Samples = Tuple[F64, F64, F64, F64]
ImuArg = Any  # a path (str) or (t, dtheta, dv, dt | None)

__version__: str
TOOL: str

class SinscalError(ValueError): ...

class Plan:
    @staticmethod
    def from_path(path: str) -> Plan: ...
    @staticmethod
    def from_toml(text: str, name: str = "<string>") -> Plan: ...
    @staticmethod
    def default() -> Plan: ...
    @property
    def name(self) -> str: ...
    @property
    def sample_rate_hz(self) -> float: ...
    @property
    def output_rate_hz(self) -> float: ...
    @property
    def has_times(self) -> bool: ...
    @property
    def operations(self) -> List[str]: ...
    @property
    def reference_on_axes(self) -> bool: ...
    @property
    def end_s(self) -> float: ...
    @property
    def steps(self) -> List[List[Dict[str, Any]]]: ...
    def to_toml(self) -> str: ...

class Unit:
    @staticmethod
    def load(arg: str) -> Unit: ...
    @staticmethod
    def from_toml(text: str, name: str = "<string>") -> Unit: ...
    @staticmethod
    def presets() -> List[str]: ...
    @property
    def name(self) -> str: ...
    @property
    def prior_sigma(self) -> Dict[str, float]: ...
    @property
    def terms(self) -> int: ...
    @property
    def parameters(self) -> List[str]: ...
    @property
    def extended_groups(self) -> List[str]: ...
    @property
    def vrw(self) -> float: ...
    @property
    def arw(self) -> float: ...
    @property
    def alignment(self) -> str: ...
    @property
    def noise(self) -> bool: ...

def simulate(plan: Plan, unit: Unit, seed: int) -> Tuple[Samples, str, Plan]: ...
def calibrate(
    plan: Plan,
    prior: Unit,
    imu: ImuArg,
    iterate: Optional[int] = None,
    gravity_measurement: bool = True,
    alignment: Optional[str] = None,
    history_stride: Optional[int] = None,
    format: Optional[str] = None,
    log_spec: Optional[str] = None,
) -> Tuple[str, str, Optional[Tuple[F64, F64]]]: ...
def analyze(
    plan: Plan, prior: Unit, tau: Optional[List[float]] = None, gravity_measurement: bool = True
) -> str: ...
def design(
    unit: Unit,
    bench: Optional[str] = None,
    budget_s: Optional[float] = None,
    objective: str = "worst",
    exclude: Optional[List[str]] = None,
    seed: int = 1,
    restarts: int = 1,
    max_vs_default: float = 1.08,
) -> Tuple[str, str]: ...
def navigate(
    plan: Plan,
    imu: ImuArg,
    alignment: str = "self-align",
    format: Optional[str] = None,
    log_spec: Optional[str] = None,
    prior: Optional[Unit] = None,
) -> Tuple[F64, I64, F64, F64, F64, F64, F64]: ...
def noise(
    imu: ImuArg,
    plan: Optional[Plan] = None,
    per_octave: int = 1,
    sample_rate_hz: Optional[float] = None,
    format: Optional[str] = None,
    log_spec: Optional[str] = None,
    vibration_sigma_m_s: Optional[float] = None,
) -> str: ...
def read_calibration(path: str) -> str: ...
def parse_calibration(text: str, name: str = "<dict>") -> str: ...
def apply(
    calibration_json: str,
    imu: ImuArg,
    name: str = "<calibration>",
    sample_rate_hz: Optional[float] = None,
    format: Optional[str] = None,
    log_spec: Optional[str] = None,
    plan: Optional[Plan] = None,
) -> Samples: ...
def read_log(
    path: str,
    sample_rate_hz: Optional[float] = None,
    format: Optional[str] = None,
    log_spec: Optional[str] = None,
) -> Samples: ...
def implausible(calibration_json: str, name: str = "<calibration>") -> Optional[str]: ...
def export(calibration_json: str, format: str = "json", name: str = "<calibration>") -> str: ...
def parameters(terms: int = 27) -> List[Tuple[str, str]]: ...
