"""SimulationResult: metrics computed on first access, signals copied together, label lookup.

``simulate`` builds its result with ``metrics=None``: the metrics of the whole run
are computed on first access, once. These tests hold that mapping to the dict
``compute_metrics()`` returns (bit for bit, key order included) and to numpy on
the recorded signals, count the computations, and check what crosses a pickle,
``dataclasses.replace``, ``save``/``load`` and a later edit of the metadata.
"""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.road import iso8608_road
from suspension_ocp.sim.result import SimulationResult
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.records import record_indicators


@pytest.fixture(scope="module")
def hydraulic_run(hplant, step):
    """3 s of class C on the hydraulic car under its force loop (spool, pressures, flags)."""
    from suspension_ocp.control.force_loop import force_loop
    from suspension_ocp.studies.designs import FORCE_LOOP_GAIN

    dt, period = step
    loop = force_loop(hplant, k_p=FORCE_LOOP_GAIN, period=period)
    road = iso8608_road("C", speed=10.0, duration=3.0, dt=0.005, seed=3, method="spectral")
    return lambda: simulate(hplant, loop, road, dt=dt)


@pytest.fixture(scope="module")
def ideal_run():
    """3 s of class C on the ideal-force car under the LQR (its saturation flag)."""
    from suspension_ocp.studies.designs import build_design

    d = build_design("lqr", ideal_force=True)
    road = iso8608_road("C", speed=10.0, duration=3.0, dt=0.005, seed=3, method="spectral")
    return lambda: simulate(d.plant, d.controller, road, dt=d.dt)


def _same(a, b) -> bool:
    """Equal to the bit: the same keys in the same order, floats with the same bytes."""
    if list(a) != list(b):
        return False
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, float) or isinstance(y, float):
            if type(x) is not type(y) or np.float64(x).tobytes() != np.float64(y).tobytes():
                return False
        elif type(x) is not type(y) or x != y:
            return False
    return True


@pytest.mark.parametrize("run", ["hydraulic_run", "ideal_run"])
def test_the_lazy_metrics_are_compute_metrics_to_the_bit(run, request):
    res = request.getfixturevalue(run)()
    eager = res.compute_metrics()
    assert _same(dict(res.metrics), eager)
    assert res.metrics == eager and eager == res.metrics
    assert repr(res.metrics) == repr(eager) and len(res.metrics) == len(eager)
    assert "rms_body_accel" in res.metrics and "nope" not in res.metrics
    # and to numpy on the recorded signals: RMS and peak of the body acceleration
    acc = res.signal("body_accel")
    assert res.metrics["rms_body_accel"] == float(np.sqrt(np.mean(acc**2)))
    assert res.metrics["peak_body_accel"] == float(np.max(np.abs(acc)))
    with pytest.raises(TypeError):
        res.metrics["rms_body_accel"] = 0.0  # read only


@pytest.mark.parametrize("run", ["hydraulic_run", "ideal_run"])
def test_the_metrics_are_computed_once_and_only_when_read(run, request, monkeypatch):
    calls = []
    compute = SimulationResult.compute_metrics

    def counted(self, window=None):
        calls.append(window)
        return compute(self, window)

    monkeypatch.setattr(SimulationResult, "compute_metrics", counted)
    res = request.getfixturevalue(run)()
    assert calls == []  # simulate does not compute them
    for _ in range(3):
        assert res.metrics["rms_body_accel"] > 0
    dict(res.metrics), repr(res.metrics), list(res.metrics.items()), res.metrics == {}
    assert calls == [None]
    # a Monte Carlo record after its run-in computes the window's metrics only
    calls.clear()
    fresh = request.getfixturevalue(run)()
    record_indicators(fresh, discard=1.0)
    assert calls == [(1.0, float(fresh.time[-1]) + 1.0)]


def test_a_pickled_or_copied_result_carries_a_plain_dict(hydraulic_run):
    res = hydraulic_run()
    for back in (pickle.loads(pickle.dumps(res)), copy.deepcopy(res)):
        assert type(back.metrics) is dict
        assert _same(back.metrics, res.compute_metrics())
        np.testing.assert_array_equal(back.outputs, res.outputs)
    assert type(pickle.loads(pickle.dumps(res.metrics))) is dict


def test_a_mapping_given_is_kept_and_replace_keeps_the_metrics(ideal_run):
    res = ideal_run()
    eager = res.compute_metrics()
    given = dataclasses.replace(res, metrics={"rms_body_accel": 1.5})
    assert given.metrics == {"rms_body_accel": 1.5} and type(given.metrics) is dict
    built = SimulationResult(
        time=res.time, states=res.states, outputs=res.outputs, commands=res.commands,
        aux=res.aux, road_height=res.road_height, state_names=res.state_names,
        output_names=res.output_names, command_names=res.command_names,
        aux_names=res.aux_names, metrics=dict(eager), metadata=res.metadata)
    assert type(built.metrics) is dict and _same(built.metrics, eager)
    # replace passes the field on, computed or not: the metrics of the record built
    # by simulate, as when simulate computed them at once
    halved = dataclasses.replace(res, outputs=0.5 * res.outputs)
    assert _same(dict(halved.metrics), eager)
    assert halved.compute_metrics()["rms_body_accel"] == pytest.approx(
        0.5 * eager["rms_body_accel"], rel=1e-15)
    # metrics=None on a result built by hand computes them from its own series
    own = dataclasses.replace(res, outputs=0.5 * res.outputs, metrics=None)
    assert _same(dict(own.metrics), halved.compute_metrics())


