"""The notebooks: paired sources, committed without outputs, executed in fast mode.

Each notebook runs with ``nbclient`` on the ``python3`` kernel (which resolves
to the interpreter running pytest) in a temporary working directory with
``SUSPENSION_OCP_FAST=1``. A probe cell appended to the notebook prints the
values the checks need as JSON; the checks compare them with references from
outside the package: the paper's Table 4 and section 2.3, the ISO 8608
formula, numpy eigenvalues and python-control margins.

Run with ``pytest -m notebooks tests/test_notebooks.py`` (about 40 s).
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
jupytext = pytest.importorskip("jupytext")
pytest.importorskip("ipykernel")

pytestmark = pytest.mark.notebooks

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NB1 = "01_plant_and_actuator"
NB2 = "02_controllers_and_study"
NB3 = "03_your_own_vehicle"
NB4 = "04_tuning_your_weights"
NB5 = "05_robustness"
NB6 = "06_optimal_bound_and_preview"
CELL_TIMEOUT_S = 300  # per cell; the whole of notebook 2 takes ~30 s on 2 cores

# Table 4 of the paper, read in SI units (docs: the "kN/m" stiffnesses are N/m).
M_S, M_U = 5580.0, 460.0  # kg
K_S, K_T = 5.8e6, 1.96e6  # N/m
C_S, C_T = 8.7e3, 7.0e3  # N s/m
# Section 2.3: piston and annulus areas (m^2), supply pressure (Pa).
A_1, A_2, P_S = 5.67e-3, 1.26e-3, 25e6
# ISO 8608 class C: G_q(n0) = 256e-6 m^3 at n0 = 0.1 1/m, waviness 2.
G_Q_N0, N0 = 256e-6, 0.1

PROBES = {
    NB1: """
import json as _json, sys as _sys
print(_json.dumps({
    "executable": _sys.executable, "prefix": _sys.prefix, "fast": FAST,
    "poles": [[p.real, p.imag] for p in poles],
    "n_welch": n_welch.tolist(), "G_welch": G_welch.tolist(),
    "rise_time_63": rise_time_63, "k_p": K_P,
    "stall_push": stall_push, "stall_pull": stall_pull,
    "tr_omega": omega_tr[::30].tolist(),
    "tr_body": passive_tr.magnitude("body_accel")[::30].tolist(),
    "tr_defl": passive_tr.magnitude("suspension_deflection")[::30].tolist(),
    "tr_tire": passive_tr.magnitude("dynamic_tire_load")[::30].tolist(),
}))
""",
    NB2: """
import json as _json, sys as _sys
print(_json.dumps({
    "executable": _sys.executable, "prefix": _sys.prefix, "fast": FAST,
    "K": K_lqr.ravel().tolist(),
    "phase_margin_deg": lqr_margins.phase_margin_deg,
    "gain_margin_upper_db": lqr_margins.gain_margin_upper_db,
    "delay_margin_ms": lqr_margins.delay_margin_ms,
    "front_tire_load_bounds": front.tire_load_bounds.tolist(),
    "front_deflection_bounds": front.deflection_bounds.tolist(),
    "front_accel": front.rms_body_accel.tolist(),
    "front_tire_load": front.rms_dynamic_tire_load.tolist(),
    "table5": {road: {name: {k: float(m[k]) for k in
                             ("rms_body_accel", "rms_suspension_deflection",
                              "rms_dynamic_tire_load")}
                      for name, m in by_ctrl.items()}
               for road, by_ctrl in study["table5"].items()},
    "table5_md": table5_md,
    "loop_omega": lqr_loop.omega[::40].tolist(),
    "loop_re": lqr_loop.loop[::40].real.tolist(), "loop_im": lqr_loop.loop[::40].imag.tolist(),
    "tr_omega": freq.designs["passive"].transmissibility.omega[::40].tolist(),
    "tr_passive_body": freq.designs["passive"].transmissibility.magnitude("body_accel")[
        ::40].tolist(),
}))
""",
    NB3: """
