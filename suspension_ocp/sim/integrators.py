"""Fixed-step plant integrators of the closed-loop graph: RK4, ROS2, exact.

Every integrator advances ``x' = f(x, u, w(t))`` over one plant step ``h``
with the command ``u`` held and the road linear over the step,
``w(t_k + s) = [z_r + s dz_r, dz_r]`` for ``0 <= s <= h`` (the simulator
samples the road onto the plant grid, so this is exact for the road it
integrates). Each is symbolic CasADi, so a roll-out through it stays
differentiable, and each is selected by name (:data:`INTEGRATORS`):

``"rk4"``
    Classical explicit Runge-Kutta, order 4. Stable only for
    ``|lambda h| < 2.79`` on the real axis: on the hydraulic plant a check
    valve opening gives ``lambda`` near -2.5e4 1/s, hence 0.1 ms steps. The
    reference the other two are measured against.
``"ros2"``
    The two-stage linearly implicit Rosenbrock method ROS2 (Verwer, Spee,
    Blom and Hundsdorfer, SIAM J. Sci. Comput. 20(4), 1999), with
    ``gamma = 1 + 1/sqrt(2)``::

        (I - gamma h A) k1 = f(x, u, w(0)) + gamma h f_z dz_r
        (I - gamma h A) k2 = f(x + h k1, u, w(h)) - 2 k1 - gamma h f_z dz_r
        x_next = x + 3/2 h k1 + 1/2 h k2

    Order 2, L-stable with the exact Jacobian ``A = df/dx``, and order 2 for
    any ``A`` (a W-method), so one Jacobian may serve several steps. The road
    is carried as the extra state ``z_r' = dz_r``: the ``f_z dz_r`` terms are
    that state's column of the augmented Jacobian (``f_z = df/dz_r``), and
    the road height is exact at both stages. The two solves share one
    factorisation of ``I - gamma h A``: a sparse LU on the matrix's structural
    nonzeros with diagonal pivots in a fill-reducing order (no pivot search is
    needed, see ``_sparse_lu``), done in states scaled to order one,
    ``x = S x~`` with ``S = diag(plant.state_scale)``: in SI units the matrix
    mixes pressures (1e7 Pa) with spool travel (1e-3 m) and its condition
    number is near 1e20; scaled it is that of the physics (about
    ``1 + gamma h |lambda|_max``). The Jacobian is CasADi's exact one,
    so the check valves' and orifices' C2 smoothing
    (:mod:`~suspension_ocp.models.hydraulic.smoothing`) is differentiated, not
    approximated.
``"ros2w"``
    The same ROS2 formulas used as a W-method whose matrix is the Jacobian of
    the plant's stiff block only (:attr:`~suspension_ocp.models.plant.Plant.stiff_states`:
    on the hydraulic plant the two velocities, the spool and the two chamber
    pressures): ``A`` is ``df_i/dx_j`` for ``i, j`` in the block and zero
    elsewhere. The method is then implicit (L-stable) in the check-valve and
    orifice modes and in the hydraulic mode, which live in that block, and
    explicit (Heun's method) in the displacements, which enter through slow
    stiffnesses (springs, tire, bump stops, chamber volumes). Still order 2 (a
    W-method keeps its order for any ``A``) and still a smooth, differentiable
    step. The displacement columns are the costly part of the Jacobian (the
    bump stops' and chamber volumes' smoothing): without them a truck FPL frame
    takes 4881 operations instead of 8346, and the step the accuracy check picks
    for the FPL and the LQR is 0.5 ms instead of 0.25 ms (docs/simulation.md).
    A plant whose stiff modes reach the displacements needs ``"ros2"``.
``"exact"``
    For plants whose dynamics are affine in ``(x, u, w)`` (the ideal-force
    quarter car): the exact solution over the step for the held command and
    the linear road, ``x_next = Phi x + Gamma [u, z_r, dz_r, 1]`` from one
    matrix exponential computed once (:func:`exact_step`). Exact at any step.
``"auto"``
    ``"exact"`` for an affine plant (:func:`is_linear`), ``"ros2w"`` for a
    plant that declares a stiff block, ``"ros2"`` otherwise
    (:func:`resolve_integrator`); the simulator records what it picked.

:func:`plant_stepper` returns the integrator as a :class:`PlantStepper`: a
``prepare`` part evaluated once per controller tick (the ROS2 Jacobian and
factorisation) and an ``advance`` part per plant step, so the closed-loop
graph evaluates one Jacobian per tick however many plant steps it holds.
:func:`plant_step` wraps one step as a CasADi Function ``(x, u, z) -> x_next``
with ``z = [z_r at the step start, dz_r over the step]``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import casadi as ca
import numpy as np
import scipy.linalg

from ..exceptions import SimulationError
from ..models.plant import Plant
from ..validation import check_number

__all__ = [
    "INTEGRATORS",
    "ROS2_GAMMA",
    "PlantStepper",
    "is_linear",
    "has_exact_steps",
    "resolve_integrator",
    "plant_stepper",
    "plant_step",
    "rk4_step",
    "ros2_step",
    "exact_step",
    "exact_transition",
]

INTEGRATORS = ("auto", "rk4", "ros2", "ros2w", "exact")
"""Names accepted by ``integrator=``: see the module docstring."""

ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)
"""gamma of ROS2: the value that makes the two-stage method L-stable (R(-inf) = 0)."""

_check_dt = functools.partial(check_number, error=SimulationError)

_LINEAR: dict[int, tuple[Plant, bool]] = {}
"""is_linear per plant (a symbolic Jacobian a call otherwise: 15 ms on the hydraulic plant)."""


class PlantStepper(NamedTuple):
    """One integrator over one plant step, split into a per-tick and a per-step part.

    Attributes
    ----------
    name : str
        The integrator, one of ``"rk4"``, ``"ros2"``, ``"exact"``.
    dt : float
        Plant step (s).
    prepare : callable
        ``prepare(x, u, z) -> context``, symbolic, evaluated once per controller
        tick at its first plant step (ROS2: the factorisation of
        ``I - gamma h A`` at that state; the others need nothing).
    advance : callable
        ``advance(x, u, z, context) -> x_next``, symbolic, one plant step.
    """

    name: str
    dt: float
    prepare: Callable[[Any, Any, Any], Any]
    advance: Callable[[Any, Any, Any, Any], Any]


def _symbols(plant: Plant) -> tuple[ca.SX, ca.SX, ca.SX]:
    return (ca.SX.sym("x", plant.n_states), ca.SX.sym("u", plant.n_inputs),
            ca.SX.sym("z", len(plant.disturbance_names)))


def is_linear(plant: Plant) -> bool:
    """True if the plant's dynamics are affine in its state, input and road.

    Checked on the CasADi expression: no entry of the Jacobian of ``dynamics``
    with respect to ``(x, u, w)`` depends on ``(x, u, w)`` (a saturation, a
    square root or an ``if_else`` makes it depend).

    Parameters
    ----------
    plant : Plant
        Any plant.

    Returns
    -------
    bool
    """
    hit = _LINEAR.get(id(plant))
    if hit is not None and hit[0] is plant:
        return hit[1]
    x, u, w = _symbols(plant)
    v = ca.vertcat(x, u, w)
    jac = ca.jacobian(plant.dynamics(x, u, w), v)
    linear = not bool(ca.depends_on(jac, v))
    if len(_LINEAR) >= 64:
        _LINEAR.clear()
    _LINEAR[id(plant)] = (plant, linear)  # the plant kept alive: its id stays its own
    return linear


def has_exact_steps(plant: Plant) -> bool:
    """True if the plant can be integrated exactly: affine everywhere, or where declared.

    A plant with a :attr:`~suspension_ocp.models.plant.Plant.linear_region` is
    integrated exactly inside it (the quarter car inside its bump stops) and by
    the stiff step outside.

    Parameters
    ----------
    plant : Plant
        Any plant.

    Returns
    -------
    bool
    """
    return plant.linear_region is not None or is_linear(plant)


def resolve_integrator(plant: Plant, integrator: str) -> str:
    """The integrator a request means for ``plant``: ``"auto"`` resolved, others checked.

    Parameters
    ----------
    plant : Plant
        The plant to integrate.
    integrator : str
        One of :data:`INTEGRATORS`.

    Returns
    -------
    str
        ``"rk4"``, ``"ros2"``, ``"ros2w"`` or ``"exact"``.

    Raises
    ------
    SimulationError
        For an unknown name, ``"exact"`` on a plant that is neither affine nor
        affine in a declared region, or ``"ros2w"`` on a plant without
        ``stiff_states``.
    """
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise SimulationError(
            f"integrator must be one of {', '.join(repr(i) for i in INTEGRATORS)}; got "
            f"{integrator!r}"
        )
    if integrator == "auto":
        if has_exact_steps(plant):
            return "exact"
        return "ros2" if plant.stiff_states is None else "ros2w"
    if integrator == "ros2w" and plant.stiff_states is None:
        raise SimulationError(
            f"integrator='ros2w' needs a plant that declares its stiff states "
            f"(Plant.stiff_states); {plant.name!r} declares none; use integrator='ros2'"
        )
    if integrator == "exact" and not has_exact_steps(plant):
        raise SimulationError(
            f"integrator='exact' needs a plant whose dynamics are affine in (x, u, w); "
            f"{plant.name!r} is nonlinear; use integrator='ros2' (or 'auto')"
        )
    return integrator


def _road(z: Any, s: float) -> Any:
    """The road ``[z_r, dz_r]`` at ``s`` seconds into a step starting at ``z``."""
    return ca.vertcat(z[0] + s * z[1], z[1])


def _rk4_stepper(plant: Plant, dt: float) -> PlantStepper:
    f = plant.dynamics

    def advance(x: Any, u: Any, z: Any, _: Any) -> Any:
        k1 = f(x, u, _road(z, 0.0))
        k2 = f(x + dt / 2 * k1, u, _road(z, dt / 2))
        k3 = f(x + dt / 2 * k2, u, _road(z, dt / 2))
        k4 = f(x + dt * k3, u, _road(z, dt))
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    return PlantStepper("rk4", dt, lambda x, u, z: None, advance)


def _elimination_order(pattern: ca.Sparsity) -> list[int]:
    """A fill-reducing order of diagonal pivots for the sparse LU of a square ``pattern``.

    Greedy minimum Markowitz count ``(r_i - 1)(c_i - 1)`` over the remaining
    rows and columns of the pattern with its diagonal, the fill of each
    elimination added before the next choice (ties by index).

    Parameters
    ----------
    pattern : casadi.Sparsity
        Square sparsity pattern.

    Returns
    -------
    list of int
        The pivots in elimination order, a permutation of ``range(n)``.
    """
    n = pattern.size1()
    rows, cols = pattern.get_triplet()
    nz = {(i, j) for i, j in zip(rows, cols)} | {(i, i) for i in range(n)}
    left, order = set(range(n)), []
    while left:
        k = min(left, key=lambda p: ((sum((p, j) in nz for j in left) - 1)
                                     * (sum((i, p) in nz for i in left) - 1), p))
        left.remove(k)
        below = [i for i in left if (i, k) in nz]
        right = [j for j in left if (k, j) in nz]
        nz |= {(i, j) for i in below for j in right}
        order.append(k)
    return order


class _SparseLU(NamedTuple):
    """LU factors of a square SX matrix, diagonal pivots in ``order`` (unit-lower ``low``)."""

    order: list[int]
    low: dict[tuple[int, int], Any]
    up: dict[tuple[int, int], Any]


def _sparse_lu(m: Any, order: list[int]) -> _SparseLU:
    """Gaussian elimination of the SX matrix ``m`` on its structural nonzeros.

    No pivot search: the pivots are the diagonal in ``order``. For the ROS2
    matrix ``I - gamma h A`` a leading block in any order is ``I - gamma h A_k``
    with ``A_k`` a principal submatrix of ``A``: the plant with the other
    states held. Its eigenvalues are those of the (scaled) physics, for a
    passive plant ``Re lambda <= 0``, so ``|1 - gamma h lambda| >= 1`` and no
    pivot vanishes. (A zero pivot would make the step non-finite, which the
    simulator reports as a failed integration.)
    """
    a: dict[tuple[int, int], Any] = {}
    sp = m.sparsity()
    for i, j in zip(*sp.get_triplet()):
        a[(i, j)] = m[i, j]
    low: dict[tuple[int, int], Any] = {}
    up: dict[tuple[int, int], Any] = {}
    left = list(order)
    for k in order:
        left.remove(k)
        pivot = a.get((k, k), 0)
        up[(k, k)] = pivot
        right = [j for j in left if (k, j) in a]
        for j in right:
            up[(k, j)] = a[(k, j)]
        for i in left:
            if (i, k) not in a:
                continue
            lik = a[(i, k)] / pivot
            low[(i, k)] = lik
            for j in right:
                a[(i, j)] = a.get((i, j), 0) - lik * a[(k, j)]
    return _SparseLU(order, low, up)


def _lu_solve(lu: _SparseLU, rhs: Any) -> Any:
    """``m^-1 rhs`` from :func:`_sparse_lu`'s factors (forward, then back substitution)."""
    y: dict[int, Any] = {}
    for pos, k in enumerate(lu.order):
        v = rhs[k]
        for i in lu.order[:pos]:
            if (k, i) in lu.low:
                v = v - lu.low[(k, i)] * y[i]
        y[k] = v
    x: dict[int, Any] = {}
    for pos in range(len(lu.order) - 1, -1, -1):
        k = lu.order[pos]
        v = y[k]
        for j in lu.order[pos + 1:]:
            if (k, j) in lu.up:
                v = v - lu.up[(k, j)] * x[j]
        x[k] = v / lu.up[(k, k)]
    return ca.vertcat(*(x[k] for k in range(len(lu.order))))


