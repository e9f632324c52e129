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


class SynthesisError(SuspensionOCPError):
    """A synthesis problem (Riccati, Kalman, LMI) has no valid solution."""


class InfeasibleDesignError(SynthesisError):
    """The requested design bounds cannot be met; the message gives the best value."""


class OutputError(SuspensionOCPError):
    """An output path cannot be written, or a result folder may not be replaced."""


class SimulationWarning(UserWarning):
    """A run that will go through but deserves attention (e.g. a plant step below 1e-5 s)."""
