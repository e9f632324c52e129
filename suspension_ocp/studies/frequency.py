"""Frequency analysis of named designs: transmissibility, response PSD, RMS and loops.

:func:`frequency_study` takes designs built by
:func:`~suspension_ocp.studies.designs.build_design` (passive, LQR, LQG, FPL,
for any vehicle) and evaluates, on one frequency grid:

* the transmissibility from the road height to the body acceleration, the
  suspension deflection and the dynamic tire load, from each design's linear
  closed loop (``Design.closed_loop("velocity")``: the plant linearised at its
  equilibrium, the controller at its operating point, joined with the
  simulator's timing, so a sampled loop is discrete at the controller's period
  and a multi-rate one is read at its frame's first tick);
* the response PSDs on the ISO 8608 road of the study and their RMS over the
  grid's band (:func:`~suspension_ocp.synthesis.frequency.spectral_rms`);
* for each active design, the loop broken at the force command of the
  ideal-force quarter car (``Design.margin_plant`` and
  ``Design.margin_controller``, where ``suspension-ocp margins`` evaluates
  them), with its margins;
* the quarter car's invariant points.

:meth:`FrequencyStudy.write` writes CSV files (and, with ``figures=True``, the
PNG figures of :mod:`~suspension_ocp.plotting.frequency`) into a folder.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import SuspensionOCPError
from ..labels import strip_unit, unit_of
from ..params import VehicleParams
from ..road import road_roughness
from ..synthesis.frequency import (
    FrequencyResponse,
    InvariantPoint,
    LoopResponse,
    frequency_grid,
    invariant_points,
    loop_response,
    response_psd,
    road_transmissibility,
    spectral_rms,
    weighted_spectral_rms,
)

__all__ = ["DesignFrequency", "FrequencyStudy", "design_frequency", "frequency_study",
           "FREQUENCY_WRITER", "FREQUENCY_FILES"]

FREQUENCY_WRITER = "suspension-ocp frequency"
"""Marker of a folder written by ``suspension-ocp frequency --out DIR``."""

FREQUENCY_FILES = {
    "transmissibility.csv": "magnitude and phase from the road height, per design and output",
    "psd.csv": "response PSD on the study's road, per design and output",
    "rms.csv": "RMS over the grid's band, from the PSD (and the ISO 2631-1 Wk-weighted "
               "body acceleration)",
    "loop.csv": "L, |S| of each active design's loop at the force command",
    "margins.csv": "margins of each active design's loop",
    "invariant_points.csv": "the quarter car's invariant points",
}
"""The CSV files :meth:`FrequencyStudy.write` writes, with what each holds."""


@dataclasses.dataclass(frozen=True)
class DesignFrequency:
    """The frequency analysis of one design.

    Attributes
    ----------
    name : str
        Design name.
    transmissibility : FrequencyResponse
        From the road height (per m) to the outputs of
        :data:`~suspension_ocp.synthesis.frequency.TRANSMISSIBILITY_OUTPUTS`
        (labels without a tick prefix).
    psd : dict of str to ndarray
        One-sided PSD of each output on the study's road ((unit)^2/Hz).
    rms : dict of str to float
        RMS of each output over the grid's band (its unit).
    weighted_rms_body_accel : float
        ISO 2631-1 Wk-weighted RMS of the body acceleration (m/s^2) from its PSD
        (:func:`~suspension_ocp.synthesis.frequency.weighted_spectral_rms`).
    loop : LoopResponse or None
        The loop at the force command (None for the passive design).
    period : float or None
        Sampling period (s) of the closed loop; None for a continuous one.
    """

    name: str
    transmissibility: FrequencyResponse
    psd: dict[str, np.ndarray]
    rms: dict[str, float]
    weighted_rms_body_accel: float
    loop: LoopResponse | None
    period: float | None


def _untick(fr: FrequencyResponse) -> FrequencyResponse:
    names = tuple(n[len("tick0."):] if n.startswith("tick0.") else n for n in fr.output_names)
    return dataclasses.replace(fr, output_names=names)


def design_frequency(design: Any, omega: Any, *, road_class: str, speed: float) -> DesignFrequency:
    """The frequency analysis of one design (module notes).

    Parameters
    ----------
    design : Design
        From :func:`~suspension_ocp.studies.designs.build_design`.
    omega : array_like
        Angular frequencies (rad/s), > 0, below the Nyquist frequency of the
        design's sampled loop.
    road_class : str
        ISO 8608 class of the PSD's road, ``"A"`` .. ``"H"``.
    speed : float
        Vehicle speed (m/s) on that road.

    Returns
    -------
    DesignFrequency
    """
    if not hasattr(design, "closed_loop") or not hasattr(design, "margin_plant"):
        raise SuspensionOCPError(
            f"design must be a Design (build_design(...)); got {type(design).__name__}")
    loop_sys = design.closed_loop("velocity")
    tr = _untick(road_transmissibility(loop_sys, omega))
    psd = response_psd(tr, road_class, speed)
    rms = {name: spectral_rms(p, tr.frequency_hz) for name, p in psd.items()}
    weighted = weighted_spectral_rms(psd["body_accel [m/s^2]"], tr.frequency_hz)
    loop = None
    if design.margin_plant is not None and design.margin_controller is not None:
        loop = loop_response(design.margin_plant, design.margin_controller.linearize(),
                             tr.omega)
    return DesignFrequency(design.name, tr, psd, rms, weighted, loop, loop_sys.period)


@dataclasses.dataclass(frozen=True)
class FrequencyStudy:
    """Frequency analysis of several designs on one grid and one road.

    Attributes
    ----------
    designs : dict of str to DesignFrequency
        By design name, in the order given.
    invariant_points : tuple of InvariantPoint
        Of the vehicle (exact only without tire damping).
    vehicle : VehicleParams
    road_class : str
        ISO 8608 class of the PSD's road.
    speed : float
        Speed on it (m/s).
    omega : ndarray
        The grid (rad/s).
    """

    designs: dict[str, DesignFrequency]
    invariant_points: tuple[InvariantPoint, ...]
    vehicle: VehicleParams
    road_class: str
    speed: float
    omega: np.ndarray

    @property
    def frequency_hz(self) -> np.ndarray:
        """The grid in Hz."""
        return self.omega / (2.0 * math.pi)

    @property
    def road_label(self) -> str:
        """``"ISO 8608 class C road at 10 m/s"``: the road of the PSDs, for titles."""
        return f"ISO 8608 class {self.road_class} road at {self.speed:g} m/s"

    def write(self, out_dir: str | Path, *, figures: bool = True) -> list[Path]:
        """Write :data:`FREQUENCY_FILES` (and the figures) into ``out_dir``.

        The files are written in place; the CLI wraps the call in
        :func:`~suspension_ocp.outputs.atomic_directory`.

        Parameters
        ----------
        out_dir : str or Path
            Folder (created).
        figures : bool
            Also write ``transmissibility.png``, ``psd.png`` and, with an
            active design, ``loop_bode.png`` and ``loop_nyquist.png``.

        Returns
        -------
        list of Path
            The files written.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = [self._write_transmissibility(out / "transmissibility.csv"),
                   self._write_psd(out / "psd.csv"), self._write_rms(out / "rms.csv")]
        loops = {n: d.loop for n, d in self.designs.items() if d.loop is not None}
        written += [self._write_loops(out / "loop.csv", loops),
                    self._write_margins(out / "margins.csv", loops),
                    self._write_invariants(out / "invariant_points.csv")]
        if figures:
            written += self._write_figures(out, loops)
        return written

    # -- CSV
    def _rows(self, path: Path, header: Sequence[str], rows: Any) -> Path:
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(rows)
        return path

    def _write_transmissibility(self, path: Path) -> Path:
        header, cols = ["frequency [Hz]"], [self.frequency_hz]
        for name, d in self.designs.items():
            tr = d.transmissibility
            for out in tr.output_names:
                unit = tr.unit(out)
                header += [f"{name}.{strip_unit(out)}_magnitude [{unit}]",
                           f"{name}.{strip_unit(out)}_phase [deg]"]
                cols += [tr.magnitude(out), tr.phase_deg(out)]
        return self._rows(path, header, np.column_stack(cols).tolist())

    def _write_psd(self, path: Path) -> Path:
        header, cols = ["frequency [Hz]"], [self.frequency_hz]
        for name, d in self.designs.items():
            for out, p in d.psd.items():
                header.append(f"{name}.{strip_unit(out)}_psd [({unit_of(out)})^2/Hz]")
                cols.append(p)
        return self._rows(path, header, np.column_stack(cols).tolist())

    def _write_rms(self, path: Path) -> Path:
        f = self.frequency_hz
        rows = []
        for name, d in self.designs.items():
            values = [(strip_unit(o), unit_of(o), v) for o, v in d.rms.items()]
            values.append(("body_accel_wk_weighted", "m/s^2", d.weighted_rms_body_accel))
            rows += [[name, out, unit, value, self.road_class, self.speed, f[0], f[-1]]
                     for out, unit, value in values]
        return self._rows(path, ["design", "output", "unit", "rms", "road_class",
                                 "speed [m/s]", "band_low [Hz]", "band_high [Hz]"], rows)

    def _write_loops(self, path: Path, loops: Mapping[str, LoopResponse]) -> Path:
        header, cols = ["frequency [Hz]"], [self.frequency_hz]
        for name, lp in loops.items():
            header += [f"{name}.L_magnitude [dB]", f"{name}.L_phase [deg]",
                       f"{name}.L_real [-]", f"{name}.L_imag [-]", f"{name}.S_magnitude [dB]"]
            cols += [20 * np.log10(np.abs(lp.loop)), np.degrees(np.unwrap(np.angle(lp.loop))),
                     lp.loop.real, lp.loop.imag, 20 * np.log10(np.abs(lp.sensitivity))]
        return self._rows(path, header, np.column_stack(cols).tolist())

    def _write_margins(self, path: Path, loops: Mapping[str, LoopResponse]) -> Path:
        keys = ("gain_margin_upper_db", "gain_margin_lower_db", "phase_margin_deg",
                "delay_margin_ms", "sensitivity_peak", "disk_margin",
                "gain_crossover_frequency", "upper_gain_frequency", "closed_loop_stable")
        rows = [[name] + [getattr(lp.margins, k) for k in keys] for name, lp in loops.items()]
        header = ["design"] + [k + (" [rad/s]" if k.endswith("frequency") else "")
                               for k in keys]
        return self._rows(path, header, rows)

    def _write_invariants(self, path: Path) -> Path:
        rows = [[strip_unit(p.output), p.frequency_hz, p.omega, p.magnitude,
                 f"({unit_of(p.output)})/m", p.exact, p.formula]
                for p in self.invariant_points]
        return self._rows(path, ["output", "frequency [Hz]", "omega [rad/s]", "magnitude",
                                 "unit", "exact", "formula"], rows)

    def _write_figures(self, out: Path, loops: Mapping[str, LoopResponse]) -> list[Path]:
        from ..plotting import (
            plot_loop_bode,
            plot_nyquist,
            plot_response_psd,
            plot_transmissibility,
            save_figure,
        )

        tr = {n: d.transmissibility for n, d in self.designs.items()}
        paths = [
            save_figure(plot_transmissibility(
                tr, invariant_points=self.invariant_points,
                title=f"Transmissibility from the road height ({self._vehicle_note()})"),
                out / "transmissibility.png"),
            save_figure(plot_response_psd(
                {n: d.psd for n, d in self.designs.items()}, self.frequency_hz,
                rms={n: d.rms for n, d in self.designs.items()},
                title=f"Response PSD on the {self.road_label}"), out / "psd.png"),
        ]
        if loops:
            paths += [
                save_figure(plot_loop_bode(loops, title="Loop at the force command "
                                                        "(ideal-force quarter car)"),
                            out / "loop_bode.png"),
                save_figure(plot_nyquist(loops, title="Nyquist plot of the loop at the force "
                                                      "command"), out / "loop_nyquist.png"),
            ]
        return paths

    def _vehicle_note(self) -> str:
        v = self.vehicle
        return f"m_s {v.sprung_mass:g} kg, m_u {v.unsprung_mass:g} kg, k_t {v.tire_stiffness:g} N/m"


