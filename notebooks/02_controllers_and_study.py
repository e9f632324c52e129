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
# # 2. Controllers and the paper's study
#
# Notebook 1 built the quarter car, the roads and the hydraulic actuator. This
# one puts controllers on them, using only `suspension_ocp`:
#
# 1. the LQR baseline: the paper tuned its weights with NSGA-II; the project's
#    stand-in is a deterministic grid search, `search_lqr_weights`;
# 2. its stability margins at the actuator input;
# 3. the three active designs, LQR, LQG and FPL (the paper's position-force
#    loop), each driving the cylinder through the inner force loop (27);
# 4. the comfort / grip trade-off as an H2 Pareto front;
# 5. a short version of the paper's study, Table 5 and Figures 8-11;
# 6. the same designs on a passenger car, every number from its own scales.
#
# Set `SUSPENSION_OCP_FAST=1` to shorten every step (the CI does).

# %%
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import Image, Markdown, display

from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.plotting import (
    plot_loop_bode,
    plot_nyquist,
    plot_pareto,
    plot_transmissibility,
)
from suspension_ocp.studies.design_file import load_vehicle
from suspension_ocp.studies.design_rules import (
    FORCE_LOOP_CROSSOVER_RATIO,
    force_limit,
    hydraulic_mode,
    tuned_lqr,
)
from suspension_ocp.studies.designs import build_design
from suspension_ocp.studies.frequency import frequency_study
from suspension_ocp.studies.paper import StudySettings, run_paper_study
from suspension_ocp.synthesis.covariance import closed_loop_rms, controller_rms
from suspension_ocp.synthesis.frequency import frequency_grid, loop_response
from suspension_ocp.synthesis.h2 import RMSBounds, pareto_front
from suspension_ocp.synthesis.margins import loop_margins

FAST = os.environ.get("SUSPENSION_OCP_FAST", "0") == "1"
SPEED = 10.0  # m/s: the paper's 36 km/h
pd.set_option("display.float_format", "{:.5g}".format)
print(f"fast mode: {FAST}")

# %% [markdown]
# ## 2.1 The LQR baseline
#
# The cost (30)-(31) weighs suspension deflection ($q_1$), tire deflection
# ($q_2$), body acceleration ($q_3 = 1$, the scale) and wheel velocity ($q_4$),
# and the force with $r$, each relative to its output's passive RMS (the grid is in
# those relative weights, so it serves any vehicle). `search_lqr_weights` scores each
# candidate by the stationary RMS values on the class C road at 10 m/s (a Lyapunov
# equation, no simulation): the mean of the three RMS ratios to the passive
# suspension, each at most 0.99, subject to the paper's 3-sigma bounds (travel, tire
# grip, the actuator's force authority), to stability margins at the actuator input
# (6 dB gain, 45 deg phase, 5 ms delay) and to a last gain crossover the force loop
# can follow. `tuned_lqr` runs it as the designs of 2.3 do, so the gain found here is
# theirs (`docs/design-rules.md` gives every rule).

# %%
vehicle = VehicleParams.paper()
linear = quarter_car(vehicle).linearize()
limit = force_limit(vehicle, ActuatorParams.paper())  # 86.2 kN either way
ceiling = hydraulic_mode(vehicle, ActuatorParams.paper()) / FORCE_LOOP_CROSSOVER_RATIO
search, _ = tuned_lqr(vehicle, "C", SPEED, limit, ceiling)
bounds = RMSBounds.paper(vehicle, force_authority=limit)  # 3 sigma: travel, wheel load, force
K_lqr = search.K
print(search.summary())
print("K =", np.array2string(K_lqr.ravel(), precision=4), "(u = -K x, N per state unit)")

# %%
rms_keys = ["body_accel", "suspension_deflection", "dynamic_tire_load", "actuator_force"]
pd.DataFrame(
    {"passive": [search.passive_rms[k] for k in rms_keys],
     "LQR": [search.rms[k] for k in rms_keys]},
    index=[f"RMS {k}" for k in rms_keys],
).assign(**{"LQR / passive": lambda d: d["LQR"] / d["passive"]})

# %% [markdown]
# ## 2.2 Stability margins
#
# The loop is broken at the force command: $L(s) = K (sI - A)^{-1} B$. The
# lower gain margin is $-\infty$ dB because the passive plant is stable (the
# loop may be opened completely); the phase margin sits at the body-mode
# crossover near 18 rad/s.

