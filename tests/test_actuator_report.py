"""Tests of ``suspension-ocp actuator``: the limits table, the force step, the envelope.

References: Table 4 (A1 = 5.67e-3 m^2, A2 = 1.26e-3 m^2, p_s = 25 MPa, m_s = 5580 kg),
the first-order error law (27) (63 % rise time 1/k_p), and the orifice law (11)-(12)
in steady flow, whose closed form gives the force margin proportional to
``1 - (v / v_0)^2`` (derived here, not taken from the code under test).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from suspension_ocp.cli import main
from suspension_ocp.exceptions import ParameterError
from suspension_ocp.plotting import plot_force_step, plot_force_velocity_envelope
from suspension_ocp.studies.actuator import (
    FORCE_DEMAND,
    STEP_TIME,
    force_step_response,
    force_velocity_envelope,
    report_text,
)

G = 9.80665
A1, A2, PS, MS = 5.67e-3, 1.26e-3, 25e6, 5580.0  # Table 4
PUSH, PULL = A1 * PS, A2 * PS  # 141.75 kN, 31.5 kN (p_o = 0)
WEIGHT = MS * G
# Documented defaults the paper does not give (ActuatorParams field docs): C_d w x_v,max.
CD, RHO, W, XMAX, BP, DPT = 0.7, 860.0, 0.0845, 2.0e-3, 1500.0, 1.0e6
KX = CD * W * math.sqrt(2.0 / RHO) * XMAX  # full-spool orifice constant, q = KX sqrt(dp)

# The table prints 6 significant digits: a value is off by at most half a unit in the
# 6th digit, i.e. 5e-6 relative.
PRINT_REL = 5e-6


def _table(text: str) -> dict[str, float]:
    rows = {}
    for line in text.splitlines()[2:]:
        key, value = line.split()[:2]
        rows[key] = float(value)
    return rows


@pytest.fixture(scope="module")
def table() -> dict[str, float]:
    return _table(report_text())


def test_report_limits_are_table4_closed_forms(table):
    assert table["max_push_force"] == pytest.approx(PUSH, rel=PRINT_REL)
    assert table["max_pull_force"] == pytest.approx(PULL, rel=PRINT_REL)
    assert table["static_force"] == pytest.approx(WEIGHT, rel=PRINT_REL)
    # Authority about the operating point: the cylinder carries m_s g statically.
    assert table["push_authority"] == pytest.approx(PUSH - WEIGHT, rel=PRINT_REL)
    assert table["pull_authority"] == pytest.approx(PULL + WEIGHT, rel=PRINT_REL)
    assert table["static_load_pressure"] == pytest.approx(WEIGHT / A1, rel=PRINT_REL)
    # Full spool at the rated 12.5 MPa drop per land: v = KX sqrt(dp) / A1.
    assert table["max_velocity"] == pytest.approx(KX * math.sqrt(12.5e6) / A1, rel=PRINT_REL)
    # Two trapped chambers at mid-stroke (V_a = A1 0.125 + 1.5e-4, V_b = A2 0.125 + 1.5e-4)
    # against the reduced mass of m_s and m_u.
    k_h = 7e8 * (A1**2 / (A1 * 0.125 + 1.5e-4) + A2**2 / (A2 * 0.125 + 1.5e-4))
    m_red = MS * 460.0 / (MS + 460.0)
    f_h = math.sqrt(k_h / m_red) / (2 * math.pi)
    assert table["hydraulic_natural_frequency"] == pytest.approx(f_h, rel=PRINT_REL)
    # The chosen plant step divides the loop period and respects the 1e-5 s floor ...
    ratio = table["force_loop_period"] / table["plant_step"]
    assert abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1
    assert table["plant_step"] >= 1e-5
    # ... and lies beyond RK4's stability limit (|lambda dt| < 2.79) at the stiffest mode
    # (check valves open, closed form in test_coupled): only an L-stable method takes it.
    assert table["fastest_mode_stress"] * table["plant_step"] > 2.79


@pytest.mark.parametrize(("k_p", "step"), [(300.0, 30e3), (300.0, -30e3), (100.0, 30e3)])
def test_force_step_rise_time_is_one_over_kp(k_p, step):
    res = force_step_response(k_p=k_p, step=step, duration=STEP_TIME + 25.0 / k_p)
    t = res.time
    demand = res.signal(FORCE_DEMAND)
    force = res.signal("actuator_force")
    before = t < STEP_TIME - 1e-9
    assert np.all(demand[before] == 0.0) and np.all(demand[~before] == step)
    # Flat road, zero demand: the plant sits at its equilibrium (1 N of 30 kN).
    assert np.max(np.abs(force[before])) < 1.0
    te = t[~before] - STEP_TIME
    err = (step - force[~before]) / step
    # (27) with a constant demand: e(t) = e(0) exp(-k_p t), so e falls to 1/e at
    # t = 1/k_p. The sampled loop and its valve may add 10 % (force_loop docstring).
    t63 = te[np.argmax(err <= math.exp(-1.0))]
    assert t63 == pytest.approx(1.0 / k_p, rel=0.10)
    # Settles on the demand within 2 % after 20 time constants (exp(-20) ~ 2e-9; what
    # remains is the body mode the force excites, which the loop rejects: measured 1.5 %
    # at the default 0.5 ms loop period, 0.3 % at 0.2 ms).
    assert np.max(np.abs(err[te > 20.0 / k_p])) < 0.02
    assert np.all(res.signal("force_loop.saturated") == 0.0)
    assert res.metadata["force_step"]["k_p"] == k_p


def test_force_step_rejects_bad_input():
    with pytest.raises(ParameterError, match="duration"):
        force_step_response(duration=0.015)
    with pytest.raises(ParameterError, match="step"):
        force_step_response(step=float("nan"))


@pytest.fixture(scope="module")
def envelope():
    v = np.concatenate([np.linspace(-2.2, 0.0, 12), np.linspace(0.1, 4.5, 12)])
    return force_velocity_envelope(velocities=v)


def test_envelope_at_zero_velocity_is_the_stall_force(envelope):
    v = envelope["velocity [m/s]"]
    zero = np.flatnonzero(v == 0.0)[0]
    # The cross-piston leakage C_a p_s = 5e-6 m^3/s passes the laminar core of both open
    # ports (slope 45/32 KX/sqrt(1 MPa) = 8e-9 m^3/(s Pa)): a drop of ~600 Pa in each
    # chamber, (A1 + A2) x 600 Pa = 4.2 N of force; 10 N bounds it.
    assert envelope["push_force [N]"][zero] == pytest.approx(PUSH, abs=10.0)
    assert envelope["pull_force [N]"][zero] == pytest.approx(PULL, abs=10.0)
    assert envelope["push_authority [N]"][zero] == pytest.approx(PUSH - WEIGHT, abs=10.0)
    assert envelope["pull_authority [N]"][zero] == pytest.approx(PULL + WEIGHT, abs=10.0)
    assert envelope["static_force [N]"] == pytest.approx(WEIGHT, rel=1e-12)


def test_envelope_falls_with_velocity_in_the_pumping_direction(envelope):
    v = envelope["velocity [m/s]"]
    push_side, pull_side = v >= 0.0, v <= 0.0
    assert np.all(np.diff(envelope["push_force [N]"][push_side]) < 0.0)
    # Pull pumps in retraction: its magnitude falls as v_p goes more negative.
    assert np.all(np.diff(envelope["pull_force [N]"][pull_side]) > 0.0)


def test_envelope_follows_the_orifice_law(envelope):
    # Steady flow through the open lands, q_1 = A1 |v|, q_2 = A2 |v|, dp = (q / KX)^2:
    # push (v >= 0) F = A1 p_s - (A1^3 + A2^3) v^2 / KX^2 - B_p v
    #                 = A1 p_s (1 - (v/v_push)^2) - B_p v, v_push^2 = KX^2 p_s / (A1^2 (1+n^3)),
    # and the mirror image for pull (v <= 0) with A2 p_s.
    n = A2 / A1
    v_push = KX * math.sqrt(PS / (A1**2 * (1 + n**3)))
    v_pull = KX * math.sqrt(n * PS / (A1**2 * (1 + n**3)))
    v = envelope["velocity [m/s]"]
    # Where a land's drop is below the 1 MPa laminar transition of the model's orifice,
    # its pressure differs from the square law by less than that drop: the force by less
    # than A_i * 1 MPa per such chamber. Plus 50 N for leakage (10 N at stall, see above).
    drops = np.vstack([(A1 * v / KX) ** 2, (A2 * v / KX) ** 2])
    tol = (A1 * (drops[0] < DPT) + A2 * (drops[1] < DPT)) * DPT + 50.0
    push = v >= 0.0
    ideal_push = PUSH * (1 - (v[push] / v_push) ** 2) - BP * v[push]
    assert np.all(np.abs(envelope["push_force [N]"][push] - ideal_push) <= tol[push])
    pull = v <= 0.0
    ideal_pull = PULL * (1 - (v[pull] / v_pull) ** 2) + BP * v[pull]
    assert np.all(np.abs(envelope["pull_force [N]"][pull] - ideal_pull) <= tol[pull])
    # Outside the laminar core (|v| >= 4.5 m/s both push drops exceed 1 MPa) it is exact
    # to leakage accuracy.
    assert envelope["push_force [N]"][-1] == pytest.approx(
        PUSH * (1 - (4.5 / v_push) ** 2) - BP * 4.5, abs=50.0)


def test_envelope_rejects_bad_velocities():
    with pytest.raises(ParameterError, match="velocities"):
        force_velocity_envelope(velocities=[])
    with pytest.raises(ParameterError, match="velocities"):
        force_velocity_envelope(velocities=[0.0, np.inf])


def test_plots_draw_the_data(envelope):
    res = force_step_response(k_p=300.0, step=30e3, duration=0.04)
    fig = plot_force_step(res, k_p=300.0, step=30e3)
    lines = fig.axes[0].get_lines()
    ideal = next(ln for ln in lines if ln.get_label().startswith("ideal"))
    t_ms, f_kn = ideal.get_data()
    # The ideal curve is 30 (1 - exp(-300 (t - 10 ms))) kN: 63.2 % one 1/k_p after the step.
    k = np.argmin(np.abs(t_ms - (STEP_TIME + 1 / 300.0) * 1e3))
    assert f_kn[k] == pytest.approx(30 * (1 - math.exp(-300 * (t_ms[k] * 1e-3 - STEP_TIME))))
    fig2 = plot_force_velocity_envelope(envelope)
    push_line = next(ln for ln in fig2.axes[0].get_lines()
                     if ln.get_label().startswith("max push"))
    assert np.allclose(push_line.get_data()[1], envelope["push_force [N]"] * 1e-3)


# ---------------------------------------------------------------- CLI


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_report_prints_the_numbers(capsys):
    code, out, err = _run(capsys, "actuator", "--report")
    assert code == 0 and err == ""
    rows = _table(out)
    assert rows["max_push_force"] == pytest.approx(PUSH, rel=PRINT_REL)
    assert rows["pull_authority"] == pytest.approx(PULL + WEIGHT, rel=PRINT_REL)
    assert "141750" in out and "31500" in out


def test_cli_vehicle_file_changes_the_limits(capsys, tmp_path):
    path = tmp_path / "p.toml"
    assert _run(capsys, "params", "--write", str(path))[0] == 0
    text = path.read_text()
    assert "supply_pressure = 25000000.0" in text
    path.write_text(text.replace("supply_pressure = 25000000.0", "supply_pressure = 21000000.0")
                    .replace("sprung_mass = 5580.0", "sprung_mass = 5000.0"))
    code, out, _ = _run(capsys, "actuator", "--report", "--vehicle", str(path))
    assert code == 0
    rows = _table(out)
    assert rows["max_push_force"] == pytest.approx(A1 * 21e6, rel=PRINT_REL)
    assert rows["push_authority"] == pytest.approx(A1 * 21e6 - 5000.0 * G, rel=PRINT_REL)


def test_cli_figures_writes_two_pngs(capsys, tmp_path):
    code, out, _ = _run(capsys, "actuator", "--figures", str(tmp_path / "fig"))
    assert code == 0
    for name in ("actuator_force_step.png", "actuator_envelope.png"):
        png = tmp_path / "fig" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size > 20_000  # two curves and labels, not a blank canvas
        assert str(png) in out


@pytest.mark.parametrize("content", [None, "[vehicle\nsprung_mass = 1", "[vehicle]\nbogus = 1\n"])
def test_cli_bad_vehicle_file_is_one_line_exit_2(capsys, tmp_path, content):
    path = tmp_path / "bad.toml"
    if content is not None:
        path.write_text(content)
    code, out, err = _run(capsys, "actuator", "--report", "--vehicle", str(path))
    assert code == 2 and out == ""
    assert err.startswith("suspension-ocp actuator: error:")
    assert err.count("\n") == 1


def test_cli_nothing_to_do_is_exit_2(capsys):
    code, _, err = _run(capsys, "actuator")
    assert code == 2 and "--report" in err and err.count("\n") == 1
