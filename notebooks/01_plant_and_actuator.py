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
# # 1. The plant and the actuator
#
# This notebook walks through the models behind the paper's study
# (*position-force feedback control of an active suspension*), using only
# `suspension_ocp`:
#
# 1. the symbolic quarter car of equations (1), (2) and (7), its linearisation,
#    poles and natural frequencies;
# 2. the state matrices printed in the paper against the ones derived from the
#    equations of motion;
# 3. the ISO 8608 class C road of (8)-(9), checked against the standard's PSD
#    with a Welch estimate, and the cosine bump of (10);
# 4. the passive suspension (PS) on both roads;
# 5. the valve-controlled asymmetric cylinder of section 2.3: its limits, its
#    force-velocity envelope, and the inner force loop (27) tracking a step.
#
# Set `SUSPENSION_OCP_FAST=1` to shorten every record (the CI does).

# %%
import os

import casadi as ca
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy import signal

from suspension_ocp.control.passive import passive
from suspension_ocp.models.hydraulic import ActuatorParams
from suspension_ocp.models.quarter_car import paper_printed_matrices, quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.plotting import (
    plot_force_step,
    plot_force_velocity_envelope,
    plot_road,
    plot_time_series,
    plot_transmissibility,
)
from suspension_ocp.road import bump_road, iso8608_psd, iso8608_road, road_roughness
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.actuator import (
    force_step_response,
    force_velocity_envelope,
    report_text,
)
from suspension_ocp.synthesis.frequency import (
    frequency_grid,
    invariant_points,
    road_transmissibility,
)

FAST = os.environ.get("SUSPENSION_OCP_FAST", "0") == "1"
SPEED = 10.0  # m/s: the paper's 36 km/h
PSD_RECORD = 60.0 if FAST else 200.0  # s of road for the Welch estimate
SIM_DURATION = 4.0 if FAST else 10.0  # s of passive simulation on the class C road
SEED = 2024
pd.set_option("display.float_format", "{:.5g}".format)
print(f"fast mode: {FAST}")

# %% [markdown]
# ## 1.1 The symbolic quarter car
#
# `quarter_car` builds the 2-DOF model as CasADi Functions. The state is (3),
# $x = [z_s - z_u,\ z_u - z_r,\ \dot z_s,\ \dot z_u]$, the input is the actuator
# force $F_u$ (pushing body and wheel apart), and the disturbance is the road
# $w = [z_r,\ \dot z_r]$. Table 4 is read in SI units (see the paper notes:
# the stiffnesses printed as "kN/m" are N/m).

# %%
vehicle = VehicleParams.paper()
plant = quarter_car(vehicle)
pd.DataFrame(
    {"value": vehicle.to_dict()}
).rename_axis("Table 4 (SI)")

# %% [markdown]
# Calling the dynamics on symbols shows the equations of motion the plant
# integrates, with tire damping $c_t$ included:

# %%
x_sym = ca.SX.sym("x", 4)
f_sym = ca.SX.sym("F_u")
w_sym = ca.SX.sym("w", 2)
xdot_sym = plant.dynamics(x_sym, f_sym, w_sym)
for name, expr in zip(plant.state_names, ca.vertsplit(xdot_sym)):
    print(f"d/dt {name:<28} = {expr}")
print("outputs:", ", ".join(plant.output_names))

# %% [markdown]
# The model is linear, so its Jacobians are the state-space matrices
# $\dot x = A x + B F_u + E w$: no hand-written matrix anywhere.

# %%
linear = plant.linearize()
pd.DataFrame(
    np.hstack([linear.A, linear.B, linear.E]),
    index=[n.split(" [")[0] for n in linear.state_names],
    columns=["A: " + n.split(" [")[0] for n in linear.state_names]
    + ["B: F_u", "E: z_r", "E: dz_r"],
)

# %% [markdown]
# ### Poles and natural frequencies
#
# Two lightly coupled modes: the body bounce near 2.5 Hz with only about 2.5 %
# damping (the paper's stiff, heavy vehicle with a small damper), and the wheel
# hop near 21 Hz. The uncoupled estimates
# $\omega_s \approx \sqrt{k_s k_t / ((k_s + k_t) m_s)}$ and
# $\omega_u \approx \sqrt{(k_s + k_t)/m_u}$ are close.

