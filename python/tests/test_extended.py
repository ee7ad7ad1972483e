"""The extended error model from Python: the presets and unit files with
`terms`, and results (truth, estimates, σ, correlations, analysis) of 31
and 46 parameters, against the command line and against physics."""

import json

import numpy as np
import pytest

import sinscal
from conftest import SEED, SHORT_PLAN


def names(n):
    return [p for p, _ in sinscal.parameters(n)]


def test_term_sets_nest():
    """The sets are prefixes of one order (a parameter's index is the same
    in every set), the 27 first."""
    assert sinscal.TERM_SETS == (27, 31, 46)
    full = names(46)
    assert len(full) == len(set(full)) == 46
    assert names(27) == sinscal.NAMES == full[:27]
    assert names(31) == full[:31] and full[27:31] == ["k2_x", "k2_y", "k2_z", "tau_ga"]
    assert sinscal.EXTENDED_PARAMETERS == sinscal.parameters(46)
    assert dict(sinscal.EXTENDED_PARAMETERS)["tau_ga"] == "s"
    with pytest.raises(ValueError, match=r"argument 'terms': 30 is not a term set: expected 27, 31 or 46"):
        sinscal.parameters(30)


@pytest.mark.parametrize(
    "preset, n, groups",
    [
        ("nav", 27, []),
        ("nav-31", 31, ["k2", "tau_ga"]),
        ("nav-46", 46, ["k2", "tau_ga", "as", "asg", "gs"]),
        ("mems-31", 31, ["k2", "tau_ga"]),
        ("mems-46", 46, ["k2", "tau_ga", "as", "asg", "gs"]),
    ],
)
def test_presets(preset, n, groups):
    assert preset in sinscal.Unit.presets()
    u = sinscal.load_unit(preset)
    assert u.terms == n and u.extended_groups == groups
    assert u.parameters == names(n) == list(u.prior_sigma)
    assert all(v > 0 for v in u.prior_sigma.values())
    assert sinscal.parameters(u) == sinscal.parameters(n)
    # The extended presets keep the base preset's 27 priors.
    base = sinscal.load_unit(preset.split("-")[0]).prior_sigma
    assert all(u.prior_sigma[k] == v for k, v in base.items())


def test_unit_file_terms():
    """A unit file's `terms` selects the set (any order); the extended
    priors come from the base preset's table, as the nav-31 preset's."""
    u = sinscal.load_unit('preset = "nav"\nterms = ["tau_ga", "k2"]\n')
    assert u.terms == 31 and u.prior_sigma == sinscal.load_unit("nav-31").prior_sigma
    u = sinscal.load_unit('preset = "mems"\nterms = ["gs", "asg", "as", "tau_ga", "k2"]\n')
    assert u.terms == 46 and u.prior_sigma == sinscal.load_unit("mems-46").prior_sigma
    assert sinscal.load_unit('preset = "nav-46"\nterms = []\n').terms == 27


def test_unit_file_terms_errors_name_the_field(tmp_path):
    with pytest.raises(sinscal.SinscalError, match=r"<string>.*terms\[0\]"):
        sinscal.load_unit('terms = ["k3"]\n')
    with pytest.raises(sinscal.SinscalError, match=r"<string>.*'terms'"):
        sinscal.load_unit('terms = ["k2"]\n')
    f = tmp_path / "unit.toml"
    f.write_text('terms = []\n[prior]\nk2 = "10 ug/g^2"\n')
    with pytest.raises(sinscal.SinscalError, match=str(f) + r".*prior\.k2"):
        sinscal.load_unit(f)


def params(doc):
    return {p["name"]: (p["estimate"], p["sigma"], p["prior_sigma"]) for p in doc["parameters"]}


def test_simulate_31_matches_cli(cli_run31):
    sim = sinscal.simulate(SHORT_PLAN, "nav-31", SEED)
    truth = json.loads((cli_run31 / "truth.json").read_text())
    assert sim.truth_file == truth
    assert list(sim.truth) == names(31)
    data = np.loadtxt(cli_run31 / "imu.csv", delimiter=",", skiprows=1)
    assert np.array_equal(data[:, 0], sim.t)
    assert np.array_equal(data[:, 1:4], sim.dtheta)
    assert np.array_equal(data[:, 4:7], sim.dv)


