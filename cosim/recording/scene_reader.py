"""Reading the ``/scene`` topic of a recording back (cosim.recording.scene wrote it).

:func:`read_scene` decodes every SceneUpdate with the descriptors the file carries (the
foxglove-sdk's FileDescriptorSet) and gives each entity's points over time. It walks the file
as the other readers do (cosim.recording.scan): a damaged part raises DamagedFileError, or,
given a ``damage`` list, is listed there and skipped.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from os import PathLike

import numpy as np

from cosim.recording import protobuf_schema
from cosim.recording.encoder import MESSAGE_HEAD
from cosim.recording.reader import checked_scan
from cosim.recording.scan import scan
from cosim.recording.scene import SCHEMA_NAME, TOPIC


class NoSceneError(ValueError):
    """The recording has no /scene topic (or none with a message)."""


@dataclass
class SceneTrack:
    """The scene over time: ``t`` (m,) [s]; per entity id ``<unit>/<part>``: ``points``
    (m, n, 3) [m], ``kind`` ("polyline" or "points"), ``frame`` (frame id), ``color`` (r, g,
    b) and, for a deflected part, ``undeflected`` (its undeflected part's entity id)."""

    t: np.ndarray
    points: dict[str, np.ndarray]
    kind: dict[str, str]
    frame: dict[str, str]
    color: dict[str, tuple[float, float, float]]
    undeflected: dict[str, str]

    def at(self, t: float) -> int:
        """Index of the last sample at or before ``t`` [s] (the first before the start)."""
        return max(int(np.searchsorted(self.t, t + 1e-12, side="right")) - 1, 0)

    def drawn(self, entity: str, i: int, exaggerate: float = 1.0) -> np.ndarray:
        """Points (n, 3) of ``entity`` at sample ``i``, its deflection from its undeflected
        shape multiplied by ``exaggerate`` (undeflected + s · (deflected − undeflected))."""
        points = self.points[entity][i]
        reference = self.undeflected.get(entity)
        if reference is None or exaggerate == 1.0:
            return points
        base = self.points[reference][i]
        return base + exaggerate * (points - base)


def read_scene(path: str | PathLike, damage: list | None = None) -> SceneTrack:
    """The /scene topic of recording ``path``; NoSceneError if it has none."""
    found = checked_scan(path, scan(path, messages=True), damage)
    ids = [i for i, c in found.channels.items() if c.topic == TOPIC]
    schema = found.schemas.get(found.channels[ids[0]].schema_id) if ids else None
    if schema is None or schema.name != SCHEMA_NAME:
        raise NoSceneError(f"{path}: has no {TOPIC} topic of {SCHEMA_NAME} messages (record "
                           "a plant FMU built by flexcosim with [run] scene_rate > 0)")
    cls = protobuf_schema.message_class(protobuf_schema.message_descriptor(schema.name,
                                                                           schema.data))
    times, updates = [], []
    for part in found.parts:
        for offset in part.offsets.get(ids[0], np.empty(0, np.int64)).tolist():
            length, _, _, log_time = struct.unpack_from("<QHIQ", part.data, offset + 1)
            times.append(log_time)
            updates.append(cls.FromString(part.data[offset + MESSAGE_HEAD:offset + 9 + length]))
    if not updates:
        raise NoSceneError(f"{path}: its {TOPIC} topic holds no message")
    order = np.argsort(times, kind="stable")
    updates = [updates[i] for i in order]
    points, kind, frame, color, undeflected = {}, {}, {}, {}, {}
    for entity in updates[0].entities:
        meta = {kv.key: kv.value for kv in entity.metadata}
        kind[entity.id] = "points" if entity.spheres else "polyline"
        frame[entity.id] = entity.frame_id
        c = (entity.spheres or entity.lines)[0].color
        color[entity.id] = (c.r, c.g, c.b)
        if "undeflected" in meta:
            undeflected[entity.id] = meta["undeflected"]
    for entity_id in kind:
        points[entity_id] = np.empty((len(updates), _count(updates[0], entity_id), 3))
    for i, update in enumerate(updates):
        for entity in update.entities:
            points[entity.id][i] = _coordinates(entity)
    return SceneTrack(np.array(times, np.int64)[order] / 1e9, points, kind, frame, color,
                      undeflected)


def _count(update, entity_id: str) -> int:
    entity = next(e for e in update.entities if e.id == entity_id)
    return len(_coordinates(entity))


def _coordinates(entity) -> list[tuple[float, float, float]]:
    if entity.spheres:
        return [(s.pose.position.x, s.pose.position.y, s.pose.position.z)
                for s in entity.spheres]
    return [(p.x, p.y, p.z) for line in entity.lines for p in line.points]
