"""Reading recordings back: MCAP → numpy arrays, pandas DataFrames, metadata.

The units' topics only: a channel whose schema is not one of flexcosim's (the ``/scene``
topic, read by cosim.recording.scene_reader) is left out.

:func:`read`, :func:`read_arrays`, :func:`read_metadata` walk the records in file order
(cosim.recording.scan), which needs no summary (a file cut short reads up to its last complete
chunk) and costs no more than an indexed read, since every chunk is read anyway. Messages of the
fixed layout (every field written) decode as numpy views; others decode one by one with
protobuf. Damaged parts (a chunk failing its CRC, a garbage record length) raise
DamagedFileError naming them, or, given a ``damage`` list, are listed there and skipped.

Columns are typed: a port recorded with its type (the channel's "types" metadata, written for
a unit with ports other than float64) reads as that numpy dtype (int8 … uint64, float32, bool;
an enumeration as its recorded integer), every other one as float64.
"""

from __future__ import annotations

import json
import struct
from functools import reduce
from os import PathLike
from typing import TYPE_CHECKING

import numpy as np
from mcap.records import Channel
from numpy.lib.stride_tricks import sliding_window_view

from cosim.recording import protobuf_schema
from cosim.recording.encoder import MESSAGE_HEAD
from cosim.recording.scan import Damage, DamagedFileError, Scan, scan

__all__ = ["read", "read_arrays", "read_metadata", "Damage", "DamagedFileError"]

if TYPE_CHECKING:
    import pandas as pd


def read(path: str | PathLike, damage: list[Damage] | None = None) -> dict[str, pd.DataFrame]:
    """Unit -> pandas DataFrame indexed by time "t" [s], one column per port (dotted names)
    of the port's dtype (module docstring). ``damage``: see the module docstring."""
    import pandas as pd  # here only: the numpy readers and the CLI start without it
    return {
        unit: pd.DataFrame(dict(zip(ports, values)), index=pd.Index(t, name="t"),
                           columns=list(ports))
        for unit, (t, _, ports, values) in _read(path, damage).items()
    }


