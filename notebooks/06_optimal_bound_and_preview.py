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
# # 6. The optimal bound, and what preview would buy
#
# How good can a suspension on this actuator be at all? `optimal_bound`
# answers for one road record: given the *whole* road in advance, it chooses
# the force at every 1 ms sample that minimises the paper's combined objective
# (the mean of the squared body acceleration, suspension deflection and
# dynamic tire load, each normalised by the passive truck's RMS on the same
# record; passive scores 1) within the actuator's authority, the travel and
# with the tire on the road. No controller, causal or not, can score lower on
# that record.
#
# Between the causal designs and that bound lies what knowing the road ahead
# is worth. The package has no preview controller; section 6.3 builds the
# textbook one here (an LQ controller that sees the next $N$ samples of road
# velocity, e.g. from a camera or from the front axle), with scipy, on the same
# discretised car, to see how much of the gap each horizon closes.
#
# Set `SUSPENSION_OCP_FAST=1` for a shorter record and fewer horizons (the CI does).

# %%
import os

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import scipy.linalg as sla

import suspension_ocp as so
from suspension_ocp.studies.design_rules import force_limit
from suspension_ocp.studies.paper import design_scores
from suspension_ocp.synthesis.bound import BOUND_SIGNALS, bound_objective

FAST = os.environ.get("SUSPENSION_OCP_FAST", "0") == "1"
SPEED = 10.0  # m/s
RECORD = 2.0 if FAST else 5.0  # s of class C road
PERIOD = 1e-3  # s: the designs' period, and the bound's
HORIZONS_MS = (0, 10, 50, 100, 200) if FAST else (0, 10, 50, 100, 200, 300, 500)
SEED = 11
pd.set_option("display.float_format", "{:.4g}".format)
print(f"fast mode: {FAST}")

# %% [markdown]
# ## 6.1 The bound and the designs on one record
#
# `design_scores` solves the bound (CasADi `Opti` + IPOPT; a convex QP) and
# scores each design on the same objective, every design on the ideal-force
# truck at 1 ms, with the bound's force limit (the actuator's incremental
# authority, 86.2 kN).

# %%
truck = so.VehicleParams.paper()
road = so.iso8608_road("C", speed=SPEED, duration=RECORD, dt=PERIOD, seed=SEED)
authority = force_limit(truck, so.ActuatorParams.paper())  # N, either way
bound, scores = design_scores(road, vehicle=truck)
print(f"IPOPT: {bound.status} in {bound.solve_time:.2f} s; bound {bound.objective:.4f}")
assert bound.status == "Solve_Succeeded"
# The simulator's passive truck and the bound's own discretisation agree: passive
# scores 1 (to the rounding of two exact integrations).
assert np.isclose(scores["passive"], 1.0, rtol=1e-6), scores["passive"]
for name, score in scores.items():
    assert score >= bound.objective * (1 - 1e-6), (name, score)  # nothing beats the bound
pd.DataFrame({"objective": {**scores, "bound": bound.objective}}).assign(
    **{"x bound": lambda d: d["objective"] / bound.objective})

# %% [markdown]
# The bound's force and travel stay inside their limits; what it does with its
# foresight shows in the force: it moves before the road does.

# %%
peak = float(np.max(np.abs(bound.force)))
assert peak <= authority * (1 + 1e-6)
print(f"bound: RMS force {bound.rms['actuator_force'] / 1e3:.1f} kN, peak {peak / 1e3:.1f} kN "
      f"of {authority / 1e3:.1f} kN; "
      f"peak travel {1e3 * np.max(np.abs(bound.signals['suspension_deflection'])):.1f} mm "
      f"(limit {1e3 * truck.travel_limit:g} mm)")

# %% [markdown]
# ## 6.2 The car the bound optimises over
#
# The bound discretises the linearised ideal-force truck exactly for a force
# held over each period and a road linear in time over it (the simulator's
# road): $x_{k+1} = A_d x_k + b_u u_k + b_v v_k$ with $v_k$ the road velocity
# over the period, and the three signals $y_k = C x_k + D u_k + F v_k$. The
# same matrices here, from `LinearSystem.discretize`.

# %%
lin = so.quarter_car(truck).linearize()
i_v = lin.disturbance_index("road_velocity")
disc = lin.discretize(PERIOD)
Ad, bu, bv = disc.A, disc.B[:, 0], disc.E[:, i_v]
rows = [lin.output_index(k) for k in BOUND_SIGNALS]
C, D, F = lin.C[rows], lin.D[rows, 0], lin.F[rows, i_v]
W = np.diag([1.0 / bound.normalisers[k] ** 2 for k in BOUND_SIGNALS])  # the objective's weights
n = bound.time.size
t_grid = np.arange(n + 1) * PERIOD
v = np.diff(np.interp(t_grid, road.time, road.height)) / PERIOD  # road velocity per period

# %% [markdown]
# ## 6.3 An LQ controller with preview
#
# With $N$ samples of preview the controller knows $v_k, \dots, v_{k+N-1}$: they
# join the state as a shift register, $p_{k+1} = S p_k + e_N v_{k+N}$, the newest
# sample unknown (white, zero mean). The LQ problem on $z = [x; p]$ with the
# objective's weights, $\sum_k y_k^T W y_k$, is one discrete Riccati equation
# (`scipy.linalg.solve_discrete_are`), and its gain is the optimal causal
# controller with that preview for a white road velocity (certainty
# equivalence: the unseen samples are replaced by their mean, zero). $N = 0$ is
# the best causal full-state controller for this objective. No force limit is
# imposed; each run is checked against the bound's constraints afterwards.

