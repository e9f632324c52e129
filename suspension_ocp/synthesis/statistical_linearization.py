"""Statistical linearisation: Booton's equivalent gains of a nonlinearity under Gaussian inputs.

A static nonlinearity ``u = f(x)`` driven by a zero-mean Gaussian vector ``x``
(covariance ``S``) is replaced by the linear gain ``N`` that minimises the mean
square of ``f(x) - N x`` (Booton 1954; the random-input describing function of
Gelb & Vander Velde, *Multiple-Input Describing Functions and Nonlinear System
Design*, 1968, ch. 1 and 8)::

    N = E[f(x) x^T] S^-1   ( = E[grad f(x)] for Gaussian x, by Stein's lemma )

For one input this is Booton's ``N = E[u e] / E[e^2]``; for a product
nonlinearity ``u = K(e) e`` it is ``E[K + e dK/de]``, not the mean gain
``E[K]``: where the gain rises with ``|e|`` the large errors, which carry the
mean square, see the larger gain. In a closed loop the input statistics depend
on ``N`` itself, so ``N`` is a fixed point: start from a gain, compute the
loop's stationary covariance, take the equivalent gain under it, repeat
(:func:`equivalent_gain_fixed_point`).

* :func:`gauss_hermite_expectation`: ``E[g(x)]`` for ``x ~ N(0, S)`` by the
  tensor-product Gauss-Hermite rule (probabilists' weights) on ``x = L z``,
  ``L L^T = S``;
* :func:`equivalent_gain`: Booton's ``N`` by that rule;
* :func:`band_limited_state_covariance`: the stationary state covariance of a
  linear system whose one disturbance has a flat one-sided PSD over a band
  (the band-limited ISO 8608 road's velocity), by the frequency integral;
* :func:`equivalent_gain_fixed_point`: the iteration, with its tolerance and
  an error when it does not converge.

The rule is exact for polynomials of degree ``2 n - 1`` in each variable; for
a kinked nonlinearity (a saturation, an interpolated table clipped to its
universe) it converges slowly and not monotonically (the unit saturation's gain
is 0.2-0.8 % off at 40 points, 0.4 % at 200), so the point count is a parameter
(``tests/test_statistical_linearization.py`` checks closed forms and scipy).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from ..exceptions import SynthesisError
from ..models.linear import LinearSystem, resolvent

__all__ = ["DEFAULT_HERMITE_POINTS", "gauss_hermite_expectation", "equivalent_gain",
           "band_limited_state_covariance", "EquivalentGainFixedPoint",
           "equivalent_gain_fixed_point"]

DEFAULT_HERMITE_POINTS = 40
"""Gauss-Hermite points per dimension: on the FPL's fuzzy surface (kinked, clipped to its
universe) 20 and 80 points move its statistically linearised RMS by less than 0.05 %
from 40 (``docs/fpl-tuning.md``)."""


def _covariance(covariance: object) -> np.ndarray:
    try:
        S = np.atleast_2d(np.asarray(covariance, dtype=float))
    except (TypeError, ValueError):
        raise SynthesisError(f"covariance must be a square matrix of numbers; got "
                             f"{covariance!r}") from None
    if S.ndim != 2 or S.shape[0] != S.shape[1] or S.shape[0] == 0:
        raise SynthesisError(f"covariance must be a square (d, d) matrix, d >= 1; got shape "
                             f"{S.shape}")
    if not np.all(np.isfinite(S)) or not np.allclose(S, S.T, rtol=1e-9, atol=0.0):
        raise SynthesisError("covariance must be finite and symmetric; symmetrise it "
                             "((S + S.T) / 2) or check its source")
    return 0.5 * (S + S.T)


def _points(n_points: object) -> int:
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or \
            not 1 <= n_points <= 200:
        # numpy's weights overflow past about 350 points
        raise SynthesisError(f"n_points must be an integer in 1..200 (Gauss-Hermite points per "
                             f"dimension, e.g. {DEFAULT_HERMITE_POINTS}); got {n_points!r}")
    return int(n_points)


def _nodes(S: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``x = L z`` (rows) and weights of the tensor rule for ``N(0, S)``."""
    d = S.shape[0]
    if n ** d > 5_000_000:
        raise SynthesisError(f"n_points ** dimension = {n}**{d} nodes is too many (> 5e6); "
                             "lower n_points")
    z, w = np.polynomial.hermite_e.hermegauss(n)
    w = w / w.sum()  # probabilists' weights sum to sqrt(2 pi)
    Z = np.stack(np.meshgrid(*([z] * d), indexing="ij"), axis=-1).reshape(-1, d)
    W = np.ones(1)
    for _ in range(d):
        W = np.multiply.outer(W, w).ravel()
    # eigen-factor: a semidefinite S (a state with no variance) has no Cholesky factor
    lam, V = np.linalg.eigh(S)
    if lam.min() < -1e-9 * max(lam.max(), 0.0) or lam.max() <= 0.0:
        raise SynthesisError("covariance must be positive semidefinite and nonzero")
    L = V * np.sqrt(np.clip(lam, 0.0, None))
    return Z @ L.T, W