def test_an_edit_of_the_metadata_after_the_run_does_not_move_the_metrics(ideal_run):
    a, b = ideal_run(), ideal_run()
    before = dict(a.metrics)
    b.metadata["travel_limit_m"] = 1e-9  # every sample beyond: travel_ok would be False
    b.metadata["batch"] = {"index": 0}
    assert _same(dict(b.metrics), before) and before["travel_ok"] is True
    assert b.compute_metrics()["travel_ok"] is False  # an explicit call reads the edit


def test_save_and_load_write_the_computed_metrics(hydraulic_run, tmp_path):
    res = hydraulic_run()
    back = SimulationResult.load(res.save(tmp_path / "run.npz"))
    assert type(back.metrics) is dict and _same(back.metrics, res.compute_metrics())


def test_signals_copies_the_samples_of_signal(hydraulic_run):
    res = hydraulic_run()
    # outputs, a state, an aux signal, the command and the road, with and without units
    names = ("spool_position", "body_accel [m/s^2]", "saturated", "road_height",
             "force_error [N]", "chamber_pressure_2", "suspension_deflection",
             res.state_names[0], res.command_names[0])
    t = res.time
    for rows in (None, t >= 1.0, (t >= 0.5) & (t < 1.25), (t < 0.3) | (t > 2.5),
                 slice(100, 2000), slice(None, None, 7), t > 99.0):
        got = res.signals(names, rows)
        assert list(got) == list(names)
        for name in names:
            want = res.signal(name)[slice(None) if rows is None else rows]
            assert got[name].flags.c_contiguous
            np.testing.assert_array_equal(got[name], want, strict=True)
    with pytest.raises(SimulationError, match="unknown signal 'nope'"):
        res.signals(("body_accel", "nope"))


def test_the_label_index_is_the_labels_own():
    """Results with the same labels in another order find their own columns."""
    n = 5
    data = np.arange(2 * n, dtype=float).reshape(n, 2)
    meta = {"travel_limit_m": 0.1, "static_wheel_load_N": 1.0, "dt_s": 1.0}

    def result(names):
        return SimulationResult(time=np.arange(n, dtype=float), states=np.zeros((n, 0)),
                                outputs=data, commands=np.zeros((n, 0)), aux=np.zeros((n, 0)),
                                road_height=np.zeros(n), state_names=(), output_names=names,
                                command_names=(), aux_names=(), metrics={}, metadata=meta)

    ab, ba = result(("a [m]", "b [N]")), result(("b [N]", "a [m]"))
    np.testing.assert_array_equal(ab.signal("a"), data[:, 0])
    np.testing.assert_array_equal(ba.signal("a"), data[:, 1])
    np.testing.assert_array_equal(ba.signal("b [N]"), data[:, 0])
    assert not ab.has_signal("a [N]") and not ab.has_signal(["a"])
    np.testing.assert_array_equal(result(["a [m]", "b [N]"]).signal("b"), data[:, 1])


def test_the_saturation_flags_are_found_by_their_own_labels():
    """Flags found once per set of aux labels: the same labels in another order read
    their own columns, and a flag of any block counts (the largest of the flags)."""
    n = 8
    names = ("body_accel [m/s^2]", "suspension_deflection [m]", "dynamic_tire_load [N]",
             "actuator_force [N]")
    outputs = np.column_stack([np.linspace(-1, 1, n), np.full(n, 0.01), np.zeros(n),
                               np.ones(n)])
    flags = np.zeros((n, 2))
    flags[:2, 0] = 1.0  # samples 0, 1
    flags[5:, 1] = 1.0  # samples 5, 6, 7
    meta = {"travel_limit_m": 0.1, "static_wheel_load_N": 1e3, "dt_s": 0.5}

    def result(aux_names):
        return SimulationResult(time=0.5 * np.arange(n), states=np.zeros((n, 0)),
                                outputs=outputs, commands=np.zeros((n, 0)), aux=flags,
                                road_height=np.zeros(n), state_names=(), output_names=names,
                                command_names=(), aux_names=aux_names, metrics=None,
                                metadata=meta)

    first = result(("a.saturated [-]", "b.force [N]")).metrics
    second = result(("b.force [N]", "a.saturated [-]")).metrics
    both = result(("a.saturated [-]", "b.saturated [-]")).metrics
    assert first["actuator_saturation_fraction"] == 2 / 8
    assert second["actuator_saturation_fraction"] == 3 / 8
    assert both["actuator_saturation_fraction"] == 5 / 8
    assert both["actuator_saturation_time"] == 5 * 0.5
    assert result(("b.force [N]", "c [-]")).metrics["actuator_saturation_fraction"] == 0.0
