"""MCAP recording of the bus, for Foxglove and for analysis: one topic ``/<unit>`` per unit.

Writer: :class:`Recorder` copies each communication step's bus row into a preallocated block;
a full block is encoded with numpy into one zstd chunk (one protobuf message per unit per sample
step, log_time = publish_time = k·step_ns, sequence = k, units interleaved per step) followed by
its message indexes, and flushed, so a killed run leaves a file readable up to its last chunk.
:meth:`Recorder.close` adds the "stop" metadata and the summary (schemas, channels, statistics,
chunk and metadata indexes, summary offsets), laid out as ``mcap.writer.Writer.finish`` does.

Reader: :func:`read`, :func:`read_arrays`, :func:`read_metadata` hop over the top-level records
in file order, which needs no summary (a truncated file reads up to its last complete chunk) and
costs no more than an indexed read, since every chunk is read anyway. Messages of the fixed layout
(every field written) decode as numpy views; others decode one by one with protobuf.
"""

from __future__ import annotations

import io
import json
import math
import struct
import zlib
from concurrent.futures import Future, ThreadPoolExecutor
from collections import defaultdict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import reduce
from os import PathLike
from typing import BinaryIO

import numpy as np
import pandas as pd
import zstandard
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import LIBRARY_IDENTIFIER, MCAP0_MAGIC
from numpy.lib.stride_tricks import sliding_window_view

from cosim import protobuf_schema

#: Bytes of a Message record before its data: opcode u8, length u64, channel_id u16,
#: sequence u32, log_time u64, publish_time u64.
_HEAD = 31
_ZSTD_LEVEL = -3  # fast: values are mostly incompressible mantissas anyway


@dataclass(frozen=True)
class ChannelSpec:
    """One recorded unit: topic ``/<unit>``, ports ``fields`` with physical ``units``, read from
    bus columns ``offset .. offset + len(fields) - 1`` (or ``columns``, one per field, when
    given) every ``period`` steps (k % period == 0)."""

    unit: str
    fields: tuple[str, ...]
    units: tuple[str, ...]
    offset: int
    period: int = 1
    columns: tuple[int, ...] | None = None

    def bus_columns(self) -> tuple[int, ...]:
        """The bus column of each field."""
        if self.columns is not None:
            return self.columns
        return tuple(range(self.offset, self.offset + len(self.fields)))


# ----------------------------------------------------------------------------------- writer


@dataclass(frozen=True)
class _Plan:
    """Encoding of channel ``id``: its Message record (uint8) with values, sequence and times 0,
    and its value slots as runs (byte offset, bus column, count, byte stride, column stride)."""

    id: int
    period: int
    record: np.ndarray
    runs: tuple[tuple[int, int, int, int, int], ...]


def _plan(channel_id: int, spec: ChannelSpec, layout: protobuf_schema.Layout) -> _Plan:
    column = dict(zip(spec.fields, spec.bus_columns()))
    head = struct.pack(
        "<BQHIQQ", Opcode.MESSAGE, _HEAD - 9 + len(layout.template), channel_id, 0, 0, 0
    )
    record = np.frombuffer(head + layout.template, np.uint8)
    slots = [(_HEAD + int(s), column[p]) for s, p in zip(layout.slots, layout.ports)]
    return _Plan(channel_id, spec.period, record, _runs(slots))


def _runs(slots: list[tuple[int, int]]) -> tuple[tuple[int, int, int, int, int], ...]:
    """Merge (byte offset, column) pairs into runs of constant byte and column strides."""
    runs: list[tuple[int, int, int, int, int]] = []
    for offset, column in slots:
        if runs:
            o0, c0, n, do, dc = runs[-1]
            if n == 1 and column > c0:
                runs[-1] = (o0, c0, 2, offset - o0, column - c0)
                continue
            if n > 1 and (offset, column) == (o0 + n * do, c0 + n * dc):
                runs[-1] = (o0, c0, n + 1, do, dc)
                continue
        runs.append((offset, column, 1, 8, 1))
    return tuple(runs)


def _view(base: np.ndarray, dtype: str, offset: int, shape: tuple, strides: tuple) -> np.ndarray:
    return np.ndarray(shape, dtype, buffer=base, offset=offset, strides=strides)