def gauss_hermite_expectation(f: Callable[[np.ndarray], np.ndarray], covariance: object, *,
                              n_points: int = DEFAULT_HERMITE_POINTS) -> np.ndarray:
    """``E[f(x)]`` for ``x ~ N(0, covariance)`` by tensor-product Gauss-Hermite quadrature.

    Parameters
    ----------
    f : callable
        Vectorised: ``f(X)`` with ``X`` of shape ``(n_nodes, d)`` (one point a
        row) returns ``(n_nodes,)`` or ``(n_nodes, m)``.
    covariance : array_like
        ``(d, d)`` symmetric positive semidefinite covariance of ``x`` (its units
        squared).
    n_points : int
        Points per dimension (``n_points ** d`` nodes in all).

    Returns
    -------
    ndarray
        ``()`` or ``(m,)``.
    """
    S = _covariance(covariance)
    X, W = _nodes(S, _points(n_points))
    values = np.asarray(f(X), dtype=float)
    if values.shape[:1] != (X.shape[0],):
        raise SynthesisError(f"f must return one value (or row) per node, shape ({X.shape[0]}, "
                             f"...); got {values.shape}")
    return np.tensordot(W, values, axes=(0, 0))


def equivalent_gain(f: Callable[[np.ndarray], np.ndarray], covariance: object, *,
                    n_points: int = DEFAULT_HERMITE_POINTS) -> np.ndarray:
    """Booton's equivalent gain ``N = E[f(x) x^T] S^-1`` for ``x ~ N(0, S)``.

    The gain of the linear map closest to ``f`` in mean square under the
    Gaussian input; it equals ``E[grad f(x)]`` (Stein's lemma), and for one input
    ``E[f(e) e] / E[e^2]``.

    Parameters
    ----------
    f : callable
        Vectorised static nonlinearity, ``f(X)`` for ``X`` of shape ``(n_nodes,
        d)``, returning ``(n_nodes,)`` (one output) or ``(n_nodes, m)``.
    covariance : array_like
        ``(d, d)`` positive definite covariance of ``x``.
    n_points : int
        Gauss-Hermite points per dimension.

    Returns
    -------
    ndarray
        ``(m, d)``; ``(d,)`` for a single-output ``f``.
    """
    S = _covariance(covariance)
    n = _points(n_points)
    if np.linalg.eigvalsh(S).min() <= 1e-12 * np.abs(S).max():
        raise SynthesisError("covariance must be positive definite for the equivalent gain "
                             "(an input with no variance has no gain); drop that input")
    X, W = _nodes(S, n)
    u = np.asarray(f(X), dtype=float)
    single = u.ndim == 1
    u = u.reshape(X.shape[0], -1)
    if u.shape[0] != X.shape[0]:
        raise SynthesisError(f"f must return one value (or row) per node; got {u.shape}")
    cross = (W[:, None] * u).T @ X  # E[u x^T], (m, d)
    N = np.linalg.solve(S, cross.T).T
    return N[0] if single else N


