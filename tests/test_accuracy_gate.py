"""Table 5's accuracy gate: the fast path against RK4 at 0.1 ms, all six cases.

Each case runs as ``suspension-ocp reproduce`` runs it (the design's chosen plant
step and integrator, its controller periods, the whole-record compiled loop);
the reference is the same design, road and controller periods with the plant
integrated by classical RK4 at 0.1 ms, a step at which RK4 has converged on
these records (halving it moves the indicators by less than 1e-5 relative,
``docs/simulation.md``). The gate is 0.5 % on each of the three RMS indicators
(the issue's bound); the step chooser aims at half of it.
"""

from __future__ import annotations

import pytest

from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.paper import INDICATORS, StudySettings, run_paper_case

GATE = 5e-3  # relative


@pytest.mark.slow
@pytest.mark.parametrize("road_name", ["iso-c", "bump"])
@pytest.mark.parametrize("name", ["passive", "lqr", "fpl"])
def test_table5_indicators_are_within_half_a_percent_of_rk4_at_0p1_ms(name, road_name):
    s = StudySettings()
    design, road, fast = run_paper_case(name, road_name, speed=s.speed, settings=s)
    ref = simulate(design.plant, design.controller, road, dt=1e-4, integrator="rk4")
    assert ref.metadata["integrator"] == "rk4" and ref.metadata["dt_s"] == 1e-4
    assert fast.metadata["dt_s"] > ref.metadata["dt_s"]  # the fast path takes larger steps
    for key in INDICATORS:
        err = fast.metrics[key] / ref.metrics[key] - 1.0
        assert abs(err) < GATE, (key, err)
