"""Shared setup: the short plan of the command-line tests, the `sinscal`
binary, and one simulated run written by the command line."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Two short operations (align 30 s, nav 10 s; the second tilted so that the
# accelerometer axes leave the vertical), as in crates/sinscal-cli/tests.
SHORT_PLAN = """name = "short"

[bench]
sample_rate_hz = 100.0
output_rate_hz = 10.0
gap_s = 5.0
vibration_sigma_m_s = 1e-4

[defaults]
align_s = 30.0
nav_s = 10.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0

[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }

[[operation]]
orientation = "E=+y N=+z U=+x"
tilt = "N+45"
turn = { axis = "E", angle_deg = 90.0 }
"""

SEED = 5

# Today's bench with one turn angle and fixed alignment and rest: few
# candidates, a design in about a second.
SMALL_BENCH = """name = "small"
[axes]
bench = ["U", "E", "N"]
max_rate_deg_s = 30.0
max_accel_deg_s2 = 100.0
angles_deg = [180.0]

[timing]
gap_s = 60.0
remount_s = 300.0
align_min_s = 60.0
align_max_s = 60.0
rest_min_s = 120.0
rest_max_s = 120.0
"""


def _binary():
    env = os.environ.get("SINSCAL_BIN")
    if env:
        # Named explicitly (CI): a missing binary is a failure, not a skip.
        assert Path(env).is_file(), f"SINSCAL_BIN={env} does not exist"
        return env
    default = ROOT / "target" / "release" / "sinscal"
    return str(default) if default.is_file() else None


@pytest.fixture(scope="session")
def cli():
    """Runs the `sinscal` binary; skips only when no binary is built and
    SINSCAL_BIN does not name one (build: cargo build --release -p sinscal-cli)."""
    exe = _binary()
    if exe is None:
        pytest.skip("no sinscal binary: cargo build --release -p sinscal-cli, or set SINSCAL_BIN")

    def run(*args):
        out = subprocess.run([exe, *map(str, args)], capture_output=True, text=True)
        assert out.returncode == 0, f"sinscal {' '.join(map(str, args))} failed:\n{out.stderr}"
        return out.stdout

    return run


@pytest.fixture(scope="session")
def short_plan_path(tmp_path_factory):
    p = tmp_path_factory.mktemp("plan") / "short.toml"
    p.write_text(SHORT_PLAN)
    return p


@pytest.fixture(scope="session")
def cli_run(cli, short_plan_path, tmp_path_factory):
    """`sinscal simulate` and `sinscal calibrate` of the short plan: the
    folder with imu.csv, truth.json, plan.toml and calibration.json."""
    d = tmp_path_factory.mktemp("run")
    cli("simulate", "--plan", short_plan_path, "--unit", "nav", "--seed", SEED, "--out", d)
    cli("calibrate", "--plan", d / "plan.toml", "--imu", d / "imu.csv", "--prior", "nav", "--out", d)
    return d


@pytest.fixture(scope="session")
def cli_run31(cli, short_plan_path, tmp_path_factory):
    """The same run with the 31-parameter model (nav-31: the 27, the
    accelerometer quadratic terms and the time offset)."""
    d = tmp_path_factory.mktemp("run31")
    cli("simulate", "--plan", short_plan_path, "--unit", "nav-31", "--seed", SEED, "--out", d)
    cli("calibrate", "--plan", d / "plan.toml", "--imu", d / "imu.csv", "--prior", "nav-31", "--out", d)
    return d