# %%
def preview_run(N):
    """Closed-loop run of the N-sample preview LQ on the record: (force, signals)."""
    nz = 4 + N
    Az = np.zeros((nz, nz))
    Az[:4, :4] = Ad
    H = np.zeros((3, nz))
    H[:, :4] = C
    if N:
        Az[:4, 4] = bv  # the current sample drives the car
        Az[4:-1, 5:] = np.eye(N - 1)  # and the register shifts
        H[:, 4] = F
    Bz = np.zeros((nz, 1))
    Bz[:4, 0] = bu
    Q, S, R = H.T @ W @ H, H.T @ W @ D[:, None], np.atleast_2d(D @ W @ D)
    P = sla.solve_discrete_are(Az, Bz, Q, R, s=S)
    K = np.linalg.solve(R + Bz.T @ P @ Bz, Bz.T @ P @ Az + S.T)[0]
    v_ahead = np.append(v, np.zeros(N))  # past the record's end: the mean
    x, force, sig = np.zeros(4), np.empty(n), np.empty((3, n))
    for k in range(n):
        force[k] = -(K[:4] @ x + K[4:] @ v_ahead[k:k + N])
        sig[:, k] = C @ x + D * force[k] + F * v[k]
        x = Ad @ x + bu * force[k] + bv * v[k]
    return force, dict(zip(BOUND_SIGNALS, sig))


preview = {}
for ms in HORIZONS_MS:
    N = int(round(ms * 1e-3 / PERIOD))
    force, sig = preview_run(N)
    # A feasible force history for the bound's problem (inside the authority and
    # the travel, the tire on the road) cannot score below the bound.
    assert np.max(np.abs(force)) < authority and np.max(np.abs(sig["suspension_deflection"])) \
        < truck.travel_limit and np.max(sig["dynamic_tire_load"]) < truck.static_wheel_load
    preview[ms] = {"objective": bound_objective(sig, bound.normalisers),
                   "peak force [kN]": np.max(np.abs(force)) / 1e3, "force": force}
    assert preview[ms]["objective"] >= bound.objective * (1 - 1e-6), ms
table = pd.DataFrame({ms: {k: val for k, val in p.items() if k != "force"}
                      for ms, p in preview.items()}).T.rename_axis("preview [ms]")
# A 200 ms look ahead (2 m at 10 m/s) buys a visible share of the gap.
assert preview[200]["objective"] < preview[0]["objective"] - 0.25 * (
    preview[0]["objective"] - bound.objective)
table.assign(**{"share of the gap closed": lambda d: (preview[0]["objective"] - d["objective"])
                / (preview[0]["objective"] - bound.objective)})

# %% [markdown]
# ## 6.4 What preview buys
#
# The causal LQ ($N = 0$) sits with the tuned designs: none of them sees the
# road, and the grid-searched LQR of the designs scores close to the best
# causal full-state gain for this objective. Each horizon closes part of the
# gap to the bound, most of it between 50 and 300 ms (0.5 to 3 m of road at
# 10 m/s, the reach of the wheel's and body's responses). On the full 5 s
# record (without `SUSPENSION_OCP_FAST`) 200 ms closes 72 % of the gap and
# 500 ms 97 %: the bound is, nearly all of it, the value of preview. What is
# left is what no run-time controller has: the bound knows where the record
# ends and fits its force to this one realisation.

# %%
fig, (ax_h, ax_f) = plt.subplots(2, 1, figsize=(10, 7.5), layout="constrained")
ax_h.plot(list(preview), [p["objective"] for p in preview.values()], "o-",
          label="LQ with preview (computed here)")
ax_h.axhline(bound.objective, color="k", lw=1.2, label=f"full-preview bound {bound.objective:.3f}")
for name, style in (("lqr", "--"), ("lqg", "-."), ("fpl", ":")):
    ax_h.axhline(scores[name], color="C3", ls=style, lw=1, label=f"{name.upper()} design "
                 f"{scores[name]:.3f}")
ax_h.set_xlabel("preview horizon [ms] (x 10 mm of road at 10 m/s)")
ax_h.set_ylabel("objective (passive = 1) [-]")
ax_h.grid(True, alpha=0.3)
ax_h.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.01, 0.5))
ax_h.set_title(f"truck, class C at {SPEED:g} m/s, {RECORD:g} s record (seed {SEED})")
window = (bound.time >= 0.5) & (bound.time <= 1.5)
ax_f.plot(bound.time[window], bound.force[window] / 1e3, "k", lw=1.2, label="bound")
for ms in (0, 200):
    ax_f.plot(bound.time[window], preview[ms]["force"][window] / 1e3, lw=0.9,
              label=f"LQ, {ms} ms preview")
ax_f.set_xlabel("time [s]")
ax_f.set_ylabel("actuator force [kN]")
ax_f.grid(True, alpha=0.3)
ax_f.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.01, 0.5))
title = ax_f.set_title("force histories")
