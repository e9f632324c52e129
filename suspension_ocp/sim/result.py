"""The frozen, self-describing result of a simulation."""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import threading
from collections.abc import Iterator, Mapping, Sequence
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
# and the interval of the kept samples, read in place of dt_s where there is one
_METRIC_METADATA_OPTIONAL = ("output_dt_s",)


class _LazyMetrics(Mapping):
    """A read-only mapping that computes ``compute()`` on first access, once.

    It holds the computation, not the result it came from (no reference
    cycle keeps a record's arrays alive). Pickled or copied it becomes the
    plain dict it computed, so a result that crosses a process boundary
    carries its metrics and not the means to compute them.
    """

    __slots__ = ("_compute", "_value", "_lock")

    def __init__(self, compute: Any) -> None:
        self._compute = compute
        self._value: dict[str, Any] | None = None
        self._lock = threading.Lock()

    def _get(self) -> dict[str, Any]:
        value = self._value
        if value is None:
            with self._lock:  # two threads reading the metrics compute them once
                if self._value is None:
                    self._value = self._compute()
                    self._compute = None  # the source record is not needed any more
                value = self._value
        return value

    def __getitem__(self, key: str) -> Any:
        return self._get()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())

    def __contains__(self, key: object) -> bool:
        return key in self._get()

    def __eq__(self, other: object) -> bool:
        if isinstance(other, _LazyMetrics):
            other = other._get()
        if not isinstance(other, Mapping):
            return NotImplemented
        return self._get() == (other if isinstance(other, dict) else dict(other.items()))

    __hash__ = None  # type: ignore[assignment]  # a mapping, as unhashable as a dict

    def __repr__(self) -> str:
        return repr(self._get())

    def __reduce__(self) -> tuple[Any, ...]:
        return (dict, (self._get(),))


@functools.lru_cache(maxsize=64)
def _label_index(groups: tuple[tuple[str, ...], ...]) -> dict[str, tuple[int, int]]:
    """``{label or unit-stripped label: (group, column)}`` of ``groups``' labels.

    The first match in the groups' order (outputs, states, commands, aux), as a
    search label by label would find it; keyed by the labels themselves, so
    results with other labels cannot share an entry.
    """
    index: dict[str, tuple[int, int]] = {}
    for g, names in enumerate(groups):
        for i, label in enumerate(names):
            index.setdefault(label, (g, i))
            index.setdefault(strip_unit(label), (g, i))
    return index


@functools.lru_cache(maxsize=64)
def _saturation_columns(aux_names: tuple[str, ...]) -> tuple[int, ...]:
    """The columns of the saturation flags among ``aux_names``."""
    return tuple(i for i, n in enumerate(aux_names) if is_saturation_flag(n))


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
    metrics : Mapping
        :meth:`compute_metrics` of the whole run, see
        :func:`suspension_ocp.metrics.suspension_metrics`. Built with
        ``metrics=None`` (as :func:`~suspension_ocp.sim.simulate.simulate`
        builds it) the result computes them on first access, once, from its
        series and metadata as they were when it was built: a read-only
        mapping equal to that dict, which pickles and copies as the plain dict.
        A mapping given is kept as it is.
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
    metrics: Mapping[str, Any] | None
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
        if self.metrics is None:
            # The source is a shallow copy of this result with a snapshot of the metadata
            # compute_metrics reads: later edits of the metadata dict (simulate_batch adds
            # its index) cannot change the metrics, and the mapping does not hold the
            # result itself, so the result is freed as soon as nobody holds it.
            source = copy.copy(self)
            object.__setattr__(source, "metadata", {
                k: self.metadata[k] for k in _METRIC_METADATA + _METRIC_METADATA_OPTIONAL
                if k in self.metadata})
            object.__setattr__(self, "metrics", _LazyMetrics(source.compute_metrics))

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
        """``(array, column)`` of the signal ``name`` (not the road), or None.

        The first label equal to ``name`` with or without its unit, outputs
        first; the label index is built once per set of labels.
        """
        groups = (tuple(self.output_names), tuple(self.state_names),
                  tuple(self.command_names), tuple(self.aux_names))
        try:
            found = _label_index(groups).get(name)
        except TypeError:  # an unhashable name (or label) is no label of the result
            return None
        if found is None:
            return None
        return (self.outputs, self.states, self.commands, self.aux)[found[0]], found[1]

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

    def signals(self, names: Sequence[str], rows: Any = None) -> dict[str, np.ndarray]:
        """Several signals at once, as contiguous copies, by label.

        :meth:`signal` gives a view of one column of the record, whose samples
        are strided in memory; this copies the columns of one array together,
        streaming the record once, which is faster than copying each column
        alone as soon as there are a few.

        Parameters
        ----------
        names : sequence of str
            Signal labels, with or without unit (outputs, states, commands, aux,
            ``road_height``).
        rows : slice or array_like of bool, optional
            The samples to copy (default all), e.g. ``result.time >= 2.0``.

        Returns
        -------
        dict
            ``{name: ndarray}`` in the order of ``names``: the samples ``rows``
            of each signal, equal to ``result.signal(name)[rows]``.

        Raises
        ------
        SimulationError
            For an unknown signal, naming the signals there are.
        """
        rows = slice(None) if rows is None else rows
        if isinstance(rows, np.ndarray) and rows.dtype == bool and rows.shape == self.time.shape:
            rows = _as_rows(rows) if rows.any() else rows
        wanted: dict[str, tuple[np.ndarray, int]] = {}
        for name in names:
            found = self._locate(name)
            if found is None or strip_unit(name) == "road_height":  # as signal() reads them
                found = (self.signal(name).reshape(-1, 1), 0)  # or raises, naming the signals
            wanted[name] = found
        return _gather(wanted, rows)

    def compute_metrics(self, window: tuple[float, float] | None = None) -> dict[str, Any]:
        """The metrics of the run, or of the samples ``t_start <= t < t_end`` of it.

        The one metrics path: the result of
        :func:`~suspension_ocp.sim.simulate.simulate` computes its
        :attr:`metrics` with ``compute_metrics()`` when they are first read. The
        travel limit, static wheel load and sample interval come from
        :attr:`metadata` (``travel_limit_m``, ``static_wheel_load_N``,
        ``output_dt_s`` or else ``dt_s``, written by ``simulate``). A controller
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
        rows = slice(None) if window is None else _as_rows(self._window_mask(window))
        m = self.metadata
        force = ("total_actuator_force" if self.has_signal("total_actuator_force")
                 else "actuator_force")  # as actuator_force()
        for name in ("body_accel", "suspension_deflection", "dynamic_tire_load", force):
            if self._locate(name) is None:
                self.signal(name)  # raises, naming the signals there are
        # One pass over the outputs for the window's series, one copy of the body
        # acceleration: the comfort weighting runs from the start of the run.
        names = ("body_accel", "suspension_deflection", "dynamic_tire_load", force,
                 "bump_stop_force", "end_stop_force")
        where = {n: self._locate(n) for n in names}
        col = _gather({n: w for n, w in where.items() if w is not None}, rows,
                      whole=("body_accel",))
        accel = col["body_accel"]
        sat = self._saturation(rows)
        # the interval of the samples kept (store_every plant steps; older results: dt_s)
        sample_dt = m.get("output_dt_s", m["dt_s"])
        return suspension_metrics(
            body_accel=accel[rows],
            suspension_deflection=col["suspension_deflection"],
            dynamic_tire_load=col["dynamic_tire_load"],
            travel_limit=m["travel_limit_m"],
            static_wheel_load=m["static_wheel_load_N"],
            actuator_force=col[force],
            saturated=np.zeros(self.time[rows].size) if sat is None else sat,
            dt=sample_dt,
            bump_stop_force=col.get("bump_stop_force"),
            end_stop_force=col.get("end_stop_force"),
        ) | body_comfort_metrics(accel, sample_dt, select=rows)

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

    def _saturation(self, rows: Any = slice(None)) -> np.ndarray | None:
        """Max over the controller's ``saturated [-]`` flags (any block) at ``rows``, or None."""
        try:
            cols = _saturation_columns(tuple(self.aux_names))
        except TypeError:  # unhashable labels: found for this call
            cols = _saturation_columns.__wrapped__(tuple(self.aux_names))
        if not cols:
            return None
        flags = list(_gather({str(j): (self.aux, j) for j in cols}, rows).values())
        # maximum, like max over the columns, is exact and propagates NaN
        out = flags[0]
        for f in flags[1:]:
            np.maximum(out, f, out=out)
        return out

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


