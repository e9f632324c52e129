# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 4. Tuning your weights
#
# The LQR of notebook 2 has its weights from a grid search. This notebook tunes
# a state feedback the other way round, from what the design must achieve, on
# the paper's truck (Table 4) at 10 m/s on a class C road:
#
# 1. the H2 state feedback (an LMI): the smallest RMS body acceleration under
#    RMS bounds on travel, tire load and force;
# 2. its stability margins, and why a margin floor is needed;
# 3. the minimum-RMS design that meets the floor, and what the floor costs;
# 4. both Pareto fronts, comfort against grip, with and without the floor;
# 5. inverse LQR: the weights for which a gain is LQR-optimal;
# 6. a design built from those weights, saved to a design file and reloaded.
#
# Everything here is a stationary (Lyapunov or LMI) computation: no simulation
# until the last cell. Set `SUSPENSION_OCP_FAST=1` for fewer Pareto points.

# %%
import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import suspension_ocp as so
from suspension_ocp.plotting import plot_time_series
from suspension_ocp.studies.design_rules import force_limit

FAST = os.environ.get("SUSPENSION_OCP_FAST", "0") == "1"
SPEED = 10.0  # m/s
ROAD = "C"
PERIOD = 1e-3  # s: the controllers' period
N_PARETO = 5 if FAST else 10
pd.set_option("display.float_format", "{:.5g}".format)
work = tempfile.TemporaryDirectory(prefix="suspension_ocp_nb4_")  # removed at exit
print(f"fast mode: {FAST}")

# %% [markdown]
# ## 4.1 The H2 state feedback
#
# `h2_state_feedback` solves one convex problem (LMIs, cvxpy): the gain
# $u = -Kx$ of least RMS body acceleration on the ISO 8608 road, subject to
# 3-sigma bounds (`RMSBounds.paper`): the travel within the 110 mm limit, the
# dynamic tire load within the static wheel load, the force within the
# actuator's authority. The LMI optimum is an upper bound on the RMS; the
# achieved values come from an independent Lyapunov evaluation.

# %%
truck = so.VehicleParams.paper()
lin = so.quarter_car(truck).linearize()
limit = force_limit(truck, so.ActuatorParams.paper())
bounds = so.RMSBounds.paper(truck, force_authority=limit)
h2 = so.h2_state_feedback(lin, roughness=ROAD, speed=SPEED, bounds=bounds)
print(h2.summary())
for key, bound in h2.bounds.items():
    # each bound holds, to the interior-point solver's tolerance
    assert h2.rms[key] <= bound * (1 + 1e-4), (key, h2.rms[key], bound)
assert h2.rms["body_accel"] <= h2.objective_rms * (1 + 1e-6)
assert np.all(np.linalg.eigvals(lin.A - lin.B @ h2.K).real < 0)

# %% [markdown]
# ## 4.2 Its margins
#
# The H2 optimum spends the whole force budget (the force bound is active) and
# nothing else restrains its gain: at the actuator input, sampled at 1 ms, its
# margins are thin. Its gain on the suspension deflection, about
# $-4.8 \cdot 10^6$ N/m, is a negative spring that cancels most of the steel
# spring $k_s = 5.8 \cdot 10^6$ N/m: the static loop gain is
# $L(0) \approx -0.83$, so 1.6 dB more gain and the body sags away (a real pole
# through $z = 1$). The floor of the CI margin gate, `MarginFloor()`, asks for
# 6 dB of gain either way, 45 deg of phase and 5 ms of delay.

# %%
floor = so.MarginFloor()
h2_margins = so.loop_margins(lin, h2.K, period=PERIOD)
print(h2_margins.summary())
print("below the floor:", "; ".join(floor.violations(h2_margins)) or "nothing")
L0 = (h2.K @ np.linalg.solve(-lin.A, lin.B))[0, 0]  # static loop gain K (-A)^-1 B
print(f"L(0) = {L0:.3f}: the deflection gain cancels "
      f"{-h2.K[0, 0] / truck.suspension_stiffness:.0%} of k_s")

# %% [markdown]
# ## 4.3 A design that meets the floor
#
# `margin_h2_design` minimises the same RMS acceleration under the same RMS
# bounds, with the floor imposed as a disk the input sensitivity
# $S = 1/(1 + L)$ must stay in, $|S - c| \le r$ (gain and phase margins), and a
# bound on the complementary sensitivity weighted by the delay (delay margin).
# Every design it returns is checked again by `loop_margins` and certified by a
# bounded-real LMI at the gain found.

