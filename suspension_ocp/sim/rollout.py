"""The whole record in one compiled loop, shared by ``simulate`` and ``simulate_batch``.

A run is the closed-loop frame step of
:func:`~suspension_ocp.sim.simulate.closed_loop_step` (controller tick(s) and
the plant steps they hold) applied frame after frame;
:func:`~suspension_ocp.sim.simulate.loop_engine` returns the :class:`LoopEngine` that does it:

- compiled (where a C compiler exists, ``compile=True`` or ``"auto"``): the
  frame step's generated C and a plain C loop over the frames
  (:data:`LOOP_SOURCE`) built as one library through the private cache of
  :func:`~suspension_ocp.sim.compile.compiled_library`; one call runs any
  number of frames with no Python in between, reading and writing numpy
  arrays in place, and releases the GIL, so the roads of a batch run on
  threads at once;
- interpreted (``compile=False``, or ``"auto"`` without a compiler): the
  same frame step under ``mapaccum`` (:func:`~suspension_ocp.sim.simulate.rollout_function`)
  in CasADi's virtual machine, at most
  :data:`CHUNK_PERIODS` frames a call.

Both run the same operations in the same order (the C is built with ``-O2``,
no fast-math), so they agree to rounding, and a batch of roads equals each
road run alone to the last bit: it is the same engine.

:func:`run_record` drives an engine over a record (the compiled one keeping every
plant step in one call, otherwise in chunks of :data:`CHUNK_PERIODS` frames)
and keeps every ``store_every``-th plant step
(the commands and aux held over their tick); :func:`record_bytes` estimates
the memory of a run before anything is allocated and :func:`check_memory`
refuses a run that would not fit.
"""

from __future__ import annotations

import ctypes
import math
import os
import time as _time
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from ..control.base import Controller
from ..exceptions import SimulationError
from ..models.plant import Plant

__all__ = [
    "CHUNK_PERIODS",
    "LOOP_SOURCE",
    "LoopShape",
    "LoopEngine",
    "RecordSignals",
    "loop_shape",
    "loop_source",
    "densified",
    "run_record",
    "record_bytes",
    "available_memory",
    "check_memory",
    "check_store_every",
]

CHUNK_PERIODS = 1000
"""Frames per call of the engine in :func:`run_record` when it keeps every k-th step
(bounds its scratch memory) or interprets (the ``mapaccum`` length)."""

LOOP_SOURCE = r"""
#include <math.h>
#include <string.h>
/* The closed loop over n frames: the frame step called in a loop, the plant and
   controller states carried in place. Arrays are C-ordered numpy arrays, one
   row per column of the step's CasADi matrices. Returns the frames done: n, or
   the index of the first frame whose plant state became non-finite; -1 if the
   step failed. */
CASADI_SYMBOL_EXPORT long long suspension_ocp_rollout(
    long long n, casadi_real* xp, casadi_real* xc, casadi_real* up,
    const casadi_real* z, const casadi_real* r, const casadi_real* noise,
    casadi_real* u, casadi_real* y, casadi_real* x, casadi_real* aux) {
  const casadi_real* arg[SZ_ARG + 1];
  casadi_real* res[SZ_RES + 1];
  casadi_int iw[SZ_IW + 1];
  casadi_real w[SZ_W + 1];
  casadi_real xp_next[NX + 1], xc_next[NC + 1];
  long long f;
  int i;
  for (f = 0; f < n; ++f) {
    arg[0] = xp;
    arg[1] = xc;
    arg[2] = f ? u + (f - 1) * K * NU : up;
    arg[3] = z + f * NSUB * 2;
    arg[4] = r + f * NR;
    arg[5] = noise + f * K * NY;
    res[0] = xp_next;
    res[1] = xc_next;
    res[2] = u + f * K * NU;
    res[3] = y + f * NSUB * NY;
    res[4] = x + f * NSUB * NX;
    res[5] = aux + f * K * NAUX;
    if (STEP(arg, res, iw, w, 0)) return -1;
    for (i = 0; i < NX; ++i) {
      if (!isfinite(xp_next[i])) return f;
    }
    memcpy(xp, xp_next, NX * sizeof(casadi_real));
    if (NC) memcpy(xc, xc_next, NC * sizeof(casadi_real));
  }
  if (n > 0) memcpy(up, u + (n - 1) * K * NU, K * NU * sizeof(casadi_real));
  return n;
}
"""
"""The C loop appended to the frame step's generated code (sizes as macros)."""

