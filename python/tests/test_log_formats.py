"""The log formats from Python (`format` = csv | bin | psins, a log
description with a column map) and the calibration's export, against the
command line on the same files."""

import json
import shutil

import numpy as np
import pytest

import sinscal

# A bench's own CSV: rates in deg/s and g, time in ms, ';' separated.
BENCH_SPEC = """format = "csv"
samples = "rates"
delimiter = ";"
sample_rate_hz = 100.0
time = { column = "time_ms", unit = "ms" }
gyro = { columns = ["wx", "wy", "wz"], unit = "deg/s" }
accel = { columns = ["ax", "ay", "az"], unit = "g" }
"""


@pytest.fixture(scope="module")
def logs(cli, cli_run, tmp_path_factory):
    """The short run's log converted by the command line to PSINS float32,
    the native binary and the bench CSV of BENCH_SPEC."""
    d = tmp_path_factory.mktemp("logs")
    src = cli_run / "imu.csv"
    cli("convert", "--in", src, "--out", d / "imu.psins")
    cli("convert", "--in", src, "--out", d / "imu.bin")
    (d / "bench.toml").write_text(BENCH_SPEC)
    cli("convert", "--in", src, "--out-spec", d / "bench.toml", "--out", d / "bench.csv")
    # A PSINS log as PSINS names it: .bin, without the native magic.
    shutil.copy(d / "imu.psins", d / "psins.bin")
    return d


def cli_calibration(cli, cli_run, tmp_path, imu, *extra):
    cli("calibrate", "--plan", cli_run / "plan.toml", "--imu", imu, "--prior", "nav", "--out", tmp_path, *extra)
    return json.loads((tmp_path / "calibration.json").read_text())


def test_psins_log_calibrates_as_cli(cli, cli_run, logs, tmp_path):
    """A PSINS log (by its name, and stated with format= under another
    name): the command line's calibration.json, the interval the plan's."""
    cli_doc = cli_calibration(cli, cli_run, tmp_path, logs / "imu.psins")
    cal = sinscal.calibrate(cli_run / "plan.toml", logs / "imu.psins", "nav")
    assert cal.to_dict() == cli_doc
    (tmp_path / "b").mkdir()
    cli_doc = cli_calibration(cli, cli_run, tmp_path / "b", logs / "psins.bin", "--format", "psins")
    cal = sinscal.calibrate(cli_run / "plan.toml", logs / "psins.bin", "nav", format="psins")
    assert cal.to_dict() == cli_doc


def test_psins_log_reads_as_float32(logs, cli_run):
    """read_log of the PSINS copy: the CSV's increments rounded to float32
    (what the layout holds), each dt the stated interval."""
    csv = sinscal.read_log(cli_run / "imu.csv")
    ps = sinscal.read_log(logs / "imu.psins", sample_rate_hz=100.0)
    assert len(ps) == len(csv)
    assert np.array_equal(ps.dtheta, csv.dtheta.astype(np.float32).astype(np.float64))
    assert np.array_equal(ps.dv, csv.dv.astype(np.float32).astype(np.float64))
    assert np.all(ps.dt == 0.01)
    # Without a rate the float32 time stamps cannot give the interval.
    with pytest.raises(sinscal.SinscalError, match=r"imu\.psins.*sample rate"):
        sinscal.read_log(logs / "imu.psins")


def test_binary_log_is_the_csv(logs, cli_run):
    csv = sinscal.read_log(cli_run / "imu.csv")
    b = sinscal.read_log(logs / "imu.bin")
    assert np.array_equal(b.t, csv.t) and np.array_equal(b.dtheta, csv.dtheta) and np.array_equal(b.dv, csv.dv)
    assert sinscal.calibrate(cli_run / "plan.toml", logs / "imu.bin", "nav", format="bin").estimates == (
        sinscal.calibrate(cli_run / "plan.toml", cli_run / "imu.csv", "nav").estimates
    )


