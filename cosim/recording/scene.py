"""The ``/scene`` topic: Foxglove ``SceneUpdate`` messages drawing every plant that has a geometry.

A plant FMU built by flexcosim carries its geometry (fmu_src.export.resources:
``resources/geometry.json`` and the serialized CasADi Function ``geometry(x, p)``). For each
such unit of a run, :func:`scene_spec` makes a :class:`SceneSource` that turns bus rows into the
geometry's points [m]: from the geometry outputs when the FMU has them (build option
``geometry_outputs``), else by evaluating the geometry function on the unit's outputs that
equal the states it needs (every position of this project's plants is an output) with the
parameter values of the run (start values and the unit's parameters, ``delta.*`` included).

Messages (schema ``foxglove.SceneUpdate``, the foxglove-sdk's own FileDescriptorSet): one every
``period`` steps (k % period == 0), log time = publish time = k·step ns, sequence k. Each part
of each plant is one SceneEntity, id ``<unit>/<part>``, frame id ``<unit>`` (the plant's frame:
metres, the plane of motion x–y, y up; fmu_src.model.geometry), timestamp = the log time;
a polyline is a LINE_STRIP, points are spheres. An entity's metadata names its unit, its part,
and, for a deflected part, its ``undeflected`` part.

The encoding is one byte template (cosim.recording.scene_encoding, made once with the SDK's
message classes); the file writer encodes its blocks' scene messages at once
(:meth:`SceneTopic.merge`, inserted before the records of their steps), the live view one at
a time (:meth:`SceneTopic.message`): the same bytes.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass

import numpy as np
from mcap.records import Channel, Schema

from cosim.recording.encoder import MESSAGE_HEAD
from cosim.recording.scene_encoding import SceneTemplate

SCHEMA_NAME = "foxglove.SceneUpdate"
TOPIC = "/scene"
GEOMETRY_JSON = "resources/geometry.json"  # as fmu_src.export.resources writes them
GEOMETRY_FUNCTION = "resources/geometry.casadi"


class SceneSource:
    """One plant unit's geometry drawn from bus rows: :meth:`points` (m, 3 · points) [m]."""

    def __init__(self, unit: str, description: dict, columns: np.ndarray, function=None,
                 parameters: np.ndarray | None = None, nx: int = 0):
        self.unit, self.description = unit, description
        self.parts = description["parts"]
        self.size = 3 * sum(p["points"] for p in self.parts)
        self._columns = columns  # geometry outputs, or the outputs equal to the states used
        self._function, self._parameters, self._nx = function, parameters, nx
        self._states = np.array([int(i) for i in description["states"]], int)
        self._mapped: dict[int, tuple] = {}

    def points(self, rows: np.ndarray) -> np.ndarray:
        """Every point's (x, y, z) [m] at each bus row of ``rows`` (m, width)."""
        values = rows[:, self._columns]
        if self._function is None:
            return values
        m = len(rows)
        if m not in self._mapped:
            self._mapped[m] = self._evaluator(m)
        evaluate, x, out, _ = self._mapped[m]
        x[:, self._states] = values
        evaluate()
        return out.copy()

    def _evaluator(self, m: int) -> tuple:
        """The geometry function mapped over m states, evaluated in place (CasADi's buffer
        API: no conversions): (evaluate, x (m, nx), out (m, size), the buffers it needs);
        x and out are column-major views of the mapped function's (nx, m) argument and
        (size, m) result."""
        mapped = self._function.map(m)
        x = np.zeros((m, self._nx))
        p = np.ascontiguousarray(np.repeat(self._parameters[None, :], m, axis=0))
        out = np.empty((m, self.size))
        buffer, evaluate = mapped.buffer()
        buffer.set_arg(0, memoryview(x))
        buffer.set_arg(1, memoryview(p))
        buffer.set_res(0, memoryview(out))
        return evaluate, x, out, (p, buffer)


def scene_spec(system, step: float, rate: float) -> SceneSpec | None:
    """The scene of a run of ``system`` at communication ``step`` [s] drawn at ``rate`` [Hz]
    (one message every max(1, round(1 / (rate · step))) steps); None when ``rate`` is 0 or
    no unit is an FMU with a geometry."""
    if not rate:
        return None
    sources = [s for u in system.units
               if (s := _source(u, system.wiring[u.name].out_begin)) is not None]
    if not sources:
        return None
    return SceneSpec(tuple(sources), max(1, round(1.0 / (rate * step))))


@dataclass(frozen=True)
class SceneSpec:
    """What the scene draws: its sources, one message every ``period`` steps."""

    sources: tuple[SceneSource, ...]
    period: int

    def topic(self, channel_id: int, step_ns: int) -> SceneTopic:
        """The scene's channel ``channel_id`` in a recording at ``step_ns``."""
        return SceneTopic(self, channel_id, step_ns)


def _has_geometry(unit) -> bool:
    """Whether ``unit`` is an FMU unit whose FMU carries a geometry."""
    path = getattr(unit, "path", None)
    if path is None or not zipfile.is_zipfile(path):
        return False
    with zipfile.ZipFile(path) as fmu:
        return GEOMETRY_JSON in fmu.namelist()


