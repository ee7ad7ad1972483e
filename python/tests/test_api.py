"""The package's own surface: version, plans and units, result objects."""

import json
import re

import numpy as np
import pytest

import sinscal
from conftest import ROOT, SHORT_PLAN, SMALL_BENCH


def test_version_is_the_workspace_version():
    text = (ROOT / "Cargo.toml").read_text()
    version = re.search(r'\[workspace\.package\][^\[]*?version = "([^"]+)"', text).group(1)
    assert sinscal.__version__ == version
    assert sinscal.TOOL == f"sinscal {version}"


def test_parameters():
    assert len(sinscal.NAMES) == 27 and len(set(sinscal.NAMES)) == 27
    assert sinscal.PARAMETERS[0] == ("b_ax", "m/s^2")


def test_plans_and_units(tmp_path):
    p = sinscal.load_plan(SHORT_PLAN)
    assert p.name == "short" and p.sample_rate_hz == 100.0 and len(p.operations) == 2
    assert not p.has_times
    f = tmp_path / "short.toml"
    f.write_text(SHORT_PLAN)
    assert sinscal.load_plan(f).to_toml() == p.to_toml()
    assert len(sinscal.load_plan(None).operations) == 14
    u = sinscal.load_unit("nav")
    assert u.name == "nav" and set(u.prior_sigma) == set(sinscal.NAMES)
    assert all(v > 0 for v in u.prior_sigma.values())
    assert "mems" in sinscal.Unit.presets()


def test_truth_follows_the_seed():
    a = sinscal.simulate(SHORT_PLAN, "nav", 3)
    b = sinscal.simulate(SHORT_PLAN, "nav", 3)
    c = sinscal.simulate(SHORT_PLAN, "nav", 4)
    assert a.truth == b.truth and np.array_equal(a.dv, b.dv)
    assert a.truth != c.truth
    assert a.plan.has_times
    # dt is the simulator's interval 1/rate.
    assert np.allclose(a.dt, 0.01, rtol=0, atol=1e-15)
    assert a.dtheta.shape == (len(a), 3) and a.dtheta.dtype == np.float64


def test_calibration_recovers_truth_and_sigma_history():
    """A navigation-grade unit on the short plan: the estimates lie within
    5 of their σ of the truth (a 27-parameter check at about 1e-4 false
    alarm each), σ never exceeds the prior, and the σ history ends at the
    final σ and does not grow (a Kalman filter's σ only shrinks)."""
    sim = sinscal.simulate(SHORT_PLAN, "nav", 11)
    cal = sinscal.calibrate(sim.plan, sim, "nav", history_stride=5)
    for n in sinscal.NAMES:
        assert abs(cal.estimates[n] - sim.truth[n]) < 5 * cal.sigma[n], n
        assert cal.sigma[n] <= cal.prior_sigma[n] * (1 + 1e-12), n
    t, sig = cal.sigma_history
    assert sig.shape == (len(t), 27) and np.all(np.diff(t) > 0)
    assert np.all(np.diff(sig, axis=0) <= 1e-12 * sig[:-1])
    # The last record is up to stride - 1 output intervals before the end:
    # at or above the final σ, and close to it.
    final = sinscal.calibrate(sim.plan, sim, "nav").sigma_array
    assert np.all(sig[-1] >= final * (1 - 1e-12))
    assert np.allclose(sig[-1], final, rtol=1e-3, atol=0)
    c = cal.correlation
    assert c.shape == (27, 27) and np.allclose(np.diag(c), 1.0) and np.allclose(c, c.T)


def test_to_dict_round_trip(tmp_path):
    sim = sinscal.simulate(SHORT_PLAN, "nav", 2)
    cal = sinscal.calibrate(sim.plan, sim, "nav")
    d = cal.to_dict()
    assert d["schema"] and [p["name"] for p in d["parameters"]] == sinscal.NAMES
    out = tmp_path / "calibration.json"
    cal.write(out)
    again = sinscal.read_calibration(out)
    assert again.to_dict() == d
    d["parameters"][0]["estimate"] = 123.0
    assert cal.to_dict()["parameters"][0]["estimate"] != 123.0  # a copy
    assert json.loads(cal.to_json()) == cal.to_dict()