# %%
floored = so.margin_h2_design(lin, roughness=ROAD, speed=SPEED, period=PERIOD,
                              bounds=bounds, floor=floor)
print(floored.summary())
assert floor.met_by(floored.margins), floor.violations(floored.margins)
assert not floored.certificate.guarantee.holds_for(floored.margins)  # [] when every one holds
cost = floored.rms["body_accel"] / h2.rms["body_accel"] - 1.0
print(f"the floor costs {100 * cost:.1f} % of RMS body acceleration")

# %% [markdown]
# The disk in the S-plane, and both designs' sensitivity $S(e^{j\omega T})$
# from 0.1 rad/s to the Nyquist frequency: the H2 design leaves the disk at low
# frequency ($|S(0)| = 1/|1 + L(0)| \approx 6$), the floored one stays inside.

# %%
disk = floor.sensitivity_disk()


def sensitivity(K, omega):
    """S = 1 / (1 + L) of u = -K x at the actuator input, the loop sampled at PERIOD."""
    loop = so.loop_transfer(lin, K, period=PERIOD)
    z = np.exp(1j * omega * PERIOD)
    n = loop.A.shape[0]
    L = np.array([(loop.C @ np.linalg.solve(zk * np.eye(n) - loop.A, loop.B) + loop.D)[0, 0]
                  for zk in z])
    return 1.0 / (1.0 + L)


omega = np.logspace(-1, np.log10(0.999 * np.pi / PERIOD), 1500)
S = {"H2 (no floor)": sensitivity(h2.K, omega), "H2 with the margin floor": sensitivity(
    floored.K, omega)}
outside = {k: float(np.max(np.abs(s - disk.center) - disk.radius)) for k, s in S.items()}
assert outside["H2 with the margin floor"] <= 1e-6 * disk.radius, outside
assert outside["H2 (no floor)"] > 0.0, outside  # the floor is what 4.2 found missing

fig, ax = plt.subplots(figsize=(6, 6), layout="constrained")
theta = np.linspace(0, 2 * np.pi, 400)
ax.fill(disk.center + disk.radius * np.cos(theta), disk.radius * np.sin(theta), color="C2",
        alpha=0.15, label=f"floor: |S - {disk.center:.2f}| <= {disk.radius:.2f}")
for label, s in S.items():
    ax.plot(s.real, s.imag, lw=1.2, label=label)
ax.plot([0], [0], "k+")
ax.set_aspect("equal")
ax.set_xlabel("Re S")
ax.set_ylabel("Im S")
ax.grid(True, alpha=0.3)
ax.legend(fontsize="small", loc="upper left")
title = ax.set_title(r"input sensitivity $S(e^{j\omega T})$, 0.1 rad/s to Nyquist")

# %% [markdown]
# ## 4.4 Pareto fronts: comfort against grip
#
# Sweep the RMS tire-load bound. `pareto_front` gives the free H2 front (one
# LMI per point), `margin_pareto_front` the front of designs meeting the floor
# (warm-started from each neighbour). The floor is one more constraint, so its
# front lies above the free one; both fall as the tire-load bound loosens.

# %%
free = so.pareto_front(lin, roughness=ROAD, speed=SPEED, tire_load_bounds=N_PARETO,
                       bounds=bounds, progress=False)
safe = so.margin_pareto_front(lin, roughness=ROAD, speed=SPEED, period=PERIOD,
                              tire_load_bounds=free.tire_load_bounds, bounds=bounds,
                              floor=floor, progress=False)
for front in (free, safe):
    order = np.argsort(front.tire_load_bounds)
    ok = np.isfinite(front.rms_body_accel[order])
    accel = front.rms_body_accel[order][ok]
    # looser grip bound, no worse comfort (1e-4: the solvers' tolerance)
    assert np.all(np.diff(accel) <= 1e-4 * accel[:-1]), accel
free_at = dict(zip(free.tire_load_bounds, free.rms_body_accel))
paired = np.array([(free_at[b], a) for b, a in zip(safe.tire_load_bounds, safe.rms_body_accel)
                   if np.isfinite(a) and np.isfinite(free_at[b])])
# The floored designs are sampled at 1 ms, the free ones continuous: 1 % covers
# what sampling alone changes at these bandwidths.
assert len(paired) >= 2 and np.all(paired[:, 1] >= 0.99 * paired[:, 0]), paired

fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
for front, label, style in ((free, "H2, no floor", "o-"), (safe, "H2 with the floor", "s-")):
    ax.plot(front.rms_dynamic_tire_load / 1e3, front.rms_body_accel, style, label=label)
ax.plot([], [], " ", label=f"passive: {h2.passive_rms['body_accel']:.2f} m/s$^2$, "
        f"{h2.passive_rms['dynamic_tire_load'] / 1e3:.1f} kN (off the axes)")
ax.set_xlabel("RMS dynamic tire load [kN]")
ax.set_ylabel("RMS body acceleration [m/s$^2$]")
ax.grid(True, alpha=0.3)
ax.legend(fontsize="small")
title = ax.set_title(f"truck, class {ROAD} at {SPEED:g} m/s: the price of the margin floor")
pd.DataFrame({"RMS accel, free [m/s^2]": free_at,
              "RMS accel, floored [m/s^2]": dict(zip(safe.tire_load_bounds,
                                                     safe.rms_body_accel))}
             ).rename_axis("tire-load bound [N]")

# %% [markdown]
# ## 4.5 Inverse LQR: which weights make a gain optimal?
#
# `inverse_lqr` looks for weights in the paper's form (30)-(31), $Q = C^T \rho C$
# on the outputs (4) and $r$ on the force, for which a given gain is the LQR
# gain (a convex LMI problem); when none exist it says so and returns the
# nearest LQR-optimal gain. The H2 optimum under RMS bounds is an LQR gain in
# disguise (the bounds' Lagrange multipliers are its weights), so its inverse
# is all but exact (a relative gain error near 1e-6, at the solver's
# tolerance); the floored design is not an LQR gain of this structure,
# and its nearest one is about 10 % away.

# %%
inverses = {"H2 (no floor)": so.inverse_lqr(lin, h2.K),
            "H2 with the floor": so.inverse_lqr(lin, floored.K)}
for label, inv in inverses.items():
    print(f"{label}:\n{inv.summary()}\n")
assert inverses["H2 (no floor)"].gain_error < 1e-4
pd.DataFrame({label: {**inv.weights, "gain error": inv.gain_error}
              for label, inv in inverses.items()})

# %% [markdown]
# The nearest LQR gain to the floored design still meets the floor: its
# weights are a tuning worth keeping.

# %%
weights = dict(inverses["H2 with the floor"].weights)
K_weights = inverses["H2 with the floor"].K_lqr
weights_margins = so.loop_margins(lin, K_weights, period=PERIOD)
print(weights_margins.summary())
assert floor.met_by(weights_margins), floor.violations(weights_margins)

# %% [markdown]
# ## 4.6 A design from your weights, saved and reloaded
#
# `build_design("lqr", weights=...)` builds the LQR from the weights; `save`
# writes every choice (vehicle, actuator, weights, design road) to a design
# file, and `Design.load` rebuilds the same design from it: the file is the
# design. The CLI reads the same file with `--design`.

# %%
mine = so.build_design("lqr", vehicle=truck, speed=SPEED, road_class=ROAD, ideal_force=True,
                       weights=weights)
path = mine.save(Path(work.name) / "my_lqr.toml")
print(path.read_text(encoding="utf-8"))
again = so.Design.load(path)
K_mine = so.paper_lqr(lin, **mine.spec.weights).K
K_again = so.paper_lqr(lin, **again.spec.weights).K
assert again.spec == mine.spec
np.testing.assert_allclose(K_again, K_weights, rtol=1e-6)

# %% [markdown]
# The reloaded design on the bump, against the passive truck: same file, same
# run.

# %%
bump = so.bump_road(speed=SPEED, onset=0.5, duration=2.0, dt=1e-3)
passive = so.build_design("passive", vehicle=truck)
runs = [so.simulate(d.plant, d.controller, bump, dt=d.dt) for d in (passive, mine, again)]
np.testing.assert_array_equal(runs[1].signal("body_accel"), runs[2].signal("body_accel"))
assert runs[2].metrics["rms_body_accel"] < runs[0].metrics["rms_body_accel"]
fig = plot_time_series(runs[::2], labels=["PS", "LQR from my_lqr.toml"],
                       signals=["body_accel [m/s^2]", "suspension_deflection [m]",
                                "dynamic_tire_load [N]", "actuator_force [N]"],
                       time_window=(0.3, 2.0), title="truck on the 0.11 m bump at 10 m/s")
