"""Measurement noise: only the controller sees it; the LQG filters what the LQR passes on."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from suspension_ocp.control.base import make_controller
from suspension_ocp.control.passive import passive
from suspension_ocp.exceptions import SimulationError, SuspensionOCPError
from suspension_ocp.road import iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import build_design

ROAD = iso8608_road("C", speed=10.0, duration=5.0, dt=0.01, seed=1)
NOISE = {"suspension_deflection": 1e-4, "tire_deflection": 1e-4, "body_accel": 0.05,
         "body_velocity": 1e-3, "wheel_velocity": 1e-3}  # the Kalman design's sensor noise


def test_noise_reaches_the_controller_with_the_stated_std(plant):
    """A probe controller logs the body acceleration it reads: reading - truth = noise."""
    y = ca.SX.sym("y", len(plant.output_names))
    i = plant.output_index("body_accel")
    probe = make_controller("probe", xc=ca.SX.sym("x", 0), y=y, r=ca.SX.sym("r", 0),
                            xc_next=ca.SX(0, 1), u=ca.DM([0.0]), aux=[y[i]],
                            period=1e-3, measurement_names=plant.output_names,
                            command_names=("actuator_force [N]",),
                            aux_names=("read_body_accel [m/s^2]",))
    res = simulate(plant, probe, ROAD, sensor_noise={"body_accel": 0.05},
                   rng=np.random.default_rng(0))
    # The reading at sample k is taken under the previous command: with u = 0 always, the
    # true value is the logged output at the same instant.
    err = res.signal("read_body_accel") - res.signal("body_accel")
    # 5000 samples: the sample std has a relative standard error 1/sqrt(2 N) = 1 %; 4 %.
    assert np.std(err) == pytest.approx(0.05, rel=0.04)
    assert abs(np.mean(err)) < 4 * 0.05 / np.sqrt(err.size)
    assert res.metadata["sensor_noise"] == {"body_accel": 0.05}


def test_plant_ignores_noise_when_the_controller_does(plant):
    clean = simulate(plant, passive(plant), ROAD)
    noisy = simulate(plant, passive(plant), ROAD, sensor_noise=NOISE,
                     rng=np.random.default_rng(1))
    np.testing.assert_array_equal(clean.outputs, noisy.outputs)


def test_lqg_filters_the_noise_the_lqr_passes_to_the_force():
    jitter = {}
    for name in ("lqr", "lqg"):
        d = build_design(name, ideal_force=True)
        clean = simulate(d.plant, d.controller, ROAD, dt=d.dt)
        noisy = simulate(d.plant, d.controller, ROAD, dt=d.dt, sensor_noise=NOISE,
                         rng=np.random.default_rng(2))
        jitter[name] = np.std(noisy.signal("actuator_force") - clean.signal("actuator_force"))
    # The Kalman filter weighs the noisy sensors against the model; state feedback applies
    # its gain to each noisy reading directly. Measured: 117 N against 215 N (ratio 0.54);
    # 0.75 leaves room for the seed while still requiring a clear reduction.
    assert jitter["lqg"] < 0.75 * jitter["lqr"]


def test_bad_noise_requests(plant):
    with pytest.raises(SimulationError, match="default_rng"):
        simulate(plant, passive(plant), ROAD, sensor_noise={"body_accel": 0.1})
    with pytest.raises(SimulationError, match="must be >= 0"):
        simulate(plant, passive(plant), ROAD, sensor_noise={"body_accel": -1.0},
                 rng=np.random.default_rng(0))
    with pytest.raises(SuspensionOCPError, match="valid outputs"):
        simulate(plant, passive(plant), ROAD, sensor_noise={"gyro": 0.1},
                 rng=np.random.default_rng(0))