import json as _json, sys as _sys
_cl = designs["lqr"].closed_loop("velocity")
print(_json.dumps({
    "executable": _sys.executable, "prefix": _sys.prefix, "fast": FAST,
    "vehicle": van.to_dict(),
    "f_hz": f_hz.tolist(),
    "passive_accel": np.abs(responses["passive"]["body_accel [m/s^2]"]).tolist(),
    "lqr_accel": [[z.real, z.imag] for z in responses["lqr"]["body_accel [m/s^2]"]],
    "lqr_loop": {"A": _cl.A.tolist(), "E": _cl.E.tolist(), "period": _cl.period,
                 "C": _cl.C[[_cl.output_index("body_accel")]].tolist(),
                 "F": _cl.F[[_cl.output_index("body_accel")]].tolist()},
}))
""",
    NB4: """
import json as _json, sys as _sys
print(_json.dumps({
    "executable": _sys.executable, "prefix": _sys.prefix, "fast": FAST,
    "period": PERIOD,
    "margin_designs": {
        label: {"K": K.ravel().tolist(), "phase_margin_deg": m.phase_margin_deg,
                "gain_margin_upper_db": m.gain_margin_upper_db}
        for label, K, m in (("h2", h2.K, h2_margins), ("floored", floored.K, floored.margins))},
    "reloaded_weights": again.spec.weights,
    "K_reloaded": K_again.ravel().tolist(),
}))
""",
    NB5: """
import json as _json, sys as _sys
print(_json.dumps({
    "executable": _sys.executable, "prefix": _sys.prefix, "fast": FAST,
    "seed": SEED, "record": RECORD, "speed": SPEED,
    "draws": draws.to_dict(orient="list"),
    "passive_rms_body_accel": [r.metrics["rms_body_accel"] for r in passive_runs],
    "passive_time": passive_runs[0].time.tolist(),
}, default=int))
""",
    NB6: """