def scene_units(system) -> dict[str, float]:
    """{unit name (its frame id): reach [m]} of the units of ``system`` the scene draws."""
    out = {}
    for u in system.units:
        if _has_geometry(u):
            with zipfile.ZipFile(u.path) as fmu:
                out[u.name] = float(json.loads(fmu.read(GEOMETRY_JSON))["reach"])
    return out


def _source(unit, offset: int) -> SceneSource | None:
    if not _has_geometry(unit):
        return None
    with zipfile.ZipFile(unit.path) as fmu:
        description = json.loads(fmu.read(GEOMETRY_JSON))
        serialized = fmu.read(GEOMETRY_FUNCTION).decode() if not description["outputs"] \
            else None
    index = {name: offset + i for i, name in enumerate(unit.outputs)}
    if description["outputs"]:
        from fmu_src.model.geometry import OUTPUT_PREFIX
        names = [f"{OUTPUT_PREFIX}{p['name']}.{axis}{i}" for p in description["parts"]
                 for i in range(p["points"]) for axis in "xyz"]
        return SceneSource(unit.name, description, np.array([index[n] for n in names]))
    import casadi as ca
    from cosim.core.run import plant_parameters
    try:
        function = ca.Function.deserialize(serialized)
    except RuntimeError as exc:
        raise ValueError(f"unit {unit.name!r}: cannot load the geometry of {unit.path} "
                         f"({GEOMETRY_FUNCTION}): {exc}; run with scene_rate = 0") from None
    values = plant_parameters(unit)
    parameters = np.array([values[name] for name in description["parameters"]])
    columns = np.array([index[name] for _, name in sorted(
        description["states"].items(), key=lambda item: int(item[0]))])
    return SceneSource(unit.name, description, columns, function, parameters,
                       description["nx"])


class SceneTopic:
    """The /scene channel (``channel_id``, also its schema id) of a run at ``step_ns``."""

    def __init__(self, spec: SceneSpec, channel_id: int, step_ns: int):
        import foxglove.messages as fm
        self.period, self.step_ns, self.id = spec.period, step_ns, channel_id
        self.sources = spec.sources
        sdk = fm.SceneUpdate.get_schema()
        self.schema = Schema(id=channel_id, name=sdk.name, encoding=sdk.encoding,
                             data=bytes(sdk.data))
        frames = sorted({s.unit for s in self.sources})
        self.channel = Channel(id=channel_id, topic=TOPIC, message_encoding="protobuf",
                               schema_id=channel_id, metadata={
                                   "period": str(self.period), "step_ns": str(step_ns),
                                   "unit": "m", "frame_ids": json.dumps(frames)})
        self._template = SceneTemplate(self.sources)

    def steps(self, k0: int, n: int) -> np.ndarray:
        """The scene's steps among k0 … k0 + n − 1."""
        first = -(-k0 // self.period) * self.period
        return np.arange(first, k0 + n, self.period, dtype=np.int64)

    def records(self, rows: np.ndarray, ks: np.ndarray) -> list[memoryview]:
        """The Message records of bus ``rows`` (m, width) at steps ``ks`` (m,)."""
        values = np.concatenate([s.points(rows) for s in self.sources], axis=1)
        return self._template.records(values, ks, self.step_ns, self.id)

    def message(self, bus: np.ndarray, k: int) -> bytes:
        """Message data of step ``k`` from its bus row (n_bus,)."""
        return bytes(self.records(bus[None, :], np.array([k]))[0][MESSAGE_HEAD:])

    def merge(self, data, indexes: dict[int, np.ndarray], rows: np.ndarray, k0: int,
              offsets) -> tuple[bytes, dict[int, np.ndarray]]:
        """Chunk ``data`` of steps k0 … k0 + len(rows) − 1 with the scene's messages inserted
        before the records of their steps; ``offsets(i)`` is the byte offset in ``data`` of
        step k0 + i; ``indexes`` are shifted to match and get the scene's own."""
        ks = self.steps(k0, len(rows))
        if not len(ks):
            return data, indexes
        records = self.records(rows[ks - k0], ks)
        at = np.asarray(offsets(ks - k0), np.int64)
        sizes = np.array([len(r) for r in records], np.int64)
        before = np.concatenate([[0], np.cumsum(sizes)])
        view, pieces, last = memoryview(data), [], 0
        for position, record in zip(at.tolist(), records):
            pieces += [view[last:position], record]
            last = position
        pieces.append(view[last:])
        shifted = {}
        for channel_id, entries in indexes.items():
            moved = entries.copy()
            moved[:, 1] += before[np.searchsorted(at, entries[:, 1].astype(np.int64),
                                                  side="right")].astype(np.uint64)
            shifted[channel_id] = moved
        own = np.empty((len(ks), 2), "<u8")
        own[:, 0] = ks * self.step_ns
        own[:, 1] = at + before[:-1]
        shifted[self.id] = own
        return b"".join(pieces), shifted
