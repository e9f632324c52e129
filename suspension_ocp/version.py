"""The package version, in the bottom layer so that every module may record it."""

__all__ = ["__version__"]

__version__ = "0.1.0"
"""Version of suspension_ocp (PEP 440); the single source of ``pyproject.toml``'s version."""