class _Block:
    """Bus buffer ``bus`` (rows, width) float64 and the chunk data it encodes into.

    Steps come in super-steps of L = lcm(periods) steps that share one byte layout, so the chunk
    is a (rows / L, bytes per super-step) uint8 array holding the record templates, and encoding
    a block is a few strided copies of values and time stamps into it.
    """

    def __init__(self, plans: list[_Plan], rows: int, width: int, step_ns: int):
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
            for o, c, count, do, dc in plan.runs:
                src = _view(
                    self.bus, "<f8", (r * width + c) * 8, (n, count), (L * width * 8, dc * 8)
                )
                self.copies.append((_view(out, "<f8", col + o, (n, count), (size, do)), src))
        column = {(plan.id, r): col for plan, r, col in places}
        self.index_offsets = {
            p.id: np.array(
                [(i // L) * size + column[p.id, i % L] for i in range(0, rows, p.period)], "<u8"
            )
            for p in plans
        }
        self.periods = {p.id: p.period for p in plans}
        self.super_k = L * np.arange(n, dtype=np.int64)

    def encode(self, k0: int, n: int) -> tuple[np.ndarray, dict[int, np.ndarray]]:
        """Chunk data (bytes,) uint8 of bus rows 0..n-1, the steps k0..k0+n-1 (k0 % rows == 0),
        and per channel id its message index entries (m, 2) uint64: (log_time ns, offset).
        The uint32 sequence is k modulo 2**32."""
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
        return self.out.reshape(-1)[:size], indexes


class Recorder:
    """Writes the bus of a run to an indexed MCAP file at ``path``.

    ``step``: communication step [s]; ``channels``: the recorded units; ``metadata``: name ->
    {key: value} records written at start; ``block_steps``: steps per chunk (rounded up to a
    multiple of the periods' lcm). Use as a context manager or call :meth:`close`.
    """

    def __init__(
        self,
        path: str | PathLike,
        step: float,
        channels: Sequence[ChannelSpec],
        metadata: dict[str, dict[str, str]],
        block_steps: int = 1000,
    ):
        self._step_ns = round(step * 1e9)
        if self._step_ns <= 0:
            raise ValueError(f"step {step} s is not a positive number of nanoseconds")
        if "stop" in metadata:
            raise ValueError('metadata name "stop" is reserved for close()')
        _check_channels(channels)
        self._specs = tuple(channels)
        lcm = math.lcm(*(c.period for c in channels))
        self._rows = -(-max(block_steps, 1) // lcm) * lcm
        records = [
            _channel_records(i, spec, self._step_ns) for i, spec in enumerate(self._specs, 1)
        ]
        self._schemas = [schema for schema, _, _ in records]
        self._channels = [channel for _, channel, _ in records]
        self._plans = [plan for _, _, plan in records]
        self._counts = {channel.id: 0 for channel in self._channels}  # messages written
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._end_time = 0
        self._k0 = 0  # steps in the chunks written
        self._i = 0  # rows in the block buffer
        self._bus: list[np.ndarray] | None = None  # row views of the block buffer
        self._block: _Block | None = None
        self._closed = False
        self._zstd = zstandard.ZstdCompressor(level=_ZSTD_LEVEL)
        # zstd and zlib release the GIL: chunks compress and write beside the stepping loop
        self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mcap-writer")
        self._pending: Future | None = None
        self._pos = 0
        self._stream: BinaryIO = open(path, "wb")
        self._write(MCAP0_MAGIC)
        self._put(Header(profile="", library=f"flexcosim; {LIBRARY_IDENTIFIER}"))
        for schema, channel in zip(self._schemas, self._channels):
            self._put(schema)
            self._put(channel)
        for name, data in metadata.items():
            self._put_metadata(name, data)
        self._stream.flush()

    @property
    def steps(self) -> int:
        """Steps appended so far."""
        return self._k0 + self._i

    def append(self, bus: np.ndarray) -> None:
        """Records the bus row (n_bus,) float64 of the next step k = 0, 1, 2, ..."""
        if self._bus is None:
            self._allocate(len(bus))
        i = self._i
        self._bus[i][:] = bus
        i += 1
        self._i = i
        if i == self._rows:
            self._write_chunk()

    def flush(self) -> None:
        """Waits until every complete block is on disk (the partial block stays buffered)."""
        self._wait()

    def close(self, status: str, reason: str = "", extra: dict[str, str] | None = None) -> None:
        """Writes the last chunk, metadata "stop" {status, reason, steps, **extra} and the summary,
        and closes the file. Later calls do nothing."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._i:
                self._write_chunk()
            self._wait()
            stop = {**(extra or {}), "status": status, "reason": reason, "steps": str(self._k0)}
            self._put_metadata("stop", stop)
            self._put(DataEnd(data_section_crc=0))  # 0: not computed (chunks carry CRCs)
            self._write_summary()
        finally:
            self._writer.shutdown(wait=True)
            self._stream.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is None:
            self.close("ok")
        else:
            self.close("error", repr(exc))

    def _allocate(self, width: int) -> None:
        if self._closed:
            raise ValueError("Recorder is closed")
        need = max(max(s.bus_columns(), default=-1) + 1 for s in self._specs)
        if width < need:
            raise ValueError(f"bus has {width} columns, channels read up to column {need - 1}")
        self._block = _Block(self._plans, self._rows, width, self._step_ns)
        self._bus = list(self._block.bus)

    def _write(self, data) -> None:
        self._stream.write(data)
        self._pos += len(data)

    def _put(self, record: McapRecord) -> tuple[int, int]:
        """Writes ``record``; returns its (offset, length) in bytes."""
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        offset = self._pos
        self._write(data)
        return offset, len(data)

    def _put_metadata(self, name: str, data: dict[str, str]) -> None:
        offset, length = self._put(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def _write_chunk(self) -> None:
        """Encodes the block buffer (here) and hands compression and writing of its chunk and
        message indexes to the writer thread; at most one chunk is in flight."""
        n = self._i
        data, indexes = self._block.encode(self._k0, n)
        self._wait()
        self._pending = self._writer.submit(self._put_chunk, data.tobytes(), indexes, self._k0)
        self._k0 += n
        self._i = 0

    def _wait(self) -> None:
        """Waits for the chunk in flight; re-raises its error here."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.result()

    def _put_chunk(self, data: bytes, indexes: dict[int, np.ndarray], k0: int) -> None:
        """Writer thread: compress, write the chunk and its message indexes, flush the file."""
        start_time = k0 * self._step_ns
        end_time = max(int(e[-1, 0]) for e in indexes.values())
        chunk = Chunk(
            compression="zstd",
            data=self._zstd.compress(data),
            message_start_time=start_time,
            message_end_time=end_time,
            uncompressed_crc=zlib.crc32(data),
            uncompressed_size=len(data),
        )
        chunk_offset, chunk_length = self._put(chunk)
        builder = RecordBuilder()
        index_offsets = {}
        for channel_id, entries in indexes.items():
            index_offsets[channel_id] = self._pos + builder.count
            builder.start_record(Opcode.MESSAGE_INDEX)
            builder.write2(channel_id)
            builder.write4(entries.nbytes)
            builder.write(entries.tobytes())
            builder.finish_record()
            self._counts[channel_id] += len(entries)
        index_data = builder.end()
        self._write(index_data)
        self._stream.flush()
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=start_time,
                message_end_time=end_time,
                chunk_start_offset=chunk_offset,
                chunk_length=chunk_length,
                message_index_offsets=index_offsets,
                message_index_length=len(index_data),
                compression=chunk.compression,
                compressed_size=len(chunk.data),
                uncompressed_size=chunk.uncompressed_size,
            )
        )
        self._end_time = end_time

    def _write_summary(self) -> None:
        """Summary section, summary offsets, footer (with summary CRC) and closing magic."""
        statistics = Statistics(
            message_count=sum(self._counts.values()),
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=0,
            metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes),
            message_start_time=0,
            message_end_time=self._end_time,
            channel_message_counts=dict(self._counts),
        )
        groups = (
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        )
        start = self._pos
        builder = RecordBuilder()
        offsets = []
        for opcode, records in groups:
            if records:
                group_start = builder.count
                for record in records:
                    record.write(builder)
                offsets.append(
                    SummaryOffset(opcode, start + group_start, builder.count - group_start)
                )
        offset_start = start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 20, start, offset_start), zlib.crc32(summary)
        )
        self._write(summary)
        self._put(Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc))
        self._write(MCAP0_MAGIC)


