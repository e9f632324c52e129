"""Steady-state Kalman filters for the LQG of section 3.1(2), and the road noise intensity.

The process noise is the road velocity ``dz_r``, white for an ISO 8608 road of
waviness 2 (see :func:`road_velocity_intensity`); it enters through the
column ``G`` of the plant's disturbance matrix ``E`` for ``road_velocity``.
The sensors are named plant outputs ``y = C x + D u`` with independent white
noise; the paper (3.1(2)) fits displacement sensors and speedometers to the
sprung and unsprung masses, and the output (4) uses the body acceleration, so
the default sensor set is :data:`PAPER_SENSORS`.

Noise conventions
-----------------
Continuous white noise ``w(t)`` has *intensity* (two-sided spectral density)
``W`` when ``E[w(t) w(t + tau)] = W delta(tau)``; its one-sided PSD is ``2 W``.
The continuous Kalman-Bucy formulas use ``W`` and the sensor intensity ``V``.
A sensor of standard deviation ``sigma`` whose white noise is band-limited to
``B`` Hz has one-sided PSD ``sigma^2 / B`` and intensity ``V = sigma^2 / (2 B)``;
a sensor sampled every ``T`` s (Nyquist band ``1 / (2 T)``) gives
``V = sigma^2 T``. The discrete filter uses ``sigma^2`` directly.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.linalg

from ..exceptions import SynthesisError
from ..labels import plain_labels, strip_unit
from ..models.linear import LinearSystem
from ..road import road_roughness
from ..validation import check_instance, check_number

__all__ = [
    "PAPER_SENSORS",
    "DEFAULT_SENSOR_NOISE",
    "KalmanResult",
    "DiscreteKalmanResult",
    "road_velocity_intensity",
    "kalman",
    "discrete_kalman",
    "van_loan",
]


PAPER_SENSORS = (
    "suspension_deflection",
    "body_accel",
    "body_velocity",
    "wheel_velocity",
)
"""Sensors of section 3.1(2): suspension displacement, body acceleration, body and
wheel velocities (speedometers)."""

DEFAULT_SENSOR_NOISE = {
    "suspension_deflection": 1e-4,
    "body_accel": 0.05,
    "body_velocity": 1e-3,
    "wheel_velocity": 1e-3,
}
"""Documented default sensor noise (standard deviation, sensor unit).

- ``suspension_deflection``: 1e-4 m, the resolution of a 12-bit conversion of a
  +/-0.2 m LVDT or draw-wire transducer.
- ``body_accel``: 0.05 m/s^2, a MEMS accelerometer with ~300 ug/sqrt(Hz)
  noise density over ~300 Hz (300e-6 * 9.81 * sqrt(300) = 0.051 m/s^2).
- ``body_velocity``, ``wheel_velocity``: 1e-3 m/s, the noise of a velocity
  transducer or of an integrated, high-passed accelerometer at 1 kHz.