def test_log_description_calibrates_as_cli(cli, cli_run, logs, tmp_path):
    """The bench CSV through its description (log_spec=, and found beside
    the log as <log>.toml): the command line's numbers."""
    cli_doc = cli_calibration(cli, cli_run, tmp_path, logs / "bench.csv", "--log-spec", logs / "bench.toml")
    cal = sinscal.calibrate(cli_run / "plan.toml", logs / "bench.csv", "nav", log_spec=logs / "bench.toml")
    assert cal.to_dict() == cli_doc
    beside = tmp_path / "beside"
    beside.mkdir()
    shutil.copy(logs / "bench.csv", beside / "bench.csv")
    shutil.copy(logs / "bench.toml", beside / "bench.csv.toml")
    again = sinscal.calibrate(cli_run / "plan.toml", beside / "bench.csv", "nav")
    assert again.estimates == cal.estimates and again.sigma == cal.sigma
    # Read back, rates × dt are the increments. The reader's dt is a
    # difference of time stamps in ms, so it carries their rounding: up to
    # an ulp of the last time, eps·t_max, against dt; 4x for the rounding
    # of the rates and units on top.
    log = sinscal.read_log(logs / "bench.csv", log_spec=logs / "bench.toml")
    csv = sinscal.read_log(cli_run / "imu.csv")
    rtol = 4 * np.finfo(np.float64).eps * csv.t[-1] / np.min(csv.dt)
    assert rtol < 1e-11
    assert np.allclose(log.dtheta, csv.dtheta, rtol=rtol, atol=0)
    assert np.allclose(log.dv, csv.dv, rtol=rtol, atol=0)
    assert np.allclose(log.dt, csv.dt, rtol=rtol, atol=0)


def test_navigate_and_apply_read_formats_as_cli(cli, cli_run, logs, tmp_path):
    out = tmp_path / "comp.csv"
    cal = cli_run / "calibration.json"
    cli("apply", "--calibration", cal, "--imu", logs / "bench.csv", "--log-spec", logs / "bench.toml", "--out", out)
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    comp = sinscal.apply(cal, logs / "bench.csv", log_spec=logs / "bench.toml")
    assert np.array_equal(data[:, 0], comp.t)
    assert np.array_equal(data[:, 1:4], comp.dtheta) and np.array_equal(data[:, 4:7], comp.dv)
    nav_out = tmp_path / "nav.csv"
    cli("navigate", "--plan", cli_run / "plan.toml", "--imu", logs / "psins.bin", "--format", "psins", "--out", nav_out)
    data = np.loadtxt(nav_out, delimiter=",", skiprows=1)
    nav = sinscal.navigate(cli_run / "plan.toml", logs / "psins.bin", format="psins")
    assert np.array_equal(data[:, 2], nav["v_e"]) and np.array_equal(data[:, 3], nav["v_n"])


def test_log_argument_errors(cli_run, logs, tmp_path):
    plan = cli_run / "plan.toml"
    with pytest.raises(ValueError, match=r"argument 'format': 'xls' is not a log format: expected csv, bin or psins"):
        sinscal.calibrate(plan, cli_run / "imu.csv", "nav", format="xls")
    sim = sinscal.read_log(cli_run / "imu.csv")
    with pytest.raises(ValueError, match=r"argument 'format': describes a log file"):
        sinscal.calibrate(plan, sim, "nav", format="csv")
    # The description says csv; psins asked for: the field is named.
    with pytest.raises(sinscal.SinscalError, match=r"bench\.toml.*'format'.*says csv.*psins"):
        sinscal.read_log(logs / "bench.csv", log_spec=logs / "bench.toml", format="psins")
    bad = tmp_path / "bad.toml"
    bad.write_text(BENCH_SPEC.replace('unit = "deg/s"', 'unit = "dps"'))
    with pytest.raises(sinscal.SinscalError, match=r"bad\.toml.*'gyro\.unit'.*dps"):
        sinscal.calibrate(plan, logs / "bench.csv", "nav", log_spec=bad)
    # A wrong unit that parses: the units check at rest names the field.
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(BENCH_SPEC.replace('unit = "g"', 'unit = "m/s^2"'))
    with pytest.raises(sinscal.SinscalError, match=r"bench\.csv.*wrong\.toml.*'accel\.unit'"):
        sinscal.read_log(logs / "bench.csv", log_spec=wrong)
    # The native binary magic under another stated format is refused.
    with pytest.raises(sinscal.SinscalError, match=r"imu\.bin.*magic"):
        sinscal.read_log(logs / "imu.bin", format="psins", sample_rate_hz=100.0)


