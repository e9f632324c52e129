"""simulate_batch: many roads through one design, each equal to simulate on it alone.

Oracle: :func:`~suspension_ocp.sim.simulate.simulate` run road by road (itself
checked against scipy and closed forms in ``test_simulate.py``): the batch maps
the same roll-out block over the roads, so every array must be identical.
"""

from __future__ import annotations

import numpy as np
import pytest

from suspension_ocp.control.base import cascade
from suspension_ocp.control.passive import ideal_force, passive
from suspension_ocp.control.state_feedback import state_feedback
from suspension_ocp.exceptions import SimulationError
from suspension_ocp.road import bump_road, flat_road, iso8608_road
from suspension_ocp.sim.batch import simulate_batch
from suspension_ocp.sim.simulate import simulate

ARRAYS = ("time", "states", "outputs", "commands", "aux", "road_height")


@pytest.fixture(scope="module")
def skyhook(plant):
    # a saturating skyhook (aux flags and a clipped command), 1 ms on the ideal car
    K = np.array([[0.0, 0.0, 1.0e5, 0.0]])
    sf = state_feedback(plant, K, period=1e-3, force_limit=2.0e4, name="skyhook")
    return cascade(sf, ideal_force(plant, period=1e-3))


def test_each_road_of_a_batch_equals_its_own_simulation(plant, skyhook):
    # seeds and speeds, 5 roads in groups of 2 (2 + 2 + 1) on 2 threads, runs of
    # 2.5 s: three roll-out blocks of 1000 periods, the last one padded
    roads = [iso8608_road("C", speed=v, duration=2.5, dt=0.01, seed=s)
             for v, s in ((10.0, 0), (10.0, 1), (20.0, 1), (5.0, 3), (10.0, 4))]
    batch = simulate_batch(plant, skyhook, roads, dt=1e-3, threads=2, group=2)
    assert len(batch) == len(roads)
    for i, road in enumerate(roads):
        alone = simulate(plant, skyhook, road, dt=1e-3)
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(batch[i], name), getattr(alone, name), name)
        assert batch[i].metrics == alone.metrics
        assert batch[i].metadata["batch"] == {"index": i, "size": 5, "threads": 2}
        assert batch[i].metadata["road"] == alone.metadata["road"]
    # the roads differ, so do the runs (a batch that repeated one road would fail here)
    assert len({b.metrics["rms_body_accel"] for b in batch}) == len(roads)
    assert np.any(batch[0].aux[:, -1] == 1.0)  # the skyhook saturates: both branches run


def test_metrics_only_and_a_common_duration(plant):
    ctrl = passive(plant, period=1e-3)
    roads = [bump_road(duration=2.0, dt=1e-3),
             iso8608_road("C", speed=10.0, duration=3.0, dt=0.01, seed=2)]
    with pytest.raises(SimulationError, match="pass duration="):
        simulate_batch(plant, ctrl, roads, dt=1e-3)
    got = simulate_batch(plant, ctrl, roads, dt=1e-3, duration=1.5, metrics_only=True,
                         threads=1)
    assert all(isinstance(m, dict) for m in got)
    assert got == [simulate(plant, ctrl, r, dt=1e-3, duration=1.5).metrics for r in roads]


def test_a_diverging_road_is_named(plant):
    # negative damping of 1e8 N s/m on the body: unstable, but a level road from the
    # equilibrium never leaves it (every RK4 stage is zero), so only the bump diverges
    unstable = cascade(state_feedback(plant, np.array([[0.0, 0.0, -1.0e8, 0.0]]),
                                      period=1e-3, name="unstable"),
                       ideal_force(plant, period=1e-3))
    roads = [flat_road(3.0, 1e-3), bump_road(duration=3.0, dt=1e-3), flat_road(3.0, 1e-3)]
    with pytest.raises(SimulationError, match=r"roads\[1\] \(bump\): integration failed"):
        simulate_batch(plant, unstable, roads, dt=1e-3, group=3)


def test_bad_batches_are_rejected(plant):
    ctrl = passive(plant, period=1e-3)
    road = flat_road(0.5, 1e-3)
    for roads, words in (([], "non-empty"), (road, "sequence"), ([road, "bump"], r"roads\[1\]")):
        with pytest.raises(SimulationError, match=words):
            simulate_batch(plant, ctrl, roads)
    for key, value in (("threads", 0), ("group", True), ("threads", 1.5)):
        with pytest.raises(SimulationError, match=key):
            simulate_batch(plant, ctrl, [road], **{key: value})
    with pytest.raises(SimulationError, match="compile must be"):
        simulate_batch(plant, ctrl, [road], compile="no")
    with pytest.raises(SimulationError, match="integer multiple"):
        simulate_batch(plant, ctrl, [road], dt=3e-4)
