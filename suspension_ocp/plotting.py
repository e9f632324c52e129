"""All figures of suspension_ocp. The library never calls ``plt.show()``.

Functions return the matplotlib ``Figure`` they drew on, so notebooks show it
and scripts save it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

__all__ = [
    "plot_time_series",
    "plot_road",
    "plot_metric_bars",
    "plot_speed_sweep",
    "save_figure",
    "DEFAULT_SIGNALS",
]

DEFAULT_SIGNALS = (
    "body_accel [m/s^2]",
    "suspension_deflection [m]",
    "dynamic_tire_load [N]",
    "actuator_force [N]",
)
"""Signals of the default time-series figure (the paper's Figures 9-11 and the force)."""


def _label(result: Any) -> str:
    return str(result.metadata.get("label") or result.metadata.get("controller", "run"))


def plot_time_series(
    results: Sequence[Any],
    *,
    signals: Sequence[str] | None = None,
    labels: Sequence[str] | None = None,
    fig: Any = None,
    title: str | None = None,
    time_window: tuple[float, float] | None = None,
) -> Any:
    """One panel per signal, one line per result (e.g. PS, LQR, FPL overlaid).

    Parameters
    ----------
    results : sequence of SimulationResult
    signals : sequence of str, optional
        Signal labels; default :data:`DEFAULT_SIGNALS` (those present).
    labels : sequence of str, optional
        Legend entries; default each result's controller name.
    time_window : (float, float), optional
        Limits of the time axis (s).
    """
    results = list(results)
    signals = list(signals or [s for s in DEFAULT_SIGNALS if results[0].has_signal(s)])
    labels = list(labels or [_label(r) for r in results])
    if fig is None:
        fig = plt.figure(figsize=(8, 2.2 * len(signals)), layout="constrained")
    axes = fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0]
    for ax, sig in zip(axes, signals):
        for res, lab in zip(results, labels):
            if res.has_signal(sig):
                ax.plot(res.time, res.signal(sig), lw=0.9, label=lab)
        ax.set_ylabel(sig.replace("_", " "))
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    if time_window is not None:
        axes[-1].set_xlim(*time_window)
    if title:
        fig.suptitle(title)
    return fig


def plot_road(road: Any, *, fig: Any = None, title: str | None = None) -> Any:
    """Road height against time, like the paper's Figures 2 and 3."""
    if fig is None:
        fig = plt.figure(figsize=(8, 3), layout="constrained")
    ax = fig.subplots()
    ax.plot(road.time, np.asarray(road.height) * 1e3, lw=0.9)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("road height z_r [mm]")
    ax.grid(True, alpha=0.3)
    speed = getattr(road, "speed", None)
    ax.set_title(title or f"{road.name}" + (f" at {speed:g} m/s" if speed else ""))
    return fig


def plot_metric_bars(
    table: Mapping[str, Mapping[str, float]],
    *,
    metrics: Sequence[tuple[str, str]] = (
        ("rms_body_accel", "RMS body accel [m/s^2]"),
        ("rms_suspension_deflection", "RMS deflection [m]"),
        ("rms_dynamic_tire_load", "RMS tire load [N]"),
    ),
    fig: Any = None,
    title: str | None = None,
) -> Any:
    """Grouped bars: ``table[controller][metric]`` for each metric."""
    if fig is None:
        fig = plt.figure(figsize=(10, 3), layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    names = list(table)
    for ax, (key, lab) in zip(axes, metrics):
        ax.bar(names, [table[n][key] for n in names], color=[f"C{i}" for i in range(len(names))])
        ax.set_title(lab, fontsize="medium")
        ax.grid(True, axis="y", alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def plot_speed_sweep(
    speeds_kmh: Sequence[float],
    table: Mapping[str, Mapping[str, Sequence[float]]],
    *,
    metrics: Sequence[tuple[str, str]] = (
        ("rms_body_accel", "(a) RMS body accel [m/s^2]"),
        ("rms_suspension_deflection", "(b) RMS deflection [m]"),
        ("rms_dynamic_tire_load", "(c) RMS tire load [N]"),
    ),
    fig: Any = None,
    title: str | None = None,
) -> Any:
    """Grouped bars over speed, like the paper's Figure 8: ``table[controller][metric][i]``."""
    if fig is None:
        fig = plt.figure(figsize=(12, 3.4), layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    names = list(table)
    x = np.arange(len(speeds_kmh))
    width = 0.8 / max(len(names), 1)
    for ax, (key, lab) in zip(axes, metrics):
        for i, n in enumerate(names):
            ax.bar(x + (i - (len(names) - 1) / 2) * width, table[n][key], width, label=n)
        ax.set_xticks(x, [f"{s:g} km/h" for s in speeds_kmh])
        ax.set_title(lab, fontsize="medium")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig: Any, path: str | Path, *, dpi: int = 120) -> Path:
    """Save and close a figure; creates the parent folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
