"""One simulator for every plant and controller.

The closed loop is one CasADi graph: a controller-frame step (measure,
controller step, plant steps) wrapped with ``mapaccum``
(:func:`rollout_function`). ``simulate`` evaluates that graph over blocks of
:data:`BLOCK_PERIODS` frames, carrying the state from block to block,
because building one ``mapaccum`` costs time linear in its length; the
whole-run graph is there for gradients, batching and code generation.

Timing: at sample ``k`` the controller sees ``y_k = outputs(x_k, u_{k-1}, w_k)``
(the measurement taken under the previous command, so there is no algebraic
loop through the accelerometer), computes ``u_k`` and holds it for one
period. The road is piecewise linear between plant steps, so its height and
velocity are exact at every stage of the plant step.

Rates: a single-rate controller is stepped once per frame (its ``period``);
a multi-rate cascade (:func:`~suspension_ocp.control.base.cascade` with
``outer.period = k inner.period``) runs its outer block once per frame on the
first tick's measurement and its inner block at each of the ``k`` ticks, the
plant measured at every tick (``y_j = outputs(x_j, u_{j-1}, w_j)``). Each
tick holds ``n_sub / k`` plant steps of the chosen integrator
(:mod:`~suspension_ocp.sim.integrators`); the plant step is ``dt`` or, with
``dt=None``, the one :func:`~suspension_ocp.sim.steps.choose_step` finds by
a convergence check.

Builders: :func:`closed_loop_step` is one frame over ``n_sub`` plant steps,
:func:`rollout_function` many frames. :func:`simulate` runs in named stages:
check the pair and the step ratio (``_check_pair``), sample the road onto the
plant grid (``_sample_road``), build the reference and noise matrices padded
to whole blocks (``_reference_matrix``, ``_block_inputs``), roll out the
cached blocks (``_block``, ``_roll_out``), assemble the arrays (``_assemble``)
and build the result with its metadata and metrics (``_metadata``,
``_result``).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections import OrderedDict
from collections.abc import Mapping
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from ..control.base import Controller
from ..exceptions import ControllerError, SimulationError, SimulationWarning
from ..labels import is_force_demand, plain_labels
from ..models.plant import Plant
from ..road import RoadProfile
from ..validation import check_instance, check_number
from ..version import __version__
from .compile import check_compile, compiled_function, compiled_library
from .guard import check_result, guard_limits
from .integrators import PlantStepper, plant_stepper, resolve_integrator, rk4_step
from .result import SimulationResult
from .rollout import (
    LoopEngine,
    RecordSignals,
    check_memory,
    check_store_every,
    densified,
    loop_shape,
    loop_source,
    record_bytes,
    run_record,
)

__all__ = [
    "simulate", "closed_loop_step", "rk4_step", "rollout_function", "loop_engine",
    "BLOCK_PERIODS", "MIN_STEP",
]

_ENGINES: OrderedDict[tuple, tuple] = OrderedDict()
_ENGINES_SIZE = 32

MIN_STEP = 1e-5
"""Smallest plant step (s) taken without a warning; the step chooser never goes below it."""


def closed_loop_step(
    plant: Plant, controller: Controller, dt: float, n_sub: int, *,
    compile: bool | str = False, integrator: str = "auto",
) -> ca.Function:
    """The closed loop over one controller frame, as one CasADi Function.

    Inputs ``(xp, xc, u_prev, Z, r, noise)`` with ``u_prev`` (n_u, ticks) the
    previous frame's commands (its last column is the command still applied),
    ``Z`` of shape (2, n_sub) (road height at each plant step start and road
    velocity over it) and ``noise`` (n_y, ticks) added to the measurement the
    controller reads at each tick; outputs ``(xp_next, xc_next, u, Y, X, aux)``
    with ``u`` (n_u, ticks) and ``aux`` (n_aux, ticks) per tick and ``Y``, ``X``
    of shape (n, n_sub): outputs and states at each plant step start. For a
    single-rate controller ``ticks = 1``. With ``compile=True`` (or ``"auto"``
    where a C compiler exists) the Function is generated as C and compiled once
    into the private cache of :mod:`~suspension_ocp.sim.compile`.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller
        Built for ``plant``, single- or multi-rate.
    dt : float
        Plant step (s).
    n_sub : int
        Plant steps per controller frame (``controller.period``), a multiple of
        ``controller.ticks``.
    compile : bool or str
        ``True``, ``False`` or ``"auto"``, see
        :func:`~suspension_ocp.sim.compile.compiled_function`.
    integrator : str
        Plant integrator, one of :data:`~suspension_ocp.sim.integrators.INTEGRATORS`.

    Returns
    -------
    casadi.Function
    """
    args = _period_graph(plant, controller, plant_stepper(plant, dt, integrator), n_sub)
    return compiled_function(ca.Function(*args), compile=compile)


def _plant_steps(plant: Plant, stepper: PlantStepper, x: Any, u: Any, Z: Any,
                 cols: range, ys: list, xs: list) -> Any:
    """The plant over the steps ``cols`` of ``Z`` under the held command ``u``.

    ``prepare`` (the ROS2 Jacobian and its factorisation) runs at every step:
    ROS2 keeps order 2 with an older Jacobian (a W-method, Verwer et al. 1999)
    but is L-stable only for the Jacobian of the step's own start, and a check
    valve can open between two steps of a tick. Measured with the Jacobian held
    over a frame (1 ms: four FPL steps, two LQR steps): a sixth fewer operations
    (7032 against 8346 a FPL frame), Table 5's largest error against RK4 0.19 ->
    0.32 %, and on a locked cylinder over the bump (the stuck-valve fault, 0.5 ms
    steps) the largest state error against RK4 0.1 ms more than doubled (10 -> 24 %
    of the pressure's peak). The outputs and states at each
    step start are appended to ``ys`` and ``xs``.
    """
    for j in cols:
        xs.append(x)
        ys.append(plant.outputs(x, u, Z[:, j]))
        x = stepper.advance(x, u, Z[:, j], stepper.prepare(x, u, Z[:, j]))
    return x


def _period_graph(
    plant: Plant, controller: Controller, stepper: PlantStepper, n_sub: int
) -> tuple[Any, ...]:
    """The arguments of ``casadi.Function`` for one controller frame.

    ``stepper`` is the plant integrator (:func:`~suspension_ocp.sim.integrators.plant_stepper`).
    A single-rate controller is stepped once on the first measurement; a
    multi-rate cascade runs its outer block there and its inner block at each
    tick, on that tick's measurement.
    """
    k = controller.ticks
    m = n_sub // k
    xp = ca.SX.sym("xp", plant.n_states)
    xc = ca.SX.sym("xc", controller.n_states)
    u_prev = ca.SX.sym("u_prev", plant.n_inputs, k)
    Z = ca.SX.sym("Z", 2, n_sub)
    r = ca.SX.sym("r", len(controller.reference_names))
    noise = ca.SX.sym("noise", len(plant.output_names), k)
    ys: list = []
    xs: list = []
    if k == 1:
        y_meas = plant.outputs(xp, u_prev[:, 0], Z[:, 0]) + noise[:, 0]
        xc_next, u, aux = controller.step(xc, y_meas, r)
        x = _plant_steps(plant, stepper, xp, u, Z, range(n_sub), ys, xs)
    else:
        outer, inner = controller.blocks
        xo, xi = xc[:outer.n_states], xc[outer.n_states:]
        x, u_last = xp, u_prev[:, k - 1]
        commands, auxs = [], []
        for j in range(k):
            y_j = plant.outputs(x, u_last, Z[:, j * m]) + noise[:, j]
            if j == 0:
                xo_next, u_outer, aux_o = outer.step(xo, y_j, r)
            xi, u_last, aux_i = inner.step(xi, y_j, u_outer)
            commands.append(u_last)
            auxs.append(ca.vertcat(u_outer, aux_o, aux_i))
            x = _plant_steps(plant, stepper, x, u_last, Z, range(j * m, (j + 1) * m), ys, xs)
        xc_next, u, aux = ca.vertcat(xo_next, xi), ca.horzcat(*commands), ca.horzcat(*auxs)
    # Common subexpressions (the plant's Jacobian shares most of its terms with the
    # dynamics) merged once: a fifth fewer operations, the same values.
    outputs = ca.cse([x, xc_next, u, ca.horzcat(*ys), ca.horzcat(*xs), aux])
    return (
        "closed_loop_step",
        [xp, xc, u_prev, Z, r, noise],
        outputs,
        ["xp", "xc", "u_prev", "Z", "r", "noise"],
        ["xp_next", "xc_next", "u", "Y", "X", "aux"],
    )


def rollout_function(
    plant: Plant,
    controller: Controller,
    dt: float,
    n_sub: int,
    n_periods: int,
    *,
    compile: bool = False,
    integrator: str = "auto",
) -> ca.Function:
    """The closed loop over ``n_periods`` controller frames as one CasADi graph.

    ``(xp0, xc0, u_prev0, Z, R, NOISE) -> (XP, XC, U, Y, X, AUX)`` built with
    ``mapaccum`` over :func:`closed_loop_step`; differentiable with respect to
    every input. Building it costs time linear in ``n_periods`` (about 40 us
    each), so :func:`simulate` evaluates a block of :data:`BLOCK_PERIODS`
    frames repeatedly instead of one graph of the whole run.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller
        Built for ``plant``.
    dt : float
        Plant step (s).
    n_sub : int
        Plant steps per controller frame.
    n_periods : int
        Controller frames of the roll-out.
    compile : bool or str
        Compile the frame step to C (``True``, ``False`` or ``"auto"``).
    integrator : str
        Plant integrator, one of :data:`~suspension_ocp.sim.integrators.INTEGRATORS`.

    Returns
    -------
    casadi.Function
    """
    step = closed_loop_step(plant, controller, dt, n_sub, compile=compile,
                            integrator=integrator)
    return step.mapaccum("rollout", n_periods, [0, 1, 2], [0, 1, 2])


BLOCK_PERIODS = 1000
"""Frames per block of the measurement noise's draw (a seed's noise does not depend on
the engine) and of the interpreted engine's ``mapaccum``."""