@pytest.mark.parametrize("fmt, name", [("json", "export.json"), ("yaml", "export.yaml"), ("psins", "export.m")])
@pytest.mark.parametrize("run", ["cli_run", "cli_run31"])
def test_export_matches_cli(cli, request, tmp_path, fmt, name, run):
    """`export` of 27 and 31 parameters: the command line's file, byte for
    byte, whether the format is named or taken from the extension."""
    d = request.getfixturevalue(run)
    cal = d / "calibration.json"
    cli("export", "--calibration", cal, "--out", tmp_path / name)
    # Bytes, not read_text(): the PSINS text has CRLF line ends.
    want = (tmp_path / name).read_bytes().decode()
    assert sinscal.export(str(cal), fmt) == want
    out = tmp_path / "py" / name
    out.parent.mkdir()
    assert sinscal.export(str(cal), path=out) == want
    assert out.read_bytes().decode() == want
    if run == "cli_run31" and fmt != "psins":
        assert "k2" in want.lower() or "quadratic" in want.lower()


def test_export_errors(cli_run, tmp_path):
    cal = sinscal.read_calibration(cli_run / "calibration.json")
    assert cal.export("yaml") == sinscal.export(cal, "yaml")
    with pytest.raises(ValueError, match=r"argument 'format': 'xml' is not an export format"):
        cal.export("xml")
    with pytest.raises(ValueError, match=r"argument 'path'.*\.json, \.yaml, \.yml or \.m"):
        sinscal.export(cal, path=tmp_path / "x.txt")
    d = cal.to_dict()
    for p in d["parameters"]:
        # Row x of the gyros' I + diag(s) + Γ zero: singular.
        if p["name"] == "s_gx":
            p["estimate"] = -1.0
        if p["name"] in ("gamma_g_xy", "gamma_g_xz"):
            p["estimate"] = 0.0
    # A scale factor of −1 is 10 000 prior σ: refused as the command line
    # refuses it, unless forced; forced, the singular matrix is the error.
    for call in (lambda **k: sinscal.export(d, "json", **k), lambda **k: sinscal.apply(d, cli_run / "imu.csv", **k)):
        with pytest.raises(sinscal.SinscalError, match=r"beyond 10 prior σ.*s_gx = -1e0 .* times its prior σ.*force=True"):
            call()
    with pytest.warns(UserWarning, match=r"force=True: .*s_gx"):
        with pytest.raises(sinscal.SinscalError, match=r"cannot export it.*gyro.*singular"):
            sinscal.export(d, "json", force=True)
    with pytest.warns(UserWarning, match=r"force=True: .*s_gx"):
        with pytest.raises(sinscal.SinscalError, match=r"cannot compensate with it.*singular"):
            sinscal.apply(d, cli_run / "imu.csv", force=True)


def test_noise_of_a_psins_log_matches_cli(cli, cli_run, logs):
    """The Allan deviation of the rests of the PSINS copy (the interval the
    plan's): the command line's document."""
    imu = str(logs / "imu.psins")
    out = json.loads(cli("noise", "--imu", imu, "--plan", cli_run / "plan.toml", "--json"))
    doc = sinscal.noise(imu, cli_run / "plan.toml")
    for s in doc["sensors"]:
        for k in ("tau", "adev", "adev_lo", "adev_hi", "edf"):
            s[k] = s[k].tolist()
    assert doc == out
