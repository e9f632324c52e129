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
# # 3. Your own vehicle
#
# Notebooks 1 and 2 ran the paper's truck. This one starts from a vehicle of
# your own, a light delivery van written as a vehicle file, and goes the whole
# way with the public API of `suspension_ocp`:
#
# 1. the vehicle file (TOML), loaded and checked;
# 2. a hydraulic actuator sized for it (the file gives none);
# 3. the four designs, passive, LQR, LQG and FPL, every number from the van's
#    own scales;
# 4. their stability margins at the actuator, on the design model and on the
#    linearised hydraulic loop;
# 5. transmissibility from the road to body acceleration, suspension travel and
#    dynamic tire load, with the invariant point every design must pass through;
# 6. a short simulation on the hydraulic car.
#
# Change the numbers in the TOML cell and rerun to design for your vehicle.
# Set `SUSPENSION_OCP_FAST=1` for shorter records (the CI does).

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
from suspension_ocp.studies.designs import tuned_lqr
from suspension_ocp.studies.hydraulic_loop import design_hydraulic_margins, hydraulic_loop_margins
from suspension_ocp.synthesis.margin_floor import DEFAULT_FLOOR

FAST = os.environ.get("SUSPENSION_OCP_FAST", "0") == "1"
SPEED = 15.0  # m/s (54 km/h): the van's design speed
ROAD_CLASS = "C"
SIM_DURATION = 2.0 if FAST else 6.0  # s of simulation on the class C road
SEED = 7
G = 9.81  # m/s^2
pd.set_option("display.float_format", "{:.5g}".format)
work = tempfile.TemporaryDirectory(prefix="suspension_ocp_nb3_")  # removed at exit
print(f"fast mode: {FAST}")

# %% [markdown]
# ## 3.1 The vehicle file
#
# A vehicle file holds a complete `[vehicle]` table (SI units) and optionally an
# `[actuator]` table. This quarter van is 650 kg of body and 65 kg of wheel on a
# 45 kN/m spring and a 3.2 kN s/m damper, with a 320 kN/m tire and +/-120 mm of
# travel. The bump stops are left out: `load_vehicle` sizes them from the
# vehicle (six times the spring, 5 mm engagement).

# %%
VAN_TOML = """\
[vehicle]
sprung_mass = 650.0           # kg
unsprung_mass = 65.0          # kg
suspension_stiffness = 45000.0  # N/m
suspension_damping = 3200.0   # N s/m
tire_stiffness = 320000.0     # N/m
tire_damping = 0.0            # N s/m: neglected, as quarter-car benchmarks do
travel_limit = 0.12           # m
"""
van_file = Path(work.name) / "van.toml"
van_file.write_text(VAN_TOML, encoding="utf-8")
source = so.load_vehicle(van_file)
van = source.vehicle
print("actuator in the file:", source.actuator)
pd.DataFrame({"value": van.to_dict()}).rename_axis("van (SI)")

# %% [markdown]
# Its body and wheel modes from the linearised quarter car. The uncoupled
# estimates $\sqrt{k_s k_t / ((k_s + k_t) m_s)}$ and $\sqrt{(k_s + k_t)/m_u}$ are
# close: a car-like 1.2 Hz body and a 12 Hz wheel hop.

# %%
van_lin = so.quarter_car(van).linearize()
modes = van_lin.poles()
modes = modes[modes.imag > 0]
modes = modes[np.argsort(np.abs(modes))]
ks, kt = van.suspension_stiffness, van.tire_stiffness
ms, mu = van.sprung_mass, van.unsprung_mass
uncoupled_hz = np.array([np.sqrt(ks * kt / (ks + kt) / ms), np.sqrt((ks + kt) / mu)]) / (2 * np.pi)
mode_hz = np.abs(modes) / (2 * np.pi)
# The coupling shifts each mode by a few per cent only.
assert np.allclose(mode_hz, uncoupled_hz, rtol=0.1), (mode_hz, uncoupled_hz)
pd.DataFrame({"natural frequency [Hz]": mode_hz,
              "damping ratio [-]": -modes.real / np.abs(modes),
              "uncoupled estimate [Hz]": uncoupled_hz},
             index=["body bounce", "wheel hop"])

# %% [markdown]
# ## 3.2 An actuator sized for it
#
# `size_actuator` picks the cylinder areas so that the static load $m_s g$ sits
# at the middle of the force envelope, from $A_1 p_s$ of push to $-A_2 p_s$ of
# pull, and the incremental authority either way is Table 4's ratio to the
# static load (1.57). The valve passes the flow of the passive car's peak
# deflection velocity on the bump.

# %%
sizing = so.size_actuator(van)
act = sizing.actuator
print(*sizing.notes, sep="\n")
print("check_actuator:", so.check_actuator(van, act) or "no warnings")
push, pull = act.piston_area * act.supply_pressure, act.annulus_area * act.supply_pressure
limit = force_limit(van, act)
# The envelope's midpoint carries the body, and its half-width is the authority.
assert np.isclose((push - pull) / 2, ms * G, rtol=1e-3), ((push - pull) / 2, ms * G)
assert np.isclose(limit, sizing.authority_ratio * ms * G, rtol=1e-3), limit
print(f"stall push {push / 1e3:.2f} kN, pull {pull / 1e3:.2f} kN, "
      f"authority +/-{limit / 1e3:.2f} kN")