class LoopShape(NamedTuple):
    """Sizes of one frame of the closed loop."""

    n_x: int
    """Plant states."""
    n_c: int
    """Controller states."""
    n_u: int
    """Plant inputs (commands)."""
    n_y: int
    """Plant outputs (measurements)."""
    n_r: int
    """Controller references."""
    n_aux: int
    """Controller aux signals."""
    ticks: int
    """Controller ticks per frame (1 for a single-rate controller)."""
    n_sub: int
    """Plant steps per frame."""


def loop_shape(plant: Plant, controller: Controller, n_sub: int) -> LoopShape:
    """The sizes of a frame of ``controller`` on ``plant`` with ``n_sub`` plant steps.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller
        Built for ``plant``.
    n_sub : int
        Plant steps per frame.

    Returns
    -------
    LoopShape
    """
    return LoopShape(plant.n_states, controller.n_states, plant.n_inputs,
                     len(plant.output_names), len(controller.reference_names),
                     len(controller.aux_names), controller.ticks, n_sub)


class RecordSignals(NamedTuple):
    """What :func:`run_record` kept of a record."""

    rows: np.ndarray
    """Plant-step indices kept (``0, s, 2s, ...`` with ``s = store_every``)."""
    states: np.ndarray
    """(n_kept, n_x) plant states at the kept step starts."""
    outputs: np.ndarray
    """(n_kept, n_y) plant outputs there."""
    commands: np.ndarray
    """(n_kept, n_u) commands applied over those steps."""
    aux: np.ndarray
    """(n_kept, n_aux) controller aux signals of their tick."""
    failed_at: int | None
    """Plant step at which the state became non-finite, or None."""
    wall: float
    """Wall time of the engine calls (s)."""


def _pointer(a: np.ndarray) -> int:
    # the address as a plain int (argtypes c_void_p): ``ctypes.data_as`` costs about
    # 10 us a call, as much as 300 frames of the loop
    return a.ctypes.data