def _channel_records(
    channel_id: int, spec: ChannelSpec, step_ns: int
) -> tuple[Schema, Channel, _Plan]:
    """Schema and Channel records of ``spec`` (channel metadata: units as JSON, period, step_ns)."""
    data, layout = protobuf_schema.build_schema(spec.unit, spec.fields)
    schema = Schema(id=channel_id, name=layout.name, encoding="protobuf", data=data)
    metadata = {
        "units": json.dumps(dict(zip(spec.fields, spec.units))),
        "period": str(spec.period),
        "step_ns": str(step_ns),
    }
    channel = Channel(
        id=channel_id,
        topic="/" + spec.unit,
        message_encoding="protobuf",
        metadata=metadata,
        schema_id=channel_id,
    )
    return schema, channel, _plan(channel_id, spec, layout)


def _check_channels(channels: Sequence[ChannelSpec]) -> None:
    if not channels:
        raise ValueError("no channels to record")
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


# ----------------------------------------------------------------------------------- reader


@dataclass
class _Scan:
    """Records of a file: schemas and channels by id, metadata, and the message data as parts
    (decompressed chunk data, {channel id: (m,) int64 offsets of its Message records})."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    metadata: list[Metadata]
    parts: list[tuple[bytes, dict[int, np.ndarray]]]


def read(path: str | PathLike) -> dict[str, pd.DataFrame]:
    """Unit -> DataFrame indexed by time "t" [s], one float64 column per port (dotted names)."""
    return {
        unit: pd.DataFrame(values, index=pd.Index(t, name="t"), columns=list(ports))
        for unit, (t, _, ports, values) in _read(path).items()
    }


def read_arrays(path: str | PathLike) -> dict[str, dict[str, np.ndarray]]:
    """Unit -> {"t": (m,) float64 s, "k": (m,) int64 step index, port: (m,) float64}."""
    out = {}
    for unit, (t, k, ports, values) in _read(path).items():
        if {"t", "k"} & set(ports):
            raise ValueError(f"unit {unit!r} has a port named 't' or 'k'; use read()")
        out[unit] = {"t": t, "k": k, **{p: values[:, i].copy() for i, p in enumerate(ports)}}
    return out


def read_metadata(path: str | PathLike) -> dict[str, dict[str, str]]:
    """Metadata records: name -> {key: value}, including "stop" when the run was closed."""
    return {m.name: m.metadata for m in _scan(path, messages=False).metadata}


def _read(
    path: str | PathLike,
) -> dict[str, tuple[np.ndarray, np.ndarray, tuple[str, ...], np.ndarray]]:
    """Unit -> (t (m,) float64 s, k (m,) int64, ports, values (m, len(ports)) float64), by time."""
    scan = _scan(path, messages=True)
    out = {}
    for channel_id, channel in scan.channels.items():
        schema = scan.schemas.get(channel.schema_id)
        if (
            channel.message_encoding != "protobuf"
            or schema is None
            or schema.encoding != "protobuf"
        ):
            raise ValueError(f"channel {channel.topic!r} is not protobuf encoded")
        descriptor = protobuf_schema.message_descriptor(schema.name, schema.data)
        parts = [
            (data, offsets[channel_id]) for data, offsets in scan.parts if channel_id in offsets
        ]
        layout = protobuf_schema.layout_of(descriptor)
        sequence, log_time, values = _decode_fixed(parts, layout) or _decode_each(
            parts, layout, descriptor
        )
        order = np.argsort(log_time, kind="stable")
        log_time = log_time[order]
        step_ns = channel.metadata.get("step_ns")
        k = log_time // int(step_ns) if step_ns else sequence[order]
        ports = _port_order(channel, layout.ports)
        columns = [layout.ports.index(p) for p in ports]
        out[channel.topic.removeprefix("/")] = (log_time / 1e9, k, ports, values[order][:, columns])
    return out


def _port_order(channel: Channel, ports: tuple[str, ...]) -> tuple[str, ...]:
    """The recorded port order (keys of the "units" channel metadata) if known, else ``ports``."""
    recorded = tuple(json.loads(channel.metadata.get("units", "{}")))
    return recorded if sorted(recorded) == sorted(ports) else ports


def _scan(path: str | PathLike, messages: bool) -> _Scan:
    """Reads the top-level records in order, up to DataEnd or the first truncated record.

    ``messages``: also read the chunks (else only schemas, channels and metadata). The message
    indexes after a chunk are used only when another record follows them (so they are complete).
    """
    scan = _Scan({}, {}, [], [])
    wanted = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA, Opcode.DATA_END}
    if messages:
        wanted |= {Opcode.CHUNK, Opcode.MESSAGE_INDEX, Opcode.MESSAGE}
    loose = bytearray()  # Message records outside chunks
    pending: tuple[Chunk, dict[int, np.ndarray]] | None = None
    with open(path, "rb") as f:
        if f.read(8) != MCAP0_MAGIC:
            raise ValueError(f"{path}: not an MCAP file")
        for opcode, body in _top_records(f, wanted):
            if opcode == Opcode.MESSAGE_INDEX and pending:
                entries = np.frombuffer(body, "<u8", offset=6).reshape(-1, 2)
                pending[1][struct.unpack_from("<H", body)[0]] = entries[:, 1].astype(np.int64)
                continue
            if pending:
                scan.parts.append(_chunk_part(scan, *pending))
                pending = None
            if opcode == Opcode.CHUNK:
                pending = (Chunk.read(_stream(body)), {})
            elif opcode == Opcode.MESSAGE:
                loose += struct.pack("<BQ", opcode, len(body)) + body
            elif opcode == Opcode.METADATA:
                scan.metadata.append(Metadata.read(_stream(body)))
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                _register(scan, opcode, body)
    if pending:  # truncated after this chunk: its message indexes may be incomplete
        scan.parts.append(_chunk_part(scan, pending[0], {}))
    if loose:
        scan.parts.append((bytes(loose), _scan_chunk(scan, bytes(loose))))
    return scan


def _top_records(f: BinaryIO, wanted: set[int]) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) of each complete top-level record with opcode in ``wanted`` (others are
    skipped), up to and including DataEnd; ends early at a truncated record."""
    while len(head := f.read(9)) == 9:
        opcode, length = struct.unpack("<BQ", head)
        if opcode not in wanted:
            f.seek(length, io.SEEK_CUR)
            continue
        body = f.read(length)
        if len(body) < length:
            return
        yield opcode, body
        if opcode == Opcode.DATA_END:
            return


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


