"""Time-domain and study figures: time series, roads, bars, speed sweeps, Pareto fronts.

Functions return the matplotlib ``Figure`` they drew on, so notebooks show it
and scripts save it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from ..labels import is_force_demand

__all__ = [
    "road_description",
    "plot_pareto",
    "plot_time_series",
    "plot_road",
    "plot_metric_bars",
    "plot_speed_sweep",
    "save_figure",
    "DEFAULT_SIGNALS",
    "plot_force_step",
    "plot_force_velocity_envelope",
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


# Units drawn instead of the SI unit of a signal: a suspension designer reads travel in mm
# and forces in kN.
_DISPLAY_UNITS = {"m": (1e3, "mm"), "N": (1e-3, "kN"), "Pa": (1e-6, "MPa")}


def _display_unit(label: str) -> tuple[float, str]:
    """Scale and unit a signal is drawn in (mm, kN, MPa; others as they are)."""
    unit = label.split(" [")[1].rstrip("]") if " [" in label else ""
    return _DISPLAY_UNITS.get(unit, (1.0, unit))


def road_description(metadata: Mapping[str, Any]) -> str:
    """The road of a run in words, from its ``metadata["road"]``, for titles.

    Parameters
    ----------
    metadata : mapping
        ``SimulationResult.metadata``.

    Returns
    -------
    str
        E.g. ``"the ISO 8608 class C road at 10 m/s (seed 0)"``, ``"the 0.11 m x
        0.6 m bump at 10 m/s"``, ``"the measured road profile.csv at 10 m/s"``.
    """
    road = metadata.get("road") or {}
    speed = road.get("speed_m_s")
    at = f" at {speed:g} m/s" if isinstance(speed, (int, float)) else ""
    gen = road.get("generator")
    if gen == "iso8608_road":
        seed = road.get("seed")
        return (f"the ISO 8608 class {road.get('road_class')} road{at}"
                + (f" (seed {seed})" if seed is not None else ""))
    if gen == "bump_road":
        return f"the {road.get('height_m'):g} m x {road.get('length_m'):g} m bump{at}"
    if gen == "measured_road":
        return f"the measured road {Path(str(road.get('source', '?'))).name}{at}"
    return f"the road {road.get('name', '?')}{at}"


def _bump_window(results: Sequence[Any]) -> tuple[float, float] | None:
    """Time axis around the bump of bump runs (0.5 s before, 1.5 s after it), else None."""
    roads = [r.metadata.get("road") or {} for r in results]
    if not roads or any(rd.get("generator") != "bump_road" for rd in roads):
        return None
    onset = min(float(rd["onset_s"]) for rd in roads)
    end = max(float(rd["onset_s"]) + float(rd["bump_duration_s"]) for rd in roads)
    t0 = min(float(np.asarray(r.time)[0]) for r in results)
    t1 = max(float(np.asarray(r.time)[-1]) for r in results)
    return max(t0, onset - 0.5), min(t1, end + 1.5)


def _find(tree: Any, key: str) -> Any:
    """The first value of ``key`` in nested mappings (a controller's settings)."""
    if isinstance(tree, Mapping):
        if key in tree:
            return tree[key]
        for value in tree.values():
            found = _find(value, key)
            if found is not None:
                return found
    return None


def _reference_lines(ax: Any, sig: str, results: Sequence[Any], scale: float,
                     unit: str) -> bool:
    """Draw the limits a signal is judged against; True if any was drawn."""
    name = sig.split(" [")[0]
    meta = results[0].metadata
    limits = [_find(r.metadata.get("controller_settings"), "force_limit") for r in results]
    limit = next((x for x in limits if isinstance(x, (int, float)) and np.isfinite(x)), None)
    if name == "dynamic_tire_load" and meta.get("static_wheel_load_N"):
        # the tire leaves the road when the dynamic load reaches the static load
        f0 = float(meta["static_wheel_load_N"])
        ax.axhline(f0 * scale, color="C3", lw=1.0, ls="--",
                   label=f"lift-off: static wheel load {f0 * scale:.3g} {unit}")
        return True
    if name == "suspension_deflection" and meta.get("travel_limit_m"):
        lim = float(meta["travel_limit_m"]) * scale
        ax.axhline(lim, color="0.3", lw=0.9, ls="--", label=f"travel limit +/-{lim:.3g} {unit}")
        ax.axhline(-lim, color="0.3", lw=0.9, ls="--")
        return True
    if name == "actuator_force" and limit is not None:
        ax.axhline(limit * scale, color="0.3", lw=0.9, ls="--",
                   label=f"force envelope +/-{limit * scale:.3g} {unit}")
        ax.axhline(-limit * scale, color="0.3", lw=0.9, ls="--")
        return True
    return False


def plot_time_series(
    results: Sequence[Any],
    *,
    signals: Sequence[str] | None = None,
    labels: Sequence[str] | None = None,
    fig: Any = None,
    title: str | None = None,
    time_window: tuple[float, float] | str | None = "auto",
    references: bool = True,
) -> Any:
    """One panel per signal, one line per result (e.g. PS, LQR, FPL overlaid).

    Lengths are drawn in mm and forces in kN. With ``references``, the
    dynamic tire load panel carries the lift-off line (the static wheel load:
    the tire leaves the road when the dynamic load reaches it), the deflection
    panel the travel limits and the actuator force panel the controller's
    force envelope (its ``force_limit``). Legends sit outside the panels, so
    they cover no data.

    Parameters
    ----------
    results : sequence of SimulationResult
        The runs to overlay; they may have different time grids.
    signals : sequence of str, optional
        Signal labels; default :data:`DEFAULT_SIGNALS` (those present in the
        first result). A result without a signal is left out of its panel.
    labels : sequence of str, optional
        Legend entries; default each result's ``label`` or controller name.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (empty); default a new one.
    title : str, optional
        Figure title; default the controllers and the road
        (:func:`road_description`).
    time_window : (float, float), "auto" or None
        Limits of the time axis (s); ``"auto"`` (default): around the bump
        (0.5 s before to 1.5 s after it) when every run is on a bump road, the
        whole record otherwise; None: the whole record.
    references : bool
        Draw the lift-off line, travel limits and force envelope (default True).

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    results = list(results)
    if not results:
        raise ValueError("results must hold at least one SimulationResult; got none")
    signals = list(signals or [s for s in DEFAULT_SIGNALS if results[0].has_signal(s)])
    labels = list(labels or [_label(r) for r in results])
    if isinstance(time_window, str):
        if time_window != "auto":
            raise ValueError(f"time_window must be (t0, t1), 'auto' or None; got {time_window!r}")
        time_window = _bump_window(results)
    if fig is None:
        fig = plt.figure(figsize=(9, 2.3 * len(signals) + 0.6), layout="constrained")
    axes = fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0]
    lines = []
    for ax, sig in zip(axes, signals):
        scale, unit = _display_unit(sig)
        lines = []
        for res, lab in zip(results, labels):
            if res.has_signal(sig):
                lines += ax.plot(res.time, np.asarray(res.signal(sig)) * scale, lw=0.9,
                                 label=lab)
        ax.set_ylabel(f"{sig.split(' [')[0].replace('_', ' ')} [{unit}]")
        ax.grid(True, alpha=0.3)
        if references and _reference_lines(ax, sig, results, scale, unit):
            refs = [h for h in ax.get_lines()
                    if h not in lines and not h.get_label().startswith("_")]
            ax.legend(handles=refs, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      fontsize="small", frameon=False)
    handles = {}
    for ax in axes:
        for line in ax.get_lines():
            if line.get_label() in labels and line.get_label() not in handles:
                handles[line.get_label()] = line
    fig.legend(list(handles.values()), list(handles), loc="outside lower center",
               ncols=max(1, len(handles)), fontsize="small", frameon=False)
    axes[-1].set_xlabel("time [s]")
    if time_window is not None:
        axes[-1].set_xlim(*time_window)
    if title is None:
        names = ", ".join(dict.fromkeys(labels))
        title = f"{names} on {road_description(results[0].metadata)}"
    if title:
        fig.suptitle(title)
    return fig


def plot_road(road: Any, *, fig: Any = None, title: str | None = None) -> Any:
    """Road height against time, like the paper's Figures 2 and 3.

    Parameters
    ----------
    road : RoadProfile
        The road; its height (m) is drawn in mm.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (empty); default a new one.
    title : str, optional
        Figure title; default the road's name and speed.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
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
    """Grouped bars: ``table[controller][metric]`` for each metric.

    Parameters
    ----------
    table : mapping of str to mapping of str to float
        ``table[controller][metric]``, e.g. the rows of Table 5; the
        controllers are drawn in the mapping's order.
    metrics : sequence of (str, str)
        ``(metric key, panel title with its SI unit in brackets)``, one panel
        each; default the three RMS indicators of Table 5. Values in m are
        drawn in mm, in N in kN.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (empty); default a new one.
    title : str, optional
        Figure title; default none.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    if fig is None:
        fig = plt.figure(figsize=(10, 3), layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    names = list(table)
    for ax, (key, lab) in zip(axes, metrics):
        scale, unit = _display_unit(lab)  # the panel's unit in brackets: m -> mm, N -> kN
        name = lab.split(" [")[0]
        ax.bar(names, [table[n][key] * scale for n in names],
               color=[f"C{i}" for i in range(len(names))])
        ax.set_title(f"{name} [{unit}]" if unit else name, fontsize="medium")
        ax.set_ylabel(f"{name} [{unit}]" if unit else name)
        ax.set_xlabel("design")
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
    intervals: Mapping[str, Mapping[str, Sequence[float]]] | None = None,
) -> Any:
    """Grouped bars over speed, like the paper's Figure 8: ``table[controller][metric][i]``.

    Parameters
    ----------
    speeds_kmh : sequence of float
        Vehicle speeds (km/h), one group of bars each.
    table : mapping of str to mapping of str to sequence of float
        ``table[controller][metric][i]`` at ``speeds_kmh[i]``.
    metrics : sequence of (str, str)
        ``(metric key, panel title with unit)``, one panel each; default the
        three RMS indicators of Figure 8.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (empty); default a new one.
    title : str, optional
        Figure title; default none.
    intervals : mapping, optional
        Half-widths of confidence intervals in ``table``'s shape
        (``intervals[controller][metric][i]``), drawn as error bars; a
        controller or metric it leaves out has none.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    if fig is None:
        fig = plt.figure(figsize=(12, 3.4), layout="constrained")
    intervals = intervals or {}
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    names = list(table)
    x = np.arange(len(speeds_kmh))
    width = 0.8 / max(len(names), 1)
    for ax, (key, lab) in zip(axes, metrics):
        for i, n in enumerate(names):
            err = intervals.get(n, {}).get(key)
            ax.bar(x + (i - (len(names) - 1) / 2) * width, table[n][key], width, label=n,
                   yerr=None if err is None else np.asarray(err, dtype=float), capsize=3)
        ax.set_xticks(x, [f"{s:g} km/h" for s in speeds_kmh])
        ax.set_title(lab, fontsize="medium")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig: Any, path: str | Path, *, dpi: int = 120) -> Path:
    """Save and close a figure; creates the parent folder.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; it is closed after saving, so loops of figures do not
        accumulate memory.
    path : str or Path
        Output file; its suffix picks the format (``.png``, ``.pdf``, ``.svg``).
    dpi : int
        Resolution of raster formats (dots per inch).

    Returns
    -------
    Path
        The path written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _force_demand_label(result: Any) -> str:
    from ..exceptions import SimulationError

    names = [n for n in result.aux_names if is_force_demand(n)]
    if not names:
        raise SimulationError(
            "result has no force-demand aux signal ('<block>.force_demand [N]'); pass the "
            "result of suspension_ocp.studies.actuator.force_step_response"
        )
    return names[0]


def plot_force_step(result: Any, *, k_p: float, step: float, fig: Any = None) -> Any:
    """Force-loop step response: demand, actual force and the ideal first order of (27).

    The ideal response is ``F_d (1 - exp(-k_p (t - t_on)))`` from the first sample
    where the demand is nonzero (``t_on``); its 63 % point is marked at
    ``t_on + 1/k_p``. A second panel shows the spool position.

    Parameters
    ----------
    result : SimulationResult
        From :func:`~suspension_ocp.studies.actuator.force_step_response`.
    k_p : float
        Force-error gain of (27) (1/s) the loop was built with.
    step : float
        Demanded force increment (N).
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (empty); default a new one.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    t = np.asarray(result.time)
    demand = result.signal(_force_demand_label(result))
    force = result.signal("actuator_force")
    on = np.flatnonzero(demand != 0.0)
    t_on = float(t[on[0]]) if on.size else 0.0
    ideal = np.where(t >= t_on, step * (1.0 - np.exp(-k_p * np.clip(t - t_on, 0.0, None))), 0.0)
    if fig is None:
        fig = plt.figure(figsize=(8, 5), layout="constrained")
    ax_f, ax_v = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    ms = t * 1e3
    ax_f.plot(ms, demand * 1e-3, "k--", lw=1.0, label="demand F_d")
    ax_f.plot(ms, ideal * 1e-3, color="C1", lw=1.6, alpha=0.8,
              label=f"ideal (27): F_d (1 - exp(-k_p t)), k_p = {k_p:g} 1/s")
    ax_f.plot(ms, force * 1e-3, color="C0", lw=1.0, label="actual force F")
    t63 = (t_on + 1.0 / k_p) * 1e3
    ax_f.axvline(t63, color="0.5", lw=0.8, ls=":")
    ax_f.annotate("t_on + 1/k_p", (t63, (1 - np.exp(-1.0)) * step * 1e-3),
                  xytext=(6, 0), textcoords="offset points", fontsize="small", va="center")
    ax_f.set_ylabel("force increment [kN]")
    ax_f.grid(True, alpha=0.3)
    ax_f.legend(loc="lower right" if step >= 0 else "upper right", fontsize="small")
    if result.has_signal("spool_position"):
        ax_v.plot(ms, result.signal("spool_position") * 1e3, color="C2", lw=1.0)
        ax_v.set_ylabel("spool x_v [mm]")
    ax_v.grid(True, alpha=0.3)
    ax_v.set_xlabel("time [ms]")
    ax_f.set_title(f"force loop step response: {step * 1e-3:g} kN about the static force")
    return fig


