"""Typed errors of suspension_ocp.

Every error raised for bad input is a :class:`ValueError` subclass, so callers
that only know the standard library can still catch it. Messages name the
argument, what was expected, what came, and how to fix it.
"""

from __future__ import annotations

__all__ = [
    "SuspensionOCPError",
    "ParameterError",
    "RoadError",
    "ControllerError",
    "SimulationError",
    "DivergenceError",
    "SynthesisError",
    "InfeasibleDesignError",
    "OutputError",
    "SimulationWarning",
]


class SuspensionOCPError(ValueError):
    """Base class of every input error raised by suspension_ocp."""


class ParameterError(SuspensionOCPError):
    """A physical parameter is missing, non-finite, out of range or unknown."""


class RoadError(SuspensionOCPError):
    """A road profile request or file is invalid (class, speed, CSV content)."""


class ControllerError(SuspensionOCPError):
    """A controller is configured inconsistently with the plant it drives."""


class SimulationError(SuspensionOCPError):
    """A simulation request is invalid, or the integration failed (NaN, blow-up)."""


class DivergenceError(SimulationError):
    """A run left the physical envelope or became non-finite (the divergence guard).

    Its attributes ``signal``, ``time`` (s), ``cause`` and ``result`` (the whole
    record, a ``SimulationResult``, or None) say where and why.
    """

    def __init__(self, message: str, *, signal: str = "", time: float = float("nan"),
                 cause: str = "", result: object = None) -> None:
        """Keep the guard's findings as attributes next to the one-line message.

        Parameters
        ----------
        message : str
            One line naming the signal, the time and the likely cause.
        signal : str
            The signal's label.
        time : float
            Time of the first sample out of the envelope (s).
        cause : str
            The likely cause.
        result : object, optional
            The run's whole record (a ``SimulationResult``), for diagnosis.
        """
        super().__init__(message)
        self.signal = signal
        self.time = time
        self.cause = cause
        self.result = result

    def __reduce__(self) -> tuple:
        # keyword attributes survive pickling (process pools); the record does not travel
        return (_divergence_error, (self.args[0], self.signal, self.time, self.cause))


def _divergence_error(message: str, signal: str, time: float, cause: str) -> DivergenceError:
    return DivergenceError(message, signal=signal, time=time, cause=cause)


class SynthesisError(SuspensionOCPError):
    """A synthesis problem (Riccati, Kalman, LMI) has no valid solution."""


class InfeasibleDesignError(SynthesisError):
    """The requested design bounds cannot be met; the message gives the best value."""


class OutputError(SuspensionOCPError):
    """An output path cannot be written, or a result folder may not be replaced."""


class SimulationWarning(UserWarning):
    """A run that will go through but deserves attention (e.g. a plant step below 1e-5 s)."""