def _register(scan: _Scan, opcode: int, body: bytes) -> None:
    """Adds a Schema or Channel record body to ``scan``."""
    if opcode == Opcode.SCHEMA:
        schema = Schema.read(_stream(body))
        scan.schemas[schema.id] = schema
    else:
        channel = Channel.read(_stream(body))
        scan.channels[channel.id] = channel


def _chunk_part(
    scan: _Scan, chunk: Chunk, indexes: dict[int, np.ndarray]
) -> tuple[bytes, dict[int, np.ndarray]]:
    """Decompressed data of ``chunk`` and its message offsets per channel id, from ``indexes``
    when they cover only known channels, else by scanning the chunk's records."""
    data = _decompress(chunk)
    if indexes and indexes.keys() <= scan.channels.keys():
        return data, indexes
    return data, _scan_chunk(scan, data)


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size
        )
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ValueError(f"unsupported chunk compression {chunk.compression!r}")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    return data


def _scan_chunk(scan: _Scan, data: bytes) -> dict[int, np.ndarray]:
    """Offsets of the Message records in ``data`` per channel id; registers schemas and channels."""
    offsets = defaultdict(list)
    pos = 0
    while pos < len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if opcode == Opcode.MESSAGE:
            offsets[struct.unpack_from("<H", data, pos + 9)[0]].append(pos)
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            _register(scan, opcode, data[pos + 9 : pos + 9 + length])
        pos += 9 + length
    return {channel_id: np.array(o, np.int64) for channel_id, o in offsets.items()}


