"""The plant step, chosen by accuracy: a convergence check on a probe record.

:func:`choose_step` takes the controller's fastest period ``T`` (the tick of
a multi-rate cascade) and the ladder ``h = T, T/2, T/4, ...`` down to
:data:`~suspension_ocp.sim.simulate.MIN_STEP` (1e-5 s). It simulates the
closed loop on the two probe records of :func:`probe_roads`, the shapes of
Table 5's two roads (:data:`PROBE_DURATION` seconds of an ISO 8608 class C
road at the design speed, and the paper's 0.11 m bump met at
:data:`PROBE_BUMP_ONSET` on a level road), at ``h`` and ``h/2``, and takes
the largest ``h`` for which halving the step changes each of the three RMS
indicators of Table 5 (body acceleration, suspension deflection, dynamic tire
load) on both records by at most ``tolerance`` (relative;
:data:`STEP_TOLERANCE`). A run that diverges fails its rung. For an
integrator of order ``p`` the error of the chosen step is then about
``2^p / (2^p - 1)`` times that change: at most twice the tolerance even for
first order (the RMS of sampled outputs converges at first order in the
sampling step when a signal jumps), 0.5 % with the default.

The check is on accuracy, not only on explicit stability: with RK4 a stiff
mode makes the large steps diverge and the ladder goes down until they do
not; with ROS2 (L-stable) the ladder stops where the indicators have
converged. If no step down to 1e-5 s passes, :class:`SimulationError` names
the stiff mode (:func:`~suspension_ocp.models.coupled.stiffness_survey` for
the hydraulic plant, the linearisation at the equilibrium otherwise) and the
options (``integrator=``, ``dt=``, ``tolerance=``).

For the ``"exact"`` integrator (an affine plant) every step is exact, so the
step is ``T`` without a probe. Choices are cached per plant and controller,
keyed by a hash of their serialised CasADi Functions and data, in the process
and across processes (:mod:`~suspension_ocp.sim.memo`), so rebuilding the same
design does not repeat the probe.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..control.base import Controller
from ..exceptions import SimulationError
from ..models.plant import Plant
from ..road import RoadProfile, bump_road, iso8608_road
from ..validation import check_instance, check_number
from .integrators import resolve_integrator
from .memo import memoized
from .simulate import MIN_STEP, simulate

__all__ = [
    "STEP_TOLERANCE",
    "PROBE_DURATION",
    "PROBE_BUMP_ONSET",
    "PROBE_SEED",
    "INDICATORS",
    "StepChoice",
    "probe_roads",
    "choose_step",
]

STEP_TOLERANCE = 2.5e-3
"""Largest relative change of an RMS indicator when the step is halved (0.25 %).

Half of the 0.5 % by which Table 5's indicators may differ from a converged
(0.1 ms RK4) run, since the error is at most twice the change (first order)."""

PROBE_DURATION = 1.0
"""Length of each probe record (s)."""

PROBE_BUMP_ONSET = 0.3
"""Time the bump probe's 0.11 m bump is met (s)."""

PROBE_SEED = 8608
"""Seed of the class C probe record (Table 5 uses another)."""

INDICATORS = ("body_accel", "suspension_deflection", "dynamic_tire_load")
"""The outputs whose RMS the check compares: Table 5's three indicators."""

_CHOICES: dict[str, StepChoice] = {}