def read_arrays(path: str | PathLike,
                damage: list[Damage] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Unit -> {"t": (m,) float64 s, "k": (m,) int64 step index, port: (m,) of its dtype}."""
    out = {}
    for unit, (t, k, ports, values) in _read(path, damage).items():
        if {"t", "k"} & set(ports):
            raise ValueError(f"unit {unit!r} has a port named 't' or 'k'; use read()")
        out[unit] = {"t": t, "k": k, **dict(zip(ports, values))}
    return out


def read_metadata(path: str | PathLike,
                  damage: list[Damage] | None = None) -> dict[str, dict[str, str]]:
    """Metadata records: name -> {key: value}, including "stop" when the run was closed."""
    return {m.name: m.metadata
            for m in checked_scan(path, scan(path, messages=False), damage).metadata}


def checked_scan(path, found: Scan, damage: list[Damage] | None) -> Scan:
    """``found`` with its damage raised (DamagedFileError) or, given ``damage``, listed there."""
    if damage is not None:
        damage.extend(found.damage)
    elif found.damage:
        raise DamagedFileError(path, found.damage)
    return found


def _read(
    path: str | PathLike, damage: list[Damage] | None
) -> dict[str, tuple[np.ndarray, np.ndarray, tuple[str, ...], np.ndarray]]:
    """Unit -> (t (m,) float64 s, k (m,) int64, ports, values: one (m,) array per port, of
    its dtype), by time."""
    found = checked_scan(path, scan(path, messages=True), damage)
    out = {}
    for channel_id, channel in found.channels.items():
        schema = found.schemas.get(channel.schema_id)
        if schema is not None and not schema.name.startswith(protobuf_schema.PACKAGE + "."):
            continue  # not a unit's topic: the scene (cosim.recording.scene_reader)
        if (
            channel.message_encoding != "protobuf"
            or schema is None
            or schema.encoding != "protobuf"
        ):
            raise ValueError(f"{path}: channel {channel.topic!r} is not protobuf encoded")
        descriptor = protobuf_schema.message_descriptor(schema.name, schema.data)
        parts = [(p.data, p.offsets[channel_id]) for p in found.parts
                 if channel_id in p.offsets]
        layout = protobuf_schema.layout_of(descriptor)
        sequence, log_time, values = _decode_fixed(parts, layout) or _decode_each(
            parts, layout, descriptor
        )
        order = np.argsort(log_time, kind="stable")
        log_time = log_time[order]
        step_ns = channel.metadata.get("step_ns")
        k = log_time // int(step_ns) if step_ns else sequence[order]
        ports = _port_order(channel, layout.ports)
        types = json.loads(channel.metadata.get("types", "{}"))
        columns = [_typed(values[layout.ports.index(p)][order], types.get(p)) for p in ports]
        out[channel.topic.removeprefix("/")] = (log_time / 1e9, k, ports, columns)
    return out


def _typed(column: np.ndarray, port_type: str | None) -> np.ndarray:
    """``column`` as the dtype of its recorded port type (an enumeration, None: as read)."""
    if port_type is None or port_type == "enum":
        return column
    return column.astype(np.bool_ if port_type == "bool" else port_type)


def _port_order(channel: Channel, ports: tuple[str, ...]) -> tuple[str, ...]:
    """The recorded port order (keys of the "units" channel metadata) if known, else ``ports``."""
    recorded = tuple(json.loads(channel.metadata.get("units", "{}")))
    return recorded if sorted(recorded) == sorted(ports) else ports


def _decode_fixed(
    parts, layout: protobuf_schema.Layout
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(sequence, log_time) (m,) int64 and values (one (m,) array per port, of its field's
    dtype) read as numpy views, or None unless every message is ``layout.template`` with its
    slots filled."""
    size = MESSAGE_HEAD + len(layout.template)
    rows = [np.empty((0, size), np.uint8)]
    for data, offsets in parts:
        buf = np.frombuffer(data, np.uint8)
        heads = sliding_window_view(buf, 9)[offsets]
        if (heads[:, 1:].copy().view("<u8") != size - 9).any():
            return None
        rows.append(sliding_window_view(buf, size)[offsets])
    records = np.concatenate(rows)
    template = np.frombuffer(layout.template, np.uint8)
    fixed = np.ones(template.size, bool)
    for slot, size in zip(layout.slots, layout.sizes):
        fixed[slot:slot + size] = False
    edges = np.flatnonzero(np.diff(np.concatenate([[0], fixed, [0]]).astype(np.int8)))
    for a, b in edges.reshape(-1, 2):  # runs of tag and length bytes
        if (records[:, MESSAGE_HEAD + a : MESSAGE_HEAD + b] != template[a:b]).any():
            return None
    values = [_column(records, d, MESSAGE_HEAD + int(s))
              for s, d in zip(layout.slots, layout.dtypes)]
    return (_column(records, "<u4", 11).astype(np.int64),
            _column(records, "<u8", 15).astype(np.int64), values)


def _column(records: np.ndarray, dtype: str, offset: int) -> np.ndarray:
    """Field at byte ``offset`` of each row of ``records`` (m, size) uint8, as a native-order
    array of ``dtype``."""
    m, size = records.shape
    if not m:
        return np.empty(0, np.dtype(dtype).newbyteorder("="))
    field = np.ndarray((m,), dtype, buffer=records, offset=offset, strides=(size,))
    return field.astype(np.dtype(dtype).newbyteorder("="))


def _decode_each(
    parts, layout: protobuf_schema.Layout, descriptor
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Like :func:`_decode_fixed`, parsing each message with protobuf (unset fields read 0)."""
    cls = protobuf_schema.message_class(descriptor)
    paths = [p.split(".") for p in layout.ports]
    sequence, log_time, values = [], [], []
    for data, offsets in parts:
        for o in offsets.tolist():
            length, _, seq, t = struct.unpack_from("<QHIQ", data, o + 1)
            message = cls.FromString(data[o + MESSAGE_HEAD : o + 9 + length])
            sequence.append(seq)
            log_time.append(t)
            values.append([reduce(getattr, path, message) for path in paths])
    rows = np.array(values, object).reshape(len(values), len(paths))
    return (np.array(sequence, np.int64), np.array(log_time, np.int64),
            [rows[:, i].astype(np.dtype(d).newbyteorder("=")) for i, d in
             enumerate(layout.dtypes)])