def _ros2_stepper(plant: Plant, dt: float, block: tuple[int, ...] | None = None,
                  name: str = "ros2") -> PlantStepper:
    """ROS2 with the Jacobian of all states (``block=None``) or of ``block`` only."""
    f = plant.dynamics
    n = plant.n_states
    s = np.asarray(plant.state_scale, float)
    gh = ROS2_GAMMA * dt
    scale = ca.DM(s)
    xs, us, zs = _symbols(plant)
    fx = plant.dynamics(xs, us, zs)
    a = ca.jacobian(fx, xs) * ca.DM(s[None, :] / s[:, None])
    f_z = ca.jacobian(fx, zs[0]) / ca.DM(s)
    if block is not None:
        # W-method: the block's rows and columns of A (and its rows of the road column);
        # the rest of W = I - gamma h A is the identity, Heun's method there
        keep = np.zeros((n, 1))
        keep[list(block)] = 1.0
        a = a * ca.DM(keep @ keep.T)
        f_z = f_z * ca.DM(keep)
        a, f_z = ca.sparsify(a), ca.sparsify(f_z)
    # The scaled Jacobian S^-1 A S and the road-height column S^-1 f_z, as one Function.
    jac = ca.Function(f"{name}_jacobian", [xs, us, zs], [a, f_z])
    # The matrix has the Jacobian's few nonzeros (29 of 49 on the hydraulic car): a
    # sparse LU on them in a fill-reducing order costs a quarter of a dense QR and
    # its two solves (about 200 operations a step instead of 820).
    order = _elimination_order(jac.sparsity_out(0) + ca.Sparsity.diag(n))

    def prepare(x: Any, u: Any, z: Any) -> Any:
        a_scaled, f_z = jac(x, u, z)
        return _sparse_lu(ca.SX.eye(n) - gh * a_scaled, order), gh * f_z * z[1]

    def solve(ctx: Any, rhs: Any) -> Any:
        return _lu_solve(ctx[0], rhs)

    def advance(x: Any, u: Any, z: Any, ctx: Any) -> Any:
        road_term = ctx[1]
        k1 = solve(ctx, f(x, u, _road(z, 0.0)) / scale + road_term)
        k2 = solve(ctx, f(x + dt * scale * k1, u, _road(z, dt)) / scale - 2 * k1 - road_term)
        return x + dt * scale * (1.5 * k1 + 0.5 * k2)

    return PlantStepper(name, dt, prepare, advance)


