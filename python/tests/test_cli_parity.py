"""Python and the command line give the same numbers for the same inputs.

The log files write every float as the shortest decimal that round-trips
(`{:e}` in Rust, parsed exactly by numpy), so the comparisons are exact
(`==` on float64) unless a test says otherwise.
"""

import json

import numpy as np
import pytest

import sinscal
from conftest import SEED, SHORT_PLAN, SMALL_BENCH


def load_csv(path):
    """A log CSV read by numpy, independently of the library's reader."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64, ndmin=2)
    return header, data


def plain(doc):
    """A document with its numpy arrays as lists, as JSON holds them."""
    if isinstance(doc, dict):
        return {k: plain(v) for k, v in doc.items()}
    if isinstance(doc, list):
        return [plain(v) for v in doc]
    if isinstance(doc, np.ndarray):
        return doc.tolist()
    return doc


def params(doc):
    return {p["name"]: (p["estimate"], p["sigma"], p["prior_sigma"]) for p in doc["parameters"]}


def test_simulate_matches_cli(cli_run):
    sim = sinscal.simulate(SHORT_PLAN, "nav", SEED)
    header, data = load_csv(cli_run / "imu.csv")
    assert header == list(sinscal.LOG_COLUMNS)
    assert data.shape == (len(sim), 7)
    assert np.array_equal(data[:, 0], sim.t)
    assert np.array_equal(data[:, 1:4], sim.dtheta)
    assert np.array_equal(data[:, 4:7], sim.dv)
    truth = json.loads((cli_run / "truth.json").read_text())
    assert {p["name"]: p["value"] for p in truth["parameters"]} == sim.truth
    assert sim.truth_file == truth
    assert sim.plan.to_toml() == (cli_run / "plan.toml").read_text()


def test_calibrate_from_path_is_calibration_json(cli_run):
    """The same file through Python: to_dict() is calibration.json itself."""
    cli_doc = json.loads((cli_run / "calibration.json").read_text())
    cal = sinscal.calibrate(plan=cli_run / "plan.toml", imu=str(cli_run / "imu.csv"), prior="nav")
    assert cal.to_dict() == cli_doc
    assert cal.estimates == {k: v[0] for k, v in params(cli_doc).items()}
    assert cal.sigma == {k: v[1] for k, v in params(cli_doc).items()}
    assert np.array_equal(cal.correlation, np.array(cli_doc["correlation"]))


def test_calibrate_from_arrays_matches_cli(cli_run):
    """The log read by numpy and passed as arrays (no dt: derived as the
    file reader derives it) gives the command line's numbers bit for bit."""
    cli_doc = json.loads((cli_run / "calibration.json").read_text())
    _, data = load_csv(cli_run / "imu.csv")
    cal = sinscal.calibrate(
        plan=cli_run / "plan.toml", imu=(data[:, 0], data[:, 1:4], data[:, 4:7]), prior="nav"
    )
    doc = cal.to_dict()
    assert params(doc) == params(cli_doc)
    assert doc["correlation"] == cli_doc["correlation"]
    assert doc["site_gravity_error"] == cli_doc["site_gravity_error"]
    assert doc["weakest"] == cli_doc["weakest"]
    # Only the log's name differs.
    doc["log"] = cli_doc["log"]
    assert doc == cli_doc


def test_calibrate_from_simulation_matches_cli(cli_run):
    """The simulator's arrays are the file's numbers (test above); without
    dt, calibrating them gives the command line's result bit for bit."""
    cli_doc = params(json.loads((cli_run / "calibration.json").read_text()))
    sim = sinscal.simulate(SHORT_PLAN, "nav", SEED)
    cal = sinscal.calibrate(plan=sim.plan, imu=(sim.t, sim.dtheta, sim.dv), prior="nav")
    assert params(cal.to_dict()) == cli_doc
    # (With the simulator's exact dt = 1/rate instead, the inputs differ:
    # the reader's time differences carry the rounding of t.)


def test_calibrate_from_dataframe_matches_cli(cli_run):
    pd = pytest.importorskip("pandas")
    cli_doc = json.loads((cli_run / "calibration.json").read_text())
    # pandas 3 parses floats exactly by default; older ones need round_trip.
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    df = pd.read_csv(cli_run / "imu.csv", **exact)
    cal = sinscal.calibrate(plan=cli_run / "plan.toml", imu=df, prior="nav")
    assert params(cal.to_dict()) == params(cli_doc)
    assert cal.to_dict()["correlation"] == cli_doc["correlation"]


def test_iterated_calibration_matches_cli(cli, cli_run, tmp_path):
    cli(
        "calibrate", "--plan", cli_run / "plan.toml", "--imu", cli_run / "imu.csv",
        "--prior", "nav", "--iterate", "3", "--out", tmp_path,
    )
    cli_doc = json.loads((tmp_path / "calibration.json").read_text())
    _, data = load_csv(cli_run / "imu.csv")
    cal = sinscal.calibrate(cli_run / "plan.toml", (data[:, 0], data[:, 1:4], data[:, 4:7]), "nav", iterate=3)
    assert cal.iterations == cli_doc["iterations"]
    assert params(cal.to_dict()) == params(cli_doc)


def test_analyze_matches_cli(cli, short_plan_path):
    out = json.loads(cli("analyze", "--plan", short_plan_path, "--prior", "nav", "--tau", "10,20", "--json"))
    runs = sinscal.analyze(short_plan_path, "nav", tau=[10, 20])
    assert runs == out["runs"]