def loop_engine(plant: Plant, controller: Controller, dt: float, n_sub: int, *,
                compile: bool | str, integrator: str) -> LoopEngine:
    """The :class:`LoopEngine` of a closed loop, built once per process and reused.

    Keyed by the identity of ``plant`` and ``controller`` (kept alive by the
    cache, so an id cannot be reused), the step, the compile option and the
    integrator; the compiled library itself is cached on disk across processes.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller
        Built for ``plant``.
    dt : float
        Plant step (s).
    n_sub : int
        Plant steps per frame (``controller.period / dt``).
    compile : bool or str
        ``True``, ``False`` or ``"auto"`` (:func:`~suspension_ocp.sim.compile.check_compile`).
    integrator : str
        Plant integrator, resolved (``"rk4"``, ``"ros2"``, ``"ros2w"`` or ``"exact"``).

    Returns
    -------
    LoopEngine
    """
    key = (id(plant), id(controller), dt, n_sub, compile, integrator)
    hit = _ENGINES.get(key)
    if hit is not None and hit[0] is plant and hit[1] is controller:
        _ENGINES.move_to_end(key)
        return hit[2]
    step = densified(closed_loop_step(plant, controller, dt, n_sub, compile=False,
                                      integrator=integrator))
    shape = loop_shape(plant, controller, n_sub)
    library = compiled_library(step, loop_source(step, shape), compile=compile)
    engine = LoopEngine(step, shape, library)
    _ENGINES[key] = (plant, controller, engine)
    while len(_ENGINES) > _ENGINES_SIZE:
        _ENGINES.popitem(last=False)
    return engine


