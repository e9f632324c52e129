"""All figures of suspension_ocp. The library never calls ``plt.show()``.

Functions return the matplotlib ``Figure`` they drew on, so notebooks show it
and scripts save it. Each module holds one family of figures:
:mod:`~suspension_ocp.plotting.time_domain` the time series, roads, metric bars,
speed sweeps, force steps, envelopes and Pareto fronts;
:mod:`~suspension_ocp.plotting.frequency` transmissibility, response PSDs and the
loop's Bode and Nyquist plots.
"""

from .frequency import (
    plot_loop_bode,
    plot_nyquist,
    plot_response_psd,
    plot_transmissibility,
)
from .time_domain import (
    DEFAULT_SIGNALS,
    plot_force_step,
    plot_force_velocity_envelope,
    plot_metric_bars,
    plot_pareto,
    plot_road,
    plot_speed_sweep,
    plot_time_series,
    save_figure,
)

__all__ = [
    "plot_pareto",
    "plot_time_series",
    "plot_road",
    "plot_metric_bars",
    "plot_speed_sweep",
    "save_figure",
    "DEFAULT_SIGNALS",
    "plot_force_step",
    "plot_force_velocity_envelope",
    "plot_transmissibility",
    "plot_response_psd",
    "plot_loop_bode",
    "plot_nyquist",
]