@dataclasses.dataclass(frozen=True)
class StepChoice:
    """A plant step chosen by :func:`choose_step`, and the evidence for it.

    Attributes
    ----------
    dt : float
        The chosen plant step (s).
    integrator : str
        The integrator it was checked with (``"rk4"``, ``"ros2"``, ``"ros2w"``,
        ``"exact"``).
    tolerance : float
        Largest relative change of an indicator allowed when the step is halved.
    probe : str
        The probe record, in words.
    rungs : tuple of dict
        Each step tried: ``dt_s``, the relative change of each indicator against
        the run at half the step (``None`` when a run diverged), ``passed``.
    """

    dt: float
    integrator: str
    tolerance: float
    probe: str
    rungs: tuple[Mapping[str, Any], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The choice as plain data (for result metadata and JSON)."""
        how = ("exact integrator: one step per tick of the fastest block" if not self.rungs
               else "convergence check: largest step whose halving changes the RMS "
                    "indicators by at most the tolerance")
        return {"how": how, "dt_s": self.dt, "integrator": self.integrator,
                "tolerance": self.tolerance, "probe": self.probe,
                "rungs": [dict(r) for r in self.rungs]}


def probe_roads(speed: float = 10.0, dt: float = 1e-3) -> dict[str, RoadProfile]:
    """The probe records of :func:`choose_step`: a class C road and the 0.11 m bump.

    ``"class C"``: :data:`PROBE_DURATION` seconds of the ISO 8608 class C road
    (seed :data:`PROBE_SEED`, the paper's 0.01 s road step, interpolated);
    ``"bump"``: the 0.11 m x 0.6 m cosine bump of (10) met at
    :data:`PROBE_BUMP_ONSET` on a level road, as long. Both on a grid of ``dt``.

    Parameters
    ----------
    speed : float
        Vehicle speed (m/s).
    dt : float
        Sample step of the records (s); :func:`choose_step` passes the
        controller's fastest period, so every plant step of its ladder falls on
        the records' samples.

    Returns
    -------
    dict of str to RoadProfile
    """
    bump = bump_road(speed=speed, onset=PROBE_BUMP_ONSET, duration=PROBE_DURATION, dt=dt)
    rough = iso8608_road("C", speed=speed, duration=PROBE_DURATION, dt=0.01, seed=PROBE_SEED)
    return {"class C": rough, "bump": bump}


def _key(plant: Plant, controller: Controller, integrator: str, tolerance: float,
         speed: float) -> str:
    """A hash of everything the choice depends on."""
    h = hashlib.sha256()
    blocks = controller.blocks or (controller,)
    for fun in (plant.dynamics, plant.outputs, *(b.step for b in blocks)):
        h.update(fun.serialize().encode())
    for arr in (plant.x_eq, plant.u_eq, plant.state_scale, controller.x0):
        h.update(np.asarray(arr, float).tobytes())
    h.update(repr((controller.period, controller.ticks, tuple(b.period for b in blocks),
                   integrator, tolerance, speed)).encode())
    return h.hexdigest()


def _indicators(plant: Plant, controller: Controller, roads: Mapping[str, RoadProfile],
                dt: float, integrator: str) -> np.ndarray | None:
    """The RMS indicators of the probe runs (records x indicators), or None if one diverged."""
    rows = []
    for road in roads.values():
        try:
            res = simulate(plant, controller, road, dt=dt, integrator=integrator)
        except SimulationError as exc:
            if "integration failed" in str(exc):
                return None
            raise
        rows.append([res.metrics[f"rms_{k}"] for k in INDICATORS])
    values = np.array(rows)
    return values if np.all(np.isfinite(values)) else None


def _stiff_mode(plant: Plant) -> str:
    """The stiffest mode of ``plant``, in words, for the error message."""
    from ..models.coupled import stiffness_survey

    try:
        survey = stiffness_survey(plant)
    except SimulationError:
        lam = np.linalg.eigvals(plant.linearize().A)
        fast = lam[np.argmax(np.abs(lam))] if lam.size else 0.0
        return (f"its fastest mode at the equilibrium is {complex(fast):.4g} 1/s "
                f"(|lambda| = {abs(fast):.3g} 1/s)")
    worst = survey["fastest_stress_state"]
    names = [n.split(" ")[0] for n in plant.state_names]
    where = ", ".join(f"{n} = {v:.3g}" for n, v in zip(names, worst) if v != 0.0)
    return (f"its stiffest mode (stiffness_survey: check valves open, ports wide open near "
            f"zero drop) has |lambda| = {survey['fastest_stress [1/s]']:.3g} 1/s at {where}; "
            f"at the operating point |lambda| <= {survey['fastest_operating [1/s]']:.3g} 1/s")


def choose_step(
    plant: Plant,
    controller: Controller,
    *,
    integrator: str = "auto",
    tolerance: float = STEP_TOLERANCE,
    speed: float = 10.0,
) -> StepChoice:
    """The largest plant step whose halving leaves the probe's RMS indicators unchanged.

    See the module docstring for the ladder, the probe and the criterion.

    Parameters
    ----------
    plant : Plant
        The plant; its outputs include :data:`INDICATORS`.
    controller : Controller
        Built for ``plant``; the ladder starts at its fastest period.
    integrator : str
        One of :data:`~suspension_ocp.sim.integrators.INTEGRATORS`.
    tolerance : float
        Largest relative change of each indicator when the step is halved, in
        (0, 0.1); default :data:`STEP_TOLERANCE`.
    speed : float
        Speed of the probe record (m/s): the design speed.

    Returns
    -------
    StepChoice

    Raises
    ------
    SimulationError
        If no step of the ladder down to 1e-5 s passes; the message names the
        plant's stiff mode and the options.
    """
    check_instance("plant", plant, Plant, error=SimulationError,
                   what="a Plant (quarter_car(), hydraulic_quarter_car() or Design.plant)")
    check_instance("controller", controller, Controller, error=SimulationError,
                   what="a Controller built for the plant")
    used = resolve_integrator(plant, integrator)
    tolerance = check_number("tolerance", tolerance, "(relative)", error=SimulationError)
    if tolerance >= 0.1:
        raise SimulationError(f"tolerance must be < 0.1 (relative); got {tolerance!r}")
    speed = check_number("speed", speed, "m/s", error=SimulationError)
    missing = [k for k in INDICATORS if k not in {n.split(" ")[0] for n in plant.output_names}]
    if missing and used != "exact":
        raise SimulationError(
            f"choose_step compares the RMS of {', '.join(INDICATORS)}, but plant "
            f"{plant.name!r} has no output {', '.join(missing)}; pass dt= explicitly"
        )
    period = controller.tick_period
    probe = (f"{PROBE_DURATION:g} s records at {speed:g} m/s: ISO 8608 class C road (seed "
             f"{PROBE_SEED}), and the 0.11 m bump at {PROBE_BUMP_ONSET:g} s")
    if used == "exact":
        return StepChoice(period, used, tolerance, "none (exact integrator)")
    return _ladder(plant, controller, used, tolerance, speed, probe)


def _ladder(plant: Plant, controller: Controller, used: str, tolerance: float, speed: float,
            probe: str) -> StepChoice:
    """The convergence check of one integrator (module docstring); cached."""
    key = _key(plant, controller, used, tolerance, speed)
    if key not in _CHOICES:
        # the probes take 0.1-3 s a design: kept across processes too (sim/memo.py)
        _CHOICES[key] = memoized("step_choice", key, lambda: _probe_ladder(
            plant, controller, used, tolerance, speed, probe))
    return _CHOICES[key]


def _probe_ladder(plant: Plant, controller: Controller, used: str, tolerance: float,
                  speed: float, probe: str) -> StepChoice:
    """The ladder of :func:`_ladder`, run."""
    period = controller.tick_period
    roads = probe_roads(speed, period)
    ladder = []
    h = period
    while h / 2 >= MIN_STEP * (1.0 - 1e-9):
        ladder.append(h)
        h /= 2
    rungs = []
    coarse = _indicators(plant, controller, roads, ladder[0], used) if ladder else None
    for h in ladder:
        fine = _indicators(plant, controller, roads, h / 2, used)
        if coarse is None or fine is None:
            change = None
            passed = False
        else:
            change = np.abs(coarse - fine) / np.maximum(np.abs(fine), 1e-300)
            passed = bool(np.all(change <= tolerance))
        rungs.append({"dt_s": h, "passed": passed, "relative_change": None if change is None
                      else {f"{rn}: {k}": float(change[i, j]) for i, rn in enumerate(roads)
                            for j, k in enumerate(INDICATORS)}})
        if passed:
            return StepChoice(h, used, tolerance, probe, tuple(rungs))
        coarse = fine
    tried = ", ".join(f"{r['dt_s']:.3g} s" for r in rungs) or "none"
    raise SimulationError(
        f"no plant step passes the convergence check for {plant.name!r} with "
        f"{controller.name!r} (integrator {used!r}): halving the step changed an RMS "
        f"indicator by more than {tolerance:.2%} (or the run diverged) at every step tried "
        f"({tried}; the ladder stops at {MIN_STEP:g} s). About the plant: "
        f"{_stiff_mode(plant)}. Options: "
        + ("integrator='ros2' (L-stable in every state: takes any stiffness), "
           if used in ("rk4", "ros2w") else "")
        + "dt=... to run at a step of your choosing (below 1e-5 s it warns), or a looser "
        "tolerance=..."
    )
