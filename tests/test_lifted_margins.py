"""Tests of synthesis/lifted_margins.py and the hydraulic-loop margins of a design.

References: closed forms of a sampled integrator loop, python-control
(``stability_margins``, ``feedback``) on the same sampled loop, the
classical SISO margins of ``loop_margins`` for a single-rate loop, lifting
invariants (an LTI loop written over a frame of two ticks keeps its gain and
phase margins), and closed-loop eigenvalues of ``discrete_closed_loop`` with
the controller scaled by the reported gain margin.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.linalg as sla

from suspension_ocp.exceptions import ControllerError, SuspensionOCPError
from suspension_ocp.models.linear import LinearSystem
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.synthesis.closed_loop import discrete_closed_loop, loop_transfer
from suspension_ocp.synthesis.lifted_margins import (
    inner_closed_plant,
    lifted_loop,
    lifted_loop_margins,
)
from suspension_ocp.synthesis.margins import loop_margins


def _integrator() -> LinearSystem:
    return LinearSystem(A=[[0.0]], B=[[1.0]], E=np.zeros((1, 0)), C=[[1.0]], D=[[0.0]],
                        F=np.zeros((1, 0)), state_names=("x [m]",), input_names=("u [m/s]",),
                        disturbance_names=(), output_names=("x [m]",))


def _gain(K: np.ndarray, names: tuple[str, ...], period: float, ticks: int = 1,
          command: str = "u [m/s]") -> LinearSystem:
    """Static ``u = -K y`` at every tick, as a (lifted) discrete LinearSystem."""
    K = np.atleast_2d(K)
    n = K.shape[1]
    D = np.kron(np.eye(ticks), -K)
    ins = names if ticks == 1 else tuple(f"tick{j}.{x}" for j in range(ticks) for x in names)
    outs = (command,) if ticks == 1 else tuple(f"tick{j}.{command}" for j in range(ticks))
    return LinearSystem(A=np.zeros((0, 0)), B=np.zeros((0, n * ticks)), E=np.zeros((0, 0)),
                        C=np.zeros((ticks, 0)), D=D, F=np.zeros((ticks, 0)), state_names=(),
                        input_names=ins, disturbance_names=(), output_names=outs,
                        period=period * ticks, ticks=ticks)


@pytest.mark.parametrize("K, T", [(100.0, 1e-3), (900.0, 1e-3), (50.0, 5e-3)])
def test_sampled_integrator_closed_form(K, T):
    # L(z) = K T / (z - 1): pole 1 - K T, so the gain may grow by 2 / (K T); |L| = 1 at
    # w_c = (2/T) asin(K T / 2), where PM = pi/2 - w_c T / 2; delay margin PM / w_c
    m = lifted_loop_margins(_integrator(), _gain(np.array([[K]]), ("x [m]",), T))
    wc = 2 / T * math.asin(K * T / 2)
    pm = math.pi / 2 - wc * T / 2
    assert m.closed_loop_stable
    assert m.gain_margin_upper_db == pytest.approx(20 * math.log10(2 / (K * T)), abs=1e-8)
    assert m.upper_gain_frequency == pytest.approx(math.pi / T, rel=1e-6)  # z = -1
    assert m.gain_margin_lower_db == -math.inf
    assert m.phase_margin_deg == pytest.approx(math.degrees(pm), abs=1e-7)
    assert m.gain_crossover_frequency == pytest.approx(wc, rel=1e-7)
    assert m.delay_margin_ms == pytest.approx(1e3 * pm / wc, rel=1e-7)


@pytest.fixture(scope="module")
def car():
    return quarter_car(VehicleParams.paper()).linearize()


def _lqr(sys, q):
    P = sla.solve_continuous_are(sys.A, sys.B, np.diag(q), np.eye(1))
    return sys.B.T @ P


GAINS = [[1e14, 1e13, 1e12, 1e10], [1e12, 1e12, 1e10, 1e8]]


@pytest.mark.parametrize("q", GAINS)
@pytest.mark.parametrize("T", [1e-3, 5e-3])
def test_single_rate_matches_python_control(car, q, T):
    K = _lqr(car, q)
    full = dataclasses.replace(car, C=np.eye(4), D=np.zeros((4, 1)), F=np.zeros((4, 2)),
                               output_names=car.state_names)
    ctrl = _gain(K, car.state_names, T, command=car.input_names[0])
    m = lifted_loop_margins(full, ctrl)
    L = loop_transfer(full, ctrl).to_control()
    gm, pm, _, wpc, wgc, _ = control.stability_margins(L)
    assert m.closed_loop_stable
    if math.isfinite(gm):
        assert m.gain_margin_upper_db == pytest.approx(20 * math.log10(gm), abs=1e-3)
        assert m.upper_gain_frequency == pytest.approx(wpc, rel=1e-3)
    assert m.phase_margin_deg == pytest.approx(abs(pm), abs=1e-3)  # a magnitude when stable
    assert m.gain_crossover_frequency == pytest.approx(wgc, rel=1e-3)
    # the closed loop: python-control's negative feedback of the same loop
    cl = np.sort_complex(control.poles(control.feedback(L, 1)))
    ours = m.closed_loop_poles[np.abs(m.closed_loop_poles) > 1e-12]  # less the held command's
    assert np.allclose(np.sort_complex(ours), cl, atol=1e-9)
    # and the classical sweep of loop_margins, every margin
    ref = loop_margins(full, ctrl)
    for f in ("gain_margin_upper_db", "phase_margin_deg", "delay_margin_ms", "disk_margin"):
        assert getattr(m, f) == pytest.approx(getattr(ref, f), rel=1e-3, abs=1e-6), f


@pytest.mark.parametrize("q", GAINS)
def test_lifted_lti_loop_keeps_its_margins(car, q):
    # the same 0.5 ms gain written as a two-tick controller of a 1 ms frame: the lifted loop's
    # eigenvalues are the SISO loop at the two aliased frequencies, so a uniform gain or phase
    # destabilises both at the same size
    K = _lqr(car, q)
    full = dataclasses.replace(car, C=np.eye(4), D=np.zeros((4, 1)), F=np.zeros((4, 2)),
                               output_names=car.state_names)
    one = lifted_loop_margins(full, _gain(K, car.state_names, 5e-4, command="F [N]"))
    two = lifted_loop_margins(full, _gain(K, car.state_names, 5e-4, ticks=2, command="F [N]"))
    assert two.period == pytest.approx(1e-3)
    assert two.closed_loop_stable == one.closed_loop_stable
    assert two.phase_margin_deg == pytest.approx(one.phase_margin_deg, abs=1e-4)
    if math.isfinite(one.gain_margin_upper_db):
        assert two.gain_margin_upper_db == pytest.approx(one.gain_margin_upper_db, abs=1e-4)
    else:
        assert two.gain_margin_upper_db == math.inf
    assert two.disk_margin == pytest.approx(one.disk_margin, rel=1e-3)


def test_gain_margin_is_where_the_scaled_loop_goes_unstable(car):
    # independent path: scale the controller by the reported margin and close the loop with
    # discrete_closed_loop (its own lifting and timing)
    K = _lqr(car, GAINS[0])
    lagged = dataclasses.replace(car, C=np.eye(4), D=np.zeros((4, 1)), F=np.zeros((4, 2)),
                                 output_names=car.state_names)
    T = 5e-3  # slow sampling: a finite upper gain margin
    ctrl = _gain(K, car.state_names, T, ticks=2, command="F [N]")
    m = lifted_loop_margins(lagged, ctrl)
    assert math.isfinite(m.gain_margin_upper_db)
    g = 10 ** (m.gain_margin_upper_db / 20)
    for f, stable in ((0.999, True), (1.001, False)):
        scaled = dataclasses.replace(ctrl, D=ctrl.D * g * f)
        assert discrete_closed_loop(lagged, scaled).is_stable() == stable


def test_lifted_loop_shape_and_errors(car):
    K = _lqr(car, GAINS[0])
    full = dataclasses.replace(car, C=np.eye(4), D=np.zeros((4, 1)), F=np.zeros((4, 2)),
                               output_names=car.state_names)
    L = lifted_loop(full, _gain(K, car.state_names, 5e-4, ticks=2, command="F [N]"))
    assert L.ticks == 2 and len(L.input_names) == 2 and len(L.output_names) == 2
    assert np.allclose(np.triu(L.D), 0.0)  # a tick's command never sees its own tick
    with pytest.raises(SuspensionOCPError, match="continuous-time"):
        lifted_loop(full.discretize(1e-3), _gain(K, car.state_names, 1e-3))
    with pytest.raises(ControllerError, match="discrete LinearSystem"):
        lifted_loop(full, K)


def test_inner_closed_plant_measures_under_the_previous_command():
    # plant y = x + u (feedthrough), x' = -x + u; inner gain u = r - 0 * y, so the frame
    # output at its start must not see the reference that arrives with it (D = 0)
    p = LinearSystem(A=[[-1.0]], B=[[1.0]], E=np.zeros((1, 0)), C=[[1.0]], D=[[1.0]],
                     F=np.zeros((1, 0)), state_names=("x [m]",), input_names=("u [N]",),
                     disturbance_names=(), output_names=("y [m]",))
    inner = LinearSystem(A=np.zeros((0, 0)), B=np.zeros((0, 1)), E=np.zeros((0, 1)),
                         C=np.zeros((1, 0)), D=[[0.0]], F=[[1.0]], state_names=(),
                         input_names=("y [m]",), disturbance_names=("r [N]",),
                         output_names=("u [N]",), period=0.1)
    sys = inner_closed_plant(p, inner, 3)
    assert sys.period == pytest.approx(0.3)
    assert np.allclose(sys.D[0], 0.0)
    # a constant reference r = 1 from rest: after one frame y = x + u_prev with
    # x = 1 - exp(-0.3) (ZOH of x' = -x + 1) and u_prev = 1
    x1 = sys.A @ np.zeros(sys.n_states) + sys.B[:, 0]
    assert float(sys.C[0] @ x1) == pytest.approx(1 - math.exp(-0.3) + 1.0, rel=1e-12)


# ------------------------------------------------- the hydraulic designs (slow: builds)


@pytest.fixture(scope="module")
def truck_designs():
    from suspension_ocp.studies.designs import build_design

    return {name: build_design(name) for name in ("lqr", "lqg", "fpl")}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lqr", "lqg", "fpl"])
def test_truck_designs_meet_the_floor_at_the_hydraulic_loop(truck_designs, name):
    from suspension_ocp.cli.cmd_margins import HYDRAULIC_DELAY_FLOOR_MS
    from suspension_ocp.studies.hydraulic_loop import HYDRAULIC_BREAKS, design_hydraulic_margins
    from suspension_ocp.testing import assert_margins

    breaks = design_hydraulic_margins(truck_designs[name])
    assert [w for w, _ in breaks] == list(HYDRAULIC_BREAKS)
    for _, m in breaks:
        assert m.closed_loop_stable
    assert_margins(truck_designs[name], loop="hydraulic", min_gain_margin_db=6.0,
                   min_phase_margin_deg=45.0, min_delay_margin_ms=HYDRAULIC_DELAY_FLOOR_MS)


@pytest.mark.slow
def test_spool_gain_margin_is_the_valve_gain_the_design_tolerates(truck_designs):
    # independent path: the design's lifted controller scaled by the margin, closed around
    # the hydraulic plant by discrete_closed_loop (the simulator's multi-rate timing)
    from suspension_ocp.studies.hydraulic_loop import design_hydraulic_margins

    d = truck_designs["lqr"]
    (_, spool), _ = design_hydraulic_margins(d)
    g = 10 ** (spool.gain_margin_upper_db / 20)
    plant, ctrl = d.plant.linearize(), d.controller.linearize()
    assert discrete_closed_loop(plant, ctrl).is_stable()
    for f, stable in ((0.999, True), (1.001, False)):
        scaled = dataclasses.replace(ctrl, C=ctrl.C * g * f, D=ctrl.D * g * f,
                                     F=ctrl.F * g * f)
        assert discrete_closed_loop(plant, scaled).is_stable() == stable


@pytest.mark.slow
def test_force_demand_break_closed_loop_matches_the_full_loop(truck_designs):
    # the force-demand break's nominal closed loop is the design's whole closed loop: the
    # same nonzero eigenvalues as discrete_closed_loop of the plant and the lifted cascade
    from suspension_ocp.studies.hydraulic_loop import design_hydraulic_margins

    d = truck_designs["lqg"]
    _, (_, demand) = design_hydraulic_margins(d)
    full = discrete_closed_loop(d.plant.linearize(), d.controller.linearize()).poles()
    ours = demand.closed_loop_poles

    def nonzero(p):
        return np.sort_complex(p[np.abs(p) > 1e-9])

    assert np.allclose(nonzero(ours), nonzero(full), atol=1e-7)


@pytest.mark.slow
def test_margins_cli_hydraulic_loop_exit_0_for_the_truck(capsys):
    from suspension_ocp.cli import main

    for name in ("lqr", "lqg", "fpl"):
        code = main(["margins", "--loop", "hydraulic", "--controller", name,
                     "--min-gain-margin-db", "6", "--min-phase-margin-deg", "45"])
        out = capsys.readouterr().out
        assert code == 0, out
        assert "break at the spool command" in out and "break at the force demand" in out
        assert "gain crossover" in out and "phase crossovers" in out and "ms" in out


def test_hydraulic_margins_refuse_what_has_no_hydraulic_loop():
    from suspension_ocp.studies.designs import build_design
    from suspension_ocp.studies.hydraulic_loop import (
        design_hydraulic_margins,
        robust_hydraulic_margins,
    )
    from suspension_ocp.testing import assert_margins

    passive = build_design("passive")
    with pytest.raises(ControllerError, match="no hydraulic loop"):
        design_hydraulic_margins(passive)
    with pytest.raises(ControllerError, match="must be a Design"):
        design_hydraulic_margins("lqr")
    with pytest.raises(ControllerError, match="no hydraulic loop"):
        robust_hydraulic_margins(passive, factors=(0.8,))
    with pytest.raises(SuspensionOCPError, match="loop must be"):
        assert_margins(passive, loop="spool")
    m = lifted_loop_margins(_integrator(), _gain(np.array([[100.0]]), ("x [m]",), 1e-3))
    with pytest.raises(SuspensionOCPError, match="needs a Design"):
        assert_margins(m, loop="hydraulic")


@pytest.mark.slow
def test_robust_hydraulic_margins_vary_one_parameter_at_a_time(truck_designs):
    from suspension_ocp.studies.hydraulic_loop import ACTUATOR_VARIATIONS, robust_hydraulic_margins

    d = truck_designs["lqr"]
    with pytest.raises(ControllerError, match="factors"):
        robust_hydraulic_margins(d, factors=(0.0,))
    rows = robust_hydraulic_margins(d, factors=(1.0,))
    assert [label for label, _ in rows] == ["nominal"] + [f"{n} x1" for n in
                                                         ACTUATOR_VARIATIONS]
    # a factor of 1 rebuilds the nominal plant: the same margins at every break
    for _, breaks in rows[1:]:
        for (_, m), (_, ref) in zip(breaks, rows[0][1], strict=True):
            assert m.gain_margin_upper_db == pytest.approx(ref.gain_margin_upper_db, abs=1e-9)
            assert m.phase_margin_deg == pytest.approx(ref.phase_margin_deg, abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lqr", "lqg", "fpl"])
def test_margins_cli_hydraulic_loop_exit_0_for_the_car(capsys, name):
    """Issue 11's must-show on the shipped car: its sized actuator (the oil spring held at
    15 k_s) leaves the force loop a valve-gain margin, so every design meets the floor."""
    from suspension_ocp.cli import main

    code = main(["margins", "--loop", "hydraulic", "--controller", name, "--vehicle", "car",
                 "--min-gain-margin-db", "6", "--min-phase-margin-deg", "45"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "all margins meet their bounds" in out
