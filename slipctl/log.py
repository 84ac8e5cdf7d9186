"""`GaitLog`: the one time-series record that simulations produce and that plots, exports
and the viewer read. Controllers never draw; they fill a log.

A log is a time vector ``time`` [s] plus named channels. Each channel has a unit and, for
vector channels, column labels (e.g. the joint names of ``q``). Discrete events (touchdown,
lift-off, phase switches, falls) are kept separately as dictionaries with a time ``t`` [s]
and a ``kind``. ``meta`` holds JSON-serialisable run information (parameters, versions).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ParameterError


@dataclass(frozen=True)
class Channel:
    """Description of one logged signal.

    Attributes:
        name: Channel name (``snake_case``; e.g. ``"grf_left"``).
        unit: Physical unit, e.g. ``"N"``, ``"m"``, ``"rad"``; ``"mixed"`` for a vector
            whose columns have different units (then ``labels`` should say which).
        labels: Column names for vector channels, ``None`` for scalar channels.
        description: One line, free text.
    """

    name: str
    unit: str
    labels: tuple[str, ...] | None = None
    description: str = ""


@dataclass
class GaitLog:
    """Named time series with units, events and run metadata.

    Attributes:
        time: Sample times [s], shape ``(n,)``, non-decreasing.
        data: Channel name -> array of shape ``(n,)`` or ``(n, k)``.
        channels: Channel name -> :class:`Channel`.
        events: List of ``{"t": float, "kind": str, ...}``.
        meta: JSON-serialisable run information.
    """

    time: np.ndarray
    data: dict[str, np.ndarray] = field(default_factory=dict)
    channels: dict[str, Channel] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float)
        n = self.time.shape[0]
        for name, arr in self.data.items():
            if np.asarray(arr).shape[:1] != (n,):
                raise ParameterError(
                    f"data[{name!r}]", f"<shape {np.shape(arr)}>", f"{n} rows (one per sample)"
                )
            if name not in self.channels:
                raise ParameterError("channels", name, "a Channel for every data entry")

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def __contains__(self, name: str) -> bool:
        return name in self.data

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[name]
        except KeyError:
            raise ParameterError("channel", name, f"one of {sorted(self.data)}") from None

    @property
    def names(self) -> list[str]:
        """Channel names, in insertion order."""
        return list(self.data)

    def unit(self, name: str) -> str:
        """Unit of channel ``name``."""
        self[name]
        return self.channels[name].unit

    def labels(self, name: str) -> tuple[str, ...] | None:
        """Column labels of a vector channel (``None`` for a scalar channel)."""
        self[name]
        return self.channels[name].labels

    def column(self, name: str, label: str) -> np.ndarray:
        """One column of a vector channel, selected by its label."""
        labels = self.labels(name) or ()
        if label not in labels:
            raise ParameterError(f"{name} label", label, f"one of {list(labels)}")
        return self[name][:, labels.index(label)]

    @property
    def duration(self) -> float:
        """Time span covered by the log [s]."""
        return float(self.time[-1] - self.time[0]) if len(self) else 0.0

    def events_of(self, kind: str) -> list[dict[str, Any]]:
        """Events whose ``kind`` equals ``kind``, in time order."""
        return [e for e in self.events if e.get("kind") == kind]

    def slice(self, t0: float, t1: float) -> GaitLog:
        """A copy restricted to ``t0 <= time <= t1`` [s] (events likewise)."""
        mask = (self.time >= t0) & (self.time <= t1)
        return GaitLog(
            time=self.time[mask].copy(),
            data={k: v[mask].copy() for k, v in self.data.items()},
            channels=dict(self.channels),
            events=[dict(e) for e in self.events if t0 <= e["t"] <= t1],
            meta=copy.deepcopy(self.meta),
        )

    def equals(self, other: GaitLog, rtol: float = 0.0, atol: float = 0.0) -> bool:
        """True when both logs hold the same channels, units, labels and (close) values."""
        if self.names != other.names or len(self) != len(other):
            return False
        if not np.allclose(self.time, other.time, rtol=rtol, atol=atol):
            return False
        for k in self.names:
            a, b = self.channels[k], other.channels[k]
            if (a.unit, a.labels) != (b.unit, b.labels):
                return False
            if not np.allclose(self.data[k], other.data[k], rtol=rtol, atol=atol, equal_nan=True):
                return False
        return True


class LogRecorder:
    """Accumulates samples during a simulation, then freezes them into a :class:`GaitLog`.

    Declare each channel once (:meth:`declare`), then call :meth:`record` once per sample
    with a value for every declared channel. Samples are written into preallocated float64
    buffers (the capacity doubles when full), so a sample costs one array write per channel.
    """

    _CAPACITY0 = 256

    def __init__(self) -> None:
        self._channels: dict[str, Channel] = {}
        self._buf: dict[str, np.ndarray] = {}
        self._time = np.empty(0)
        self._n = 0
        self.events: list[dict[str, Any]] = []

    def declare(
        self,
        name: str,
        unit: str,
        labels: tuple[str, ...] | list[str] | None = None,
        description: str = "",
    ) -> None:
        """Declare a channel (before the first :meth:`record`)."""
        if self._n or self._buf:
            raise ParameterError("declare", name, "channels declared before the first sample")
        self._channels[name] = Channel(
            name, unit, tuple(labels) if labels is not None else None, description
        )

    def _allocate(self, values: dict[str, Any]) -> None:
        """Buffers shaped like the first sample's values."""
        cap = self._CAPACITY0
        for k, v in values.items():
            shape = np.shape(v)
            labels = self._channels[k].labels
            if labels is not None and shape != (len(labels),):
                raise ParameterError(k, v, f"{len(labels)} values ({', '.join(labels)})")
            if labels is None and shape != ():
                raise ParameterError(k, v, "a scalar")
            self._buf[k] = np.empty((cap, *shape))
        self._time = np.empty(cap)

    def _grow(self) -> None:
        cap = 2 * self._time.shape[0]
        for k, b in self._buf.items():
            nb = np.empty((cap, *b.shape[1:]))
            nb[: b.shape[0]] = b
            self._buf[k] = nb
        nt = np.empty(cap)
        nt[: self._n] = self._time[: self._n]
        self._time = nt

    def record(self, t: float, **values: Any) -> None:
        """Append one sample at time ``t`` [s]; ``values`` must cover every declared channel
        (scalars for unlabelled channels, one value per label otherwise)."""
        if values.keys() != self._channels.keys():
            missing = sorted(set(self._channels) - set(values))
            extra = sorted(set(values) - set(self._channels))
            raise ParameterError(
                "record", f"missing={missing} extra={extra}", "exactly the declared channels"
            )
        if not self._buf:
            self._allocate(values)
        i = self._n
        if i == self._time.shape[0]:
            self._grow()
        buf = self._buf
        for k, v in values.items():
            row = buf[k]
            if row.ndim > 1 and type(v) in (float, int):  # would broadcast into the row
                raise ParameterError(k, v, f"{row.shape[1]} values, not a scalar")
            try:
                row[i] = v
            except (ValueError, TypeError) as exc:
                raise ParameterError(k, v, f"values of shape {row.shape[1:]}") from exc
        self._time[i] = t
        self._n = i + 1  # last: a sample cut short (Ctrl-C inside record()) is not counted

    def event(self, t: float, kind: str, **info: Any) -> None:
        """Record a discrete event (touchdown, lift-off, fall, ...) at time ``t`` [s]."""
        self.events.append({"t": float(t), "kind": kind, **info})

    def __len__(self) -> int:
        return self._n

    def finish(self, meta: dict[str, Any] | None = None) -> GaitLog:
        """Copy the samples into a :class:`GaitLog` (the recorder can keep recording)."""
        n = self._n
        data = {}
        for k, ch in self._channels.items():
            if n:
                data[k] = self._buf[k][:n].copy()
            else:
                lab = ch.labels
                data[k] = np.zeros((0, len(lab))) if lab else np.zeros(0)
        return GaitLog(
            time=self._time[:n].copy(),
            data=data,
            channels=dict(self._channels),
            events=[dict(e) for e in self.events],
            meta=dict(meta or {}),
        )
