"""The bytes of the /scene messages (cosim.recording.scene): one template, records by the block.

:class:`SceneTemplate` encodes every part of every drawn plant once, with foxglove-sdk's own
message classes, as SceneEntity bytes without timestamp whose point coordinates are 8-byte
slots (found by the sentinel values they were encoded with). :meth:`SceneTemplate.records`
then makes the MCAP Message records of many steps at once with numpy: steps whose timestamps
encode to equally many bytes share one record layout (the entities with their field tags and
lengths, made once), so a block of messages is a few array copies — the points into their
slots, the timestamp into each entity, the record header — not Python work per message.
"""

from __future__ import annotations

import numpy as np
from mcap.opcode import Opcode

from cosim.recording.encoder import MESSAGE_HEAD
from cosim.recording.protobuf_schema import varint

#: Drawing sizes relative to the plant's reach (geometry.json): line width, marker diameter.
LINE_WIDTH, UNDEFLECTED_WIDTH, MARKER_SIZE = 0.012, 0.005, 0.04
COLORS = ((0.12, 0.47, 0.71), (0.84, 0.15, 0.16), (0.17, 0.63, 0.17), (1.0, 0.5, 0.05),
          (0.58, 0.4, 0.74), (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.09, 0.75, 0.81))
UNDEFLECTED_COLOR = (0.55, 0.55, 0.55)
MARKER_COLOR = (0.15, 0.15, 0.15)
_SENTINEL = 1.0e6  # slot i holds _SENTINEL + i until filled
_NS = 1_000_000_000