def test_analyze_default_tau_matches_cli(cli, short_plan_path):
    out = json.loads(cli("analyze", "--plan", short_plan_path, "--prior", "nav-31", "--json"))
    assert {"runs": sinscal.analyze(short_plan_path, "nav-31")} == out


def test_noise_document_matches_cli(cli, cli_run, tmp_path):
    """One schema: Python's noise document is the command line's, printed
    and written (noise.json, noise-unit.toml), with the plan's vibration
    or a given one."""
    imu, plan = str(cli_run / "imu.csv"), cli_run / "plan.toml"
    out = json.loads(cli("noise", "--imu", imu, "--plan", plan, "--out", tmp_path, "--json"))
    doc = plain(sinscal.noise(imu, plan))
    assert doc == out
    assert json.loads((tmp_path / "noise.json").read_text()) == out
    assert (tmp_path / "noise-unit.toml").read_text() == doc["unit_fragment"]
    assert doc["vibration_sigma_m_s"] == 1e-4
    out = json.loads(cli("noise", "--imu", imu, "--plan", plan, "--vibration-sigma-m-s", "2e-4", "--json"))
    assert plain(sinscal.noise(imu, plan, vibration_sigma_m_s=2e-4)) == out
    assert [s["sensor_quantization"] is None for s in out["sensors"]] == [True] * 3 + [False] * 3


def test_noise_of_a_static_log_matches_cli(cli, tmp_path):
    """Without a plan: the whole log, its interval from the time stamps."""
    rng = np.random.default_rng(3)
    n, dt = 4000, 0.01
    t = (np.arange(n) + 1) * dt
    dtheta = 1e-5 * np.sqrt(dt) * rng.standard_normal((n, 3))
    dv = 1e-4 * np.sqrt(dt) * rng.standard_normal((n, 3))
    dv[:, 2] += 9.8 * dt
    path = tmp_path / "static.csv"
    rows = np.column_stack([t, dtheta, dv])
    np.savetxt(path, rows, delimiter=",", header=",".join(sinscal.LOG_COLUMNS), comments="", fmt="%.17g")
    out = json.loads(cli("noise", "--imu", path, "--json"))
    assert plain(sinscal.noise(str(path))) == out
    assert out["vibration_sigma_m_s"] is None and len(out["segments"]) == 1


def test_design_document_matches_cli(cli, tmp_path):
    bench = tmp_path / "bench.toml"
    bench.write_text(SMALL_BENCH)
    d = tmp_path / "design"
    cli("design", "--unit", "nav", "--bench", bench, "--budget-s", "3000", "--exclude", "s_a",
        "--max-vs-default", "0", "--out", d)
    out = sinscal.design("nav", bench=str(bench), budget_s=3000.0, exclude=["s_a"], max_vs_default=0.0)
    assert out["design"] == json.loads((d / "design.json").read_text())
    assert out["plan"].to_toml() == (d / "plan.toml").read_text()


def test_navigate_matches_cli(cli, cli_run, tmp_path):
    out = tmp_path / "nav.csv"
    cli("navigate", "--plan", cli_run / "plan.toml", "--imu", cli_run / "imu.csv", "--out", out)
    header, data = load_csv(out)
    assert header == ["t", "op", "v_e", "v_n", "x_e", "x_n", "q0", "q1", "q2", "q3"]
    nav = sinscal.navigate(cli_run / "plan.toml", cli_run / "imu.csv")
    assert data.shape[0] == len(nav["t"])
    # t is written with 6 decimals; the rest round-trips exactly.
    assert np.max(np.abs(data[:, 0] - nav["t"])) <= 5e-7
    assert np.array_equal(data[:, 1], nav["op"])
    for j, k in enumerate(["v_e", "v_n", "x_e", "x_n"]):
        assert np.array_equal(data[:, 2 + j], nav[k]), k
    assert np.array_equal(data[:, 6:10], nav["q"])


def test_apply_with_a_plan_matches_cli(cli, cli_run, tmp_path):
    """apply --plan: the size effect's ω̇ from the plan, bit for bit as the
    command line; it differs from the tracked rate's (the two are different
    compensations of the same lever arms)."""
    out = tmp_path / "comp.csv"
    cal, imu, plan = cli_run / "calibration.json", cli_run / "imu.csv", cli_run / "plan.toml"
    cli("apply", "--calibration", cal, "--imu", imu, "--plan", plan, "--out", out)
    _, data = load_csv(out)
    comp = sinscal.apply(cal, imu, plan=plan)
    assert np.array_equal(data[:, 0], comp.t)
    assert np.array_equal(data[:, 1:4], comp.dtheta)
    assert np.array_equal(data[:, 4:7], comp.dv)
    tracked = sinscal.apply(cal, imu)
    assert np.array_equal(tracked.dtheta, comp.dtheta)
    assert not np.array_equal(tracked.dv, comp.dv)


def test_apply_matches_cli(cli, cli_run, tmp_path):
    out = tmp_path / "comp.csv"
    cli("apply", "--calibration", cli_run / "calibration.json", "--imu", cli_run / "imu.csv", "--out", out)
    _, data = load_csv(out)
    for cal in (cli_run / "calibration.json", sinscal.read_calibration(cli_run / "calibration.json")):
        comp = sinscal.apply(cal, cli_run / "imu.csv")
        assert np.array_equal(data[:, 0], comp.t)
        assert np.array_equal(data[:, 1:4], comp.dtheta)
        assert np.array_equal(data[:, 4:7], comp.dv)
