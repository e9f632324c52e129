"""Whole-body vibration comfort after ISO 2631-1:1997.

The standard judges vibration by the frequency-weighted acceleration ``a_w(t)``:
the measured acceleration filtered by a weighting that models how sensitive a
seated, standing or recumbent person is at each frequency. ``Wk`` weights the
vertical (z) axis, ``Wd`` the horizontal (x, y) axes; the quarter car has only
the vertical axis, so the simulator's metrics use ``Wk``, and ``Wd`` is given
as the standard defines it for models with horizontal motion.

* :mod:`.weighting`: the weightings as exact analog transfer functions, their
  frequency response, and discrete filters checked against them;
* :mod:`.indicators`: weighted RMS, running RMS and MTVV, VDV, crest factor,
  the ratios that say when the basic method is insufficient, the comfort
  scale of Annex C, and the comfort keys of a simulation's metrics.

``docs/comfort.md`` gives the parameters, the discrete filter's error and the
references the tests check against.
"""

from __future__ import annotations

from .indicators import (
    COMFORT_METRIC_KEYS,
    COMFORT_SCALE,
    CREST_FACTOR_LIMIT,
    MTVV_RATIO_LIMIT,
    RUNNING_RMS_TIME,
    VDV_RATIO_LIMIT,
    ComfortMetrics,
    body_comfort_metrics,
    comfort_metrics,
    comfort_reactions,
    crest_factor,
    mtvv,
    running_rms,
    vibration_dose_value,
    weighted_comfort_metrics,
)
from .weighting import (
    DISCRETE_TOLERANCE,
    EVALUATION_BAND,
    MAX_STEP,
    MIN_STEP,
    WD,
    WEIGHTINGS,
    WK,
    DiscreteWeighting,
    WeightingParameters,
    discrete_weighting,
    weighted_acceleration,
    weighting_parameters,
    weighting_response,
    weighting_sections,
    weighting_transfer_function,
)

__all__ = [
    "WeightingParameters",
    "WK",
    "WD",
    "WEIGHTINGS",
    "weighting_parameters",
    "weighting_sections",
    "weighting_transfer_function",
    "weighting_response",
    "DiscreteWeighting",
    "discrete_weighting",
    "weighted_acceleration",
    "EVALUATION_BAND",
    "DISCRETE_TOLERANCE",
    "MAX_STEP",
    "MIN_STEP",
    "running_rms",
    "mtvv",
    "vibration_dose_value",
    "crest_factor",
    "ComfortMetrics",
    "weighted_comfort_metrics",
    "comfort_metrics",
    "body_comfort_metrics",
    "COMFORT_SCALE",
    "comfort_reactions",
    "RUNNING_RMS_TIME",
    "MTVV_RATIO_LIMIT",
    "VDV_RATIO_LIMIT",
    "CREST_FACTOR_LIMIT",
    "COMFORT_METRIC_KEYS",
]