class SceneTemplate:
    """The entities of ``sources`` (cosim.recording.scene.SceneSource) in order: ``size``
    coordinates to fill, the sum of the sources' sizes."""

    def __init__(self, sources):
        import foxglove.messages as fm
        entities, start = [], 0
        for source in sources:
            reach = float(source.description["reach"])
            references = {p["undeflected"] for p in source.parts if p.get("undeflected")}
            for number, part in enumerate(source.parts):
                n = part["points"]
                slots = _SENTINEL + np.arange(start, start + 3 * n, dtype=float).reshape(n, 3)
                entities.append(_entity(fm, source.unit, part, number, slots, reach,
                                        part["name"] in references))
                start += 3 * n
        self.size = start
        blob = b"".join(entities)
        self._template = np.frombuffer(blob, np.uint8)
        sentinels = [v.tobytes() for v in (_SENTINEL + np.arange(start)).astype("<f8")]
        if any(blob.count(v) != 1 for v in sentinels):
            raise RuntimeError("scene template: a coordinate slot is not found exactly once")
        self._slots = (np.array([blob.find(v) for v in sentinels])[:, None]
                       + np.arange(8)).ravel()
        ends = np.cumsum([len(e) for e in entities])
        self._spans = list(zip([0, *ends[:-1].tolist()], ends.tolist()))
        self._layouts: dict[tuple[int, int], tuple] = {}

    def records(self, values: np.ndarray, ks: np.ndarray, step_ns: int,
                channel_id: int) -> list[memoryview]:
        """The Message records (log time = publish time = k · ``step_ns``, sequence k) of
        steps ``ks`` (m,) with the points ``values`` (m, size) [m], in the order of ``ks``."""
        ns = ks.astype(np.int64) * step_ns
        seconds, nanos = np.divmod(ns, _NS)
        len_s = np.where(seconds > 0, _varint_lengths(seconds), 0)
        len_n = np.where(nanos > 0, _varint_lengths(nanos), 0)
        code = 16 * len_s + len_n
        # −0.0 as 0.0: the value an SDK encoder leaves out
        coordinates = np.ascontiguousarray(values + 0.0, "<f8").view(np.uint8)
        out: list[memoryview | None] = [None] * len(ks)
        for group in np.unique(code).tolist():
            rows = np.flatnonzero(code == group) if len(ks) > 1 else np.zeros(1, np.int64)
            layout, slots, stamps, size = self._layout(group // 16, group % 16)
            records = np.repeat(layout[None, :], len(rows), axis=0)
            records[:, slots] = coordinates[rows]
            stamp = _stamp(seconds[rows], nanos[rows], group // 16, group % 16)
            records[:, stamps] = np.tile(stamp, len(self._spans))
            _field(records, 9, "<u2")[:] = channel_id
            _field(records, 11, "<u4")[:] = ks[rows] & 0xFFFFFFFF
            _field(records, 15, "<u8")[:] = ns[rows]
            _field(records, 23, "<u8")[:] = ns[rows]
            view = memoryview(records.tobytes())
            for j, i in enumerate(rows.tolist()):
                out[i] = view[j * size:(j + 1) * size]
        return out

    def _layout(self, len_s: int, len_n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """The record layout of timestamps with ``len_s``/``len_n`` varint bytes (0: the
        field is left out, as proto3 does for 0): (record bytes with opcode and length set,
        byte index of each coordinate byte, of each timestamp byte (entity by entity), size).
        Made once per pair."""
        key = (len_s, len_n)
        if key not in self._layouts:
            stamp = 2 + (1 + len_s if len_s else 0) + (1 + len_n if len_n else 0)
            pieces, moved, stamps, at = [bytes(MESSAGE_HEAD)], [], [], MESSAGE_HEAD
            for a, b in self._spans:
                head = b"\x12" + varint(stamp + b - a)
                pieces += [head, bytes(stamp), self._template[a:b].tobytes()]
                stamps.append(at + len(head) + np.arange(stamp))
                moved.append((a, b, at + len(head) + stamp))
                at += len(head) + stamp + b - a
            layout = np.frombuffer(b"".join(pieces), np.uint8).copy()
            layout[0] = Opcode.MESSAGE
            layout[1:9] = np.frombuffer(np.array([at - 9], "<u8").tobytes(), np.uint8)
            shift = np.zeros(len(self._template), np.int64)
            for a, b, position in moved:
                shift[a:b] = position - a
            self._layouts[key] = (layout, self._slots + shift[self._slots],
                                  np.concatenate(stamps), at)
        return self._layouts[key]


def _stamp(seconds: np.ndarray, nanos: np.ndarray, len_s: int, len_n: int) -> np.ndarray:
    """(m, bytes) uint8: SceneEntity field 1, the google.protobuf.Timestamp (seconds, nanos)
    of each step, ``len_s``/``len_n`` varint bytes each (0: left out)."""
    inner = (1 + len_s if len_s else 0) + (1 + len_n if len_n else 0)
    out = np.empty((len(seconds), 2 + inner), np.uint8)
    out[:, :2] = (0x0A, inner)
    at = 2
    for tag, count, value in ((0x08, len_s, seconds), (0x10, len_n, nanos)):
        if count:
            out[:, at] = tag
            for j in range(count):
                out[:, at + 1 + j] = ((value >> (7 * j)) & 0x7F) | (0x80 if j < count - 1 else 0)
            at += 1 + count
    return out


def _field(records: np.ndarray, offset: int, dtype: str) -> np.ndarray:
    """The field at byte ``offset`` of every row of ``records`` (m, size) uint8, writable."""
    return np.ndarray((records.shape[0],), dtype, buffer=records, offset=offset,
                      strides=(records.shape[1],))


_VARINT_LIMITS = np.array([1 << (7 * j) for j in range(1, 9)], np.int64)  # up to 2**56


def _varint_lengths(values: np.ndarray) -> np.ndarray:
    """Bytes of the protobuf varint of each non-negative int64."""
    return 1 + np.searchsorted(_VARINT_LIMITS, values, side="right")


def _entity(fm, unit: str, part: dict, number: int, slots: np.ndarray, reach: float,
            reference: bool) -> bytes:
    """One part's SceneEntity (no timestamp) with ``slots`` (n, 3) as its coordinates;
    ``reference``: the part is another's undeflected shape (drawn thin and grey)."""
    metadata = [fm.KeyValuePair(key="unit", value=unit),
                fm.KeyValuePair(key="part", value=part["name"])]
    if part.get("undeflected"):
        metadata.append(fm.KeyValuePair(key="undeflected",
                                        value=f"{unit}/{part['undeflected']}"))
    kwargs = {}
    if part["kind"] == "points":
        d = MARKER_SIZE * reach
        kwargs["spheres"] = [fm.SpherePrimitive(
            pose=fm.Pose(position=fm.Vector3(x=x, y=y, z=z),
                         orientation=fm.Quaternion(x=0, y=0, z=0, w=1)),
            size=fm.Vector3(x=d, y=d, z=d), color=_color(fm, MARKER_COLOR))
            for x, y, z in slots.tolist()]
    else:
        kwargs["lines"] = [fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip,
            thickness=(UNDEFLECTED_WIDTH if reference else LINE_WIDTH) * reach,
            scale_invariant=False,
            points=[fm.Point3(x=x, y=y, z=z) for x, y, z in slots.tolist()],
            color=_color(fm, UNDEFLECTED_COLOR if reference else COLORS[number % len(COLORS)]))]
    entity = fm.SceneEntity(frame_id=unit, id=f"{unit}/{part['name']}", metadata=metadata,
                            **kwargs)
    encoded = fm.SceneUpdate(entities=[entity]).encode()  # field 2, length, the entity
    position = 1
    while encoded[position] & 0x80:
        position += 1
    return encoded[position + 1:]


def _color(fm, rgb):
    r, g, b = rgb
    return fm.Color(r=r, g=g, b=b, a=1.0)