def _ros2w_stepper(plant: Plant, dt: float) -> PlantStepper:
    if plant.stiff_states is None:
        raise SimulationError(
            f"integrator='ros2w' needs Plant.stiff_states; {plant.name!r} declares none; "
            "use integrator='ros2'"
        )
    return _ros2_stepper(plant, dt, plant.stiff_states, "ros2w")


def _affine_parts(plant: Plant) -> tuple[np.ndarray, ...]:
    """``f(x, u, w) = A x + B u + E w + c``: returns ``(A, B, E, c)`` (numbers).

    Taken at the equilibrium on a flat road, which lies in the plant's linear
    region when it has one: there the dynamics equal this affine model.
    """
    x, u, w = _symbols(plant)
    f = plant.dynamics(x, u, w)
    A, B, E, f0 = (ca.jacobian(f, x), ca.jacobian(f, u), ca.jacobian(f, w), f)
    # the affine model through the operating point: f = A x + B u + E w + c
    c = f0 - ca.mtimes(A, x) - ca.mtimes(B, u) - ca.mtimes(E, w)
    parts = ca.Function("affine_parts", [x, u, w], [A, B, E, c])
    point = (plant.x_eq, plant.u_eq, np.zeros(w.numel()))
    return tuple(np.array(m, dtype=float) for m in parts(*point))


