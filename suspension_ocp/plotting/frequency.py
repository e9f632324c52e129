"""Frequency-domain figures: transmissibility, response PSD, loop Bode and Nyquist plots.

The functions take the results of :mod:`suspension_ocp.synthesis.frequency`
(or anything with the same attributes) and return the matplotlib ``Figure``.
Magnitudes are drawn in the units a designer reads: body acceleration in
(m/s^2)/m, suspension deflection in m/m, dynamic tire load in kN/m.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from ..labels import strip_unit, unit_of

__all__ = ["plot_transmissibility", "plot_response_psd", "plot_loop_bode", "plot_nyquist"]

# Display scale and unit of a response per m of road height, by output name.
_DISPLAY = {
    "body_accel": (1.0, "(m/s$^2$)/m", "body acceleration"),
    "suspension_deflection": (1.0, "m/m", "suspension deflection"),
    "dynamic_tire_load": (1e-3, "kN/m", "dynamic tire load"),
}
_PSD_DISPLAY = {
    "body_accel": (1.0, "(m/s$^2$)$^2$/Hz", "body acceleration", 1.0, "m/s$^2$"),
    "suspension_deflection": (1e6, "mm$^2$/Hz", "suspension deflection", 1e3, "mm"),
    "dynamic_tire_load": (1e-6, "kN$^2$/Hz", "dynamic tire load", 1e-3, "kN"),
}


def _display(label: str) -> tuple[float, str, str]:
    name = strip_unit(label)
    return _DISPLAY.get(name, (1.0, f"({unit_of(label)})/m", name.replace("_", " ")))


def plot_transmissibility(
    responses: Mapping[str, Any],
    *,
    invariant_points: Sequence[Any] = (),
    outputs: Sequence[str] | None = None,
    title: str | None = None,
) -> Any:
    """Magnitude and phase from the road height, one row per output, one line per design.

    Parameters
    ----------
    responses : mapping of str to FrequencyResponse
        ``{design name: road transmissibility}`` on any grids.
    invariant_points : sequence of InvariantPoint
        Marked (a ring) on the panel of their output, labelled exact or
        approximate.
    outputs : sequence of str, optional
        Output labels; default those of the first response.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not responses:
        raise ValueError("responses must hold at least one design; got none")
    first = next(iter(responses.values()))
    outputs = list(outputs or first.output_names)
    fig, axes = plt.subplots(len(outputs), 2, figsize=(11, 2.9 * len(outputs)),
                             squeeze=False, layout="constrained")
    for row, out in enumerate(outputs):
        scale, unit, what = _display(out)
        ax_m, ax_p = axes[row]
        for name, fr in responses.items():
            f = fr.frequency_hz
            ax_m.loglog(f, scale * fr.magnitude(out), label=name)
            ax_p.semilogx(f, fr.phase_deg(out), label=name)
        marked = ""
        for p in invariant_points:
            if strip_unit(p.output) == strip_unit(out):
                ax_m.plot(p.frequency_hz, scale * p.magnitude, "o", mfc="none", mec="k", ms=9)
                marked = (f" (ring: invariant point, {p.frequency_hz:.3g} Hz"
                          + ("" if p.exact else ", exact for c$_t$ = 0") + ")")
        ax_m.set_ylabel(f"|{what}| [{unit}]")
        ax_p.set_ylabel("phase [deg]")
        ax_m.set_title(f"{what}: magnitude{marked}", fontsize="medium")
        ax_p.set_title(f"{what}: phase", fontsize="medium")
        for ax in (ax_m, ax_p):
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel("frequency [Hz]")
    # one legend under the panels: inside one it would cover curves
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=max(1, len(names)),
               frameon=False)
    if title:
        fig.suptitle(title)
    return fig