# %% [markdown]
# ## 3.3 The four designs
#
# `build_design` fills every choice the user leaves out from the design rules,
# in the van's scale (the LQR weights by the normalised grid search on the
# design road, the FPL's impedance and fuzzy-PID gains from the body and wheel
# modes, the force limit from the actuator). Here the designs run on an ideal
# force actuator (`ideal_force=True`): fast to build, and their linear closed
# loops are the ones the margins and transmissibility below are about. The
# hydraulic LQR of 3.6 uses the same gain behind the force loop.

# %%
designs = {name: so.build_design(name, vehicle=van, actuator=act, speed=SPEED,
                                 road_class=ROAD_CLASS, ideal_force=True)
           for name in so.design_names()}
for name, d in designs.items():
    print(f"{name.upper()}:")
    for note in d.notes:
        print("    " + note)

# %% [markdown]
# ## 3.4 Stability margins
#
# At the force command of the ideal-force van, discrete at the controllers'
# 1 ms. The margin floor of the CI gate (`DEFAULT_FLOOR`: 6 dB both ways,
# 45 deg, 5 ms) must hold for every design.

# %%
active = [n for n in designs if n != "passive"]
margins = {n: so.loop_margins(designs[n].margin_plant, designs[n].margin_controller.linearize())
           for n in active}
for n, m in margins.items():
    assert m.closed_loop_stable, n
    assert DEFAULT_FLOOR.met_by(m), (n, DEFAULT_FLOOR.violations(m))
pd.DataFrame({n.upper(): {
    "gain margin up [dB]": m.gain_margin_upper_db,
    "phase margin [deg]": m.phase_margin_deg,
    "delay margin [ms]": m.delay_margin_ms,
    "sensitivity peak Ms": m.sensitivity_peak,
    "disk margin alpha": m.disk_margin,
} for n, m in margins.items()})

# %% [markdown]
# ### At the hydraulic loop
#
# On the van the gain runs behind the inner force loop (27) and the
# valve-controlled cylinder, whose chambers resonate near 40 Hz.
# `design_hydraulic_margins` linearises the hydraulic car at its equilibrium and
# each controller at its operating point, with the simulator's sampling (outer
# block at 1 ms, force loop at 0.5 ms), and breaks the loop where it runs: at the
# spool command (its gain margin is the valve-gain factor the loop tolerates)
# and at the force demand. Every active design is checked against the floor
# of the hydraulic loop (GM 6 dB, PM 45 deg).

# %%
hyd_designs = {n: so.build_design(n, vehicle=van, actuator=act, speed=SPEED,
                                  road_class=ROAD_CLASS) for n in active}
hyd_design = hyd_designs["lqr"]
k_p = hyd_design.spec.force_loop_gain
hyd_margins = {n: dict(design_hydraulic_margins(d)) for n, d in hyd_designs.items()}
print(f"force loop k_p = {k_p:.4g} 1/s")
rows = []
for n, breaks in hyd_margins.items():
    for where, m in breaks.items():
        rows.append({"design": n, "break": where, "GM [dB]": m.gain_margin_upper_db,
                     "PM [deg]": m.phase_margin_deg, "delay [ms]": m.delay_margin_ms})
        assert m.closed_loop_stable, (n, where)
        assert m.gain_margin_upper_db >= 6.0 and m.phase_margin_deg >= 45.0, (n, where)
print(pd.DataFrame(rows).to_string(index=False))
# The LQR's gain through the state-feedback analysis of the same hydraulic car
K_van = tuned_lqr(van, ROAD_CLASS, SPEED).K  # the "lqr" design's gain, u = -K x
sf = hydraulic_loop_margins(K_van, van_lin.state_names, vehicle=van, actuator=act, k_p=k_p)
print(sf.summary())
assert sf.closed_loop_stable
# two constructions of the same loop (the design's blocks; the gain on the car closed by (27))
lqr_fd = hyd_margins["lqr"]["force demand"]
assert abs(sf.gain_margin_upper_db - lqr_fd.gain_margin_upper_db) < 0.05
assert abs(sf.phase_margin_deg - lqr_fd.phase_margin_deg) < 0.5

# %% [markdown]
# ## 3.5 Transmissibility
#
# `Design.frequency_response` evaluates each design's linear closed loop from
# the road height, exactly (at $z = e^{j\omega T}$ for the sampled loops). With
# no tire damping, every force acting between body and wheel leaves one point
# untouched: at the wheel's tire frequency $\omega_t = \sqrt{k_t/m_u}$ the wheel's
# inertia cancels its tire spring, so $m_s \ddot z_s = k_t z_r$ and
# $|\ddot z_s / z_r| = k_t / m_s$ whatever the controller: the *invariant
# point* of body acceleration. Below it an active design can cut the body
# resonance; above it the passive damper's transmission is the one to beat.

