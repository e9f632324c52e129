"""Tests of the plant-step chooser (sim/steps.py): accuracy, never silently.

References: runs at a 4x finer step on records that are not the probe, the
stiffness survey's check-valve mode, and the 1e-5 s floor of the brief.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from suspension_ocp.control.force_loop import force_loop
from suspension_ocp.control.passive import passive
from suspension_ocp.exceptions import SimulationError, SimulationWarning
from suspension_ocp.models.coupled import hydraulic_quarter_car, stiffness_survey
from suspension_ocp.models.hydraulic.chamber import operating_point
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.road import bump_road, flat_road, iso8608_road
from suspension_ocp.sim.simulate import MIN_STEP, simulate
from suspension_ocp.sim.steps import PROBE_SEED, STEP_TOLERANCE, choose_step
from suspension_ocp.studies.designs import build_design

INDICATORS = ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")


@pytest.fixture(scope="module")
def fpl():
    return build_design("fpl")


def test_the_chosen_step_meets_the_tolerance_on_records_that_are_not_the_probe(fpl):
    choice = choose_step(fpl.plant, fpl.controller)
    assert fpl.dt == choice.dt and choice.integrator == "ros2w"
    assert fpl.controller.tick_period / choice.dt == round(fpl.controller.tick_period / choice.dt)
    # Other records than the probe's (1 s, seed 8608, bump at 0.3 s), at the design speed
    # the choice is made for: Table 5's class C seed over 4 s, the bump met at 1.2 s of 3 s.
    # Against a run at a quarter of the chosen step the indicators differ by less than the
    # tolerance. (At another speed the design, and its step, are chosen anew: the bump at
    # 15 m/s moves the body acceleration by 0.43 % between 0.5 and 0.125 ms.)
    assert PROBE_SEED != 2024
    roads = (iso8608_road("C", speed=10.0, duration=4.0, dt=0.01, seed=2024),
             bump_road(speed=10.0, onset=1.2, duration=3.0, dt=choice.dt / 4))
    for road in roads:
        coarse = simulate(fpl.plant, fpl.controller, road, dt=choice.dt)
        fine = simulate(fpl.plant, fpl.controller, road, dt=choice.dt / 4)
        for key in INDICATORS:
            assert coarse.metrics[key] == pytest.approx(fine.metrics[key], rel=STEP_TOLERANCE), (
                road.name, key)


def test_the_choice_is_recorded_and_cached(fpl):
    road = flat_road(0.05, 1e-3)
    res = simulate(fpl.plant, fpl.controller, road)
    step = res.metadata["step_choice"]
    assert res.metadata["dt_s"] == step["dt_s"] == fpl.dt
    assert step["tolerance"] == STEP_TOLERANCE and "class C" in step["probe"]
    assert step["rungs"][-1]["passed"] and not any(r["passed"] for r in step["rungs"][:-1])
    # A rebuilt design is a new object with the same Functions: the cached choice returns.
    again = build_design("fpl")
    assert again.controller is not fpl.controller
    assert choose_step(again.plant, again.controller) is choose_step(fpl.plant, fpl.controller)
    given = simulate(fpl.plant, fpl.controller, road, dt=fpl.dt)
    assert given.metadata["step_choice"] == {"how": "dt given by the caller"}


def test_exact_integration_needs_no_probe():
    qc = quarter_car()
    choice = choose_step(qc, passive(qc, period=2e-3))
    assert choice.dt == 2e-3 and choice.integrator == "exact" and choice.rungs == ()


def _car_and_actuator():
    """The issue's passenger car, with the default actuator scaled to it by hand.

    Areas, valve, chamber volumes, piston mass and friction scaled by the sprung-mass
    ratio 400/5580: the static load pressure stays at 0.39 p_s (about p_s/2) and the
    authority at 1.6 times the static corner load either way, as on the truck.
    """
    car = dataclasses.replace(VehicleParams.paper(), sprung_mass=400.0, unsprung_mass=40.0,
                              suspension_stiffness=2e4, suspension_damping=1500.0,
                              tire_stiffness=2e5)
    a = ActuatorParams.paper()
    s = car.sprung_mass / VehicleParams.paper().sprung_mass
    act = dataclasses.replace(
        a, piston_area=a.piston_area * s, annulus_area=a.annulus_area * s,
        port_area_gradient=a.port_area_gradient * s, chamber_volume_1=a.chamber_volume_1 * s,
        chamber_volume_2=a.chamber_volume_2 * s, piston_mass=a.piston_mass * s,
        viscous_friction=a.viscous_friction * s)
    return car, act


def test_a_passenger_car_with_a_sized_actuator_gets_a_step_above_the_floor():
    car, act = _car_and_actuator()
    op = operating_point(car, act)
    assert 0.3 < op.load_pressure / act.supply_pressure < 0.6
    assert op.push_authority > 1.5 * op.static_force and op.pull_authority > 1.5 * op.static_force
    plant = hydraulic_quarter_car(car, act)
    # The designs' force loop (0.5 ms) with a zero force demand: the cylinder and its loop
    # carrying the car, the hardest case for the step (docs/simulation.md).
    ctrl = force_loop(plant, k_p=300.0, period=5e-4)
    choice = choose_step(plant, ctrl)
    # Measured: 62.5 us, set by the dynamic tire load's sampling (the paper's tire damping
    # on a 40 kg wheel); 0.25 ms with a car tire's 150 N s/m.
    assert choice.dt >= MIN_STEP
    road = iso8608_road("C", speed=10.0, duration=0.5, dt=0.01, seed=4)
    res = simulate(plant, ctrl, road, dt=choice.dt)
    assert res.time[-1] == pytest.approx(0.5 - choice.dt) and np.all(np.isfinite(res.states))
    assert res.metrics["actuator_saturation_fraction"] == 0.0


def test_no_step_passing_is_an_error_naming_the_stiff_mode(hplant):
    # RK4 on an oil 1000 times stiffer: the check-valve mode scales with the bulk modulus.
    act = dataclasses.replace(ActuatorParams.paper(), bulk_modulus=7e11)
    plant = hydraulic_quarter_car(actuator=act)
    fastest = stiffness_survey(plant)["fastest_stress [1/s]"]
    assert fastest > 1e3 * stiffness_survey(hplant)["fastest_stress [1/s]"] * 0.5
    with pytest.raises(SimulationError) as info:
        # a 0.1 ms period keeps the ladder short: 0.1, 0.05, 0.025 ms (the next is < 1e-5 s)
        choose_step(plant, passive(plant, period=1e-4), integrator="rk4")
    msg = str(info.value)
    assert "no plant step passes the convergence check" in msg
    assert f"{fastest:.3g} 1/s" in msg and "check valves open" in msg
    assert "integrator='ros2'" in msg and "dt=" in msg and "1e-05 s" in msg


def test_a_step_below_the_floor_runs_only_with_a_warning():
    qc = quarter_car()
    with pytest.warns(SimulationWarning, match="below 1e-05 s"):
        res = simulate(qc, passive(qc), flat_road(0.01, 1e-3), dt=5e-6)
    assert res.metadata["dt_s"] == 5e-6
    with pytest.raises(SimulationError, match="tolerance must be"):
        choose_step(qc, passive(qc), integrator="rk4", tolerance=0.5)


def test_cli_simulate_takes_a_step_and_an_integrator(capsys):
    import json

    from suspension_ocp.cli import main

    def run(*extra):
        assert main(["simulate", "--controller", "lqr", "--road", "bump", "--duration", "1.5",
                     "--json", *extra]) == 0
        return json.loads(capsys.readouterr().out)

    chosen = run()
    assert chosen["settings"]["integrator"] == "ros2w" and chosen["settings"]["dt"] == 5e-4
    ref = run("--integrator", "rk4", "--dt", "1e-4")
    assert ref["settings"]["integrator"] == "rk4" and ref["settings"]["dt"] == 1e-4
    for key in INDICATORS:  # the design's chosen step against RK4 at 0.1 ms
        assert chosen[key] == pytest.approx(ref[key], rel=2 * STEP_TOLERANCE), key
    # the CLI says so on stderr, one line (it does not let warnings escape as tracebacks)
    assert main(["simulate", "--duration", "0.01", "--dt", "5e-6", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["settings"]["dt"] == 5e-6
    assert "warning: dt = 5e-06 s is below 1e-05 s" in err
