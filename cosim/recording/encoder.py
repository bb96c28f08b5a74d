"""The one message encoder of every recording sink: bus rows → protobuf messages (fixed layout).

:class:`Encoding` turns the recorded channels (cosim.recording.channels.ChannelSpec) of a run
into topics: per recorded unit its MCAP Schema and Channel records (topic ``/<unit>``,
metadata: physical units, period, step_ns) and its :class:`Plan`, the byte template of its
Message record with each port's 8 value bytes at known offsets. The MCAP file writer encodes
blocks of rows with :class:`Block` (a few strided numpy copies per chunk), the live view single
rows with :meth:`Plan.message`; both fill the same template through the same value runs, so a
recorded column is added in one place and the file and the live view cannot disagree. A value
run writes the bus's float64 values as its fields' type (cosim.recording.protobuf_schema:
exact, since a typed port's values on the bus are values of its type).

Message records: log_time = publish_time = k·step_ns, sequence = k (mod 2**32), one message per
unit per sample of the unit (k % period == 0), units interleaved per step. A run that draws a
scene (cosim.recording.scene) has one more topic, ``/scene``, after the units': its messages
are inserted into the blocks before the records of their steps.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from mcap.opcode import Opcode
from mcap.records import Channel, Schema

from cosim.recording import protobuf_schema
from cosim.recording.channels import ChannelSpec

#: Bytes of a Message record before its data: opcode u8, length u64, channel_id u16,
#: sequence u32, log_time u64, publish_time u64.
MESSAGE_HEAD = 31


@dataclass(frozen=True)
class Plan:
    """Encoding of channel ``id``: its Message record (uint8) with values, sequence and times 0,
    and its value slots as runs (byte offset in the record, bus column, count, byte stride,
    column stride, value dtype)."""

    id: int
    period: int
    record: np.ndarray
    runs: tuple[tuple[int, int, int, int, int, str], ...]

    def message(self, bus: np.ndarray) -> bytes:
        """The message data (protobuf bytes) of bus row ``bus`` (n_bus,) float64."""
        record = self.record.copy()
        for offset, column, count, byte_stride, column_stride, dtype in self.runs:
            _view(record, dtype, offset, (count,), (byte_stride,))[:] = bus[
                column : column + count * column_stride : column_stride
            ]
        return record[MESSAGE_HEAD:].tobytes()


@dataclass(frozen=True)
class Topic:
    """One recorded unit: its MCAP schema and channel records and its message plan."""

    spec: ChannelSpec
    schema: Schema
    channel: Channel
    plan: Plan


class Encoding:
    """The topics of a run recording ``channels`` at communication ``step`` [s] (channel ids 1…),
    and ``scene`` (a cosim.recording.scene.SceneSpec or None: the channel after them)."""

    def __init__(self, channels: Sequence[ChannelSpec], step: float, scene=None):
        self.step_ns = round(step * 1e9)
        if self.step_ns <= 0:
            raise ValueError(f"step {step} s is not a positive number of nanoseconds")
        _check_channels(channels)  # none: a valid file of metadata only
        self.topics = tuple(_topic(i, spec, self.step_ns) for i, spec in enumerate(channels, 1))
        #: the /scene topic (cosim.recording.scene.SceneTopic) or None
        self.scene = None if scene is None else scene.topic(len(self.topics) + 1, self.step_ns)
        #: steps of one super-step: the lcm of the periods (chunks start at its multiples)
        self.lcm = math.lcm(*(t.plan.period for t in self.topics))
        #: bus columns the topics read: a bus needs at least this many
        self.width = max((max(t.spec.bus_columns(), default=-1) + 1 for t in self.topics),
                         default=0)

    @property
    def records(self) -> tuple[list[Schema], list[Channel]]:
        """The Schema and Channel records of every topic, in channel id order."""
        extra = [] if self.scene is None else [self.scene]
        return ([t.schema for t in self.topics] + [t.schema for t in extra],
                [t.channel for t in self.topics] + [t.channel for t in extra])

    def block(self, rows: int, width: int) -> Block:
        """A block buffer of ``rows`` (a multiple of :attr:`lcm`) bus rows of ``width`` columns."""
        if width < self.width:
            raise ValueError(f"bus has {width} columns, channels read up to column "
                             f"{self.width - 1}")
        return Block([t.plan for t in self.topics], rows, width, self.step_ns, self.scene)


def _topic(channel_id: int, spec: ChannelSpec, step_ns: int) -> Topic:
    types = spec.types and tuple(map(protobuf_schema.field_type, spec.types))
    data, layout = protobuf_schema.build_schema(spec.unit, spec.fields, types)
    schema = Schema(id=channel_id, name=layout.name, encoding="protobuf", data=data)
    metadata = {
        "units": json.dumps(dict(zip(spec.fields, spec.units))),
        "period": str(spec.period),
        "step_ns": str(step_ns),
    }
    if spec.types:  # the port types (the reader's column dtypes), enumerations' items
        metadata["types"] = json.dumps({f: t.name for f, t in zip(spec.fields, spec.types)})
        enums = {f: {"type": t.enum, "items": dict(t.items)}
                 for f, t in zip(spec.fields, spec.types) if t.kind == "enum"}
        if enums:
            metadata["enums"] = json.dumps(enums)
    channel = Channel(id=channel_id, topic="/" + spec.unit, message_encoding="protobuf",
                      metadata=metadata, schema_id=channel_id)
    return Topic(spec, schema, channel, plan(channel_id, spec, layout))


def plan(channel_id: int, spec: ChannelSpec, layout: protobuf_schema.Layout) -> Plan:
    column = dict(zip(spec.fields, spec.bus_columns()))
    head = struct.pack(
        "<BQHIQQ", Opcode.MESSAGE, MESSAGE_HEAD - 9 + len(layout.template), channel_id, 0, 0, 0
    )
    record = np.frombuffer(head + layout.template, np.uint8)
    slots = [(MESSAGE_HEAD + int(s), column[p], d)
             for s, p, d in zip(layout.slots, layout.ports, layout.dtypes)]
    return Plan(channel_id, spec.period, record, _runs(slots))


def _runs(slots: list[tuple[int, int, str]]) -> tuple[tuple[int, int, int, int, int, str], ...]:
    """Merge (byte offset, column, dtype) triples into runs of one dtype and constant byte and
    column strides."""
    runs: list[tuple[int, int, int, int, int, str]] = []
    for offset, column, dtype in slots:
        if runs and runs[-1][5] == dtype:
            o0, c0, n, do, dc, _ = runs[-1]
            if n == 1 and column > c0:
                runs[-1] = (o0, c0, 2, offset - o0, column - c0, dtype)
                continue
            if n > 1 and (offset, column) == (o0 + n * do, c0 + n * dc):
                runs[-1] = (o0, c0, n + 1, do, dc, dtype)
                continue
        runs.append((offset, column, 1, 8, 1, dtype))
    return tuple(runs)


def _view(base: np.ndarray, dtype: str, offset: int, shape: tuple, strides: tuple) -> np.ndarray:
    return np.ndarray(shape, dtype, buffer=base, offset=offset, strides=strides)


class Block:
    """Bus buffer ``bus`` (rows, width) float64 and the chunk data it encodes into.

    Steps come in super-steps of L = lcm(periods) steps that share one byte layout, so the chunk
    is a (rows / L, bytes per super-step) uint8 array holding the record templates, and encoding
    a block is a few strided copies of values and time stamps into it.
    """

    def __init__(self, plans: list[Plan], rows: int, width: int, step_ns: int, scene=None):
        self.scene = scene
        self.L = L = math.lcm(*(p.period for p in plans))
        self.step_ns = step_ns
        self.bus = np.empty((rows, width))
        places, self.starts = [], []  # (plan, residue, byte column); byte start of each residue
        size = 0
        for r in range(L):
            self.starts.append(size)
            for plan in plans:
                if r % plan.period == 0:
                    places.append((plan, r, size))
                    size += plan.record.size
        self.starts.append(size)
        n = rows // L
        self.out = out = np.empty((n, size), np.uint8)
        self.copies, self.stamps = [], []
        for plan, r, col in places:
            out[:, col : col + plan.record.size] = plan.record
            self.stamps.append(
                (
                    r,
                    _view(out, "<u4", col + 11, (n,), (size,)),
                    _view(out, "<u8", col + 15, (n, 2), (size, 8)),
                )
            )
            for o, c, count, do, dc, dtype in plan.runs:
                src = _view(
                    self.bus, "<f8", (r * width + c) * 8, (n, count), (L * width * 8, dc * 8)
                )
                self.copies.append((_view(out, dtype, col + o, (n, count), (size, do)), src))
        column = {(plan.id, r): col for plan, r, col in places}
        self.index_offsets = {
            p.id: np.array(
                [(i // L) * size + column[p.id, i % L] for i in range(0, rows, p.period)], "<u8"
            )
            for p in plans
        }
        self.periods = {p.id: p.period for p in plans}
        self.super_k = L * np.arange(n, dtype=np.int64)

    def encode(self, k0: int, n: int) -> tuple[np.ndarray | bytes, dict[int, np.ndarray]]:
        """Chunk data (bytes,) uint8 (bytes with a scene) of bus rows 0..n-1, the steps
        k0..k0+n-1 (k0 % L == 0), and per channel id its message index entries (m, 2) uint64:
        (log_time ns, offset). The uint32 sequence is k modulo 2**32."""
        s = -(-n // self.L)
        for dst, src in self.copies:
            dst[:s] = src[:s]
        for r, sequence, times in self.stamps:
            k = self.super_k[:s] + (k0 + r)
            sequence[:s] = k
            times[:s] = (k * self.step_ns)[:, None]
        size = (n // self.L) * self.starts[-1] + self.starts[n % self.L]
        indexes = {}
        for channel_id, offsets in self.index_offsets.items():
            period = self.periods[channel_id]
            m = -(-n // period)
            entries = np.empty((m, 2), "<u8")
            entries[:, 0] = (k0 + period * np.arange(m)) * self.step_ns
            entries[:, 1] = offsets[:m]
            indexes[channel_id] = entries
        data = self.out.reshape(-1)[:size]
        if self.scene is None:
            return data, indexes
        size_L, starts = self.starts[-1], np.array(self.starts)
        return self.scene.merge(data, indexes, self.bus[:n], k0,
                                lambda i: (i // self.L) * size_L + starts[i % self.L])


def _check_channels(channels: Sequence[ChannelSpec]) -> None:
    if len({c.unit for c in channels}) != len(channels):
        raise ValueError("unit names are not unique")
    if len(channels) > 0xFFFF:
        raise ValueError("more than 65535 channels")
    for c in channels:
        if len(c.units) != len(c.fields):
            raise ValueError(f"unit {c.unit!r}: need one physical unit per field")
        if c.columns is not None and (len(c.columns) != len(c.fields) or min(c.columns) < 0):
            raise ValueError(f"unit {c.unit!r}: need one bus column >= 0 per field")
        if c.period < 1 or c.offset < 0:
            raise ValueError(f"unit {c.unit!r}: period must be >= 1 and offset >= 0")