class LoopEngine:
    """The closed loop of one plant, controller and plant step, over any number of frames.

    Built by :func:`~suspension_ocp.sim.simulate.loop_engine`; see the module docstring.
    """

    def __init__(self, step: ca.Function, shape: LoopShape,
                 library: ctypes.CDLL | None) -> None:
        """The engine of ``step``, compiled if ``library`` is given.

        Parameters
        ----------
        step : casadi.Function
            The frame step, as the interpreted SX Function of
            :func:`~suspension_ocp.sim.simulate.closed_loop_step` (``compile=False``).
        shape : LoopShape
            Its sizes.
        library : ctypes.CDLL or None
            The compiled loop (:data:`LOOP_SOURCE`), or None to interpret.
        """
        self.step = step
        self.shape = shape
        self.compiled = library is not None
        self._blocks: dict[int, ca.Function] = {}
        self._c = None
        if library is not None:
            c = library.suspension_ocp_rollout
            c.restype = ctypes.c_longlong
            c.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 10
            self._c = c

    def run(self, n: int, xp: np.ndarray, xc: np.ndarray, up: np.ndarray, z: np.ndarray,
            r: np.ndarray, noise: np.ndarray, u: np.ndarray, y: np.ndarray, x: np.ndarray,
            aux: np.ndarray) -> int:
        """Run ``n`` frames in place; return the frames done (``n`` unless one diverged).

        Parameters
        ----------
        n : int
            Frames to run.
        xp, xc : ndarray
            Plant (n_x,) and controller (n_c,) states, updated to the last frame's end.
        up : ndarray
            (ticks, n_u) previous commands (the last row applied), updated.
        z, r, noise : ndarray
            Road segments (n n_sub, 2), references (n, n_r), noise (n ticks, n_y).
        u, y, x, aux : ndarray
            Outputs written: commands (n ticks, n_u), outputs and states at each plant
            step start (n n_sub, n_y / n_x), aux (n ticks, n_aux).

        Returns
        -------
        int
            ``n``, or the index of the first frame whose end state is non-finite (its
            outputs are written, later ones are not).
        """
        if self._c is not None:
            done = self._c(n, *(_pointer(a) for a in (xp, xc, up, z, r, noise, u, y, x, aux)))
            if done < 0:
                raise SimulationError("the compiled closed-loop step reported an error")
            return int(done)
        return self._run_interpreted(n, xp, xc, up, z, r, noise, u, y, x, aux)

    def _block(self, n: int) -> tuple[int, ca.Function]:
        """The ``mapaccum`` of the smallest built size >= ``n``, else one of ``n``."""
        fits = sorted(size for size in self._blocks if size >= n)
        if fits:
            return fits[0], self._blocks[fits[0]]
        self._blocks[n] = self.step.mapaccum("rollout", n, [0, 1, 2], [0, 1, 2])
        return n, self._blocks[n]

    def _run_interpreted(self, n: int, xp: np.ndarray, xc: np.ndarray, up: np.ndarray,
                         z: np.ndarray, r: np.ndarray, noise: np.ndarray, u: np.ndarray,
                         y: np.ndarray, x: np.ndarray, aux: np.ndarray) -> int:
        s = self.shape
        size, fun = self._block(n)
        pad = size - n
        if pad:  # a level road at the last height, the last reference held, no noise
            z = np.vstack([z, np.tile([z[-1, 0], 0.0], (pad * s.n_sub, 1))])
            r = np.vstack([r, np.repeat(r[-1:], pad, axis=0)]) if s.n_r else \
                np.zeros((size, 0))
            noise = np.vstack([noise, np.zeros((pad * s.ticks, s.n_y))])
        XP, XC, U, Y, X, AUX = fun(xp, xc, up.T, z.T, r.T, noise.T)
        XP = np.array(XP)[:, :n]
        bad = ~np.all(np.isfinite(XP), axis=0)
        done = int(np.argmax(bad)) if bad.any() else n
        written = min(done + 1, n)
        u[:written * s.ticks] = np.array(U).T[:written * s.ticks]
        aux[:written * s.ticks] = np.array(AUX).T[:written * s.ticks]
        y[:written * s.n_sub] = np.array(Y).T[:written * s.n_sub]
        x[:written * s.n_sub] = np.array(X).T[:written * s.n_sub]
        if done == n:
            xp[:] = XP[:, n - 1]
            xc[:] = np.array(XC)[:, n - 1]
            up[:] = u[(n - 1) * s.ticks:n * s.ticks]
        return done


def densified(step: ca.Function) -> ca.Function:
    """``step`` with every output dense (a structural zero would shift the C loop's rows).

    Parameters
    ----------
    step : casadi.Function
        An SX Function.

    Returns
    -------
    casadi.Function
    """
    if all(step.sparsity_out(i).is_dense() for i in range(step.n_out())):
        return step
    args = step.sx_in()
    outs = [ca.densify(o) for o in step.call(args)]
    return ca.Function(step.name(), args, outs, step.name_in(), step.name_out())


def loop_source(step: ca.Function, s: LoopShape) -> str:
    """:data:`LOOP_SOURCE` with the sizes of ``step`` and ``s`` defined.

    Parameters
    ----------
    step : casadi.Function
        The frame step whose generated C the loop calls.
    s : LoopShape
        Its sizes.

    Returns
    -------
    str
    """
    sizes = {"SZ_ARG": step.sz_arg(), "SZ_RES": step.sz_res(), "SZ_IW": step.sz_iw(),
             "SZ_W": step.sz_w(), "NX": s.n_x, "NC": s.n_c, "NU": s.n_u, "NY": s.n_y,
             "NR": s.n_r, "NAUX": s.n_aux, "K": s.ticks, "NSUB": s.n_sub}
    defines = "".join(f"#define {k} {v}\n" for k, v in sizes.items())
    return defines + f"#define STEP {step.name()}\n" + LOOP_SOURCE