def test_dataframes():
    pd = pytest.importorskip("pandas")
    sim = sinscal.simulate(SHORT_PLAN, "nav", 2)
    df = sinscal.simulate(SHORT_PLAN, "nav", 2, dataframe=True)
    assert list(df.columns) == list(sinscal.LOG_COLUMNS) + ["dt"]
    assert df.attrs["truth"] == sim.truth
    assert np.array_equal(df[["dv_x", "dv_y", "dv_z"]].to_numpy(), sim.dv)
    cal_df = sinscal.calibrate(sim.plan, df, "nav")
    cal = sinscal.calibrate(sim.plan, sim, "nav")
    assert params_equal(cal_df, cal)
    table = cal.to_dataframe()
    assert list(table.index) == sinscal.NAMES
    assert table.loc["b_gz", "sigma"] == cal.sigma["b_gz"]
    nav = sinscal.navigate(sim.plan, sim, dataframe=True)
    assert isinstance(nav, pd.DataFrame) and list(nav.columns)[:2] == ["t", "op"]


def params_equal(a, b):
    return a.estimates == b.estimates and a.sigma == b.sigma


def test_navigation_of_an_error_free_unit_stays_at_rest():
    """The ideal unit without noise: the velocity error stays below 1e-5 m/s
    (the library's own invariant for an error-free run)."""
    sim = sinscal.simulate(SHORT_PLAN, "ideal", 0)
    nav = sinscal.navigate(sim.plan, sim)
    assert set(np.unique(nav["op"])) == {1, 2}
    assert np.max(np.abs(nav["v_e"])) < 1e-5 and np.max(np.abs(nav["v_n"])) < 1e-5
    assert np.allclose(np.linalg.norm(nav["q"], axis=1), 1.0)


def test_apply_with_the_truth_removes_the_errors():
    """Compensating with the true parameters gives the error-free unit's
    increments: close to the ideal unit's log of the same seed (noise and
    vibration come from the same streams and stay)."""
    sim = sinscal.simulate(SHORT_PLAN, "nav", 9)
    d = sinscal.calibrate(sim.plan, sim, "nav").to_dict()
    for p in d["parameters"]:
        p["estimate"] = sim.truth[p["name"]]
    comp = sinscal.apply(d, sim)
    raw_err = np.max(np.abs(sim.dv - comp.dv))
    assert raw_err > 0
    # Compensated with the truth, the estimate from the compensated log is
    # near zero in units of σ.
    again = sinscal.calibrate(sim.plan, comp, "nav")
    z = np.abs(again.estimate_array) / again.sigma_array
    assert np.max(z) < 5, z


def test_analyze():
    runs = sinscal.analyze(SHORT_PLAN, "nav", tau=15)
    assert len(runs) == 1 and runs[0]["tau"] == 15
    rows = runs[0]["parameters"]
    assert [r["name"] for r in rows][:27] == sinscal.NAMES
    assert all(r["posterior_sigma"] <= r["prior_sigma"] * (1 + 1e-12) for r in rows)


def test_array_layouts_give_the_same_numbers():
    """C-contiguous arrays are read in place, other layouts copied once:
    Fortran order, strided views and separate columns give equal results."""
    sim = sinscal.simulate(SHORT_PLAN, "nav", 4)
    ref = sinscal.calibrate(sim.plan, (sim.t, sim.dtheta, sim.dv), "nav")
    wide = np.zeros((len(sim), 6))
    wide[:, ::2] = sim.dv
    layouts = [
        (sim.t, np.asfortranarray(sim.dtheta), sim.dv),
        (sim.t, sim.dtheta, wide[:, ::2]),
        (sim.t, [sim.dtheta[:, j] for j in range(3)], [sim.dv[:, j].copy() for j in range(3)]),
    ]
    for imu in layouts:
        assert params_equal(sinscal.calibrate(sim.plan, imu, "nav"), ref)