"""


@dataclasses.dataclass(frozen=True)
class KalmanResult:
    """Continuous steady-state Kalman-Bucy filter ``dxh = A xh + B u + L (y - C xh - D u)``.

    Attributes
    ----------
    L : ndarray, shape (n_states, n_sensors)
        Filter gain ``(P C^T) V^-1``.
    P : ndarray, shape (n_states, n_states)
        Steady-state estimation-error covariance (state units squared).
    estimator_poles : ndarray
        Eigenvalues of ``A - L C`` (1/s), sorted.
    process_noise : float
        Intensity ``W`` of ``dz_r`` (m^2/s^2 per Hz, two-sided).
    sensor_intensity : ndarray, shape (n_sensors, n_sensors)
        Diagonal measurement-noise intensity ``V`` (unit^2 / Hz, two-sided).
    sensors : tuple of str
        Output labels used as sensors, in the order of ``y``.
    A, B, G, C, D : ndarray
        Model of the filter: process noise enters as ``G dz_r``.
    state_names : tuple of str
        Labels of the estimated states.
    """

    L: np.ndarray
    P: np.ndarray
    estimator_poles: np.ndarray
    process_noise: float
    sensor_intensity: np.ndarray
    sensors: tuple[str, ...]
    A: np.ndarray
    B: np.ndarray
    G: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class DiscreteKalmanResult:
    """Steady-state discrete Kalman filter of the ZOH-sampled plant.

    Current-estimate form (the one :func:`~suspension_ocp.control.state_feedback.lqg`
    runs), with ``xh_k|k-1`` the prediction::

        xh_k|k   = xh_k|k-1 + L (y_k - C xh_k|k-1 - D u)        (measurement update)
        xh_k+1|k = Ad xh_k|k + Bd u_k                            (time update)

    The predictor-form gain (python-control's ``dlqe``) is
    ``L_predictor = Ad L``: ``xh_k+1|k = Ad xh_k|k-1 + Bd u_k + L_predictor (y_k - ...)``.

    Attributes
    ----------
    L : ndarray, shape (n_states, n_sensors)
        Current-estimate (filter) gain ``P C^T (C P C^T + Rd)^-1``.
    L_predictor : ndarray
        Predictor gain ``Ad L``.
    P : ndarray
        Steady a-priori error covariance of ``xh_k|k-1`` (the DARE solution).
    P_filtered : ndarray
        Steady a-posteriori covariance of ``xh_k|k``: ``(I - L C) P``.
    estimator_poles : ndarray
        Eigenvalues of ``Ad (I - L C)`` (inside the unit circle), sorted.
    period : float
        Sampling period T (s).
    Ad, Bd, C, D : ndarray
        ZOH-discretised model; ``C`` and ``D`` are the sensor rows.
    Qd : ndarray
        Discrete process-noise covariance (Van Loan) of the road velocity.
    Rd : ndarray
        Discrete measurement-noise covariance ``diag(sigma^2)``.
    process_noise : float
        Intensity ``W`` of ``dz_r`` the design used (two-sided).
    sensor_noise : tuple of float
        Standard deviations of the sensors (sensor units).
    sensors : tuple of str
        Output labels used as sensors.
    state_names : tuple of str
        Labels of the estimated states.
    """

    L: np.ndarray
    L_predictor: np.ndarray
    P: np.ndarray
    P_filtered: np.ndarray
    estimator_poles: np.ndarray
    period: float
    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Qd: np.ndarray
    Rd: np.ndarray
    process_noise: float
    sensor_noise: tuple[float, ...]
    sensors: tuple[str, ...]
    state_names: tuple[str, ...]


def road_velocity_intensity(
    roughness: float | str,
    speed: float,
    *,
    n0: float = 0.1,
    one_sided: bool = False,
) -> float:
    r"""White-noise level of the road velocity ``dz_r`` on an ISO 8608 road (8)-(9).

    Derivation. ISO 8608 gives the one-sided spatial displacement PSD
    ``G_q(n) = G_q(n0) (n / n0)^-2`` (m^3, ``n`` in cycles/m). At speed ``v``
    the temporal frequency is ``f = v n`` and the temporal one-sided PSD of
    ``z_r`` is ``G_z(f) = G_q(f / v) / v`` (m^2/Hz). Differentiating
    multiplies by ``(2 pi f)^2``::

        G_dz(f) = (2 pi f)^2 G_q(n0) n0^2 v^2 / f^2 / v = (2 pi n0)^2 G_q(n0) v

    which does not depend on ``f``: for waviness 2 the road velocity is white,
    with one-sided PSD ``(2 pi n0)^2 G_q(n0) v`` (m^2/s^2/Hz). For
    ``E[dz_r(t) dz_r(t + tau)] = W delta(tau)`` (the convention of the
    continuous Kalman and Lyapunov formulas) the two-sided density is half of
    it::

        W = 2 pi^2 n0^2 G_q(n0) v

    This is the ``W`` the filter of (9), ``dz_r = -2 pi f0 z_r + w``, must be
    driven with to reproduce ISO 8608 above its cut-off ``f0``.

    Parameters
    ----------
    roughness : float or str
        ``G_q(n0)`` in m^3 (``> 0``), or an ISO 8608 class letter ``"A"``..``"H"``
        (geometric mean, class C = 256e-6 m^3).
    speed : float
        Vehicle speed ``v`` (m/s), ``> 0``.
    n0 : float
        Reference spatial frequency (1/m), 0.1 by ISO 8608.
    one_sided : bool
        If True return the one-sided PSD ``2 W`` instead of ``W``.

    Returns
    -------
    float
        ``W`` (m^2/s^2 per Hz, two-sided) or the one-sided PSD.
    """
    if isinstance(roughness, str):
        g = road_roughness(roughness)
    else:
        g = _positive("roughness G_q(n0) (m^3)", roughness)
    v = _positive("speed (m/s)", speed)
    n0 = _positive("n0 (1/m)", n0)
    one = (2.0 * math.pi * n0) ** 2 * g * v
    return one if one_sided else 0.5 * one


def kalman(
    sys: LinearSystem,
    *,
    sensors: Sequence[str] = PAPER_SENSORS,
    process_noise: float,
    sensor_noise: Mapping[str, float] | None = None,
    sensor_bandwidth: float,
) -> KalmanResult:
    """Continuous steady-state Kalman-Bucy filter by the dual Riccati equation.

    Solves ``A P + P A^T - P C^T V^-1 C P + G W G^T = 0`` and returns
    ``L = P C^T V^-1``.

    Parameters
    ----------
    sys : LinearSystem
        Plant; the process noise enters through its ``road_velocity``
        disturbance column.
    sensors : sequence of str
        Output names measured (default :data:`PAPER_SENSORS`).
    process_noise : float
        Intensity ``W`` of ``dz_r`` (two-sided, m^2/s^2/Hz), e.g. from
        :func:`road_velocity_intensity`; ``> 0``.
    sensor_noise : mapping of str to float, optional
        Standard deviation of each sensor in its unit (``> 0``); missing
        sensors take :data:`DEFAULT_SENSOR_NOISE`.
    sensor_bandwidth : float
        One-sided bandwidth ``B`` (Hz) over which ``sensor_noise`` is white;
        the intensity is ``sigma^2 / (2 B)``. For a sensor sampled at period
        ``T`` pass ``1 / (2 T)``.

    Returns
    -------
    KalmanResult

    Raises
    ------
    SynthesisError
        For unknown sensors, sensors that see the road directly, bad noise
        levels, an undetectable plant or a failed Riccati solve.
    """
    check_instance("sys", sys, LinearSystem, error=SynthesisError,
                   what="a LinearSystem (plant.linearize())")
    W = _positive("process_noise W (m^2/s^2/Hz)", process_noise)
    band = _positive("sensor_bandwidth (Hz)", sensor_bandwidth)
    names, C, D, sigma = _sensor_rows(sys, sensors, sensor_noise)
    G = _road_velocity_column(sys)
    V = np.diag(sigma**2 / (2.0 * band))
    A = np.asarray(sys.A, float)
    _check_detectable(A, C, names)
    Qn = W * (G @ G.T)
    try:
        P = scipy.linalg.solve_continuous_are(A.T, C.T, Qn, V)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SynthesisError(f"the filter Riccati equation failed ({exc})") from None
    P = 0.5 * (P + P.T)
    L = P @ C.T @ np.linalg.inv(V)
    poles = np.sort_complex(np.linalg.eigvals(A - L @ C))
    return KalmanResult(
        L=_frozen(L),
        P=_frozen(P),
        estimator_poles=_frozen(poles),
        process_noise=W,
        sensor_intensity=_frozen(V),
        sensors=names,
        A=_frozen(A),
        B=_frozen(np.asarray(sys.B, float)),
        G=_frozen(G),
        C=_frozen(C),
        D=_frozen(D),
        state_names=tuple(sys.state_names),
    )


def discrete_kalman(
    sys: LinearSystem,
    *,
    period: float,
    sensors: Sequence[str] = PAPER_SENSORS,
    process_noise: float,
    sensor_noise: Mapping[str, float] | None = None,
) -> DiscreteKalmanResult:
    """Steady-state Kalman filter of the ZOH-discretised plant at period ``T``.

    The input is held over each period (ZOH): ``Ad = e^{A T}``,
    ``Bd = int_0^T e^{A s} ds B``. The road velocity stays continuous white
    noise of intensity ``W`` over the period; its effect on the state at the
    next sample has covariance ``Qd = int_0^T e^{A s} G W G^T e^{A^T s} ds``
    (Van Loan, :func:`van_loan`). Each sample carries sensor noise of variance
    ``sigma^2``, so ``Rd = diag(sigma^2)``.

    Parameters
    ----------
    sys : LinearSystem
        Continuous plant.
    period : float
        Sampling period T (s), ``> 0``.
    sensors : sequence of str
        Output names measured (default :data:`PAPER_SENSORS`).
    process_noise : float
        Intensity ``W`` of ``dz_r`` (two-sided, m^2/s^2/Hz).
    sensor_noise : mapping of str to float, optional
        Standard deviation of each sample (sensor unit, ``> 0``); missing
        sensors take :data:`DEFAULT_SENSOR_NOISE`.

    Returns
    -------
    DiscreteKalmanResult
        In current-estimate form; see the class docstring.
    """
    check_instance("sys", sys, LinearSystem, error=SynthesisError,
                   what="a LinearSystem (plant.linearize())")
    T = _positive("period (s)", period)
    W = _positive("process_noise W (m^2/s^2/Hz)", process_noise)
    names, C, D, sigma = _sensor_rows(sys, sensors, sensor_noise)
    G = _road_velocity_column(sys)
    A = np.asarray(sys.A, float)
    sampled = sys.discretize(T)
    Ad, Bd = sampled.A, sampled.B
    _, Qd = van_loan(A, W * (G @ G.T), T)
    Rd = np.diag(sigma**2)
    _check_detectable_discrete(Ad, C, names)
    try:
        P = scipy.linalg.solve_discrete_are(Ad.T, C.T, Qd, Rd)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SynthesisError(f"the discrete filter Riccati equation failed ({exc})") from None
    P = 0.5 * (P + P.T)
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + Rd)
    Pf = (np.eye(A.shape[0]) - L @ C) @ P
    poles = np.linalg.eigvals(Ad @ (np.eye(A.shape[0]) - L @ C))
    poles = poles[np.lexsort((poles.imag, np.abs(poles)))]
    return DiscreteKalmanResult(
        L=_frozen(L),
        L_predictor=_frozen(Ad @ L),
        P=_frozen(P),
        P_filtered=_frozen(0.5 * (Pf + Pf.T)),
        estimator_poles=_frozen(poles),
        period=T,
        Ad=_frozen(Ad),
        Bd=_frozen(Bd),
        C=_frozen(C),
        D=_frozen(D),
        Qd=_frozen(Qd),
        Rd=_frozen(Rd),
        process_noise=W,
        sensor_noise=tuple(float(s) for s in sigma),
        sensors=names,
        state_names=tuple(sys.state_names),
    )


def van_loan(A: np.ndarray, Qc: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Van Loan's method: ``Ad = e^{A T}`` and ``Qd = int_0^T e^{A s} Qc e^{A^T s} ds``.

    With ``M = [[-A, Qc], [0, A^T]] T`` and ``e^M = [[., F12], [0, F22]]``:
    ``Ad = F22^T`` and ``Qd = F22^T F12`` (C. F. Van Loan, "Computing integrals
    involving the matrix exponential", IEEE TAC 23(3), 1978).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Continuous state matrix (1/s).
    Qc : ndarray, shape (n, n)
        Continuous process-noise intensity ``G W G^T`` (two-sided).
    period : float
        Sampling period T (s).

    Returns
    -------
    Ad, Qd : ndarray
        State transition over T and the discrete process-noise covariance.
    """
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = Qc
    M[n:, n:] = A.T
    F = scipy.linalg.expm(M * period)
    Ad = F[n:, n:].T
    Qd = Ad @ F[:n, n:]
    return Ad, 0.5 * (Qd + Qd.T)


def _sensor_rows(
    sys: LinearSystem,
    sensors: Sequence[str],
    sensor_noise: Mapping[str, float] | None,
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(sensors, str) or len(sensors) == 0:
        raise SynthesisError(
            f"sensors must be a non-empty sequence of output names; got {sensors!r}; "
            f"valid outputs are: {', '.join(plain_labels(sys.output_names))}"
        )
    noise = dict(sensor_noise or {})
    idx = []
    for s in sensors:
        try:
            idx.append(sys.output_index(s))
        except ValueError:
            raise SynthesisError(
                f"sensors: unknown output {s!r}; valid outputs are: "
                f"{', '.join(plain_labels(sys.output_names))}"
            ) from None
    if len(set(idx)) != len(idx):
        raise SynthesisError(f"sensors must not repeat an output; got {list(sensors)!r}")
    labels = tuple(sys.output_names[i] for i in idx)
    plain = tuple(strip_unit(s) for s in labels)
    unknown = [k for k in noise if strip_unit(k) not in plain]
    if unknown:
        raise SynthesisError(
            f"sensor_noise names {unknown!r}, which are not among the sensors "
            f"{list(plain)!r}; add them to sensors or remove them"
        )
    noise = {strip_unit(k): v for k, v in noise.items()}
    sigma = []
    for name in plain:
        if name in noise:
            sigma.append(_positive(f"sensor_noise[{name!r}]", noise[name]))
        elif name in DEFAULT_SENSOR_NOISE:
            sigma.append(DEFAULT_SENSOR_NOISE[name])
        else:
            raise SynthesisError(
                f"sensor_noise has no entry for {name!r} and there is no default; "
                "give its standard deviation in the sensor's unit"
            )
    F = np.asarray(sys.F, float)[idx]
    direct = [plain[i] for i in range(len(idx)) if np.any(F[i] != 0.0)]
    if direct:
        raise SynthesisError(
            f"sensor(s) {direct!r} depend on the road directly (disturbance feedthrough "
            "F != 0); the filter has no road state, so choose sensors among the "
            "outputs without road feedthrough (e.g. "
            f"{', '.join(PAPER_SENSORS)})"
        )
    C = np.asarray(sys.C, float)[idx]
    D = np.asarray(sys.D, float)[idx]
    return labels, C, D, np.array(sigma)


def _road_velocity_column(sys: LinearSystem) -> np.ndarray:
    names = plain_labels(sys.disturbance_names)
    j = sys.disturbance_index("road_velocity")
    E = np.asarray(sys.E, float)
    others = [i for i in range(E.shape[1]) if i != j and np.any(E[:, i] != 0.0)]
    if others:
        raise SynthesisError(
            f"disturbance(s) {[names[i] for i in others]!r} drive the state besides "
            "road_velocity; the filter models road_velocity only"
        )
    return E[:, [j]]


def _check_detectable(A: np.ndarray, C: np.ndarray, names: Sequence[str]) -> None:
    n = A.shape[0]
    Cs = C / np.maximum(np.linalg.norm(C, axis=1, keepdims=True), 1e-300) * np.linalg.norm(A)
    for lam in np.linalg.eigvals(A):
        if lam.real >= 0:
            sv = np.linalg.svd(np.vstack([A - lam * np.eye(n), Cs]), compute_uv=False)
            if sv[n - 1] <= 1e-9 * sv[0]:
                raise SynthesisError(
                    f"mode {lam:.4g} 1/s is not observable from sensors {list(names)!r}; "
                    "add a sensor that sees it"
                )


def _check_detectable_discrete(Ad: np.ndarray, C: np.ndarray, names: Sequence[str]) -> None:
    n = Ad.shape[0]
    Cs = C / np.maximum(np.linalg.norm(C, axis=1, keepdims=True), 1e-300)
    for lam in np.linalg.eigvals(Ad):
        if abs(lam) >= 1.0:
            sv = np.linalg.svd(np.vstack([Ad - lam * np.eye(n), Cs]), compute_uv=False)
            if sv[n - 1] <= 1e-9 * sv[0]:
                raise SynthesisError(
                    f"mode {lam:.4g} is not observable from sensors {list(names)!r}; "
                    "add a sensor that sees it"
                )


_positive = functools.partial(check_number, error=SynthesisError)

def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr)
    arr.setflags(write=False)
    return arr
