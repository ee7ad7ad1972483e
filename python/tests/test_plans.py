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


# The general form in small: an Euler attitude, a body-axis turn, a
# smooth (raised-cosine) turn about a body vector, then a bench-axis turn.
GENERAL_PLAN = """name = "general"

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
attitude = { pitch_deg = 10.0, roll_deg = 0.0, yaw_deg = 30.0 }
[[operation.step]]
turn = { axis = "+z", angle_deg = 90.0, duration_s = 9.0 }
rest_s = 5.0
[[operation.step]]
turn = { axis = [0.0, 0.6, 0.8], frame = "body", angle_deg = -90.0, profile = "smooth" }
rest_s = 5.0
[[operation.step]]
turn = { axis = "N", angle_deg = 45.0 }
rest_s = 10.0
"""


def test_general_plan_steps():
    p = sinscal.load_plan(GENERAL_PLAN)
    s = p.steps[0]
    assert [x["frame"] for x in s] == ["body", "body", "enu"]
    assert [x["shape"] for x in s] == ["trapezoid", "raised-cosine", "trapezoid"]
    assert [x["angle_deg"] for x in s] == pytest.approx([90.0, -90.0, 45.0], abs=1e-12)
    assert s[1]["axis"] == pytest.approx([0.0, 0.6, 0.8], abs=1e-12)
    assert s[2]["enu_axis"] == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    assert s[0]["duration_s"] == pytest.approx(9.0, abs=1e-12)
    # A misspelt profile: the library's message names the field.
    with pytest.raises(sinscal.SinscalError, match=r"<string>.*profile"):
        sinscal.load_plan(GENERAL_PLAN.replace('"smooth"', '"smoothed"'))


def test_error_free_unit_navigates_the_general_plan_at_rest():
    """The ideal unit without noise through body-axis, smooth and bench
    turns: what velocity error remains is the strapdown algorithm's
    discretization residual, which falls as h² (halving the sample
    interval quarters it: the ratio within 3.5..4.5), and at the default
    plan's 400 Hz it is below the library's 1e-5 m/s invariant for an
    error-free run."""

    def worst(rate):
        text = GENERAL_PLAN.replace("sample_rate_hz = 100.0", f"sample_rate_hz = {rate}")
        sim = sinscal.simulate(text, "ideal", 0)
        nav = sinscal.navigate(sim.plan, sim)
        return max(np.max(np.abs(nav["v_e"])), np.max(np.abs(nav["v_n"])))

    e100, e200, e400 = worst(100.0), worst(200.0), worst(400.0)
    assert 3.5 < e100 / e200 < 4.5 and 3.5 < e200 / e400 < 4.5, (e100, e200, e400)
    assert e400 < 1e-5, e400


def test_general_plan_calibrates_as_cli(cli, tmp_path):
    plan = tmp_path / "general.toml"
    plan.write_text(GENERAL_PLAN)
    cli("simulate", "--plan", plan, "--unit", "nav-46", "--seed", 8, "--out", tmp_path)
    cli("calibrate", "--plan", tmp_path / "plan.toml", "--imu", tmp_path / "imu.csv", "--prior", "nav-46", "--out", tmp_path)
    cli_doc = json.loads((tmp_path / "calibration.json").read_text())
    sim = sinscal.simulate(plan, "nav-46", 8)
    cal = sinscal.calibrate(sim.plan, (sim.t, sim.dtheta, sim.dv), "nav-46")
    doc = cal.to_dict()
    doc["log"] = cli_doc["log"]
    assert doc == cli_doc and cal.terms == 46