def check_store_every(store_every: Any, error: type[Exception] = SimulationError) -> int:
    """``store_every`` as an int >= 1, or ``error`` saying what was expected.

    Parameters
    ----------
    store_every : int
        Keep every ``store_every``-th plant step of the outputs.
    error : type
        Exception class raised.

    Returns
    -------
    int
    """
    if isinstance(store_every, bool) or not isinstance(store_every, (int, np.integer)) \
            or store_every < 1:
        raise error(f"store_every must be an integer >= 1 (keep every k-th plant step of "
                    f"the time series; 1 keeps all); got {store_every!r}")
    return int(store_every)


def record_bytes(shape: LoopShape, n_ctrl: int, store_every: int = 1) -> int:
    """Estimated memory (bytes) of one run of ``n_ctrl`` frames, before allocation.

    The inputs on the plant grid (road segments, grid times and heights), the
    per-tick references, noise, commands and aux, and the kept time series
    counted twice (the result and the metrics' temporaries).

    Parameters
    ----------
    shape : LoopShape
        Sizes of a frame.
    n_ctrl : int
        Frames of the run.
    store_every : int
        Plant steps per kept sample.

    Returns
    -------
    int
    """
    n_plant = n_ctrl * shape.n_sub
    n_ticks = n_ctrl * shape.ticks
    kept = math.ceil(n_plant / store_every)
    inputs = 4 * n_plant + n_ctrl * shape.n_r + n_ticks * (shape.n_y + shape.n_u + shape.n_aux)
    series = kept * (shape.n_x + shape.n_y + shape.n_u + shape.n_aux + 2)
    return 8 * (inputs + 2 * series)