def test_calibrate_31_matches_cli(cli_run31):
    """calibration.json of 31 parameters through Python is the command
    line's, from the file and from arrays (then only the log's name
    differs); its correlation is 31 x 31."""
    cli_doc = json.loads((cli_run31 / "calibration.json").read_text())
    cal = sinscal.calibrate(cli_run31 / "plan.toml", str(cli_run31 / "imu.csv"), "nav-31")
    assert cal.to_dict() == cli_doc
    assert cal.terms == 31 and cal.names == names(31)
    c = cal.correlation
    assert c.shape == (31, 31) and np.allclose(np.diag(c), 1.0) and np.allclose(c, c.T, rtol=0, atol=1e-12)
    data = np.loadtxt(cli_run31 / "imu.csv", delimiter=",", skiprows=1)
    arrays = sinscal.calibrate(cli_run31 / "plan.toml", (data[:, 0], data[:, 1:4], data[:, 4:7]), "nav-31")
    doc = arrays.to_dict()
    doc["log"] = cli_doc["log"]
    assert doc == cli_doc
    try:
        import pandas  # noqa: F401
    except ImportError:
        return
    assert list(cal.to_dataframe().index) == names(31)


def test_apply_31_matches_cli(cli, cli_run31, tmp_path):
    """Compensation inverts the extended terms too, as `sinscal apply`."""
    out = tmp_path / "comp.csv"
    cal = cli_run31 / "calibration.json"
    cli("apply", "--calibration", cal, "--imu", cli_run31 / "imu.csv", "--out", out)
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    comp = sinscal.apply(cal, cli_run31 / "imu.csv")
    assert np.array_equal(data[:, 0], comp.t)
    assert np.array_equal(data[:, 1:4], comp.dtheta)
    assert np.array_equal(data[:, 4:7], comp.dv)


def test_analyze_46_matches_cli(cli, short_plan_path):
    out = json.loads(cli("analyze", "--plan", short_plan_path, "--prior", "mems-46", "--tau", "10,20", "--json"))
    runs = sinscal.analyze(short_plan_path, "mems-46", tau=[10, 20])
    assert runs == out["runs"]
    assert [r["name"] for r in runs[0]["parameters"]][:46] == names(46)


def test_sigma_history_follows_the_term_set():
    """46 parameters: the σ history has 46 columns, never grows (a Kalman
    filter's σ only shrinks) and ends at or above the final σ (the last
    operation's rests are measured by gravity after its last output
    interval: up to 8 % lower on this short plan)."""
    sim = sinscal.simulate(SHORT_PLAN, "mems-46", 2)
    # The σ history is of one pass, and one pass is outside the envelope
    # of a MEMS prior: the result says so.
    with pytest.warns(UserWarning, match="one pass only"):
        cal = sinscal.calibrate(sim.plan, sim, "mems-46", history_stride=5)
    assert cal.linearization["passes_enough"] is False
    t, sig = cal.sigma_history
    assert cal.terms == 46 and sig.shape == (len(t), 46)
    assert np.all(np.diff(sig, axis=0) <= 1e-12 * sig[:-1])
    assert np.all(sig[-1] >= cal.sigma_array * (1 - 1e-12))
    assert set(cal.estimates) == set(sim.truth) == set(names(46))


NOISE_FREE_31 = 'preset = "nav"\nname = "nav-31 noise-free"\nterms = ["k2", "tau_ga"]\nnoise = false\n'


def test_noise_free_recovery_of_31_parameters_on_the_default_plan():
    """Without noise the estimation error is the prior's part the data
    do not remove: e = P·P0⁻¹·(x̂0 − x), of covariance P·P0⁻¹·P ≤ P, so
    each error is normal with σ at most the posterior σ; the covariance
    analysis predicts that σ (calibrate's σ agree with it within 5 %, the
    library's invariant). 4 σ: about 6e-5 false alarm per parameter."""
    unit = sinscal.load_unit(NOISE_FREE_31)
    assert unit.terms == 31 and not unit.noise
    sim = sinscal.simulate(None, unit, 21)
    assert len(sim.truth) == 31
    predicted = {r["name"]: r["posterior_sigma"] for r in sinscal.analyze(None, unit)[0]["parameters"]}
    cal = sinscal.calibrate(sim.plan, sim, unit)
    assert cal.names == names(31)
    for n in cal.names:
        err = cal.estimates[n] - sim.truth[n]
        assert abs(err) < 4 * predicted[n], (n, err, predicted[n])
        assert abs(cal.sigma[n] / predicted[n] - 1) < 0.05, (n, cal.sigma[n], predicted[n])
    # The extended terms are determined well beyond their prior (the
    # default plan's turns and tilts excite them): at least 5x.
    for n in ("k2_x", "k2_y", "k2_z", "tau_ga"):
        assert predicted[n] < cal.prior_sigma[n] / 5, (n, predicted[n], cal.prior_sigma[n])