def frequency_study(
    designs: Sequence[Any],
    *,
    road_class: str = "C",
    speed: float = 10.0,
    omega: Any = None,
) -> FrequencyStudy:
    """Frequency analysis of several designs of one vehicle (module notes).

    Parameters
    ----------
    designs : sequence of Design
        From :func:`~suspension_ocp.studies.designs.build_design`, all for one
        vehicle (their ``spec.vehicle``), distinct names.
    road_class : str
        ISO 8608 class of the PSD's road (``"A"`` .. ``"H"``, or ``"iso-c"``).
    speed : float
        Vehicle speed on it (m/s), > 0.
    omega : array_like, optional
        Angular frequencies (rad/s); default
        :func:`~suspension_ocp.synthesis.frequency.frequency_grid`, 0.1 .. 100 Hz.

    Returns
    -------
    FrequencyStudy
    """
    designs = list(designs)
    if not designs:
        raise SuspensionOCPError("designs must hold at least one Design; got none")
    names = [d.name for d in designs]
    if len(set(names)) != len(names):
        raise SuspensionOCPError(f"designs must have distinct names; got {names}")
    vehicles = {d.spec.vehicle for d in designs if d.spec is not None}
    if len(vehicles) != 1:
        raise SuspensionOCPError(
            f"designs must share one vehicle (Design.spec.vehicle); got {len(vehicles)}")
    road_roughness(road_class)  # a bad class fails here, before any work
    key = road_class.strip().upper().removeprefix("ISO-")
    w = frequency_grid() if omega is None else omega
    results = {d.name: design_frequency(d, w, road_class=key, speed=speed) for d in designs}
    vehicle = vehicles.pop()
    first = next(iter(results.values()))
    return FrequencyStudy(results, invariant_points(vehicle), vehicle, key, float(speed),
                          first.transmissibility.omega)