_check_number = functools.partial(check_number, error=SimulationError)


class _RoadOnGrid(NamedTuple):
    """The road on the plant grid ``t_k = k dt``, ``k = 0 .. n_plant``, of one run."""

    time: np.ndarray
    """(n_plant + 1,) grid times (s)."""
    height: np.ndarray
    """(n_plant + 1,) road height ``z_r`` at the grid (m)."""
    segments: np.ndarray
    """(n_plant, 2) ``z_r`` at each plant step start (m) and ``dz_r`` over the step (m/s)."""
    n_ctrl: int
    """Controller periods of the run; ``n_plant = n_ctrl * n_sub``."""


def _check_types(plant: Any, controller: Any, sensor_noise: Any, rng: Any) -> None:
    """The arguments' types, named in SimulationError (not an AttributeError deep inside)."""
    check_instance("plant", plant, Plant, error=SimulationError,
                   what="a Plant (quarter_car(), hydraulic_quarter_car() or Design.plant)")
    check_instance("controller", controller, Controller, error=SimulationError,
                   what="a Controller (passive(plant), Design.controller, ...)")
    if sensor_noise is not None:
        if not isinstance(sensor_noise, Mapping):
            raise SimulationError(
                "sensor_noise must be a mapping {output name: std} or None; got "
                f"{type(sensor_noise).__name__} {sensor_noise!r}")
        for name in sensor_noise:
            if not isinstance(name, str):
                raise SimulationError(f"sensor_noise keys must be output names (str); got "
                                      f"{name!r}")
    check_instance("rng", rng, np.random.Generator, optional=True, error=SimulationError,
                   what="a numpy.random.Generator (numpy.random.default_rng(seed))")


