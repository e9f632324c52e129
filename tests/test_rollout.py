"""The whole-record loop: batch equals singles for multi-rate loops, decimation, memory.

Oracles: :func:`~suspension_ocp.sim.simulate.simulate` of each road alone (itself
checked against scipy and closed forms in ``test_simulate.py`` and against the
lifted linear loop in ``test_multirate.py``), numpy slicing of the full record,
and numpy's RMS of the kept samples.
"""

from __future__ import annotations

import numpy as np
import pytest

from suspension_ocp.control.base import cascade
from suspension_ocp.control.passive import ideal_force, passive
from suspension_ocp.control.state_feedback import state_feedback
from suspension_ocp.exceptions import SimulationError, SimulationWarning
from suspension_ocp.road import bump_road, flat_road, iso8608_road
from suspension_ocp.sim.batch import simulate_batch
from suspension_ocp.sim.rollout import LoopShape, record_bytes
from suspension_ocp.sim.simulate import simulate

ARRAYS = ("time", "states", "outputs", "commands", "aux", "road_height")


@pytest.fixture(scope="module")
def multirate(plant):
    """A saturating skyhook at 2 ms over an ideal-force inner block at 0.5 ms: 4 ticks."""
    K = np.array([[0.0, 0.0, 1.0e5, 0.0]])
    outer = state_feedback(plant, K, period=2e-3, force_limit=2.0e4, name="skyhook")
    return cascade(outer, ideal_force(plant, period=5e-4))


def test_a_multirate_batch_equals_each_road_alone(plant, multirate):
    # 3 roads in groups of 2 on 2 threads (the first alone, then 2), 4 ticks a frame,
    # 2 plant steps a tick; 2.5 s = 1250 frames: two chunks of the loop, the last short
    assert multirate.ticks == 4
    roads = [iso8608_road("C", speed=v, duration=2.5, dt=0.01, seed=s)
             for v, s in ((10.0, 0), (20.0, 1), (5.0, 3))]
    batch = simulate_batch(plant, multirate, roads, dt=2.5e-4, threads=2, group=2)
    for i, road in enumerate(roads):
        alone = simulate(plant, multirate, road, dt=2.5e-4)
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(batch[i], name), getattr(alone, name), name)
        assert batch[i].metrics == alone.metrics
        assert batch[i].metadata["batch"] == {"index": i, "size": 3, "threads": 2}
    assert len({b.metrics["rms_body_accel"] for b in batch}) == len(roads)


def test_the_compiled_loop_gives_the_interpreted_multirate_run(plant, multirate):
    road = bump_road(speed=10.0, duration=1.5, dt=1e-3)
    vm = simulate(plant, multirate, road, dt=2.5e-4, compile=False)
    c = simulate(plant, multirate, road, dt=2.5e-4, compile=True)
    assert vm.metadata["compiled"] is False and c.metadata["compiled"] is True
    # the same operations in the same order (-O2, no fast-math): equal to rounding
    scale = np.max(np.abs(vm.outputs), axis=0) + 1e-30
    assert np.max(np.abs(c.outputs - vm.outputs) / scale) < 1e-12
    np.testing.assert_array_equal(c.commands, vm.commands)


@pytest.mark.parametrize("compile", [True, False])
def test_store_every_keeps_every_kth_plant_step(plant, multirate, compile):
    road = iso8608_road("C", speed=10.0, duration=1.2, dt=0.01, seed=5)
    full = simulate(plant, multirate, road, dt=2.5e-4, compile=compile)
    for k in (3, 8):
        kept = simulate(plant, multirate, road, dt=2.5e-4, compile=compile, store_every=k)
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(kept, name), getattr(full, name)[::k], name)
        assert kept.metadata["store_every"] == k
        assert kept.metadata["output_dt_s"] == pytest.approx(k * 2.5e-4)
        accel = full.signal("body_accel")[::k]
        assert kept.metrics["rms_body_accel"] == pytest.approx(
            np.sqrt(np.mean(accel ** 2)), rel=1e-12)


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "2", None])
def test_store_every_must_be_a_positive_integer(plant, bad):
    with pytest.raises(SimulationError, match="store_every must be an integer >= 1"):
        simulate(plant, passive(plant), flat_road(0.5, 1e-3), store_every=bad)
    with pytest.raises(SimulationError, match="store_every"):
        simulate_batch(plant, passive(plant), [flat_road(0.5, 1e-3)],
                       store_every=bad)


def test_the_memory_estimate_counts_the_kept_samples():
    shape = LoopShape(n_x=4, n_c=0, n_u=1, n_y=10, n_r=0, n_aux=0, ticks=1, n_sub=10)
    # per plant step: 4 doubles of inputs (segments, grid, heights); per kept sample,
    # twice the 4 + 10 + 1 + 0 states/outputs/commands/aux plus time and road height
    n_ctrl = 1000
    n_plant = n_ctrl * shape.n_sub
    per_tick = shape.n_y + shape.n_u
    assert record_bytes(shape, n_ctrl) == 8 * (4 * n_plant + n_ctrl * per_tick
                                               + 2 * n_plant * 17)
    assert record_bytes(shape, n_ctrl, 10) == 8 * (4 * n_plant + n_ctrl * per_tick
                                                   + 2 * (n_plant // 10) * 17)


def test_a_run_too_big_for_memory_is_refused_before_it_starts(plant):
    road = iso8608_road("C", speed=10.0, duration=10.0, dt=0.01, seed=1)
    ctrl = passive(plant)
    # 1e8 plant steps of 1e-7 s: tens of GB; refused at once (a run that allocated
    # first would take minutes and the memory), with the warning about the step
    with pytest.warns(SimulationWarning, match="below 1e-05 s"), \
            pytest.raises(SimulationError, match="GB of time series") as err:
        simulate(plant, ctrl, road, dt=1e-7, memory_limit=1e9)
    msg = str(err.value)
    assert "store_every" in msg and "memory_limit" in msg and "dt" in msg
    # at the design step the same record fits a small limit only when decimated
    with pytest.raises(SimulationError, match="store_every"):
        simulate(plant, ctrl, road, dt=1e-4, memory_limit=2e7)
    ok = simulate(plant, ctrl, road, dt=1e-4, memory_limit=2e7, store_every=10)
    assert ok.time.size == 10_000
    with pytest.raises(SimulationError, match="memory_limit must be"):
        simulate(plant, ctrl, road, memory_limit=-1.0)
    with pytest.raises(SimulationError, match="GB of time series"):
        simulate_batch(plant, ctrl, [road, road], dt=1e-4, memory_limit=2e7)
