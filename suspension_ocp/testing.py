"""Helpers for users' own test suites (pytest or plain ``unittest``).

``assert_margins`` turns the stability-margin requirements of a design into
one assertion, so a CI job fails with a message naming every violated margin::

    from suspension_ocp.testing import assert_margins

    def test_my_design_is_robust():
        design = h2_state_feedback(sys, roughness="C", speed=10.0)
        assert_margins(design, min_gain_margin_db=6, min_phase_margin_deg=45)
"""

from __future__ import annotations

from typing import Any

from .control.base import Controller
from .exceptions import SuspensionOCPError
from .studies.designs import Design
from .studies.hydraulic_loop import design_hydraulic_margins
from .synthesis.margins import Margins, MarginTable, loop_margins, margin_check

__all__ = ["assert_margins"]


def assert_margins(
    design_or_margins: Any,
    *,
    min_gain_margin_db: float | None = 6.0,
    min_phase_margin_deg: float | None = 45.0,
    min_delay_margin_ms: float | None = 5.0,
    max_sensitivity_peak: float | None = None,
    period: float | None = None,
    loop: str = "outer",
) -> None:
    """Raise ``AssertionError`` listing every margin below its requirement.

    Parameters
    ----------
    design_or_margins : Margins, MarginTable, tuple or design
        * :class:`~suspension_ocp.synthesis.margins.Margins` (from
          :func:`loop_margins`), checked as is;
        * a :class:`MarginTable` (from :func:`robust_margins`): every row is
          checked and the messages name the operating point;
        * a :class:`~suspension_ocp.studies.designs.Design` (its outer loop,
          the controller linearised at its operating point);
        * a ``(plant, controller)`` tuple, passed to :func:`loop_margins`
          (a :class:`~suspension_ocp.control.base.Controller` is linearised
          at its operating point first);
        * a design with attributes ``system`` and ``K`` (e.g. an
          :class:`~suspension_ocp.synthesis.h2.H2Design`), ``u = -K x``.
    min_gain_margin_db : float or None
        Required gain margin both ways (dB); default 6 dB (a factor 2 up and
        down). ``None`` skips the check.
    min_phase_margin_deg : float or None
        Required phase margin (deg); default 45.
    min_delay_margin_ms : float or None
        Required delay margin (ms); default 5 ms (a few samples of a 1 kHz loop).
    max_sensitivity_peak : float or None
        Largest acceptable ``Ms``; default: not checked.
    period : float or None
        Sampling period (s) used when the margins are computed here.
    loop : str
        For a ``Design``: ``"outer"`` (default) its outer controller on the
        ideal-force car, broken at the force command; ``"hydraulic"`` the
        design on the hydraulic car, broken at the spool command and at the
        force demand
        (:func:`~suspension_ocp.studies.hydraulic_loop.design_hydraulic_margins`),
        every break checked.

    Raises
    ------
    AssertionError
        With one line per violated margin.
    """
    requirements = dict(
        min_gain_margin_db=min_gain_margin_db,
        min_phase_margin_deg=min_phase_margin_deg,
        min_delay_margin_ms=min_delay_margin_ms,
        max_sensitivity_peak=max_sensitivity_peak,
    )
    if isinstance(design_or_margins, MarginTable):
        problems = []
        for row in design_or_margins.rows:
            for msg in margin_check(row.margins, **requirements):
                problems.append(
                    f"sprung mass {row.sprung_mass:g} kg (x{row.sprung_mass_factor:g}), "
                    f"{row.speed:g} m/s: {msg}"
                )
    elif loop not in ("outer", "hydraulic"):
        raise SuspensionOCPError(f"loop must be 'outer' or 'hydraulic'; got {loop!r}")
    elif loop == "hydraulic":
        if not isinstance(design_or_margins, Design):
            raise SuspensionOCPError(
                "loop='hydraulic' needs a Design on the hydraulic plant (build_design(name)); "
                f"got {type(design_or_margins).__name__}"
            )
        problems = [f"{where}: {msg}"
                    for where, m in design_hydraulic_margins(design_or_margins)
                    for msg in margin_check(m, **requirements)]
    else:
        problems = margin_check(_margins_of(design_or_margins, period), **requirements)
    if problems:
        raise AssertionError("stability margins violated:\n  " + "\n  ".join(problems))


def _margins_of(obj: Any, period: float | None) -> Margins:
    if isinstance(obj, Margins):
        return obj
    if isinstance(obj, tuple) and len(obj) == 2:
        plant, controller = obj
        if isinstance(controller, Controller):
            controller = controller.linearize()
        return loop_margins(plant, controller, period=period)
    if isinstance(obj, Design):
        if obj.margin_plant is None or obj.margin_controller is None:
            raise SuspensionOCPError(f"design {obj.name!r} has no loop to check (passive)")
        return loop_margins(obj.margin_plant, obj.margin_controller.linearize(),
                            loop="force command of the ideal-force quarter car")
    if hasattr(obj, "system") and hasattr(obj, "K"):
        return loop_margins(obj.system, obj.K, period=period)
    raise SuspensionOCPError(
        "design_or_margins must be Margins, a MarginTable, a Design, a (plant, controller) "
        f"tuple or a synthesis result with .system and .K; got {type(obj).__name__}"
    )