# %%
poles = linear.poles()
modes = poles[poles.imag > 0]
modes = modes[np.argsort(np.abs(modes))]
natural_frequencies_hz = np.abs(modes) / (2 * np.pi)
damping_ratios = -modes.real / np.abs(modes)
ks, kt = vehicle.suspension_stiffness, vehicle.tire_stiffness
ms, mu = vehicle.sprung_mass, vehicle.unsprung_mass
uncoupled_hz = np.array([np.sqrt(ks * kt / (ks + kt) / ms), np.sqrt((ks + kt) / mu)]) / (2 * np.pi)
pd.DataFrame(
    {
        "pole [1/s]": [f"{p.real:.3f} +/- {p.imag:.3f}j" for p in modes],
        "natural frequency [Hz]": natural_frequencies_hz,
        "damping ratio [-]": damping_ratios,
        "uncoupled estimate [Hz]": uncoupled_hz,
    },
    index=["body bounce", "wheel hop"],
)

# %% [markdown]
# ## 1.2 The printed matrices against the derived ones
#
# The matrices printed after (5) and (6) carry typos (see the paper notes):
# they drop $c_t$, drop $c_s$ from $A_{as}$, print $+k_t/m_u$ in $A_{ps}$ and use
# the opposite force sign in $B_{as}$. `paper_printed_matrices` returns them as
# printed, only for this comparison.

# %%
printed = paper_printed_matrices(vehicle)
comparison = {
    "A_ps (passive)": (printed["A_ps"], linear.A),
    "A_as (active)": (printed["A_as"], linear.A),
    "B_as": (printed["B_as"], linear.B),
    "Gamma (dz_r column)": (printed["Gamma"], linear.E[:, [1]]),
}
rows = []
for label, (p_mat, d_mat) in comparison.items():
    for i, j in zip(*np.nonzero(~np.isclose(p_mat, d_mat, rtol=1e-12, atol=0.0))):
        rows.append({"matrix": label, "entry": f"({i + 1},{j + 1})",
                     "printed": p_mat[i, j], "derived": d_mat[i, j]})
pd.DataFrame(rows)

# %% [markdown]
# The sign of $k_t/m_u$ matters most: with it the printed passive matrix is
# unstable (a real pole in the right half plane), and the undamped $A_{as}$ has
# its poles on the imaginary axis. The derived matrix is stable.

# %%
pd.DataFrame(
    {
        "derived A": np.sort_complex(linear.poles()),
        "printed A_ps": np.sort_complex(np.linalg.eigvals(printed["A_ps"])),
        "printed A_as": np.sort_complex(np.linalg.eigvals(printed["A_as"])),
    }
).map(lambda p: f"{p.real:9.3f} {p.imag:+9.3f}j")

# %% [markdown]
# ## 1.3 The ISO 8608 class C road
#
# `iso8608_road` integrates the paper's (9) read as an Ornstein-Uhlenbeck
# process, $dq = -2\pi f_0 q\,dt + \pi n_0 \sqrt{2 G_q(n_0) v}\,dW$, exactly
# discretised. Its one-sided spatial PSD should follow ISO 8608,
# $G_q(n) = G_q(n_0) (n/n_0)^{-2}$ with $G_q(n_0) = 256 \cdot 10^{-6}$ m$^3$
# for class C. We check that with a Welch estimate on a long record: a
# temporal PSD $S(f)$ at speed $v$ maps to $G_q(n) = v S(f)$ at $n = f / v$.
# The paper's figure 2 shows the first 10 s, sampled every 0.01 s.

# %%
road = iso8608_road("C", speed=SPEED, duration=PSD_RECORD, dt=0.01, seed=SEED)
road_10s = iso8608_road("C", speed=SPEED, duration=10.0, dt=0.01, seed=SEED)
fig = plot_road(road_10s, title=f"ISO 8608 class C road at {SPEED:g} m/s (seed {SEED})")

# %%
roughness = road_roughness("C")
f_welch, s_welch = signal.welch(road.height, fs=1.0 / road.dt, nperseg=2048)
n_welch = f_welch[1:] / SPEED  # 1/m
G_welch = SPEED * s_welch[1:]  # m^3
band = (n_welch >= 0.05) & (n_welch <= 2.83)
psd_mean_ratio = float(np.mean(G_welch[band] / iso8608_psd(n_welch[band], roughness)))

fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
ax.loglog(n_welch, G_welch, lw=0.8, label=f"Welch estimate, {PSD_RECORD:g} s record")
ax.loglog(n_welch, iso8608_psd(n_welch, roughness), "k--", lw=1.2,
          label="ISO 8608 class C, $G_q(n_0) (n/n_0)^{-2}$")
ax.axvspan(0.05, 2.83, color="0.9", zorder=0, label="band compared")
ax.set_xlabel("spatial frequency n [1/m]")
ax.set_ylabel("$G_q(n)$ [m$^3$]")
ax.set_title(f"road PSD: band-averaged ratio to ISO 8608 = {psd_mean_ratio:.3f}")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize="small")
print(f"mean Welch / ISO 8608 ratio over 0.05-2.83 1/m: {psd_mean_ratio:.3f}")

# %% [markdown]
# ## 1.4 The bump
#
# Equation (10) is a raised cosine of height $h = 0.11$ m and length
# $l = 0.6$ m; at 10 m/s the wheel crosses it in $l/v = 0.06$ s. (10) starts it
# at $t = 0$ while the text places it between 1 s and 2 s: `bump_road` puts the
# onset at 1 s.

# %%
bump = bump_road(speed=SPEED, onset=1.0, duration=3.0, dt=1e-3)
fig = plot_road(bump, title="0.11 m raised road (bump) at 10 m/s")
fig.axes[0].set_xlim(0.9, 1.2)
print(f"bump lasts {bump.metadata['bump_duration_s'] * 1e3:.0f} ms, "
      f"peak {bump.height.max() * 1e3:.0f} mm")

# %% [markdown]
# ## 1.5 The passive suspension
#
# The passive controller holds the actuator force at zero; `simulate` runs it
# at 1 ms steps on the road, interpolating the 0.01 s road samples linearly.
# The quarter car is linear, so the default `integrator="auto"` integrates it
# exactly (one matrix exponential for the held force and the linear road).

# %%
ps = passive(plant)
run_c = simulate(plant, ps, road_10s, dt=1e-3, duration=SIM_DURATION)
fig = run_c.plot(("body_accel [m/s^2]", "suspension_deflection [m]", "dynamic_tire_load [N]"))
title = fig.suptitle(f"passive suspension on the class C road ({SIM_DURATION:g} s)")

# %%
run_bump = simulate(plant, ps, bump, dt=1e-3)
fig = plot_time_series([run_bump],
                       signals=["body_accel [m/s^2]", "suspension_deflection [m]",
                                "dynamic_tire_load [N]"],
                       labels=["PS"], time_window=(0.8, 3.0),
                       title="passive suspension on the bump")

# %% [markdown]
# The RMS indicators of Table 5, and the limit checks: travel within
# $\pm 110$ mm, and the tire on the road. The paper assumes the dynamic tire
# load stays below the static wheel load $(m_s + m_u) g \approx 59$ kN; the
# simulator reports the fraction of samples where it does not (the tire lifts
# off). On the bump the passive tire load swings well past it.

# %%
keys = ["rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load",
        "max_travel", "travel_ok", "tire_lift_off_fraction"]
pd.DataFrame(
    {"class C road": [run_c.metrics[k] for k in keys],
     "bump": [run_bump.metrics[k] for k in keys]}, index=keys)

# %% [markdown]
# ### The passive suspension in frequency
#
# What a designer looks at first: the transmissibility from the road height to
# the three indicators (`synthesis.frequency.road_transmissibility` on the
# plant linearised with the actuator force at zero). The body mode sits near
# 2.5 Hz and the wheel hop near 10 Hz; the rings are the invariant points, which
# no suspension force can move (exact with no tire damping, approximate with
# Table 4's $c_t$): body acceleration $k_t/m_s$ at $\sqrt{k_t/m_u}$, deflection
# $(m_s+m_u)/m_s$ at $\sqrt{k_t/(m_s+m_u)}$. The flat body-acceleration
# magnitude of about 350 (m/s$^2$)/m above the wheel hop is that invariant
# point's level, which is why the active designs of notebook 2 cannot lower it.