def _as_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array, or SimulationError naming ``name``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SimulationError(f"{name} must be an array of numbers; got "
                              f"{type(value).__name__} {value!r}"[:300]) from None
    if not np.all(np.isfinite(arr)):
        raise SimulationError(f"{name} must be finite; got {value!r}"[:300])
    return arr


def _check_pair(plant: Plant, controller: Controller, dt: float) -> int:
    """Check that ``controller`` drives ``plant`` at a whole number of steps ``dt``.

    Returns the plant steps per controller frame, ``n_sub`` (a whole number of
    steps per tick of the fastest block).
    """
    if controller.measurement_names != plant.output_names:
        raise ControllerError(
            f"controller {controller.name!r} was built for another plant: its measurements "
            f"do not match the outputs of {plant.name!r}; build it with this plant"
        )
    if len(controller.command_names) != plant.n_inputs:
        raise ControllerError(
            f"controller {controller.name!r} commands {len(controller.command_names)} "
            f"signal(s) but plant {plant.name!r} takes {plant.n_inputs} input(s) "
            f"({', '.join(plant.input_names)})"
        )
    if plain_labels(controller.command_names) != plain_labels(plant.input_names):
        hint = (" (an outer controller's force demand goes through an inner block: "
                "cascade(outer, ideal_force(plant)) or cascade(outer, force_loop(plant, ...)))"
                if any(is_force_demand(c) for c in controller.command_names) else "")
        raise ControllerError(
            f"controller {controller.name!r} commands {list(controller.command_names)} but "
            f"plant {plant.name!r} takes {list(plant.input_names)}; the labels must match"
            + hint
        )
    ratio = controller.tick_period / dt
    m = int(round(ratio))
    if m < 1 or abs(ratio - m) > 1e-9 * max(1.0, ratio):
        what = ("controller period" if controller.ticks == 1 else
                "period of the fastest block (the inner tick)")
        raise SimulationError(
            f"{what} {controller.tick_period} s must be an integer multiple of "
            f"dt = {dt} s; choose dt = period / k"
        )
    return m * controller.ticks


def _check_road(road: Any) -> RoadProfile:
    """Return ``road`` if it is a :class:`~suspension_ocp.road.RoadProfile`, else raise."""
    if not isinstance(road, RoadProfile):
        raise SimulationError(
            "road must be a suspension_ocp.road.RoadProfile (height z_r in m on a uniform "
            f"time grid from 0 s, and the speed in m/s); got {type(road).__name__}; build "
            "one with iso8608_road, bump_road, measured_road, flat_road or "
            "RoadProfile(time=..., height=..., speed=...) from suspension_ocp.road"
        )
    return road