def exact_transition(plant: Plant, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``Phi``, ``Gamma`` of the exact step ``x_next = Phi x + Gamma [u, z_r, dz_r, 1]``.

    For ``x' = A x + B u + E w + c`` with ``w(s) = [z_r + s dz_r, dz_r]``: the
    state ``[x, u, z_r, dz_r, 1]`` obeys a linear ODE (``u`` and ``dz_r``
    constant, ``z_r' = dz_r``) whose transition over ``dt`` is one matrix
    exponential (``scipy.linalg.expm``).

    Parameters
    ----------
    plant : Plant
        A plant with affine dynamics (:func:`is_linear`) and the road ``w = [z_r, dz_r]``.
    dt : float
        Step (s).

    Returns
    -------
    Phi : ndarray
        (n, n) state transition over ``dt``.
    Gamma : ndarray
        (n, n_u + 3) response to ``[u, z_r at the step start, dz_r, 1]``.
    """
    A, B, E, c = _affine_parts(plant)
    n, m = A.shape[0], B.shape[1]
    size = n + m + 3
    M = np.zeros((size, size))
    M[:n, :n], M[:n, n:n + m] = A, B
    M[:n, n + m], M[:n, n + m + 1] = E[:, 0], E[:, 1]
    M[:n, n + m + 2] = c.ravel()
    M[n + m, n + m + 1] = 1.0  # z_r' = dz_r
    Phi = scipy.linalg.expm(M * dt)
    return Phi[:n, :n], Phi[:n, n:]


def _exact_stepper(plant: Plant, dt: float) -> PlantStepper:
    if not has_exact_steps(plant):
        raise SimulationError(
            f"integrator='exact' needs an affine plant; {plant.name!r} is nonlinear; use "
            "integrator='ros2'"
        )
    if len(plant.disturbance_names) != 2:
        raise SimulationError(
            f"integrator='exact' expects the road w = [z_r, dz_r]; {plant.name!r} has "
            f"{len(plant.disturbance_names)} disturbances"
        )
    Phi, Gamma = (ca.DM(m) for m in exact_transition(plant, dt))

    def exact(x: Any, u: Any, z: Any) -> Any:
        return ca.mtimes(Phi, x) + ca.mtimes(Gamma, ca.vertcat(u, z, 1.0))

    region = plant.linear_region
    if region is None or is_linear(plant):
        return PlantStepper("exact", dt, lambda x, u, z: None,
                            lambda x, u, z, _: exact(x, u, z))
    # Piecewise affine: the exact step where the step starts and ends inside the
    # region, the stiff step where it does not (a bump stop engaged, the wheel in
    # the air). Both are evaluated; the choice is per step.
    stiff = _ros2_stepper(plant, dt)

    def advance(x: Any, u: Any, z: Any, ctx: Any) -> Any:
        x_next = exact(x, u, z)
        inside = ca.logic_and(region(x, u, _road(z, 0.0)) <= 0.0,
                              region(x_next, u, _road(z, dt)) <= 0.0)
        return ca.if_else(inside, x_next, stiff.advance(x, u, z, ctx))

    return PlantStepper("exact", dt, stiff.prepare, advance)


_STEPPERS = {"rk4": _rk4_stepper, "ros2": _ros2_stepper, "ros2w": _ros2w_stepper,
             "exact": _exact_stepper}


def plant_stepper(plant: Plant, dt: float, integrator: str = "auto") -> PlantStepper:
    """The integrator ``integrator`` over steps of ``dt`` for ``plant``.

    Parameters
    ----------
    plant : Plant
        The plant.
    dt : float
        Plant step (s), > 0.
    integrator : str
        One of :data:`INTEGRATORS`; ``"auto"`` is resolved by
        :func:`resolve_integrator`.

    Returns
    -------
    PlantStepper
    """
    dt = _check_dt("dt", dt, "s")
    return _STEPPERS[resolve_integrator(plant, integrator)](plant, dt)


def plant_step(plant: Plant, dt: float, integrator: str = "auto") -> ca.Function:
    """One plant step as a CasADi Function ``(x, u, z) -> x_next``.

    ``z = [z_r at the step start (m), dz_r over the step (m/s)]``; ROS2
    evaluates its Jacobian at ``(x, u, z)``.

    Parameters
    ----------
    plant : Plant
        The plant.
    dt : float
        Plant step (s), > 0.
    integrator : str
        One of :data:`INTEGRATORS`.

    Returns
    -------
    casadi.Function
    """
    stepper = plant_stepper(plant, dt, integrator)
    x, u, z = _symbols(plant)
    x_next = stepper.advance(x, u, z, stepper.prepare(x, u, z))
    return ca.Function(stepper.name, [x, u, z], [x_next], ["x", "u", "z"], ["x_next"])


def rk4_step(plant: Plant, dt: float) -> ca.Function:
    """One classical RK4 step of ``plant`` over ``dt`` with a linear road segment.

    ``(x, u, z) -> x_next`` where ``z = [z_r at step start, dz_r over the step]``.

    Parameters
    ----------
    plant : Plant
        The plant whose ``dynamics`` Function is integrated.
    dt : float
        Step (s).

    Returns
    -------
    casadi.Function
    """
    return plant_step(plant, dt, "rk4")


def ros2_step(plant: Plant, dt: float) -> ca.Function:
    """One ROS2 step (module docstring) of ``plant`` over ``dt``, Jacobian at its start.

    Parameters
    ----------
    plant : Plant
        The plant; its ``state_scale`` scales the linear solve.
    dt : float
        Step (s).

    Returns
    -------
    casadi.Function
        ``(x, u, z) -> x_next``.
    """
    return plant_step(plant, dt, "ros2")


def exact_step(plant: Plant, dt: float) -> ca.Function:
    """The exact step of an affine plant for a held command and a linear road segment.

    Parameters
    ----------
    plant : Plant
        A plant with affine dynamics (:func:`is_linear`).
    dt : float
        Step (s).

    Returns
    -------
    casadi.Function
        ``(x, u, z) -> x_next``.
    """
    return plant_step(plant, dt, "exact")