# %%
omega_tr = frequency_grid(0.1, 100.0, 600)  # rad/s, 0.1-100 Hz
passive_tr = road_transmissibility(plant.linearize(), omega_tr)
fig = plot_transmissibility({"PS": passive_tr}, invariant_points=invariant_points(vehicle),
                            title="passive suspension: transmissibility from the road height")
body_tr = passive_tr.magnitude("body_accel")
f_peak_body = omega_tr[np.argmax(body_tr / omega_tr**2)] / (2 * np.pi)
print(f"body displacement transmissibility peaks at {f_peak_body:.2f} Hz; "
      f"|H_accel| at 100 Hz = {body_tr[-1]:.0f} (m/s^2)/m, k_t/m_s = "
      f"{vehicle.tire_stiffness / vehicle.sprung_mass:.0f}")
# below the body mode the body follows the road: |H_accel| / w^2 -> 1
assert abs(body_tr[0] / omega_tr[0] ** 2 - 1.0) < 0.01

# %% [markdown]
# Note the ratio of RMS body acceleration to RMS deflection, of the order of
# $10^3$ 1/s$^2$ on the random road: the stiff spring of Table 4 makes the body
# follow the wheel. Table 5's passive row gives about 53 1/s$^2$, which is why
# the project compares orderings and decline ratios rather than absolute values.

# %%
accel_over_deflection = (run_c.metrics["rms_body_accel"]
                         / run_c.metrics["rms_suspension_deflection"])
print(f"RMS accel / RMS deflection on the class C road: {accel_over_deflection:.0f} 1/s^2")

# %% [markdown]
# ## 1.6 The hydraulic actuator
#
# A valve-controlled asymmetric cylinder (section 2.3) with area ratio
# $n = A_2/A_1 = 1.26/5.67$ at 25 MPa supply. Its total force runs from
# $A_1 p_s \approx 141.8$ kN of push to $A_2 p_s \approx 31.5$ kN of pull. The
# midpoint of that envelope is almost exactly the sprung weight, so the
# project reads the cylinder as carrying the static load $F_0$: the controllers
# command the increment about it, with about $\pm 86$ kN of authority either way.

# %%
actuator = ActuatorParams.paper()
print(report_text(vehicle, actuator))

# %% [markdown]
# ### Force-velocity envelope
#
# The steady force the cylinder can hold with the spool fully open either way,
# at each piston velocity: the margin over the stall force falls with the
# square of the velocity in the pumping direction.

# %%
velocities = np.linspace(-3.0, 3.0, 31 if FAST else 61)
envelope = force_velocity_envelope(actuator, velocities=velocities, vehicle=vehicle)
fig = plot_force_velocity_envelope(envelope)
stall_push = envelope["stall_push_force [N]"]
stall_pull = envelope["stall_pull_force [N]"]
print(f"stall forces: push {stall_push / 1e3:.2f} kN, pull {stall_pull / 1e3:.2f} kN; "
      f"static force F_0 {envelope['static_force [N]'] / 1e3:.2f} kN")

# %% [markdown]
# ### The inner force loop
#
# The force loop (27) makes the force error decay as $e(t) = e(0) e^{-k_p t}$,
# so a step of the demand should give $F(t) = F_d (1 - e^{-k_p t})$, reaching
# 63 % after $1/k_p$. Here a 30 kN step about the static force, with
# $k_p = 300$ 1/s, on a flat road.

# %%
K_P = 300.0
STEP = 30e3
step_run = force_step_response(vehicle=vehicle, actuator=actuator, k_p=K_P, step=STEP,
                               duration=0.05 if FAST else 0.1)
fig = plot_force_step(step_run, k_p=K_P, step=STEP)
t_on = step_run.metadata["force_step"]["step_time"]
force = step_run.signal("actuator_force")
after = step_run.time >= t_on
i63 = np.flatnonzero(after & (force >= (1.0 - np.exp(-1.0)) * STEP))[0]
rise_time_63 = float(step_run.time[i63] - t_on)
print(f"63 % rise time {rise_time_63 * 1e3:.2f} ms against 1/k_p = {1e3 / K_P:.2f} ms")

# %% [markdown]
# The loop follows the ideal first order closely: the hydraulic mode near
# 47 Hz and the 0.5 ms loop period (the designs' default) add only a fraction
# of a millisecond.
# Notebook 2 puts outer controllers (LQR, LQG, FPL) on top of this loop.
