"""suspension_ocp: optimal-control design toolkit for active vehicle suspensions."""

from .version import __version__

__all__ = ["__version__"]