def plot_response_psd(
    psds: Mapping[str, Mapping[str, np.ndarray]],
    frequency_hz: Any,
    *,
    rms: Mapping[str, Mapping[str, float]] | None = None,
    title: str | None = None,
) -> Any:
    """Response PSDs on a road, one panel per output, one line per design.

    Parameters
    ----------
    psds : mapping of str to mapping of str to ndarray
        ``{design: {output label: one-sided PSD in SI units^2/Hz}}``.
    frequency_hz : array_like
        The grid (Hz).
    rms : mapping, optional
        ``{design: {output label: RMS}}``, shown in the legends.
    title : str, optional
        Figure title (name the road).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not psds:
        raise ValueError("psds must hold at least one design; got none")
    f = np.asarray(frequency_hz, dtype=float)
    outputs = list(next(iter(psds.values())))
    fig, axes = plt.subplots(1, len(outputs), figsize=(4.2 * len(outputs), 4.4),
                             squeeze=False, layout="constrained")
    for ax, out in zip(axes[0], outputs):
        name = strip_unit(out)
        scale, unit, what, rscale, runit = _PSD_DISPLAY.get(
            name, (1.0, f"({unit_of(out)})$^2$/Hz", name, 1.0, unit_of(out)))
        for design, by_out in psds.items():
            label = design
            if rms is not None and out in rms.get(design, {}):
                label += f" (RMS {rscale * rms[design][out]:.3g} {runit})"
            ax.loglog(f, scale * np.asarray(by_out[out]), label=label)
        ax.set_title(what, fontsize="medium")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"PSD [{unit}]")
        ax.grid(True, which="both", alpha=0.3)
        # below the panel: inside, a legend would cover the low-frequency asymptotes
        ax.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.2),
                  frameon=False)
    if title:
        fig.suptitle(title)
    return fig


def plot_loop_bode(loops: Mapping[str, Any], *, title: str | None = None) -> Any:
    """Bode plot of ``L`` and ``|S|`` for each loop, with the margins marked.

    Parameters
    ----------
    loops : mapping of str to LoopResponse
        ``{design: loop response}`` (``omega``, ``loop``, ``sensitivity``,
        ``margins``).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not loops:
        raise ValueError("loops must hold at least one loop; got none")
    fig, (ax_m, ax_p, ax_s) = plt.subplots(3, 1, sharex=True, figsize=(8, 8),
                                           layout="constrained")
    for k, (name, lp) in enumerate(loops.items()):
        color = f"C{k}"
        f = lp.omega / (2 * math.pi)
        m = lp.margins
        ax_m.semilogx(f, 20 * np.log10(np.abs(lp.loop)), color=color, label=name)
        ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(lp.loop))), color=color, label=name)
        ax_s.semilogx(f, 20 * np.log10(np.abs(lp.sensitivity)), color=color,
                      label=f"{name}: Ms {m.sensitivity_peak:.3g}")
        if np.isfinite(m.gain_crossover_frequency):
            fc = m.gain_crossover_frequency / (2 * math.pi)
            ax_m.axvline(fc, color=color, lw=0.8, ls=":")
            ax_p.axvline(fc, color=color, lw=0.8, ls=":",
                         label=f"{name}: PM {m.phase_margin_deg:.1f} deg at {fc:.3g} Hz")
        if np.isfinite(m.upper_gain_frequency):
            fg = m.upper_gain_frequency / (2 * math.pi)
            ax_m.plot(fg, -m.gain_margin_upper_db, "v", color=color,
                      label=f"{name}: GM +{m.gain_margin_upper_db:.1f} dB at {fg:.3g} Hz")
    ax_m.axhline(0.0, color="0.4", lw=0.8)
    ax_p.axhline(-180.0, color="0.4", lw=0.8)
    ax_s.axhline(0.0, color="0.4", lw=0.8)
    ax_m.set_ylabel("|L| [dB]")
    ax_p.set_ylabel("phase of L [deg]")
    ax_s.set_ylabel("|S| = |1/(1+L)| [dB]")
    ax_s.set_xlabel("frequency [Hz]")
    for ax in (ax_m, ax_p, ax_s):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="x-small", loc="best")
    if title:
        fig.suptitle(title)
    return fig


def plot_nyquist(loops: Mapping[str, Any], *, title: str | None = None,
                 radius: float = 3.0) -> Any:
    """Nyquist curves of the loops near -1, with the unit circle and the ``1/Ms`` disks.

    Parameters
    ----------
    loops : mapping of str to LoopResponse
        ``{design: loop response}``.
    title : str, optional
        Figure title.
    radius : float
        Half-width of the view around the origin (the critical point -1 in it).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not loops:
        raise ValueError("loops must hold at least one loop; got none")
    fig, ax = plt.subplots(figsize=(8.5, 6), layout="constrained")
    t = np.linspace(0, 2 * math.pi, 400)
    ax.plot(np.cos(t), np.sin(t), color="0.6", lw=0.8, label="|L| = 1")
    for k, (name, lp) in enumerate(loops.items()):
        color = f"C{k}"
        L = lp.loop
        ax.plot(L.real, L.imag, color=color, label=name)
        ax.plot(L.real, -L.imag, color=color, ls="--", lw=0.8)
        r = 1.0 / lp.margins.sensitivity_peak
        ax.plot(-1 + r * np.cos(t), r * np.sin(t), color=color, lw=0.6, ls=":",
                label=f"{name}: 1/Ms = {r:.3g}")
    ax.plot([-1.0], [0.0], "k+", ms=12, mew=2, label="-1")
    ax.set_xlim(-radius, radius)
    ax.set_ylim(-radius, radius)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.grid(True, alpha=0.3)
    # outside the axes: a legend inside would cover the curves near -1
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
    if title:
        ax.set_title(title)
    return fig