def band_limited_state_covariance(system: LinearSystem, *, psd: float,
                                  band_hz: tuple[float, float],
                                  n_frequencies: int = 4000) -> np.ndarray:
    """Stationary state covariance under a disturbance with a flat PSD over a band.

    ``X = integral_{f_lo}^{f_hi} Re[h(f) h(f)^H] psd df``, ``h = (p I - A)^-1 E``
    with ``p = 2 pi i f`` (continuous) or ``exp(2 pi i f T)`` (discrete, the
    disturbance held over each period), trapezoid in ``ln f``.

    Parameters
    ----------
    system : LinearSystem
        Stable, with one disturbance (e.g. ``road_input_form(plant, "velocity")``
        closed with a controller).
    psd : float
        One-sided PSD of the disturbance over the band (its unit squared per Hz).
    band_hz : tuple of float
        ``(f_lo, f_hi)`` in Hz, ``0 < f_lo < f_hi``.
    n_frequencies : int
        Log-spaced frequencies (>= 100).

    Returns
    -------
    ndarray
        ``(n_states, n_states)``, symmetric.
    """
    if not isinstance(system, LinearSystem) or system.E.shape[1] != 1:
        raise SynthesisError("system must be a LinearSystem with one disturbance (the road "
                             "velocity); got " + (f"{system.E.shape[1]} disturbances" if
                                                 isinstance(system, LinearSystem) else
                                                 type(system).__name__))
    lo, hi = (float(b) for b in band_hz)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise SynthesisError(f"band_hz must satisfy 0 < f_lo < f_hi (Hz); got {band_hz!r}")
    if not (math.isfinite(psd) and psd >= 0.0):
        raise SynthesisError(f"psd must be finite and >= 0; got {psd!r}")
    if isinstance(n_frequencies, bool) or not isinstance(n_frequencies, int) or \
            n_frequencies < 100:
        raise SynthesisError(f"n_frequencies must be an integer >= 100; got {n_frequencies!r}")
    A, E = np.asarray(system.A, float), np.asarray(system.E, float)
    f = np.geomspace(lo, hi, n_frequencies)
    p = np.exp(2j * math.pi * f * system.period) if system.is_discrete else 2j * math.pi * f
    h = resolvent(A, E, p)[:, :, 0]
    integrand = np.real(h[:, :, None] * np.conj(h[:, None, :])) * (psd * f)[:, None, None]
    X = np.trapezoid(integrand, np.log(f), axis=0)
    return 0.5 * (X + X.T)


@dataclasses.dataclass(frozen=True)
class EquivalentGainFixedPoint:
    """The converged equivalent gains of a loop and their iteration.

    Attributes
    ----------
    gains : ndarray
        The fixed point ``N = update(N)``.
    start : ndarray
        The gains the iteration started from.
    iterations : int
        Updates made.
    change : float
        Largest relative change of a gain at the last update.
    history : tuple of ndarray
        The gains after each update.
    """

    gains: np.ndarray
    start: np.ndarray
    iterations: int
    change: float
    history: tuple[np.ndarray, ...]


def equivalent_gain_fixed_point(update: Callable[[np.ndarray], np.ndarray], start: object, *,
                                tolerance: float = 1e-6, max_iterations: int = 50
                                ) -> EquivalentGainFixedPoint:
    """Iterate ``N <- update(N)`` until no gain moves by more than ``tolerance`` (relative).

    ``update`` closes the loop with the gains ``N``, computes the stationary
    covariance of the nonlinearity's inputs, and returns the equivalent gains
    under it (:func:`equivalent_gain`).

    Parameters
    ----------
    update : callable
        ``update(N) -> N_new``, arrays of one shape.
    start : array_like
        Initial gains, all nonzero (the change is relative to them).
    tolerance : float
        Convergence: ``max |N_new - N| / |N| <= tolerance`` (-), > 0.
    max_iterations : int
        Updates allowed (>= 1).

    Returns
    -------
    EquivalentGainFixedPoint

    Raises
    ------
    SynthesisError
        If the iteration does not converge within ``max_iterations`` (or a
        gain becomes non-finite): no equivalent linear loop is claimed.
    """
    N = np.asarray(start, dtype=float).copy()
    if N.size == 0 or not np.all(np.isfinite(N)) or np.any(N == 0.0):
        raise SynthesisError(f"start must be finite, nonzero gains; got {start!r}")
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance)
            and tolerance > 0):
        raise SynthesisError(f"tolerance must be a relative change > 0; got {tolerance!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or \
            max_iterations < 1:
        raise SynthesisError(f"max_iterations must be an integer >= 1; got {max_iterations!r}")
    start_gains, history, change = N.copy(), [], math.inf
    for k in range(1, max_iterations + 1):
        new = np.asarray(update(N), dtype=float)
        if new.shape != N.shape or not np.all(np.isfinite(new)):
            raise SynthesisError(f"the equivalent-gain update returned {new!r} at iteration "
                                 f"{k}: the loop is unstable or the covariance diverged")
        change = float(np.max(np.abs(new - N) / np.abs(N)))
        history.append(new)
        N = new
        if change <= tolerance:
            return EquivalentGainFixedPoint(N, start_gains, k, change, tuple(history))
    raise SynthesisError(
        f"the equivalent gains did not converge in {max_iterations} iterations (last relative "
        f"change {change:.3g} > tolerance {tolerance:g}, gains {N}); raise max_iterations, or "
        "the loop has no stable statistically linearised equilibrium")
