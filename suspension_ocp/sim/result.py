"""The frozen, self-describing result of a simulation."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..comfort import body_comfort_metrics
from ..exceptions import SimulationError
from ..labels import is_saturation_flag, plain_labels, strip_unit
from ..metrics import suspension_metrics
from ..outputs import check_output_file

__all__ = ["SimulationResult"]

# Metadata keys compute_metrics reads: the limits the metrics are judged against.
_METRIC_METADATA = ("travel_limit_m", "static_wheel_load_N", "dt_s")


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Time series, labels, metrics and metadata of one closed-loop run.

    All series share ``time`` (s), the plant's integration grid; commands and
    controller aux signals are held (zero-order) between controller samples.

    Attributes
    ----------
    time : ndarray, shape (N,)
    states, outputs, commands, aux : ndarray, shape (N, n)
    road_height : ndarray, shape (N,)
        z_r (m) at ``time``.
    state_names, output_names, command_names, aux_names : tuple of str
    metrics : dict
        :meth:`compute_metrics` of the whole run, see
        :func:`suspension_ocp.metrics.suspension_metrics`.
    metadata : dict
        Plant, controller, parameters, road (with seed), step sizes, version.
    """

    time: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    commands: np.ndarray
    aux: np.ndarray
    road_height: np.ndarray
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    command_names: tuple[str, ...]
    aux_names: tuple[str, ...]
    metrics: Mapping[str, Any]
    metadata: Mapping[str, Any]

    _ARRAYS = ("time", "states", "outputs", "commands", "aux", "road_height")
    _NAMES = ("state_names", "output_names", "command_names", "aux_names")

    def __post_init__(self) -> None:
        for name in self._ARRAYS:
            value = getattr(self, name)
            # A read-only float array that owns its data (as simulate passes) is kept;
            # anything else is copied, so the caller's arrays cannot change the result.
            if isinstance(value, np.ndarray) and value.dtype == np.float64 \
                    and value.base is None and not value.flags.writeable:
                continue
            arr = np.array(value, dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def _groups(self) -> list[tuple[str, tuple[str, ...], np.ndarray]]:
        return [
            ("output", self.output_names, self.outputs),
            ("state", self.state_names, self.states),
            ("command", self.command_names, self.commands),
            ("aux", self.aux_names, self.aux),
        ]

    @property
    def labels(self) -> list[str]:
        """Every signal label, outputs first."""
        seen: list[str] = []
        for _, names, _ in self._groups():
            seen += [n for n in names if n not in seen]
        return seen + ["road_height [m]"]

    def signal(self, name: str) -> np.ndarray:
        """One signal by label (with or without unit): outputs, states, commands, aux, road.

        Parameters
        ----------
        name : str
            Signal label, e.g. ``"body_accel"`` or ``"body_accel [m/s^2]"``.

        Returns
        -------
        ndarray
            The series on :attr:`time`.
        """
        if strip_unit(name) == "road_height":
            return self.road_height
        found = self._locate(name)
        if found is None:
            raise SimulationError(
                f"unknown signal {name!r}; available: {', '.join(plain_labels(self.labels))}"
            )
        return found[0][:, found[1]]

    def _locate(self, name: str) -> tuple[np.ndarray, int] | None:
        """``(array, column)`` of the signal ``name`` (not the road), or None."""
        for _, names, data in self._groups():
            for i, label in enumerate(names):
                if name == label or name == strip_unit(label):
                    return data, i
        return None

    def _columns(self, names: tuple[str, ...]) -> dict[str, np.ndarray]:
        """Contiguous copies of the signals ``names`` that exist, by name.

        The columns of one array are gathered in one pass over its rows: a column
        of the C-ordered record is strided, and copying each alone reads the whole
        array once per column.
        """
        where: dict[int, tuple[np.ndarray, list[tuple[str, int]]]] = {}
        for name in names:
            found = self._locate(name)
            if found is not None:
                where.setdefault(id(found[0]), (found[0], []))[1].append((name, found[1]))
        out: dict[str, np.ndarray] = {}
        for data, cols in where.values():
            block = np.ascontiguousarray(data[:, [i for _, i in cols]].T)
            out.update((name, block[k]) for k, (name, _) in enumerate(cols))
        return out

    def has_signal(self, name: str) -> bool:
        """True if :meth:`signal` knows ``name``.

        Parameters
        ----------
        name : str
            Signal label, with or without unit.
        """
        try:
            self.signal(name)
        except SimulationError:
            return False
        return True

    def compute_metrics(self, window: tuple[float, float] | None = None) -> dict[str, Any]:
        """The metrics of the run, or of the samples ``t_start <= t < t_end`` of it.

        The one metrics path: :func:`~suspension_ocp.sim.simulate.simulate` fills
        :attr:`metrics` with ``compute_metrics()``. The travel limit, static wheel
        load and sample interval come from :attr:`metadata` (``travel_limit_m``,
        ``static_wheel_load_N``, ``output_dt_s`` or else ``dt_s``, written by
        ``simulate``). A controller
        without ``saturated [-]`` flags never saturates: its saturation
        fraction and time are 0. The peak bump-stop and end-stop forces are
        given when the plant has those outputs (results saved before the stops
        were modelled have not).

        The ISO 2631-1 comfort keys (``rms_weighted_body_accel``,
        ``vdv_body_accel``, ``mtvv_body_accel``, ``crest_factor_body_accel``,
        ``comfort_note``) come from
        :func:`~suspension_ocp.comfort.body_comfort_metrics`: Wk weighting over
        the whole run, evaluated on the window. A window shorter than 1 s or a
        step coarser than 3 ms gives ``None`` values and a note saying why.

        Parameters
        ----------
        window : (float, float), optional
            ``(t_start, t_end)`` in s, ``t_start < t_end``, half open; None
            (default) for the whole run.

        Returns
        -------
        dict
            See :func:`suspension_ocp.metrics.suspension_metrics` and
            :func:`suspension_ocp.comfort.body_comfort_metrics`.

        Raises
        ------
        SimulationError
            If ``window`` is not an increasing pair of finite times, holds no
            sample, or the metadata lacks one of the keys above.
        """
        missing = [k for k in _METRIC_METADATA if k not in self.metadata]
        if missing:
            raise SimulationError(
                f"compute_metrics needs metadata keys {', '.join(_METRIC_METADATA)} (written "
                f"by simulate); this result lacks {', '.join(missing)}: add them to metadata "
                "(dataclasses.replace) or rerun simulate"
            )
        mask = slice(None) if window is None else self._window_mask(window)
        m = self.metadata
        sat = self._saturation()
        force = ("total_actuator_force" if self.has_signal("total_actuator_force")
                 else "actuator_force")  # as actuator_force()
        col = self._columns(("body_accel", "suspension_deflection", "dynamic_tire_load",
                             force, "bump_stop_force", "end_stop_force"))
        for name in ("body_accel", "suspension_deflection", "dynamic_tire_load", force):
            if name not in col:
                self.signal(name)  # raises, naming the signals there are
        accel = col["body_accel"]
        stops = {k: col[k][mask] if k in col else None
                 for k in ("bump_stop_force", "end_stop_force")}
        # the interval of the samples kept (store_every plant steps; older results: dt_s)
        sample_dt = m.get("output_dt_s", m["dt_s"])
        return suspension_metrics(
            body_accel=accel[mask],
            suspension_deflection=col["suspension_deflection"][mask],
            dynamic_tire_load=col["dynamic_tire_load"][mask],
            travel_limit=m["travel_limit_m"],
            static_wheel_load=m["static_wheel_load_N"],
            actuator_force=col[force][mask],
            saturated=np.zeros(self.time.size)[mask] if sat is None else sat[mask],
            dt=sample_dt,
            **stops,
        ) | body_comfort_metrics(accel, sample_dt, select=mask)

    def _window_mask(self, window: Any) -> np.ndarray:
        """Boolean mask of the samples ``t_start <= t < t_end`` of ``window``."""
        fix = "pass window=(t_start, t_end) in s with t_start < t_end, or None for the run"
        try:
            t_start, t_end = (float(w) for w in window)
        except (TypeError, ValueError):
            raise SimulationError(f"window must be a pair of times; got {window!r}; {fix}"
                                  ) from None
        if not (np.isfinite(t_start) and np.isfinite(t_end) and t_start < t_end):
            raise SimulationError(
                f"window must be finite with t_start < t_end (s); got {window!r}; {fix}"
            )
        mask = (self.time >= t_start) & (self.time < t_end)
        if not mask.any():
            raise SimulationError(
                f"window [{t_start}, {t_end}) s holds no sample of a run over "
                f"[{self.time[0]}, {self.time[-1]}] s; {fix}"
            )
        return mask

    def actuator_force(self) -> np.ndarray:
        """Total actuator force (N): the cylinder's, static share included, if modelled."""
        if self.has_signal("total_actuator_force"):
            return self.signal("total_actuator_force")
        return self.signal("actuator_force")

    def _saturation(self) -> np.ndarray | None:
        """Max over the controller's ``saturated [-]`` flags (any block), or None."""
        cols = [i for i, n in enumerate(self.aux_names) if is_saturation_flag(n)]
        if not cols:
            return None
        return np.max(self.aux[:, cols], axis=1)

    def to_pandas(self) -> Any:
        """All signals as a ``pandas.DataFrame`` indexed by time (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                "to_pandas() needs pandas: pip install 'suspension_ocp[pandas]'"
            ) from exc
        cols = {label: self.signal(label) for label in self.labels}
        return pd.DataFrame(cols, index=pd.Index(self.time, name="time [s]"))

    def save(self, path: str | Path) -> Path:
        """Write arrays and metadata to one ``.npz`` file (metadata as JSON inside).

        Parameters
        ----------
        path : str or Path
            Destination ending in ``.npz``; a name without a suffix gets
            ``.npz`` appended (as :func:`numpy.savez` does). Missing parent
            folders are created.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        OutputError
            If ``path`` has another suffix (``out.txt`` is not silently written
            as ``out.npz``) or cannot be written.
        """
        path = check_output_file("path", path)
        if path.suffix == "":
            path = path.with_name(path.name + ".npz")
        path = check_output_file("path", path, suffixes=(".npz",))
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "metrics": dict(self.metrics),
            "metadata": dict(self.metadata),
            **{n: list(getattr(self, n)) for n in self._NAMES},
        }
        np.savez_compressed(
            path,
            **{n: getattr(self, n) for n in self._ARRAYS},
            meta_json=np.array(json.dumps(meta, default=_json_default)),
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`.

        Parameters
        ----------
        path : str or Path
            An ``.npz`` file from :meth:`save`.

        Returns
        -------
        SimulationResult
        """
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta_json"]))
            arrays = {n: data[n] for n in cls._ARRAYS}
        return cls(
            **arrays,
            **{n: tuple(meta[n]) for n in cls._NAMES},
            metrics=meta["metrics"],
            metadata=meta["metadata"],
        )

    def plot(self, signals: tuple[str, ...] | None = None, *, fig: Any = None) -> Any:
        """Time-series figure (see :func:`suspension_ocp.plotting.plot_time_series`).

        Parameters
        ----------
        signals : tuple of str, optional
            Signals, one panel each; default the paper's indicators and the force.
        fig : matplotlib Figure, optional
            Figure to draw on.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from ..plotting import plot_time_series

        return plot_time_series([self], signals=signals, fig=fig)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if dataclasses.is_dataclass(obj):
        return dataclasses.asdict(obj)
    return str(obj)