# %%
lqr_margins = loop_margins(linear, K_lqr)
print(lqr_margins.summary())

# %%
# L, S = 1/(1 + L) and T on a grid, with the margins marked (synthesis.frequency)
lqr_loop = loop_response(linear, K_lqr, frequency_grid(0.1, 1000.0, 800))
fig = plot_loop_bode({"LQR": lqr_loop},
                     title=f"LQR loop at the actuator input: PM "
                           f"{lqr_loop.margins.phase_margin_deg:.1f} deg, GM "
                           f"+{lqr_loop.margins.gain_margin_upper_db:.1f} dB")

# %% [markdown]
# ## 2.3 The three active designs
#
# `build_design` puts a plant and a controller together. Every active design
# commands the force increment about the static load, clipped at the
# cylinder's authority, and an inner force loop (27), its gain $k_p$ the coupled
# hydraulic mode or four times the wheel hop, whichever is higher (532 1/s for
# the truck), makes the valve-controlled cylinder follow it:
#
# * **LQR**: full-state feedback with the tuned weights;
# * **LQG**: the same gain on a discrete Kalman filter's estimate from the
#   sensors of the paper's 3.1(2): suspension deflection, body acceleration,
#   body and wheel velocity;
# * **FPL**: the paper's scheme, impedance model (35) and fuzzy PID position
#   loop (39)-(43) around the LQG.
#
# Each design also carries the ideal-force quarter car and its outer controller,
# where the margins are evaluated (discrete, at the controller's 1 ms period).

# %%
designs = {name: build_design(name, vehicle=vehicle, speed=SPEED, road_class="C")
           for name in ("lqr", "lqg", "fpl")}
for name, design in designs.items():
    print(f"{name.upper()}: {len(design.controller.state_names)} controller states, "
          f"plant step {design.dt * 1e3:g} ms, period {design.controller.period * 1e3:g} ms")
    for note in design.notes:
        print(f"    {note}")

# %%
design_margins = {name: loop_margins(d.margin_plant, d.margin_controller.linearize())
                  for name, d in designs.items()}
pd.DataFrame(
    {name.upper(): {
        "closed loop stable": m.closed_loop_stable,
        "gain margin up [dB]": m.gain_margin_upper_db,
        "phase margin [deg]": m.phase_margin_deg,
        "delay margin [ms]": m.delay_margin_ms,
        "sensitivity peak Ms": m.sensitivity_peak,
        "disk margin alpha": m.disk_margin,
    } for name, m in design_margins.items()}
)

# %% [markdown]
# The LQG keeps the LQR's margins at the actuator input: its Kalman filter
# takes the *measured* actuator force (a plant output) as its known input, not
# its own command, so a gain or phase error at the actuator reaches the
# estimate too and the loop seen from there is $K (sI - A)^{-1} B$ again. (The
# classical loss of LQG margins appears when the filter is fed the command.)
# The FPL's extra loops barely move the margins.

# %% [markdown]
# ### The designs in the frequency domain
#
# `frequency_study` takes the designs' linear closed loops (the plant linearised at its
# equilibrium, each controller at its operating point, joined with the simulator's
# timing) and gives the transmissibility from the road height, the response PSDs on the
# class C road at 10 m/s and each loop at the force command. The rings are the quarter
# car's invariant points: at the wheel-hop frequency $\sqrt{k_t/m_u}$ the body
# acceleration is $k_t/m_s$ per metre of road whatever acts between the masses, and at
# $\sqrt{k_t/(m_s+m_u)}$ the suspension deflection is $(m_s+m_u)/m_s$ (exact without tire
# damping; the truck's tire damping makes them markers). No controller can move them:
# above the wheel hop the active designs keep the body acceleration near $k_t/m_s$
# (about 350 (m/s$^2$)/m for the truck) where the passive suspension rolls off.
# `suspension-ocp frequency --controller passive,lqr,fpl --out DIR` writes the same
# figures and their CSV files.

# %%
freq = frequency_study([build_design("passive", vehicle=vehicle)] + list(designs.values()),
                       road_class="C", speed=SPEED)
fig = plot_transmissibility({n: d.transmissibility for n, d in freq.designs.items()},
                            invariant_points=freq.invariant_points,
                            title=f"Transmissibility from the road height ({freq.road_label})")