import json as _json, sys as _sys
print(_json.dumps({
    "executable": _sys.executable, "prefix": _sys.prefix, "fast": FAST,
    "seed": SEED, "record": RECORD, "speed": SPEED, "period": PERIOD,
    "bound": bound.objective, "normalisers": bound.normalisers, "n": int(bound.time.size),
    "peak_force": peak, "authority": authority,
    "peak_travel": float(np.max(np.abs(bound.signals["suspension_deflection"]))),
    "peak_tire_load": float(np.max(np.abs(bound.signals["dynamic_tire_load"]))),
    "scores": scores,
    "preview": {str(k): p["objective"] for k, p in preview.items()},
}))
""",
}


def _sources() -> list[Path]:
    return sorted(NOTEBOOK_DIR.glob("*.py"))


def _quarter_car_matrices() -> tuple[np.ndarray, np.ndarray]:
    """A and B of (1)-(2) with c_t, written from the equations of motion.

    State [z_s - z_u, z_u - z_r, dz_s, dz_u]; +F_u on the body, -F_u on the wheel.
    """
    A = np.array([
        [0.0, 0.0, 1.0, -1.0],
        [0.0, 0.0, 0.0, 1.0],
        [-K_S / M_S, 0.0, -C_S / M_S, C_S / M_S],
        [K_S / M_U, -K_T / M_U, C_S / M_U, -(C_S + C_T) / M_U],
    ])
    B = np.array([[0.0], [0.0], [1.0 / M_S], [-1.0 / M_U]])
    return A, B


def _execute(name: str, workdir: Path) -> tuple[object, dict]:
    """Run the committed .ipynb plus its probe cell; return the notebook and the probe."""
    nb = nbformat.read(NOTEBOOK_DIR / f"{name}.ipynb", as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(PROBES[name]))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SUSPENSION_OCP_FAST", "1")
        mp.setenv("TMPDIR", str(workdir))  # the study's temporary folder lands here too
        mp.delenv("MPLBACKEND", raising=False)  # keep the kernel's inline backend
        client = nbclient.NotebookClient(
            nb, timeout=CELL_TIMEOUT_S, kernel_name="python3",
            resources={"metadata": {"path": str(workdir)}},
        )
        client.execute()  # raises CellExecutionError on the first failing cell
    stream = "".join(o.get("text", "") for o in nb.cells[-1].outputs
                     if o.output_type == "stream" and o.name == "stdout")
    return nb, json.loads(stream)


def _outputs(nb) -> list:
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]


def _figure_count(nb) -> int:
    return sum(1 for o in _outputs(nb)
               if o.output_type in ("display_data", "execute_result") and "image/png" in o.data)


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """Execute each notebook once for the module: {name: (notebook, probe)}."""
    cache: dict[str, tuple[object, dict]] = {}

    def run(name: str):
        if name not in cache:
            cache[name] = _execute(name, tmp_path_factory.mktemp(name))
        return cache[name]

    return run


# ------------------------------------------------------------------ pairing


def test_every_notebook_is_a_pair():
    py = {p.stem for p in _sources()}
    ipynb = {p.stem for p in NOTEBOOK_DIR.glob("*.ipynb")}
    assert py == ipynb, f"unpaired notebooks: {sorted(py ^ ipynb)}"
    assert {NB1, NB2} <= py


@pytest.mark.parametrize("source", _sources(), ids=lambda p: p.stem)
def test_pair_has_identical_cells(source):
    py = jupytext.read(source)
    ipynb = jupytext.read(source.with_suffix(".ipynb"))

    def cells(nb, kind):
        return [c.source for c in nb.cells if c.cell_type == kind]

    assert cells(py, "code") == cells(ipynb, "code"), (
        f"{source.name} and its .ipynb differ in code cells; regenerate with "
        f"`jupytext --to ipynb {source.name}`"
    )
    assert cells(py, "markdown") == cells(ipynb, "markdown")


@pytest.mark.parametrize("source", _sources(), ids=lambda p: p.stem)
def test_ipynb_committed_without_outputs(source):
    nb = nbformat.read(source.with_suffix(".ipynb"), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code
    assert all(not c.outputs and c.execution_count is None for c in code)
    assert nb.metadata["kernelspec"]["name"] == "python3"


# ------------------------------------------------------------------ notebook 1


def test_plant_notebook_runs_on_this_interpreter_in_fast_mode(executed):
    nb, probe = executed(NB1)
    assert not [o for o in _outputs(nb) if o.output_type == "error"]
    # The "python3" kernel must be this venv's interpreter (jupyter_client swaps the
    # spec's "python" for sys.executable), so it imports this checkout's package.
    assert probe["executable"] == sys.executable
    assert probe["prefix"] == sys.prefix
    assert probe["fast"] is True
    # road, road PSD, bump, passive on the C road, passive on the bump, the passive
    # transmissibility, force-velocity envelope, force step: 8 figures, each shown once.
    assert _figure_count(nb) == 8


def test_plant_notebook_poles_match_the_equations_of_motion(executed):
    _, probe = executed(NB1)
    A, _ = _quarter_car_matrices()
    expected = np.sort_complex(np.linalg.eigvals(A))
    got = np.sort_complex(np.array([complex(re, im) for re, im in probe["poles"]]))
    # Same matrix entries up to rounding; the eigenvalues are well separated
    # (|p| from 15 to 133 1/s), so 1e-9 relative is ample for double precision.
    np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_plant_notebook_transmissibility_matches_the_equations_of_motion(executed):
    """The passive transmissibility against H(jw) of (1)-(2) assembled here, per m of road."""
    _, probe = executed(NB1)
    A, _ = _quarter_car_matrices()
    w = np.asarray(probe["tr_omega"])
    # road velocity column of (1)-(2); per m of road height the road velocity is jw
    e = np.array([0.0, -1.0, 0.0, C_T / M_U])
    H_x = np.array([1j * wk * np.linalg.solve(1j * wk * np.eye(4) - A, e) for wk in w])
    np.testing.assert_allclose(probe["tr_body"], np.abs(H_x @ A[2]), rtol=1e-9)
    np.testing.assert_allclose(probe["tr_defl"], np.abs(H_x[:, 0]), rtol=1e-9)
    # tire force k_t (z_u - z_r) + c_t (dz_u - dz_r), its sign irrelevant to |H|
    tire = K_T * H_x[:, 1] + C_T * (H_x[:, 3] - 1j * w)
    np.testing.assert_allclose(probe["tr_tire"], np.abs(tire), rtol=1e-9)


def test_plant_notebook_road_psd_follows_iso8608(executed):
    _, probe = executed(NB1)
    n = np.asarray(probe["n_welch"])
    G = np.asarray(probe["G_welch"])
    band = (n >= 0.05) & (n <= 2.83)
    iso = G_Q_N0 * (n[band] / N0) ** -2.0
    ratio = float(np.mean(G[band] / iso))
    # A 60 s record in 2048-sample Welch segments: ~5 averages a bin (relative
    # sd ~0.45 per bin), ~280 independent bins in the band -> sd of the mean
    # ~0.03; 15 % is five standard deviations.
    assert abs(ratio - 1.0) < 0.15, ratio


def test_plant_notebook_force_loop_and_stall_forces(executed):
    _, probe = executed(NB1)
    # (27): e = e0 exp(-k_p t) reaches 63 % at 1/k_p. Allowed: 0.5 ms, one loop
    # period of 0.5 ms, for the sampling delay and the valve and oil lag.
    assert abs(probe["rise_time_63"] - 1.0 / probe["k_p"]) < 0.5e-3
    # Stall forces A1 p_s and A2 p_s (section 2.3); exact closed forms.
    assert math.isclose(probe["stall_push"], A_1 * P_S, rel_tol=1e-12)
    assert math.isclose(probe["stall_pull"], A_2 * P_S, rel_tol=1e-12)


# ------------------------------------------------------------------ notebook 2


def test_study_notebook_runs_on_this_interpreter_in_fast_mode(executed):
    nb, probe = executed(NB2)
    assert not [o for o in _outputs(nb) if o.output_type == "error"]
    # The "python3" kernel must be this venv's interpreter (jupyter_client swaps the
    # spec's "python" for sys.executable), so it imports this checkout's package.
    assert probe["executable"] == sys.executable
    assert probe["prefix"] == sys.prefix
    assert probe["fast"] is True
    # Bode plot, transmissibility, Nyquist plot, Pareto front, and the study's Figure 9b
    # and Figure 8 images.
    assert _figure_count(nb) == 6


def test_study_notebook_frequency_plots_match_the_equations_of_motion(executed):
    control = pytest.importorskip("control")
    _, probe = executed(NB2)
    A, B = _quarter_car_matrices()
    K = np.asarray(probe["K"]).reshape(1, 4)
    w = np.asarray(probe["loop_omega"])
    L = control.ss(A, B, K, np.zeros((1, 1)))(1j * w)  # L(s) = K (sI - A)^-1 B
    np.testing.assert_allclose(np.asarray(probe["loop_re"]) + 1j * np.asarray(probe["loop_im"]),
                               L, rtol=1e-8)
    # passive body acceleration per m of road height: j w c (j w I - A)^-1 e with the road
    # velocity column e of (1)-(2) (the road height enters no equation) and c = A's row 3
    w = np.asarray(probe["tr_omega"])
    e = np.array([0.0, -1.0, 0.0, C_T / M_U])
    H = np.array([1j * wk * A[2] @ np.linalg.solve(1j * wk * np.eye(4) - A, e) for wk in w])
    np.testing.assert_allclose(probe["tr_passive_body"], np.abs(H), rtol=1e-9)


def test_study_notebook_lqr_margins_match_python_control(executed):
    control = pytest.importorskip("control")
    _, probe = executed(NB2)
    A, B = _quarter_car_matrices()
    K = np.asarray(probe["K"]).reshape(1, 4)
    assert np.all(np.linalg.eigvals(A - B @ K).real < 0)
    loop = control.ss(A, B, K, np.zeros((1, 1)))  # L(s) = K (sI - A)^-1 B
    gm, pm, _, _, wgc, _ = control.stability_margins(loop, returnall=True)
    # Upper gain margin: the smallest gain ratio > 1 at the phase crossovers.
    gm_up_db = 20 * np.log10(min(g for g in np.atleast_1d(gm) if g > 1))
    # python-control locates crossovers by interpolation and the package by
    # brentq on a dense grid: 0.05 deg and 0.05 dB cover both.
    assert abs(probe["gain_margin_upper_db"] - gm_up_db) < 0.05
    pm = np.atleast_1d(pm)
    assert abs(probe["phase_margin_deg"] - np.min(np.abs(pm))) < 0.05
    # Delay margin: smallest PM_i / w_i with PM_i taken in [0, 2 pi).
    delay = min(np.radians(p % 360.0) / w for p, w in zip(pm, np.atleast_1d(wgc)))
    assert math.isclose(probe["delay_margin_ms"], 1e3 * delay, rel_tol=1e-3)


def test_study_notebook_pareto_front_is_monotone(executed):
    _, probe = executed(NB2)
    bounds = np.asarray(probe["front_tire_load_bounds"])
    accel = np.asarray(probe["front_accel"])
    load = np.asarray(probe["front_tire_load"])
    assert len(bounds) == 10
    assert np.all(np.isfinite(accel)), "every point of the auto range should be feasible"
    assert len(set(probe["front_deflection_bounds"])) == 1
    order = np.argsort(bounds)
    # Loosening the tire-load bound cannot raise the optimal RMS acceleration;
    # each point meets its own bound. 1e-4 relative covers the interior-point
    # solver's tolerance on the scaled problem.
    assert np.all(np.diff(accel[order]) <= 1e-4 * accel[order][:-1])
    assert np.all(load <= bounds * (1 + 1e-4))


def test_study_notebook_shows_table5(executed):
    nb, probe = executed(NB2)
    shown = [o.data["text/markdown"] for o in _outputs(nb)
             if o.output_type == "display_data" and "text/markdown" in o.data]
    assert shown == [probe["table5_md"]]
    table = probe["table5"]
    assert set(table) == {"iso-c", "bump"}
    for road, by_ctrl in table.items():
        assert set(by_ctrl) == {"passive", "lqr", "fpl"}
        for name in ("lqr", "fpl"):
            # The paper's Table 5 ordering: both active designs lower the RMS body
            # acceleration against the passive suspension on both roads.
            assert by_ctrl[name]["rms_body_accel"] < by_ctrl["passive"]["rms_body_accel"], (
                road, name)
    md = probe["table5_md"]
    for label, name in (("PS", "passive"), ("LQR", "lqr"), ("FPL", "fpl")):
        row = next(line for line in md.splitlines() if line.startswith(f"| {label} |"))
        assert f"{table['iso-c'][name]['rms_body_accel']:.4g}" in row


# ------------------------------------------------------------------ notebooks 3 to 6


@pytest.mark.parametrize(("name", "min_figures"), [(NB3, 2), (NB4, 3), (NB5, 2), (NB6, 1)])
def test_design_notebooks_run_on_this_interpreter(executed, name, min_figures):
    nb, probe = executed(name)
    assert not [o for o in _outputs(nb) if o.output_type == "error"]
    assert probe["executable"] == sys.executable
    assert probe["fast"] is True
    assert _figure_count(nb) >= min_figures


def test_own_vehicle_notebook_passive_transmissibility_matches_the_closed_form(executed):
    _, probe = executed(NB3)
    v = probe["vehicle"]
    ms, mu, ks, cs, kt = (v[k] for k in ("sprung_mass", "unsprung_mass", "suspension_stiffness",
                                          "suspension_damping", "tire_stiffness"))
    assert v["tire_damping"] == 0.0
    s = 2j * np.pi * np.asarray(probe["f_hz"])
    # z_s / z_r of the two-mass car, from its equations of motion (c_t = 0).
    body = kt * (cs * s + ks) / ((ms * s**2 + cs * s + ks) * (mu * s**2 + cs * s + ks + kt)
                                 - (cs * s + ks) ** 2)
    # Both are exact: only double-precision round-off separates them.
    np.testing.assert_allclose(probe["passive_accel"], np.abs(s**2 * body), rtol=1e-8)


def test_own_vehicle_notebook_lqr_transmissibility_matches_python_control(executed):
    control = pytest.importorskip("control")
    _, probe = executed(NB3)
    loop = probe["lqr_loop"]
    sys_d = control.ss(np.asarray(loop["A"]), np.asarray(loop["E"]), np.asarray(loop["C"]),
                       np.asarray(loop["F"]), loop["period"])
    w = 2 * np.pi * np.asarray(probe["f_hz"])
    resp = control.frequency_response(sys_d, w)
    # Per m/s of held road velocity; per m of road height it is j omega times that.
    expected = 1j * w * np.asarray(resp.complex).ravel()
    got = np.array([complex(re, im) for re, im in probe["lqr_accel"]])
    np.testing.assert_allclose(got, expected, rtol=1e-8)


def _sampled_car(period):
    """Table 4's car, force held over ``period`` (ZOH): (Ad, Bd) by scipy's expm."""
    import scipy.linalg as sla

    A, B = _quarter_car_matrices()
    M = sla.expm(np.block([[A, B], [np.zeros((1, 5))]]) * period)
    return M[:4, :4], M[:4, 4:]


def test_weights_notebook_margins_match_independent_references(executed):
    control = pytest.importorskip("control")
    _, probe = executed(NB4)
    T = probe["period"]
    Ad, Bd = _sampled_car(T)
    for label, d in probe["margin_designs"].items():
        K = np.asarray(d["K"]).reshape(1, 4)
        # Upper gain margin from the eigenvalues: the loop gain scaled by the margin is
        # where the sampled closed loop leaves the unit disk (0.1 % either side). The H2
        # design's crossing is at z = 1 (DC), which python-control's margins do not see.
        g = 10 ** (d["gain_margin_upper_db"] / 20)
        radius = [np.max(np.abs(np.linalg.eigvals(Ad - f * g * Bd @ K))) for f in (0.999, 1.001)]
        assert radius[0] < 1.0 < radius[1], (label, radius)
        # Phase margin at the gain crossover, python-control on L(z) = K (zI - Ad)^-1 Bd;
        # it interpolates the crossover: 0.1 deg covers both methods.
        loop = control.ss(Ad, Bd, K, np.zeros((1, 1)), T)
        with warnings.catch_warnings():  # its note that it falls back to the FRD method
            warnings.simplefilter("ignore", UserWarning)
            _, pm, _, _, _, _ = control.stability_margins(loop, returnall=True)
        assert abs(d["phase_margin_deg"] - np.min(np.abs(np.atleast_1d(pm)))) < 0.1, label
    # The floor the notebook imposes: 6 dB up and 45 deg hold for the floored design.
    floored = probe["margin_designs"]["floored"]
    assert floored["gain_margin_upper_db"] >= 6.0 and floored["phase_margin_deg"] >= 45.0


def test_weights_notebook_reloaded_design_is_the_lqr_of_its_weights(executed):
    import scipy.linalg as sla

    _, probe = executed(NB4)
    A, B = _quarter_car_matrices()
    w = probe["reloaded_weights"]
    # The outputs (4) of (30): deflection, tire deflection, body accel, wheel velocity.
    C = np.vstack([np.eye(4)[0], np.eye(4)[1], A[2], np.eye(4)[3]])
    D = np.vstack([[0.0], [0.0], B[2], [0.0]])
    rho = np.diag([w["q1"], w["q2"], w["q3"], w["q4"]])
    Q, N, R = C.T @ rho @ C, C.T @ rho @ D, D.T @ rho @ D + w["r"]
    P = sla.solve_continuous_are(A, B, Q, R, s=N)
    K = np.linalg.solve(R, B.T @ P + N.T)
    # scipy's Riccati solver on weights spanning 24 decades: 1e-6 relative.
    np.testing.assert_allclose(probe["K_reloaded"], K.ravel(), rtol=1e-6)


def test_robustness_notebook_draws_and_passive_runs(executed):
    import scipy.linalg as sla

    from suspension_ocp.road import iso8608_road

    _, probe = executed(NB5)
    draws = probe["draws"]
    n = len(draws["road_seed"])
    # The draws the notebook describes, regenerated with numpy alone.
    rng = np.random.default_rng(probe["seed"])
    expected = {"sprung_mass_factor": rng.uniform(0.7, 1.3, n),
                "tire_stiffness_factor": rng.uniform(0.8, 1.2, n),
                "bulk_modulus_factor": rng.uniform(0.6, 1.0, n),
                "valve_time_constant_factor": rng.uniform(1.0, 2.0, n)}
    for key, values in expected.items():
        np.testing.assert_array_equal(draws[key], values)
    # Each perturbed passive truck, integrated here from its equations of motion:
    # the road is linear between its 1 ms samples, so its velocity is held and the
    # zero-order-hold discretisation (scipy's expm) is exact.
    T = 1e-3
    t = np.asarray(probe["passive_time"])
    for i in range(n):
        ms, kt = M_S * draws["sprung_mass_factor"][i], K_T * draws["tire_stiffness_factor"][i]
        A = np.array([[0.0, 0.0, 1.0, -1.0], [0.0, 0.0, 0.0, 1.0],
                      [-K_S / ms, 0.0, -C_S / ms, C_S / ms],
                      [K_S / M_U, -kt / M_U, C_S / M_U, -(C_S + C_T) / M_U]])
        E = np.array([0.0, -1.0, 0.0, C_T / M_U])  # road velocity
        M = sla.expm(np.block([[A, E[:, None]], [np.zeros((1, 5))]]) * T)
        road = iso8608_road("C", speed=probe["speed"], duration=probe["record"], dt=T,
                            seed=int(draws["road_seed"][i]))
        v = np.diff(np.interp(np.append(t, t[-1] + T), road.time, road.height)) / T
        x, accel = np.zeros(4), np.empty(t.size)
        for k in range(t.size):
            accel[k] = A[2] @ x
            x = M[:4, :4] @ x + M[:4, 4] * v[k]
        # Same samples and the same exact map: only round-off separates them.
        assert math.isclose(probe["passive_rms_body_accel"][i], float(np.sqrt(np.mean(accel**2))),
                            rel_tol=1e-6), i


def test_bound_notebook_bound_is_the_least_squares_optimum(executed):
    import scipy.linalg as sla

    from suspension_ocp.road import iso8608_road

    _, probe = executed(NB6)
    # On this record no constraint is active (force, travel, tire contact), so the
    # bound is the unconstrained optimum: a linear least-squares problem in the
    # force samples, solved here with numpy on Table 4's car discretised by scipy.
    assert probe["peak_force"] < 0.9 * probe["authority"]
    assert probe["peak_travel"] < 0.9 * 0.11
    assert probe["peak_tire_load"] < 0.9 * (M_S + M_U) * 9.81
    T, n = probe["period"], probe["n"]
    A, B = _quarter_car_matrices()
    E = np.array([0.0, -1.0, 0.0, C_T / M_U])  # road velocity
    M = sla.expm(np.block([[A, B, E[:, None]], [np.zeros((2, 6))]]) * T)
    Ad, bu, bv = M[:4, :4], M[:4, 4], M[:4, 5]
    # Signals: body acceleration, deflection, tire load (its sign does not matter here).
    C = np.vstack([A[2], np.eye(4)[0], [0.0, -K_T, 0.0, -C_T]])
    D, F = np.array([B[2, 0], 0.0, 0.0]), np.array([0.0, 0.0, C_T])
    road = iso8608_road("C", speed=probe["speed"], duration=probe["record"], dt=T,
                        seed=probe["seed"])
    t = np.arange(n + 1) * T
    v = np.diff(np.interp(t, road.time, road.height)) / T
    x, free = np.zeros(4), np.empty((3, n))  # the passive response (u = 0)
    markov, h = np.empty((3, n)), bu.copy()
    markov[:, 0] = D
    for k in range(n):
        free[:, k] = C @ x + F * v[k]
        x = Ad @ x + bv * v[k]
        if k + 1 < n:
            markov[:, k + 1] = C @ h
            h = Ad @ h
    normalisers = np.sqrt(np.mean(free**2, axis=1))
    np.testing.assert_allclose(
        normalisers, [probe["normalisers"][k] for k in ("body_accel", "suspension_deflection",
                                                        "dynamic_tire_load")], rtol=1e-6)
    rows = [sla.toeplitz(markov[i], np.zeros(n)) / normalisers[i] for i in range(3)]
    G, y0 = np.vstack(rows), np.concatenate([free[i] / normalisers[i] for i in range(3)])
    u, *_ = np.linalg.lstsq(G, -y0, rcond=None)
    optimum = float(np.sum((G @ u + y0) ** 2) / (3 * n))
    # IPOPT stops at tol 1e-10 on a convex QP: 1e-6 relative is ample.
    assert math.isclose(probe["bound"], optimum, rel_tol=1e-6), (probe["bound"], optimum)
    for name, score in {**probe["scores"], **probe["preview"]}.items():
        assert score >= optimum * (1 - 1e-6), name