def test_noise_recovers_white_noise_density():
    """White rate noise of density N (rad/√s, m/s/√s) has σ(τ) = N/√τ: the
    fitted white term is N. With 1e5 samples the Allan deviation at the
    shortest τ is known to about 1/√(1e5) = 0.3 %; 3 % leaves a margin of
    about ten of that."""
    rng = np.random.default_rng(1)
    n, dt, arw, vrw = 100_000, 0.01, 1e-5, 1e-4
    t = (np.arange(n) + 1) * dt
    dtheta = arw * np.sqrt(dt) * rng.standard_normal((n, 3))
    dv = vrw * np.sqrt(dt) * rng.standard_normal((n, 3))
    dv[:, 2] += 9.8 * dt  # at rest, z up
    report = sinscal.noise((t, dtheta, dv))
    assert [s["name"] for s in report["sensors"]][:1] == ["gyro_x"] and len(report["sensors"]) == 6
    for s in report["sensors"]:
        want = arw if s["kind"] == "gyro" else vrw
        white = s["fit"]["terms"]["white"]
        assert abs(white["value"] - want) < 0.03 * want, (s["name"], white)
        assert np.all(s["adev_lo"] <= s["adev"]) and np.all(s["adev"] <= s["adev_hi"])


def test_innovation_statistics_of_clean_data():
    """Simulated data match the filter's model: per operation and overall
    the NIS is χ² with dof degrees of freedom, so NIS/dof is near 1 (its σ
    is √(2/dof), about 0.1 here; 0.5..2 is far outside chance)."""
    sim = sinscal.simulate(SHORT_PLAN, "nav", 6)
    inn = sinscal.calibrate(sim.plan, sim, "nav").innovation
    assert [o["op"] for o in inn["per_operation"]] == [1, 2]
    overall = inn["test"]["overall"]
    assert overall["dof"] > 100
    assert 0.5 < overall["nis"] / overall["dof"] < 2.0
    assert overall["lower"] < overall["dof"] < overall["upper"]


def test_design_returns_a_plan_whose_analysis_is_the_reported_accuracy():
    """The designed plan fits the budget, and an independent covariance
    analysis of it gives the σ design.json reports (to 1e-9: the same
    exact analysis, not the designer's information sum)."""
    out = sinscal.design("nav", bench=SMALL_BENCH, budget_s=3000.0, exclude=["s_a"], max_vs_default=0.0)
    doc = out["design"]
    assert doc["budget_s"] == 3000.0
    assert 0 < doc["plan_duration_s"] <= 3000.0
    runs = sinscal.analyze(out["plan"], "nav")
    by_name = {p["name"]: p["posterior_sigma"] for p in runs[0]["parameters"]}
    for p in doc["parameters"]:
        assert abs(p["posterior_sigma"] - by_name[p["name"]]) <= 1e-9 * by_name[p["name"]], p["name"]
    with pytest.raises(ValueError, match="objective"):
        sinscal.design("nav", bench=SMALL_BENCH, objective="best")


def test_a_failed_self_check_is_recorded_and_strict_raises():
    """One sample with 2 mm/s too much Δv (20 times the vibration σ of
    0.1 mm/s) 35 s into the first operation (alignment 30 s at 100 Hz)
    fails the innovation test: a warning, ``checks_passed`` False and the
    failure in calibration.json; with ``strict=True`` :class:`SelfCheckFailed`
    carrying the result. The clean run passes."""
    sim = sinscal.simulate(SHORT_PLAN, "nav", 5)
    clean = sinscal.calibrate(sim.plan, sim, "nav", strict=True)
    assert clean.checks_passed is True and clean.failed_checks == []
    dv = sim.dv.copy()
    dv[3500, 0] += 2e-3
    spiked = (sim.t, sim.dtheta, dv, sim.dt)
    with pytest.warns(UserWarning, match="the innovation test failed"):
        cal = sinscal.calibrate(sim.plan, spiked, "nav")
    assert cal.checks_passed is False
    assert [c["check"] for c in cal.failed_checks] == ["innovation_test"]
    assert cal.to_dict()["self_check"]["passed"] is False
    with pytest.warns(UserWarning), pytest.raises(sinscal.SelfCheckFailed) as err:
        sinscal.calibrate(sim.plan, spiked, "nav", strict=True)
    assert err.value.failed[0]["check"] == "innovation_test"
    assert isinstance(err.value, sinscal.SinscalError)