def _record_periods(road: Any, period: float, duration: float | None) -> int:
    """The run's whole controller periods: ``duration`` (default the road's) rounded down.

    ``duration`` must not run past the road.
    """
    road = _check_road(road)
    road_end = road.duration
    duration = road_end if duration is None else _check_number("duration", duration, "seconds")
    if duration > road_end + 1e-9:
        raise SimulationError(
            f"duration {duration} s is longer than the road ({road_end} s); generate a "
            "longer road or shorten the run"
        )
    n_ctrl = int(math.floor(duration / period + 1e-9))
    if n_ctrl < 1:
        raise SimulationError(
            f"duration {duration} s is shorter than one controller period ({period} s)"
        )
    return n_ctrl


def _sample_road(road: Any, dt: float, period: float, n_sub: int,
                 duration: float | None) -> _RoadOnGrid:
    """The road on the plant grid over the run's whole controller periods.

    The road is linear between its samples, so the segments' heights and
    slopes are exact at every stage of the plant step. ``duration`` (s,
    default the road's) is rounded down to whole periods and must not run past
    the road.
    """
    n_ctrl = _record_periods(road, period, duration)
    t_grid = np.arange(n_ctrl * n_sub + 1) * dt
    z = np.interp(t_grid, road.time, road.height)
    # (n_plant, 2), C-ordered: the loop's layout, so it is passed without a copy
    return _RoadOnGrid(t_grid, z, np.column_stack([z[:-1], np.diff(z) / dt]), n_ctrl)


def _initial_state(plant: Plant, x0: Any) -> np.ndarray:
    """The plant state at t = 0: ``x0``, or the plant's equilibrium if None."""
    xp0 = plant.x_eq if x0 is None else _as_array("x0", x0).ravel()
    if xp0.size != plant.n_states:
        raise SimulationError(f"x0 must have {plant.n_states} entries; got {xp0.size}")
    return xp0


def _reference_matrix(controller: Controller, reference: Any, n_ctrl: int) -> np.ndarray:
    """(n_r, n_ctrl) reference per controller sample: zero, constant or given per sample."""
    n_r = len(controller.reference_names)
    if reference is None:
        return np.zeros((n_r, n_ctrl))
    ref = _as_array("reference", reference)
    if ref.ndim <= 1 and ref.size == n_r:
        return np.tile(ref.reshape(n_r, 1), (1, n_ctrl))
    if ref.shape == (n_ctrl, n_r):
        return ref.T
    raise SimulationError(
        f"reference must have shape ({n_r},) or ({n_ctrl}, {n_r}); got {ref.shape}"
    )


def _noise_matrix(plant: Plant, sensor_noise: Mapping[str, float] | None,
                  rng: np.random.Generator | None, n_periods: int) -> np.ndarray:
    """(n_y, n_periods) measurement noise: zero, or white with the given std per output.

    One column per measurement the controller takes (per tick of a multi-rate one).
    """
    out = np.zeros((len(plant.output_names), n_periods))
    if not sensor_noise:
        return out
    if not isinstance(rng, np.random.Generator):
        raise SimulationError("sensor_noise needs rng=numpy.random.default_rng(seed), so the "
                              f"run can be repeated; got rng={rng!r}")
    for name, std in sensor_noise.items():
        i = plant.output_index(name)
        out[i] = rng.standard_normal(n_periods) * _check_number(
            f"sensor_noise[{name!r}]", std, "(output units)", minimum=0.0, strict=False)
    return out


def _run_noise(plant: Plant, sensor_noise: Mapping[str, float] | None,
               rng: np.random.Generator | None, n_ctrl: int, ticks: int) -> np.ndarray:
    """(n_ctrl ticks, n_y) measurement noise of the run, one row per measurement.

    Drawn output by output for the run rounded up to whole blocks of
    :data:`BLOCK_PERIODS` frames and cut, so a seed gives the noise it gave when
    the run was evaluated block by block.
    """
    if not sensor_noise:  # no draw: zeros in the loop's layout (a transposed copy costs 1 ms)
        return _zeros(n_ctrl * ticks, len(plant.output_names))
    block = min(BLOCK_PERIODS, n_ctrl)
    padded = math.ceil(n_ctrl / block) * block * ticks
    return _noise_matrix(plant, sensor_noise, rng, padded)[:, :n_ctrl * ticks].T


