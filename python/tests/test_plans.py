"""The general plans from Python: multi-step operations with turns about
the unit's own axes (plans/multiposition-19.toml), loaded, analysed,
simulated and calibrated as the command line does."""

import json

import numpy as np
import pytest

import sinscal
from conftest import ROOT

PLAN19 = ROOT / "plans" / "multiposition-19.toml"
SEED19 = 4


def test_multiposition_plan_structure():
    """What the file says: one operation of 18 body-axis turns of 90° in
    9 s, a 90 s rest after the first and 40 s after the others."""
    p = sinscal.load_plan(PLAN19)
    assert p.name == "multiposition-19" and p.reference_on_axes
    assert len(p.operations) == 1
    steps = p.steps[0]
    assert len(steps) == 18
    assert all(s["frame"] == "body" for s in steps)
    assert all(abs(abs(s["angle_deg"]) - 90.0) < 1e-12 for s in steps)
    assert all(abs(s["duration_s"] - 9.0) < 1e-12 for s in steps)
    assert [s["rest_s"] for s in steps] == [90.0] + [40.0] * 17
    # A body-axis turn's ENU axis is a unit vector (the axis carried by
    # the attitude at the turn's start); the first turn is about +y of a
    # level unit with x East, y North: North.
    for s in steps:
        assert abs(np.linalg.norm(s["enu_axis"]) - 1.0) < 1e-12
    assert np.allclose(steps[0]["enu_axis"], [0.0, 1.0, 0.0], atol=1e-12)
    # The default plan: 14 operations of one turn each, about bench axes.
    d = sinscal.load_plan(None)
    assert [len(s) for s in d.steps] == [1] * 14 and d.steps[0][0]["frame"] == "enu"


def test_analyze_multiposition_matches_cli(cli):
    out = json.loads(cli("analyze", "--plan", PLAN19, "--prior", "nav-31", "--json"))
    runs = sinscal.analyze(PLAN19, "nav-31")
    assert runs == out["runs"]
    assert len(runs[0]["parameters"]) >= 31


@pytest.fixture(scope="module")
def cli_run19(cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("run19")
    cli("simulate", "--plan", PLAN19, "--unit", "nav-31", "--seed", SEED19, "--out", d)
    cli("calibrate", "--plan", d / "plan.toml", "--imu", d / "imu.csv", "--prior", "nav-31", "--out", d)
    return d


def test_simulate_multiposition_matches_cli(cli_run19):
    sim = sinscal.simulate(PLAN19, "nav-31", SEED19)
    assert sim.truth_file == json.loads((cli_run19 / "truth.json").read_text())
    assert sim.plan.to_toml() == (cli_run19 / "plan.toml").read_text()
    data = np.loadtxt(cli_run19 / "imu.csv", delimiter=",", skiprows=1)
    assert np.array_equal(data[:, 0], sim.t)
    assert np.array_equal(data[:, 1:4], sim.dtheta)
    assert np.array_equal(data[:, 4:7], sim.dv)


def test_calibrate_multiposition_matches_cli_and_truth(cli_run19):
    """calibration.json of the 19-position run through Python is the
    command line's; the estimates lie within 5 σ of the truth (31
    parameters at about 6e-7 false alarm each)."""
    cli_doc = json.loads((cli_run19 / "calibration.json").read_text())
    cal = sinscal.calibrate(cli_run19 / "plan.toml", str(cli_run19 / "imu.csv"), "nav-31")
    assert cal.to_dict() == cli_doc
    truth = json.loads((cli_run19 / "truth.json").read_text())
    for p in truth["parameters"]:
        n = p["name"]
        assert abs(cal.estimates[n] - p["value"]) < 5 * cal.sigma[n], n
