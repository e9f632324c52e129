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
# # 5. Robustness: payload, stiffness and the actuator
#
# A design is made for one vehicle; the one on the road carries another
# payload, runs on tires at another pressure, and its cylinder's oil holds air
# and its valve ages. This notebook keeps the paper truck's LQR as designed
# (nominal gain, nominal force-loop gain) and changes the plant under it:
#
# 1. a Monte Carlo in time: random payload, tire stiffness, oil bulk modulus
#    and valve time constant, each run on its own road seed, on the hydraulic
#    car;
# 2. the stability margins of the loop the gain runs on, the linearised
#    hydraulic car closed by its force loop, over a grid of payload and tire
#    stiffness, and over a grid of bulk modulus and valve time constant.
#
# Set `SUSPENSION_OCP_FAST=1` for fewer samples and shorter records (the CI does).

# %%
import dataclasses
import os

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import suspension_ocp as so
from suspension_ocp.studies.design_rules import force_limit
from suspension_ocp.studies.designs import FORCE_LOOP_PERIOD, OUTER_PERIOD, tuned_lqr
from suspension_ocp.studies.hydraulic_loop import hydraulic_loop_margins

FAST = os.environ.get("SUSPENSION_OCP_FAST", "0") == "1"
SPEED = 10.0  # m/s
N_SAMPLES = 6 if FAST else 16  # Monte Carlo draws
RECORD = 1.0 if FAST else 3.0  # s of class C road per draw
N_GRID = 4 if FAST else 7  # points per axis of the margin grids
SEED = 2026
pd.set_option("display.float_format", "{:.4g}".format)
print(f"fast mode: {FAST}")

# %% [markdown]
# ## 5.1 The nominal design
#
# The LQR of the `"lqr"` design (the normalised weight search, class C at
# 10 m/s), behind the inner force loop (27) with the truck's `k_p` = 532 1/s
# (four times the wheel hop, above the coupled hydraulic mode; `build_design` records it in
# `Design.spec.force_loop_gain`). The cascade is built here from the same
# blocks `build_design` uses, so that the plant under it can change. The plant
# step is 0.5 ms, the step `choose_step` picks for the nominal truck (ROS2;
# halving it moves the RMS indicators by at most 0.1 %).

# %%
truck = so.VehicleParams.paper()
actuator = so.ActuatorParams.paper()
lqr = tuned_lqr(truck, "C", SPEED)
K = lqr.K
K_P = 296.0  # 1/s: the truck's force-loop gain
DT = 5e-4  # s
limit = force_limit(truck, actuator)
state_names = so.quarter_car(truck).linearize().state_names
print("K =", np.array2string(K.ravel(), precision=4), "(u = -K x)")


def hydraulic_lqr(vehicle, act):
    """The nominal LQR and force loop on the hydraulic car of (vehicle, act)."""
    plant = so.hydraulic_quarter_car(vehicle, act)
    outer = so.state_feedback(plant, lqr, period=OUTER_PERIOD, force_limit=limit, name="lqr")
    inner = so.force_loop(plant, k_p=K_P, period=FORCE_LOOP_PERIOD)
    return plant, so.cascade(outer, inner, name="lqr")


# %% [markdown]
# ## 5.2 Monte Carlo in time
#
# Each draw takes, uniformly, a payload from -30 % to +30 % of the sprung mass
# and a tire stiffness within +/-20 % (the box of `VehiclePolytope`), an oil
# bulk modulus from 60 % to 100 % of the nominal 700 MPa (entrained air only
# lowers it) and a valve time constant from 1 to 2 times the nominal 2 ms (a
# worn or colder valve), and its own road seed. Each runs against the passive
# truck of the same draw on the same road. The records are short and the runs
# use CasADi's virtual machine (`compile=False`): each draw is a new plant,
# and compiling each to C would take longer than running it.