@functools.lru_cache(maxsize=4)
def _zeros(rows: int, cols: int) -> np.ndarray:
    """A read-only zero array, shared by the runs of one length: the loop only reads
    the noise, and a fresh one cost a third of a millisecond a record."""
    out = np.zeros((rows, cols))
    out.setflags(write=False)
    return out


def _failure(failed_at: int, dt: float, integrator: str) -> SimulationError:
    """The error of a run whose state became non-finite at plant step ``failed_at``."""
    hint = ("integrator='ros2' (stiff-stable) or a smaller dt"
            if integrator in ("rk4", "ros2w") else "a smaller dt")
    return SimulationError(
        f"integration failed at t = {failed_at * dt:.6g} s: the state became NaN or inf "
        f"(integrator {integrator!r}, dt = {dt} s); try {hint}, or check the parameters"
    )


def _metadata(plant: Plant, controller: Controller, road: RoadProfile, *, dt: float,
              duration: float, wall: float, compile: bool,
              sensor_noise: Mapping[str, float] | None, integrator: dict[str, str],
              step_choice: dict[str, Any] | None, store_every: int = 1) -> dict[str, Any]:
    """What the run was: package, plant, parameters, controller, road, steps, limits.

    ``travel_limit_m``, ``static_wheel_load_N`` and ``output_dt_s`` (the
    interval of the kept samples, ``store_every`` plant steps) are what
    :meth:`SimulationResult.compute_metrics` judges the run against.
    """
    vehicle = plant.params["vehicle"]
    return {
        "package": "suspension_ocp",
        "version": __version__,
        "plant": plant.name,
        "plant_notes": list(plant.notes),
        "params": {k: v.to_dict() for k, v in plant.params.items() if hasattr(v, "to_dict")},
        "controller": controller.name,
        "controller_settings": dict(controller.settings),
        "road": {"name": road.name, "speed_m_s": road.speed, **road.metadata},
        "dt_s": dt,
        "store_every": store_every,
        "output_dt_s": dt * store_every,
        "integrator": integrator["used"],
        "integrator_requested": integrator["requested"],
        "step_choice": step_choice or {"how": "dt given by the caller"},
        "controller_period_s": controller.period,
        "controller_ticks": controller.ticks,
        "controller_tick_period_s": controller.tick_period,
        "duration_s": duration,
        "travel_limit_m": vehicle.travel_limit,
        "static_wheel_load_N": vehicle.static_wheel_load,
        "wall_time_s": wall,
        "compiled": bool(compile),
        "sensor_noise": dict(sensor_noise or {}),
    }


def _result(plant: Plant, controller: Controller, road: _RoadOnGrid,
            signals: RecordSignals, metadata: dict[str, Any]) -> SimulationResult:
    """The frozen result of the kept ``signals``, its metrics computed on first access.

    A Monte Carlo record reads the metrics of its window after the run-in, not
    those of the whole run: computed lazily (``metrics=None``), the whole run's
    cost nothing until they are read. The signals the metrics need are looked
    up here, so a plant without them fails in ``simulate`` as it always did.
    """
    rows = signals.rows
    arrays = (road.time[rows], signals.states, signals.outputs, signals.commands,
              signals.aux, road.height[rows])
    for arr in arrays:  # made here, held by nobody else: the result keeps them uncopied
        if arr.base is None:
            arr.setflags(write=False)
    time, X, Y, U, A, z = arrays
    result = SimulationResult(
        time=time, states=X, outputs=Y, commands=U, aux=A, road_height=z,
        state_names=plant.state_names, output_names=plant.output_names,
        command_names=controller.command_names, aux_names=controller.aux_names,
        metrics=None, metadata=metadata,
    )
    for name in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
        result.signal(name)  # raises as compute_metrics would, naming the signals there are
    result.actuator_force()
    return result


