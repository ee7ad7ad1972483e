# %% [markdown]
# # Simulate and calibrate a navigation-grade unit from Python
#
# Notebook-style (cells marked `# %%`; runs as a plain script too):
# simulate the 14-operation default plan, calibrate the unit's parameters
# (27, or 31 / 46 with `--unit nav-31`, `nav-46`) with the telescopic
# Kalman filter, compare with the truth, and plot how σ of a few
# parameters falls along the calibration (matplotlib, if installed).
#
#     pip install ./python matplotlib pandas
#     python python/examples/simulate_calibrate.py [--quick] [--unit nav-31] [--out sigma.png]
#
# `--quick` samples at 100 Hz with 120 s alignments (a few seconds instead
# of about a minute at the plan's 400 Hz).

# %%
import argparse
import time

import numpy as np

import sinscal

parser = argparse.ArgumentParser()
parser.add_argument("--quick", action="store_true", help="100 Hz, 120 s alignments")
parser.add_argument("--unit", default="nav", help="preset or unit file (nav, nav-31, nav-46, ...)")
parser.add_argument("--out", default="sigma_convergence.png", help="plot file (needs matplotlib)")
args = parser.parse_args()

plan = sinscal.Plan.default()
if args.quick:
    text = plan.to_toml().replace("sample_rate_hz = 400.0", "sample_rate_hz = 100.0")
    text = text.replace("align_s = 300.0", "align_s = 120.0")
    plan = sinscal.load_plan(text)
print(plan)

# %% Simulate: arrays t (s), dtheta (N, 3) rad, dv (N, 3) m/s, and the truth.
t0 = time.perf_counter()
sim = sinscal.simulate(plan, unit=args.unit, seed=42)
print(f"{len(sim)} samples simulated in {time.perf_counter() - t0:.1f} s")

# %% Calibrate from the arrays, recording σ every 10 output intervals.
t0 = time.perf_counter()
cal = sinscal.calibrate(plan=sim.plan, imu=sim, prior=args.unit, history_stride=10)
names = cal.names  # the unit's parameters: 27, 31 or 46
print(f"calibrated in {time.perf_counter() - t0:.1f} s")

# %% Estimates against the truth, in units of σ (z should look N(0, 1)).
z = np.array([(cal.estimates[n] - sim.truth[n]) / cal.sigma[n] for n in names])
print(f"normalized errors: mean {z.mean():+.2f}, rms {np.sqrt(np.mean(z**2)):.2f}, max |z| {np.abs(z).max():.2f}")
try:
    table = cal.to_dataframe()
    table["truth"] = [sim.truth[n] for n in table.index]
    table["z"] = z
    print(table[["unit", "truth", "estimate", "sigma", "prior_sigma", "z"]].to_string())
except ImportError:
    for n, zi in zip(names, z):
        print(f"{n:10s} {cal.estimates[n]:+.4e} ± {cal.sigma[n]:.2e} {cal.units[n]:8s} z = {zi:+.2f}")

# %% σ convergence, as a fraction of the prior σ.
t, sigma = cal.sigma_history
prior = np.array([cal.prior_sigma[n] for n in names])
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None
shown = ["b_ax", "s_ax", "rho_xy", "b_gx", "s_gx", "gamma_g_xy"]
shown = [n for n in shown if n in names] or names[:6]
if plt is None:
    print("matplotlib not installed: final σ / prior σ")
    for n in shown:
        print(f"  {n:10s} {sigma[-1, names.index(n)] / cal.prior_sigma[n]:.3g}")
else:
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for n in shown:
        i = names.index(n)
        ax.semilogy(t / 60.0, sigma[:, i] / prior[i], label=n)
    ax.set_xlabel("time since calibration start (min)")
    ax.set_ylabel("posterior σ / prior σ")
    ax.set_title(f"σ convergence, {sim.plan.name}, unit {args.unit} ({cal.terms} parameters)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(ncol=3, fontsize="small")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"plot -> {args.out}")