def available_memory() -> int | None:
    """Memory available to a new allocation (bytes): ``MemAvailable``, else physical memory.

    Returns
    -------
    int or None
        None where neither can be read (not Linux nor a POSIX ``sysconf``).
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def check_memory(estimate: int, memory_limit: float | None, *, what: str) -> None:
    """Raise SimulationError if ``estimate`` bytes exceed ``memory_limit``.

    Parameters
    ----------
    estimate : int
        Bytes the run would hold (:func:`record_bytes`).
    memory_limit : float or None
        Limit (bytes); None: half of :func:`available_memory` (no check where it
        cannot be read).
    what : str
        The run, for the message (e.g. ``"10 s at dt = 1e-07 s"``).
    """
    if memory_limit is None:
        avail = available_memory()
        if avail is None:
            return
        limit, why = 0.5 * avail, f"half of the {avail / 1e9:.3g} GB available"
    else:
        if isinstance(memory_limit, bool) or not isinstance(memory_limit, (int, float)) \
                or not memory_limit > 0 or not math.isfinite(memory_limit):
            raise SimulationError(f"memory_limit must be a number of bytes > 0, or None "
                                  f"(half the available memory); got {memory_limit!r}")
        limit, why = float(memory_limit), "memory_limit"
    if estimate > limit:
        raise SimulationError(
            f"the run ({what}) would hold about {estimate / 1e9:.3g} GB of time series, more "
            f"than {limit / 1e9:.3g} GB ({why}); keep fewer samples (store_every=k keeps "
            "every k-th plant step), shorten the run, take a larger dt, or raise memory_limit"
        )


def run_record(engine: LoopEngine, start: tuple[Any, Any, Any], segments: np.ndarray,
               reference: np.ndarray, noise: np.ndarray, n_ctrl: int,
               store_every: int = 1) -> RecordSignals:
    """Run ``engine`` over a whole record, keeping every ``store_every``-th plant step.

    Parameters
    ----------
    engine : LoopEngine
        From :func:`~suspension_ocp.sim.simulate.loop_engine`.
    start : tuple
        ``(plant state, controller state, previous command)`` at t = 0.
    segments : ndarray
        (n_plant, 2) road height at each plant step start (m) and velocity over it (m/s).
    reference : ndarray
        (n_ctrl, n_r) controller reference per frame.
    noise : ndarray
        (n_ctrl ticks, n_y) measurement noise, one row per tick.
    n_ctrl : int
        Frames of the record.
    store_every : int
        Plant steps per kept sample (1 keeps all).

    Returns
    -------
    RecordSignals
        The kept samples; after a divergence, those before it and ``failed_at``.
    """
    s = engine.shape
    k, n_sub = s.ticks, s.n_sub
    m = n_sub // k
    n_plant = n_ctrl * n_sub
    xp = np.array(start[0], dtype=float).ravel().copy()
    xc = np.array(start[1], dtype=float).ravel().copy()
    up = np.tile(np.asarray(start[2], float).reshape(1, -1), (k, 1))
    segments = np.ascontiguousarray(segments, dtype=float)
    reference = np.ascontiguousarray(reference, dtype=float)
    noise = np.ascontiguousarray(noise, dtype=float)
    every = store_every == 1
    # The compiled engine writes a whole record straight into the run's arrays in one
    # call (chunks would only add calls: the state is carried in place either way, so
    # the result is the same to the bit); the interpreted one builds a mapaccum of the
    # chunk's length, and store_every > 1 keeps one chunk's scratch.
    chunk = n_ctrl if every and engine.compiled else min(CHUNK_PERIODS, n_ctrl)
    # store_every = 1: the engine writes straight into the run's arrays; else into
    # one chunk's scratch, from which the kept rows are copied
    rows = np.arange(0, n_plant, store_every)
    n_x, n_y = (n_plant, n_plant) if every else (rows.size, rows.size)
    X, Y = np.empty((n_x, s.n_x)), np.empty((n_y, s.n_y))
    ticks_u = np.empty((n_ctrl * k if every else chunk * k, s.n_u))
    ticks_a = np.empty((n_ctrl * k if every else chunk * k, s.n_aux))
    if every:
        U, A = ticks_u, ticks_a
    else:
        U, A = np.empty((rows.size, s.n_u)), np.empty((rows.size, s.n_aux))
        y_c, x_c = np.empty((chunk * n_sub, s.n_y)), np.empty((chunk * n_sub, s.n_x))
    failed_at = None
    t0 = _time.perf_counter()
    for f0 in range(0, n_ctrl, chunk):
        n = min(chunk, n_ctrl - f0)
        p0 = f0 * n_sub
        if every:
            t_rows, p_rows = slice(f0 * k, (f0 + n) * k), slice(p0, p0 + n * n_sub)
            out = (ticks_u[t_rows], Y[p_rows], X[p_rows], ticks_a[t_rows])
        else:
            out = (ticks_u, y_c, x_c, ticks_a)
        done = engine.run(n, xp, xc, up, segments[p0:p0 + n * n_sub], reference[f0:f0 + n],
                          noise[f0 * k:(f0 + n) * k], *out)
        written = min(done + 1, n) * n_sub
        if not every:
            sel = np.flatnonzero((rows >= p0) & (rows < p0 + written))
            local = rows[sel] - p0
            X[sel], Y[sel] = x_c[local], y_c[local]
            U[sel], A[sel] = ticks_u[local // m], ticks_a[local // m]
        if done < n:
            states = out[2][:written]
            bad = ~np.all(np.isfinite(states), axis=1)
            failed_at = p0 + (int(np.argmax(bad)) if bad.any() else written)
            break
    wall = _time.perf_counter() - t0
    if every and m > 1:  # one plant step a tick: the per-tick arrays are the per-step ones
        U, A = np.repeat(U, m, axis=0), np.repeat(A, m, axis=0)
    if failed_at is not None:
        keep = rows < failed_at
        rows = rows[keep]
        X, Y, U, A = (arr[:rows.size] for arr in (X, Y, U, A))
    return RecordSignals(rows, X, Y, U, A, failed_at, wall)