# %%
rng = np.random.default_rng(SEED)
polytope = so.VehiclePolytope(truck)
draws = pd.DataFrame({
    "sprung_mass_factor": rng.uniform(*polytope.sprung_mass_range, N_SAMPLES),
    "tire_stiffness_factor": rng.uniform(*polytope.tire_stiffness_range, N_SAMPLES),
    "bulk_modulus_factor": rng.uniform(0.6, 1.0, N_SAMPLES),
    "valve_time_constant_factor": rng.uniform(1.0, 2.0, N_SAMPLES),
    "road_seed": rng.integers(0, 2**31, N_SAMPLES),
})
rows, passive_runs = [], []
for draw in draws.itertuples():
    vehicle = polytope.member(draw.sprung_mass_factor, draw.tire_stiffness_factor)
    act = dataclasses.replace(
        actuator, bulk_modulus=draw.bulk_modulus_factor * actuator.bulk_modulus,
        valve_time_constant=draw.valve_time_constant_factor * actuator.valve_time_constant)
    road = so.iso8608_road("C", speed=SPEED, duration=RECORD, dt=1e-3, seed=int(draw.road_seed))
    plant, controller = hydraulic_lqr(vehicle, act)
    active = so.simulate(plant, controller, road, dt=DT, compile=False)
    qc = so.quarter_car(vehicle)
    passive = so.simulate(qc, so.passive(qc), road, dt=1e-3, compile=False)
    passive_runs.append(passive)
    rows.append({
        **{k: active.metrics[k] / passive.metrics[k] for k in
           ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")},
        "max_travel [m]": active.metrics["max_travel"],
        "travel_ok": active.metrics["travel_ok"],
        "rms_force [N]": float(np.sqrt(np.mean(active.signal("actuator_force") ** 2))),
    })
mc = pd.concat([draws, pd.DataFrame(rows)], axis=1)
# Every draw keeps the comfort gain and stays within the travel and the force
# authority (the demand is clipped at it; the RMS is well inside).
assert (mc["rms_body_accel"] < 1.0).all(), mc["rms_body_accel"]
assert mc["travel_ok"].all()
assert (mc["rms_force [N]"] < limit).all()
mc

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained", sharey=True)
for ax, factor, label in ((axes[0], "sprung_mass_factor", "sprung mass / nominal [-]"),
                          (axes[1], "valve_time_constant_factor",
                           "valve time constant / nominal [-]")):
    for key, name in (("rms_body_accel", "body acceleration"),
                      ("rms_suspension_deflection", "suspension travel"),
                      ("rms_dynamic_tire_load", "dynamic tire load")):
        ax.plot(mc[factor], mc[key], "o", label=name)
    ax.axhline(1.0, color="0.4", lw=0.8)
    ax.set_xlabel(label)
    ax.grid(True, alpha=0.3)
axes[0].set_ylabel("RMS, LQR / passive of the same draw [-]")
axes[1].legend(fontsize="small")
title = fig.suptitle(f"nominal LQR on {N_SAMPLES} perturbed hydraulic trucks, class C at "
                     f"{SPEED:g} m/s, {RECORD:g} s records")

# %% [markdown]
# ## 5.3 Margins over a grid
#
# `hydraulic_loop_margins` closes the hydraulic car with its force loop,
# linearises both at the operating point and breaks the outer loop at the
# force demand: the loop the gain actually runs on. First the vehicle grid
# (payload and tire stiffness, the nominal actuator), then the actuator grid
# (bulk modulus and valve time constant, the nominal vehicle).

# %%
mass_f = np.linspace(*polytope.sprung_mass_range, N_GRID)
tire_f = np.linspace(*polytope.tire_stiffness_range, N_GRID)
beta_f = np.linspace(0.6, 1.0, N_GRID)
tau_f = np.linspace(1.0, 2.0, N_GRID)


def margins_at(vehicle, act):
    return hydraulic_loop_margins(K, state_names, vehicle=vehicle, actuator=act, k_p=K_P)


vehicle_grid = [[margins_at(polytope.member(m, k), actuator) for k in tire_f] for m in mass_f]
actuator_grid = [[margins_at(truck, dataclasses.replace(
    actuator, bulk_modulus=b * actuator.bulk_modulus,
    valve_time_constant=t * actuator.valve_time_constant)) for t in tau_f] for b in beta_f]
for m in [m for row in vehicle_grid + actuator_grid for m in row]:
    assert m.closed_loop_stable
floor = so.MarginFloor()
below = sum(not floor.met_by(m) for row in vehicle_grid + actuator_grid for m in row)
print(f"{below} of {2 * N_GRID ** 2} grid points below the floor "
      f"({floor.gain_margin_db:g} dB, {floor.phase_margin_deg:g} deg, "
      f"{floor.delay_margin_ms:g} ms)")
assert below == 0  # the nominal gain keeps the CI floor over both boxes

# %% [markdown]
# The margins move, but not far. The phase margin sits at the body mode, near
# 18 rad/s, where it would allow tens of ms of delay; the delay margin is set at
# the loop's last gain crossover, near 200 rad/s above the wheel hop (9.5 ms on
# the ideal-force truck sampled at 1 ms, 8.6 ms on the hydraulic loop). A lighter body gives
# less delay margin, softer oil a little more. The valve time constant hardly
# matters: the inner force loop closes around the valve at $k_p$ and the outer
# loop sees only what is left.

# %%
delay_vehicle = np.array([[m.delay_margin_ms for m in row] for row in vehicle_grid])
delay_actuator = np.array([[m.delay_margin_ms for m in row] for row in actuator_grid])
pm_vehicle = np.array([[m.phase_margin_deg for m in row] for row in vehicle_grid])
# A heavier body answers the same force with less acceleration: less loop gain,
# more delay margin, along the whole tire-stiffness axis.
assert np.all(np.diff(delay_vehicle, axis=0) > 0), delay_vehicle
# A valve twice as slow moves the delay margin by less than 1 %: the force loop
# closes around the valve at k_p, well above the outer loop's crossovers.
valve_spread = np.ptp(delay_actuator, axis=1) / delay_actuator.mean(axis=1)
assert np.all(valve_spread < 0.01), valve_spread
fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
panels = ((axes[0], delay_vehicle, tire_f, mass_f, "tire stiffness / nominal [-]",
           "sprung mass / nominal [-]", "vehicle (nominal actuator)"),
          (axes[1], delay_actuator, tau_f, beta_f, "valve time constant / nominal [-]",
           "bulk modulus / nominal [-]", "actuator (nominal vehicle)"))
for ax, data, x, y, xlabel, ylabel, what in panels:
    mesh = ax.pcolormesh(x, y, data, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="delay margin [ms]")
    if data.min() < floor.delay_margin_ms < data.max():
        ax.contour(x, y, data, levels=[floor.delay_margin_ms], colors="w", linewidths=1.5)
    ax.plot(1.0, 1.0, "w+", ms=12)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(what)
title = fig.suptitle("nominal LQR on the linearised hydraulic loop: delay margin "
                     f"(floor {floor.delay_margin_ms:g} ms; + nominal)")

# %%
pd.DataFrame({
    "vehicle grid": {"worst phase margin [deg]": pm_vehicle.min(),
                     "worst delay margin [ms]": delay_vehicle.min(),
                     "worst upper gain margin [dB]": min(
                         m.gain_margin_upper_db for row in vehicle_grid for m in row)},
    "actuator grid": {"worst phase margin [deg]": min(
                          m.phase_margin_deg for row in actuator_grid for m in row),
                      "worst delay margin [ms]": delay_actuator.min(),
                      "worst upper gain margin [dB]": min(
                          m.gain_margin_upper_db for row in actuator_grid for m in row)},
})