_SLAB_ROWS = 8192
"""Rows of the record copied per slab by :func:`_gather`: 8192 rows of 18 outputs are
1.2 MB, which stay in a core's cache while each wanted column is copied out of them."""


def _gather(wanted: Mapping[str, tuple[np.ndarray, int]], rows: Any,
            whole: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Contiguous copies of the columns ``wanted`` (name -> (array, column)) at ``rows``.

    The names in ``whole`` are copied over all rows instead. A column of the
    C-ordered record is strided: copied alone, it streams the whole array from
    memory once per column. For a run of rows (a slice), the columns of one
    array are copied slab by slab, so the array is streamed once. Other
    ``rows`` (a mask) are fancy-indexed column by column. The values are the
    samples themselves: nothing is computed.
    """
    if not (isinstance(rows, slice) and rows.step in (None, 1)):
        return {name: np.ascontiguousarray(data[slice(None) if name in whole else rows, j])
                for name, (data, j) in wanted.items()}
    by_array: dict[int, tuple[np.ndarray, list[tuple[str, int, int, int]]]] = {}
    for name, (data, j) in wanted.items():
        start, stop, _ = (slice(None) if name in whole else rows).indices(data.shape[0])
        by_array.setdefault(id(data), (data, []))[1].append((name, j, start, max(start, stop)))
    out: dict[str, np.ndarray] = {}
    for data, cols in by_array.values():
        blocks = {name: np.empty(stop - start) for name, _, start, stop in cols}
        lo, hi = min(c[2] for c in cols), max(c[3] for c in cols)
        for c0 in range(lo, hi, _SLAB_ROWS):
            c1 = min(c0 + _SLAB_ROWS, hi)
            slab = data[c0:c1]
            for name, j, start, stop in cols:
                a, b = max(c0, start), min(c1, stop)
                if a < b:
                    blocks[name][a - start:b - start] = slab[a - c0:b - c0, j]
        out.update(blocks)
    return {name: out[name] for name in wanted}


def _as_rows(mask: np.ndarray) -> slice | np.ndarray:
    """``mask`` as a slice when its samples are one run (a window of increasing times).

    A slice selects a view, not a copy; the same samples in the same order.
    """
    idx = np.flatnonzero(mask)
    first, last = int(idx[0]), int(idx[-1])
    return slice(first, last + 1) if last - first + 1 == idx.size else mask


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if dataclasses.is_dataclass(obj):
        return dataclasses.asdict(obj)
    return str(obj)