# %%
f_hz = np.logspace(-1.3, 2, 600)
omega = 2 * np.pi * f_hz
omega_t = np.sqrt(kt / mu)
responses = {n: d.frequency_response(omega) for n, d in designs.items()}
invariant = {n: abs(d.frequency_response(omega_t)["body_accel [m/s^2]"][0])
             for n, d in designs.items()}
# The sampled loops see the road velocity held over 1 ms: at omega_t T = 0.07 rad
# that shifts the magnitude by well under 1 %.
for n, value in invariant.items():
    assert np.isclose(value, kt / ms, rtol=0.01), (n, value, kt / ms)
panels = [("body_accel [m/s^2]", "body acceleration [(m/s$^2$)/m]", 1.0),
          ("suspension_deflection [m]", "suspension travel [mm/mm]", 1.0),
          ("dynamic_tire_load [N]", "dynamic tire load [kN/m]", 1e-3)]
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7.5, 8), layout="constrained")
for ax, (key, ylabel, scale) in zip(axes, panels):
    for n, resp in responses.items():
        ax.loglog(f_hz, scale * np.abs(resp[key]), label=n.upper() if n != "passive" else "PS")
    ax.axvline(omega_t / (2 * np.pi), color="0.5", lw=0.8, ls=":")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
axes[0].plot(omega_t / (2 * np.pi), kt / ms, "ko", mfc="none", ms=9,
             label=r"invariant point $k_t/m_s$")
axes[0].legend(fontsize="small", ncol=3, loc="lower right")
axes[-1].set_xlabel("frequency [Hz]")
title = axes[0].set_title(f"van: transmissibility from road height, designs for class "
                          f"{ROAD_CLASS} at {SPEED:g} m/s")

# %% [markdown]
# At low frequency the van rides the road: body acceleration grows as
# $\omega^2$ (unit displacement transmissibility) and the travel vanishes, as
# $\omega^2$ for the passive van and only as $\omega$ for the active designs,
# whose body-velocity feedback (a skyhook) pushes against the road's velocity.

# %%
f_low = np.array([1e-3, 1e-2])  # Hz
slopes = {}
for n, d in designs.items():
    r = d.frequency_response(2 * np.pi * f_low)
    assert np.allclose(np.abs(r["body_accel [m/s^2]"]), (2 * np.pi * f_low) ** 2, rtol=0.01), n
    travel = np.abs(r["suspension_deflection [m]"])
    assert travel[0] < 1e-3, (n, travel)
    slopes[n] = float(np.log10(travel[1] / travel[0]))  # decades of travel per decade
assert np.isclose(slopes["passive"], 2.0, atol=0.05)
assert all(np.isclose(slopes[n], 1.0, atol=0.1) for n in active), slopes
body_peak = {n: float(np.max(np.abs(r["body_accel [m/s^2]"][f_hz < 3.0])))
             for n, r in responses.items()}
pd.DataFrame({"travel slope at 1-10 mHz [decades/decade]": slopes,
              "peak |body accel / z_r| below 3 Hz [(m/s^2)/m]": body_peak})

# %% [markdown]
# ## 3.6 A short simulation
#
# The hydraulic LQR (the sized cylinder behind its force loop) against the
# passive van on a class C road at 15 m/s. `simulate` uses each design's own
# step. The van is well damped (damping ratio 0.3), which leaves a state
# feedback little room on all three indicators at once: over four 40 s records
# (seeds 0-3) the hydraulic LQR gives 0.994 / 0.71 / 0.98 of the passive body
# acceleration / deflection / tire load. A record of a few seconds scatters the
# acceleration ratio by more than that 0.6 % (1.015 for seed 7 over 6 s), and a
# record that starts at rest is short of the stationary travel too, so the
# checks below are on what a short record resolves: both runs inside the travel
# limit, the LQR's deflection below the passive one.

# %%
road = so.iso8608_road(ROAD_CLASS, speed=SPEED, duration=SIM_DURATION, dt=1e-3, seed=SEED)
runs = {
    "PS": so.simulate(designs["passive"].plant, designs["passive"].controller, road,
                      dt=designs["passive"].dt),
    "LQR (hydraulic)": so.simulate(hyd_design.plant, hyd_design.controller, road,
                                   dt=hyd_design.dt),
}
fig = plot_time_series(
    list(runs.values()), labels=list(runs),
    signals=["body_accel [m/s^2]", "suspension_deflection [m]", "dynamic_tire_load [N]",
             "actuator_force [N]"],
    title=f"van on an ISO 8608 class {ROAD_CLASS} road at {SPEED:g} m/s (seed {SEED})")
keys = ["rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load",
        "max_travel", "travel_ok"]
table = pd.DataFrame({label: [r.metrics[k] for k in keys] for label, r in runs.items()},
                     index=keys)
defl_ratio = (runs["LQR (hydraulic)"].metrics["rms_suspension_deflection"]
              / runs["PS"].metrics["rms_suspension_deflection"])
assert all(r.metrics["travel_ok"] for r in runs.values())
assert defl_ratio < 1.0, defl_ratio
table