def plot_force_velocity_envelope(env: Mapping[str, Any], fig: Any = None) -> Any:
    """Steady-state force-velocity envelope of the cylinder, full spool either way.

    Total force on the masses on the left axis (push positive, pull negative),
    the increment about the static force F_0 on the right axis; the area between
    the two curves is what the actuator can hold at each piston velocity.

    Parameters
    ----------
    env : dict
        From :func:`~suspension_ocp.studies.actuator.force_velocity_envelope`.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (empty); default a new one.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    v = np.asarray(env["velocity [m/s]"], float)
    push = np.asarray(env["push_force [N]"], float)
    pull = -np.asarray(env["pull_force [N]"], float)
    f0 = float(env["static_force [N]"])
    if fig is None:
        fig = plt.figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.fill_between(v, pull * 1e-3, push * 1e-3, where=push >= pull, color="C0", alpha=0.12,
                    label="attainable force")
    ax.plot(v, push * 1e-3, color="C3", lw=1.4, label="max push (spool +x_v,max)")
    ax.plot(v, pull * 1e-3, color="C0", lw=1.4, label="max pull (spool -x_v,max)")
    ax.axhline(f0 * 1e-3, color="k", lw=0.9, ls="--",
               label=f"static force F_0 = {f0 * 1e-3:.1f} kN")
    ax.axhline(0.0, color="0.4", lw=0.6)
    ax.axvline(0.0, color="0.4", lw=0.6)
    ax.set_xlabel("piston velocity v_p = dz_s - dz_u [m/s] (extension > 0)")
    ax.set_ylabel("total cylinder force [kN]")
    sec = ax.secondary_yaxis("right", functions=(lambda f: f - f0 * 1e-3, lambda f: f + f0 * 1e-3))
    sec.set_ylabel("increment about F_0 [kN]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize="small")
    ax.set_title("steady-state force-velocity envelope")
    return fig


def _outliers(v: np.ndarray, factor: float = 4.0) -> np.ndarray:
    """Mask of values farther than ``factor`` interquartile ranges beyond the quartiles."""
    if v.size < 4:
        return np.zeros(v.shape, dtype=bool)
    q1, q3 = np.percentile(v, [25, 75])
    spread = max(q3 - q1, 1e-9 * max(abs(q1), abs(q3), 1e-300))
    return (v < q1 - factor * spread) | (v > q3 + factor * spread)


def _limits(values: np.ndarray, pad: float = 0.08) -> tuple[float, float]:
    lo, hi = float(np.min(values)), float(np.max(values))
    span = hi - lo if hi > lo else max(abs(hi), 1e-12) * 0.1
    return lo - pad * span, hi + pad * span


def plot_pareto(
    front: Any,
    ax: Any = None,
    markers: Mapping[str, tuple[float, float]] | None = None,
) -> Any:
    """Scatter RMS body acceleration vs RMS dynamic tire load, coloured by deflection.

    Scales to any vehicle: the axis limits come from the bulk of the front
    (points beyond four interquartile ranges of the others are outliers,
    drawn as open triangles on the edge they lie beyond and counted in the
    legend) and from the marked designs; the colour bar has no offset (its
    ticks are the deflections themselves), and when the deflection is the
    same at every point the bar is replaced by that value in the legend.

    Parameters
    ----------
    front : ParetoFront
        From :func:`~suspension_ocp.synthesis.h2.pareto_front` or
        :func:`~suspension_ocp.synthesis.margin_pareto.margin_pareto_front`;
        only its feasible points are drawn.
    ax : matplotlib Axes, optional
        Drawn into; a new figure is made if omitted. ``plt.show()`` is never called.
    markers : mapping, optional
        ``{label: (rms_body_accel, rms_tire_load)}`` extra designs to mark
        (passive, LQR, ...), in m/s^2 and N.

    Returns
    -------
    matplotlib Axes
    """
    from matplotlib.ticker import ScalarFormatter

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    ok = np.asarray(front.feasible, dtype=bool)
    x = np.asarray(front.rms_body_accel, dtype=float)[ok]
    y = np.asarray(front.rms_dynamic_tire_load, dtype=float)[ok] * 1e-3
    c = np.asarray(front.rms_suspension_deflection, dtype=float)[ok] * 1e3
    out = _outliers(x) | _outliers(y)
    inside = ~out
    flat = c.size == 0 or np.ptp(c) <= 1e-6 * max(np.abs(c).max(), 1e-300) + 1e-6
    if flat:
        label = f"front, RMS deflection {c[0]:.4g} mm" if c.size else "front"
        sc = ax.scatter(x[inside], y[inside], color="C0", s=22, label=label)
    else:
        sc = ax.scatter(x[inside], y[inside], c=c[inside], cmap="viridis", s=22,
                        vmin=c.min(), vmax=c.max())
        bar = ax.figure.colorbar(sc, ax=ax, label="RMS suspension deflection (mm)")
        fmt = ScalarFormatter(useOffset=False)
        fmt.set_scientific(False)
        bar.formatter = fmt
        bar.update_ticks()
    bounds = np.asarray(front.deflection_bounds, dtype=float)[ok]
    for d in np.unique(bounds[inside]):
        sel = inside & (bounds == d)
        order = np.argsort(x[sel])
        ax.plot(x[sel][order], y[sel][order], color="0.6", linewidth=0.8, zorder=0)
    mk = dict(markers or {})
    xs = np.concatenate([x[inside], [v[0] for v in mk.values()]])
    ys = np.concatenate([y[inside], [v[1] * 1e-3 for v in mk.values()]])
    if xs.size:
        ax.set_xlim(*_limits(xs))
        ax.set_ylim(*_limits(ys))
    for label, (acc, load) in mk.items():
        ax.plot([acc], [load * 1e-3], marker="*", markersize=11, linestyle="none", label=label)
    if out.any():
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        ox, oy = np.clip(x[out], x0, x1), np.clip(y[out], y0, y1)
        ax.scatter(ox, oy, marker="^", facecolors="none", edgecolors="C3", s=50, clip_on=False,
                   label=f"{int(out.sum())} point(s) off scale, drawn on the edge (up to "
                         f"{x[out].max():.3g} m/s$^2$, {y[out].max():.3g} kN)")
    if mk or out.any() or flat:
        ax.legend(fontsize="small")
    ax.set_xlabel("RMS body acceleration (m/s$^2$)")
    ax.set_ylabel("RMS dynamic tire load (kN)")
    ax.set_title("H2 Pareto front" + (" under the margin floor" if getattr(
        front, "floor", None) is not None else ""))
    ax.grid(True, alpha=0.3)
    return ax