def _decode_fixed(
    parts, layout: protobuf_schema.Layout
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(sequence, log_time) (m,) int64 and values (m, ports) float64 read as numpy views, or None
    unless every message is ``layout.template`` with its slots filled."""
    size = _HEAD + len(layout.template)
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
    fixed[(layout.slots[:, None] + np.arange(8)).ravel()] = False
    edges = np.flatnonzero(np.diff(np.concatenate([[0], fixed, [0]]).astype(np.int8)))
    for a, b in edges.reshape(-1, 2):  # runs of tag and length bytes
        if (records[:, _HEAD + a : _HEAD + b] != template[a:b]).any():
            return None
    values = np.empty((len(records), len(layout.slots)))
    if len(records):
        for i, slot in enumerate(layout.slots):
            values[:, i] = _column(records, "<f8", _HEAD + int(slot))
        return _column(records, "<u4", 11), _column(records, "<u8", 15), values
    return np.empty(0, np.int64), np.empty(0, np.int64), values


def _column(records: np.ndarray, dtype: str, offset: int) -> np.ndarray:
    """Field at byte ``offset`` of each row of ``records`` (m, size) uint8, as int64 or float64."""
    m, size = records.shape
    field = np.ndarray((m,), dtype, buffer=records, offset=offset, strides=(size,))
    return field.astype(np.float64 if dtype == "<f8" else np.int64)


def _decode_each(
    parts, layout: protobuf_schema.Layout, descriptor
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Like :func:`_decode_fixed`, parsing each message with protobuf (unset fields read 0.0)."""
    cls = protobuf_schema.message_class(descriptor)
    paths = [p.split(".") for p in layout.ports]
    sequence, log_time, values = [], [], []
    for data, offsets in parts:
        for o in offsets.tolist():
            length, _, seq, t = struct.unpack_from("<QHIQ", data, o + 1)
            message = cls.FromString(data[o + _HEAD : o + 9 + length])
            sequence.append(seq)
            log_time.append(t)
            values.append([reduce(getattr, path, message) for path in paths])
    shape = (len(values), len(paths))
    return (
        np.array(sequence, np.int64),
        np.array(log_time, np.int64),
        np.array(values, np.float64).reshape(shape),
    )