def _plant_step_for(plant: Plant, controller: Controller, dt: float | None,
                    integrator: str) -> tuple[float, str, dict[str, Any] | None]:
    """The plant step and integrator of a run: the caller's, or the chooser's.

    ``dt=None`` asks :func:`~suspension_ocp.sim.steps.choose_step` (cached per
    plant and controller); a step the caller gives below :data:`MIN_STEP`
    runs, with a :class:`~suspension_ocp.exceptions.SimulationWarning`.
    """
    used = resolve_integrator(plant, integrator)
    if dt is None:
        from .steps import choose_step

        choice = choose_step(plant, controller, integrator=used)
        return choice.dt, used, choice.to_dict()
    dt = _check_number("dt", dt, "seconds")
    if dt < MIN_STEP * (1.0 - 1e-9):
        warnings.warn(
            f"dt = {dt:g} s is below {MIN_STEP:g} s: the run will be slow and use much "
            f"memory ({controller.period / dt:.0f} plant steps per controller frame). A stiff "
            "plant does not need it with integrator='ros2' (or 'auto'); dt=None chooses the "
            "step by a convergence check",
            SimulationWarning, stacklevel=3,
        )
    return dt, used, None


def simulate(
    plant: Plant,
    controller: Controller,
    road: RoadProfile,
    *,
    dt: float | None = None,
    integrator: str = "auto",
    duration: float | None = None,
    x0: Any = None,
    reference: Any = None,
    sensor_noise: Mapping[str, float] | None = None,
    rng: np.random.Generator | None = None,
    compile: bool | str = "auto",
    store_every: int = 1,
    memory_limit: float | None = None,
) -> SimulationResult:
    """Simulate ``controller`` on ``plant`` over ``road``.

    Parameters
    ----------
    plant : Plant
        E.g. :func:`~suspension_ocp.models.quarter_car.quarter_car`.
    controller : Controller
        Built for this plant (its measurement labels are the plant's outputs);
        single-rate or a multi-rate cascade.
    road : RoadProfile
        Road height as the vehicle meets it, from
        :func:`~suspension_ocp.road.iso8608_road`,
        :func:`~suspension_ocp.road.bump_road`,
        :func:`~suspension_ocp.road.measured_road`,
        :func:`~suspension_ocp.road.flat_road` or built directly.
    dt : float, optional
        Fixed plant step (s); the period of the controller's fastest block must
        be an integer multiple of it. Default: chosen by
        :func:`~suspension_ocp.sim.steps.choose_step` (a convergence check on a
        probe record, cached per plant and controller; recorded in
        ``metadata["step_choice"]``). A step below :data:`MIN_STEP` warns.
    integrator : str
        Plant integrator (:data:`~suspension_ocp.sim.integrators.INTEGRATORS`):
        ``"auto"`` (default: ``"exact"`` for an affine plant, ``"ros2w"`` for
        one that declares its stiff states, the hydraulic plant, ``"ros2"``
        otherwise), ``"rk4"``, ``"ros2"``, ``"ros2w"`` or ``"exact"``; the one
        used is ``metadata["integrator"]``.
    duration : float, optional
        Simulated time (s); default the road's duration. It is rounded down
        to a whole number of controller periods.
    x0 : array_like, optional
        Initial plant state; default the plant's equilibrium.
    reference : array_like, optional
        Controller reference, constant (n_r,) or per controller sample
        (n_ctrl, n_r); default zero.
    sensor_noise : mapping, optional
        Standard deviation of white measurement noise per plant output, in that
        output's unit, e.g. ``{"body_accel": 0.05, "suspension_deflection": 1e-4}``;
        drawn once per controller sample (per tick of a multi-rate controller)
        and added to what the controller reads (the plant and the logged
        outputs stay noiseless).
    rng : numpy.random.Generator, optional
        Source of the noise; required with ``sensor_noise``.
    compile : bool or str
        ``"auto"`` (default): the closed-loop step is generated as C and
        compiled where a C compiler exists, once, into a private per-user
        cache that later calls and processes reuse (one line on stderr says
        so the first time; a few seconds for the hydraulic designs), and the
        CasADi virtual machine runs it otherwise, with a one-line note.
        ``True``: compile, or raise if there is no compiler. ``False``: never
        compile. The whole record then runs as one compiled C loop
        (:mod:`~suspension_ocp.sim.rollout`), which gives the virtual
        machine's results; see :mod:`~suspension_ocp.sim.compile` and
        ``docs/performance.md``.
    store_every : int
        Keep every ``store_every``-th plant step of the time series (default 1:
        all). The metrics are then computed from the kept samples (sampled
        every ``store_every * dt`` s, recorded as ``metadata["output_dt_s"]``):
        sampling a 10 s hydraulic FPL run every 1 ms instead of every plant step
        moves its RMS dynamic tire load by a few tenths of a percent.
    memory_limit : float, optional
        Bytes the run's time series may take
        (:func:`~suspension_ocp.sim.rollout.record_bytes`, estimated before
        anything is allocated); default half of the memory available. A run
        above it is refused with an error naming the remedies (``store_every``,
        a shorter run, a larger ``dt``).

    Returns
    -------
    SimulationResult
        With :attr:`~SimulationResult.metrics` from
        :meth:`~SimulationResult.compute_metrics` over the whole run, computed
        when they are first read.

    Raises
    ------
    ControllerError
        If ``controller`` was built for another plant.
    SimulationError
        For a ``plant``, ``controller``, ``road``, ``rng`` or ``compile`` of the
        wrong type (a duck-typed road is rejected: a ``RoadProfile`` checks that
        its time starts at 0, increases uniformly and is finite), a bad step,
        integrator, duration, ``x0``, ``reference``, noise request or ``compile``
        option, a failed compilation, a failed integration, a bad ``store_every``,
        a run whose time series would exceed ``memory_limit``, or (``dt=None``)
        no step that passes the convergence check.
    DivergenceError
        (a ``SimulationError``) for a run that is not physical: a non-finite
        signal, or travel, wheel load, body acceleration or chamber pressure
        beyond :func:`~suspension_ocp.sim.guard.guard_limits` (the divergence
        guard, :mod:`~suspension_ocp.sim.guard`); its ``.result`` holds the record.
    """
    compile = check_compile(compile)
    _check_types(plant, controller, sensor_noise, rng)
    store_every = check_store_every(store_every)
    dt, used, choice = _plant_step_for(plant, controller, dt, integrator)
    n_sub = _check_pair(plant, controller, dt)
    n_ctrl = _record_periods(road, controller.period, duration)
    check_memory(record_bytes(loop_shape(plant, controller, n_sub), n_ctrl, store_every),
                 memory_limit, what=f"{n_ctrl * controller.period:g} s in "
                                    f"{n_ctrl * n_sub} plant steps of {dt:g} s")
    grid = _sample_road(road, dt, controller.period, n_sub, duration)
    xp0 = _initial_state(plant, x0)
    R = _reference_matrix(controller, reference, grid.n_ctrl)
    noise = _run_noise(plant, sensor_noise, rng, grid.n_ctrl, controller.ticks)
    engine = loop_engine(plant, controller, dt, n_sub, compile=compile, integrator=used)
    signals = run_record(engine, (xp0, controller.x0, plant.u_eq), grid.segments, R.T,
                         noise, grid.n_ctrl, store_every)
    if signals.failed_at is not None:
        raise _failure(signals.failed_at, dt, used)
    metadata = _metadata(plant, controller, road, dt=dt, duration=grid.n_ctrl * n_sub * dt,
                         wall=signals.wall, compile=engine.compiled, sensor_noise=sensor_noise,
                         integrator={"used": used, "requested": integrator},
                         step_choice=choice, store_every=store_every)
    return check_result(_result(plant, controller, grid, signals, metadata),
                        guard_limits(plant))
