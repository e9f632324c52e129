"""Stationary RMS of a linear loop on the band-limited ISO 8608 road (the study's default).

The study's random road (:data:`~suspension_ocp.road.DEFAULT_ROAD_METHOD`) is the
ISO 8608 spectrum (8) with waviness 2 inside the band ``n_lo .. n_hi`` (1/m)
the paper names: at speed ``v`` its road velocity has the flat one-sided PSD
``S0 = (2 pi n0)^2 G_q(n0) v`` between ``v n_lo`` and ``v n_hi`` hertz and
nothing outside. That spectrum is not rational, so no shaping filter and
Lyapunov equation give the stationary variance exactly; the frequency
integral does::

    var(z) = integral_{v n_lo}^{v n_hi} |H_z(f)|^2 S0 df

with ``H_z`` the response of output ``z`` to the road velocity (its height
integrated, :func:`~suspension_ocp.synthesis.closed_loop.road_input_form`).
For a discrete controller the loop is the simulator's
(:func:`~suspension_ocp.synthesis.closed_loop.discrete_closed_loop`: the road
velocity held over each controller period, the command held, the outputs at
the sampling instants), evaluated at ``z = exp(2 pi i f T)``; the hold of a
road velocity below 28.3 Hz over 1 ms changes its amplitude by less than
0.14 %. Unlike the white-road Lyapunov values
(:func:`~suspension_ocp.synthesis.covariance.controller_rms`), every output
here is the quantity the simulator records: the dynamic tire load with its
``c_t dz_r`` term, and the sensors seeing the road velocity, which is finite
under this road. ``tests/test_stationary.py`` checks the integral against the
Lyapunov values of the white road as the band widens.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ..exceptions import SimulationError
from ..models.linear import LinearSystem, resolvent
from ..road import ISO8608_BAND
from ..synthesis.closed_loop import discrete_closed_loop, road_input_form
from ..synthesis.covariance import QUANTITIES, road_velocity_psd
from .designs import Design, build_design

__all__ = ["band_limited_rms", "BAND_FREQUENCIES", "held_fuzzy_gains", "HELD_QUANTISATION"]

HELD_QUANTISATION = 1e-6
"""Factor on the fuzzy PID's quantisation factors in :func:`held_fuzzy_gains`."""

BAND_FREQUENCIES = 4000
"""Frequencies of the integral, log-spaced over the band: 16 000 move no value by more
than 1e-5 relative on the study's designs (``tests/test_stationary.py``)."""


def band_limited_rms(plant: LinearSystem, controller: LinearSystem | None, *,
                     roughness: str | float, speed: float,
                     band: tuple[float, float] = ISO8608_BAND,
                     n_frequencies: int = BAND_FREQUENCIES) -> dict[str, float]:
    """Stationary RMS of the design quantities on the band-limited ISO 8608 road.

    Parameters
    ----------
    plant : LinearSystem
        Continuous linearised plant with the disturbances ``road_height`` and
        ``road_velocity`` and the outputs of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`
        (the ideal-force car, ``Design.margin_plant``).
    controller : LinearSystem or None
        Discrete controller from the plant's outputs to its force input
        (``Controller.linearize()``); None for the passive car (no force).
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s), > 0.
    band : tuple of float
        Spatial band ``(n_lo, n_hi)`` (1/m), ``0 < n_lo < n_hi``; the paper's
        0.011 .. 2.83 1/m by default.
    n_frequencies : int
        Log-spaced frequencies of the integral (>= 100).

    Returns
    -------
    dict
        ``{quantity: rms}`` for :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`,
        SI units; the dynamic tire load includes its ``c_t dz_r`` term.
    """
    if not isinstance(plant, LinearSystem) or plant.is_discrete:
        raise SimulationError(f"plant must be a continuous LinearSystem (Design.margin_plant); "
                              f"got {type(plant).__name__}")
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise SimulationError(f"band must be (n_lo, n_hi) in 1/m; got {band!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise SimulationError(f"band must satisfy 0 < n_lo < n_hi (1/m); got {band!r}")
    if isinstance(n_frequencies, bool) or not isinstance(n_frequencies, int) or \
            n_frequencies < 100:
        raise SimulationError(f"n_frequencies must be an integer >= 100; got {n_frequencies!r}")
    s0 = road_velocity_psd(roughness, speed)
    sys = road_input_form(plant, "velocity")
    f = np.geomspace(lo * speed, hi * speed, n_frequencies)
    if controller is None:
        A, E, C, F = (np.asarray(m) for m in (sys.A, sys.E, sys.C, sys.F))
        points = 2j * math.pi * f
        names = list(sys.output_names)
    else:
        cl = discrete_closed_loop(sys, controller)
        A, E, C, F = (np.asarray(m) for m in (cl.A, cl.E, cl.C, cl.F))
        points = np.exp(2j * math.pi * f * cl.period)
        names = list(cl.output_names)
    H = (C[None] @ resolvent(A, E, points) + F[None])[:, :, 0]
    # trapezoid in ln f: the resonances are resolved at every octave alike
    var = np.trapezoid(np.abs(H) ** 2 * s0 * f[:, None], np.log(f), axis=0)
    out = {}
    for q in QUANTITIES:
        i = next((k for k, n in enumerate(names) if n.split(" [")[0] == q), None)
        if i is None:
            raise SimulationError(f"plant has no output {q!r}; its outputs are "
                                  f"{', '.join(names)}")
        out[q] = float(math.sqrt(max(var[i], 0.0)))
    return out


def held_fuzzy_gains(design: Design) -> Design:
    """The FPL ``design`` with its fuzzy gains held at the operating point.

    The quantisation factors ``k_e``, ``k_ec`` are scaled by
    :data:`HELD_QUANTISATION`, so the fuzzy inputs stay at zero and the gains are
    ``K0 + q dK(0, 0)`` at every error: in the time domain the loop its
    linearisation describes (``Controller.linearize()`` is unchanged, the
    quantisation factors do not enter it). Saturation and the integral's
    clamping remain.

    Parameters
    ----------
    design : Design
        An FPL design (``build_design("fpl", ...)``, a study row's).

    Returns
    -------
    Design
        Rebuilt with the same vehicle, actuator, weights, impedance, washout,
        ideal-force choice and (hydraulic) force-loop gain.
    """
    spec = getattr(design, "spec", None)
    if spec is None or spec.name != "fpl" or spec.position_gains is None:
        raise SimulationError(f"design must be an FPL design with its position gains; got "
                              f"{getattr(spec, 'name', type(design).__name__)!r}")
    g = spec.position_gains
    held = dataclasses.replace(g, error_quantization=g.error_quantization * HELD_QUANTISATION,
                               error_rate_quantization=g.error_rate_quantization
                               * HELD_QUANTISATION)
    kw: dict[str, Any] = dict(ideal_force=spec.ideal_force, vehicle=spec.vehicle,
                              actuator=spec.actuator, weights=spec.weights,
                              impedance=spec.impedance, position_gains=held,
                              washout_frequency=spec.washout_frequency, speed=spec.speed,
                              road_class=spec.road_class, tire=spec.tire)
    if not spec.ideal_force:
        kw["force_loop_gain"] = spec.force_loop_gain
    return build_design("fpl", **kw)
