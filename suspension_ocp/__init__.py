"""suspension_ocp: optimal-control design toolkit for active vehicle suspensions."""

__version__ = "0.1.0"
