"""The optimal (full-preview) bound: consistent with the simulator, below every design."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from suspension_ocp.control.base import make_controller
from suspension_ocp.exceptions import SynthesisError
from suspension_ocp.road import bump_road, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import build_design
from suspension_ocp.synthesis.bound import BOUND_SIGNALS, bound_objective, optimal_bound


@pytest.fixture(scope="module")
def record():
    return iso8608_road("C", speed=10.0, duration=4.0, dt=0.01, seed=5)


@pytest.fixture(scope="module")
def bound(plant, record):
    return optimal_bound(plant.linearize(), record, period=1e-3)


def _score(name, record, bound):
    d = build_design(name, ideal_force=True)
    r = simulate(d.plant, d.controller, record, dt=d.dt, duration=bound.time[-1] + 1e-3)
    return bound_objective({k: r.signal(k)[:bound.time.size] for k in BOUND_SIGNALS},
                           bound.normalisers)


def test_passive_scores_one_through_the_simulator(record, bound):
    """The bound's exact discretisation and the simulator's (exact) integration agree."""
    # Both are the matrix exponential at 1 ms (the simulator's "auto" integrator on the
    # linear car); 1e-5 is the tolerance RK4 at 1 ms used to need.
    assert _score("passive", record, bound) == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("name", ["lqr", "fpl"])
def test_no_design_beats_the_bound(record, bound, name):
    assert bound.status == "Solve_Succeeded"
    assert bound.objective < _score(name, record, bound)


def test_constraints_hold(bound, vehicle):
    assert np.max(np.abs(bound.force)) <= 86e3 * (1 + 1e-6)
    assert np.max(np.abs(bound.states[:, 0])) <= vehicle.travel_limit * (1 + 1e-6)
    assert np.max(bound.signals["dynamic_tire_load"]) <= vehicle.static_wheel_load * (1 + 1e-6)


def test_optimal_force_replayed_open_loop_reproduces_the_states(plant, record, bound):
    """Feed the optimal force to the simulator as a command sequence: same trajectory."""
    y = ca.SX.sym("y", len(plant.output_names))
    r = ca.SX.sym("r", 1)
    player = make_controller("playback", xc=ca.SX.sym("x", 0), y=y, r=r, xc_next=ca.SX(0, 1),
                             u=r, period=1e-3, measurement_names=plant.output_names,
                             command_names=("actuator_force [N]",),
                             reference_names=("force [N]",))
    res = simulate(plant, player, record, duration=bound.time[-1] + 1e-3,
                   reference=bound.force.reshape(-1, 1))
    scale = np.max(np.abs(bound.states), axis=0)
    # RK4 (local error ~(|lambda| dt)^5 / 120 ~ 3e-7) over 4000 steps: 1e-4 of the range.
    assert np.max(np.abs(res.states[:bound.time.size] - bound.states) / scale) < 1e-4


def test_a_binding_force_limit_costs_performance(plant, bound):
    road = bump_road(speed=10.0, duration=2.0, dt=1e-3)
    loose = optimal_bound(plant.linearize(), road, period=2e-3, keep_contact=False)
    tight = optimal_bound(plant.linearize(), road, period=2e-3, force_limit=5e3,
                          keep_contact=False)
    assert np.max(np.abs(tight.force)) == pytest.approx(5e3, rel=1e-4)
    assert loose.objective < tight.objective < 1.0
    # With 5 kN the wheel cannot be kept on the road over the bump (passive lifts off):
    with pytest.raises(SynthesisError, match="keep_contact=False"):
        optimal_bound(plant.linearize(), road, period=2e-3, force_limit=5e3)
    with pytest.raises(SynthesisError, match="period must be"):
        optimal_bound(plant.linearize(), road, period=-1.0)