pd.DataFrame({n: {k.split(" [")[0]: v for k, v in d.rms.items()}
              for n, d in freq.designs.items()}).rename_axis("RMS over 0.1 .. 100 Hz (SI)")

# %%
fig = plot_nyquist({n.upper(): d.loop for n, d in freq.designs.items() if d.loop is not None},
                   title="Nyquist plot at the force command (ideal-force car)")

# %% [markdown]
# ## 2.4 The comfort / grip trade-off
#
# `pareto_front` solves the H2 state-feedback LMI for the smallest RMS body
# acceleration under a sweep of RMS tire-load bounds (with the paper's travel
# and force bounds). Each point is an optimal full-state design; the passive
# suspension and the LQR baseline sit above the front. The front's gains are
# free (any full-state gain meeting the RMS bounds, no margin floor), while the
# LQR is held to the paper's weight structure and to the margins of 2.1.

# %%
front = pareto_front(linear, roughness="C", speed=SPEED, tire_load_bounds=10, bounds=bounds,
                     progress=False)
ax = plot_pareto(front, markers={
    "passive": (search.passive_rms["body_accel"], search.passive_rms["dynamic_tire_load"]),
    "LQR": (search.rms["body_accel"], search.rms["dynamic_tire_load"]),
})
print(f"{int(front.feasible.sum())} of {len(front)} points feasible, "
      f"solved in {front.solve_time:.2f} s")

# %% [markdown]
# ## 2.5 The paper's study, short
#
# `run_paper_study` simulates PS, LQR and FPL on the class C road and on the
# bump at 36 km/h, sweeps the speed for Figure 8, and writes CSV, Markdown and
# PNG files. `fast=True` shortens every record to 2 s (the paper's is 10 s),
# so the numbers here are indicative; `suspension-ocp reproduce` writes the
# full results.

# %%
study_dir = tempfile.TemporaryDirectory(prefix="suspension_ocp_study_")  # removed at exit
out_dir = Path(study_dir.name)
settings = StudySettings(sweep_speeds_kmh=(5.0, 35.0)) if FAST else StudySettings()
study = run_paper_study(out_dir=out_dir, settings=settings, fast=True, progress=False)
table5_md = (out_dir / "table5.md").read_text(encoding="utf-8")
display(Markdown(table5_md))

# %% [markdown]
# As the project's notes say, the absolute RMS values of Table 5 cannot come
# out of Table 4's parameters (the passive ratio of acceleration to deflection
# alone is off by a factor of about 20), so compare the orderings and the
# decline ratios against PS.

# %%
decline = pd.DataFrame({
    (road, name.upper()): {
        k: 100.0 * (1.0 - by_ctrl[name][k] / by_ctrl["passive"][k])
        for k in ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")
    }
    for road, by_ctrl in study["table5"].items() for name in by_ctrl if name != "passive"
})
decline.rename_axis("decline vs PS [%]")

# %%
display(Image(filename=str(out_dir / "fig9b_bump.png")))
display(Image(filename=str(out_dir / "fig8_speed_sweep.png")))

# %% [markdown]
# ## 2.6 The same designs on a passenger car
#
# The shipped car (`--vehicle car`: 400 kg / 40 kg, 20 kN/m, 1500 N s/m, 200 kN/m)
# has no actuator table, so `build_design` sizes one for it, and every other number
# (force limit, LQR weights, impedance, fuzzy-PID gains, washout) follows from the
# car's own body and wheel modes, travel and static load. Here on the ideal-force car,
# stationary RMS on the class C road at 15 m/s. The car's well-damped passive suspension
# leaves little to gain on all three indicators at once: the trade-off itself is the
# point (`docs/design-rules.md`).

# %%
car = load_vehicle("car").vehicle
car_lin = quarter_car(car).linearize()
car_passive = closed_loop_rms(car_lin, np.zeros((1, 4)), roughness="C", speed=15.0)
car_table = {}
for name in ("lqr", "lqg", "fpl"):
    d = build_design(name, vehicle=car, speed=15.0, ideal_force=True)
    rms = controller_rms(car_lin, d.margin_controller.linearize(), roughness="C", speed=15.0)
    car_table[name.upper()] = {k: 100 * (1 - rms[k] / car_passive[k]) for k in rms_keys[:3]}
print(*build_design("fpl", vehicle=car, speed=15.0, ideal_force=True).notes[:2], sep="\n")
pd.DataFrame(car_table).rename_axis("reduction vs passive [%]")
