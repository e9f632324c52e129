"""Batches: same numbers serially, on threads and on processes; payload and seeds."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.road import iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.batch import Case, grid, run_batch
from suspension_ocp.studies.designs import build_design

CASES = grid(design=["passive", "lqr"], seed=[0, 1], duration=[2.0], ideal_force=[True])


def test_serial_run_equals_a_direct_simulation():
    res = run_batch(CASES[:1], progress=False)[0]
    d = build_design("passive", ideal_force=True)
    road = iso8608_road("C", speed=10.0, duration=2.0, dt=0.005, seed=0, method="spectral")
    direct = simulate(d.plant, d.controller, road, dt=d.dt).metrics
    assert res.metrics == direct


@pytest.mark.parametrize("pool", [ThreadPoolExecutor, ProcessPoolExecutor])
def test_executors_give_the_serial_numbers_in_case_order(pool):
    serial = run_batch(CASES, progress=False)
    with pool(max_workers=2) as ex:
        parallel = run_batch(CASES, executor=ex, progress=False)
    assert [r.case for r in parallel] == CASES
    assert [r.metrics for r in parallel] == [r.metrics for r in serial]


def test_payload_changes_the_plant_not_the_controller():
    light, nominal, heavy = run_batch(
        grid(design=["passive"], sprung_mass_factor=[0.7, 1.0, 1.3], road=["bump"],
             duration=[3.0], ideal_force=[True]), progress=False)
    # A heavier body on the same springs accelerates less over the same bump.
    assert light.metrics["peak_body_accel"] > nominal.metrics["peak_body_accel"] \
        > heavy.metrics["peak_body_accel"]


def test_grid_rejects_unknown_fields_strings_and_missing_design():
    with pytest.raises(TypeError, match="payload"):
        grid(design=["lqr"], payload=[1.0])
    with pytest.raises(SimulationError, match="design"):
        grid(seed=[0])
    with pytest.raises(SimulationError, match="design must be an iterable"):
        grid(design="lqr")  # would otherwise run designs "l", "q" and "r"
    with pytest.raises(SimulationError, match="speed must be an iterable"):
        grid(design=["lqr"], speed=10.0)
    cases = grid(design=["lqr", "fpl"], seed=range(3))
    assert [(c.design, c.seed) for c in cases] == [
        ("lqr", 0), ("lqr", 1), ("lqr", 2), ("fpl", 0), ("fpl", 1), ("fpl", 2)]
    # the defaults of every axis are the Case defaults
    assert cases[0] == Case("lqr") and Case("lqr").speed == 10.0


def test_grid_axes_are_the_case_fields():
    import dataclasses
    import inspect

    params = inspect.signature(grid).parameters
    assert list(params) == [f.name for f in dataclasses.fields(Case)]
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in params.values())
    for f in dataclasses.fields(Case)[1:]:
        assert tuple(params[f.name].default) == (f.default,), f.name


@pytest.mark.slow  # starting the cluster and its two worker processes: 6-7 s
def test_dask_local_cluster_gives_the_serial_numbers():
    distributed = pytest.importorskip("dask.distributed")
    # passive cases only: each worker process would otherwise run the LQR weight search
    cases = grid(design=["passive"], seed=[0, 1, 2], duration=[2.0], ideal_force=[True],
                 road=["iso-c", "bump"])
    serial = run_batch(cases, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        parallel = run_batch(cases, executor=client.get_executor(), progress=False)
    assert [r.case for r in parallel] == cases
    assert [r.metrics for r in parallel] == [r.metrics for r in serial]
    assert len({r.metrics["rms_body_accel"] for r in serial[:3]}) == 3  # seeds differ


def test_a_case_runs_the_study_road_unless_told_otherwise():
    """The batch's random road is the study's (the band-limited ISO 8608 spectrum at 5 ms),
    as the CLI's and `reproduce`'s; the paper's filtered noise (9) at 10 ms on request."""
    design = build_design("passive", ideal_force=True)

    def direct(method, dt):
        road = iso8608_road("C", speed=10.0, duration=2.0, dt=dt, seed=3, method=method)
        return simulate(design.plant, design.controller, road, dt=design.dt).metrics

    default = run_batch([Case("passive", duration=2.0, seed=3, ideal_force=True)],
                        progress=False)[0].metrics
    paper = run_batch([Case("passive", duration=2.0, seed=3, ideal_force=True,
                            road_method="filtered-noise", road_dt=0.01)],
                      progress=False)[0].metrics
    for key in ("rms_body_accel", "rms_dynamic_tire_load"):
        assert default[key] == direct("spectral", 0.005)[key]
        assert paper[key] == direct("filtered-noise", 0.01)[key]
        assert default[key] != paper[key]
    cases = grid(design=["passive"], road_method=["spectral", "filtered-noise"])
    assert [c.road_method for c in cases] == ["spectral", "filtered-noise"]
