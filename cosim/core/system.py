"""System: units plus connections "unit.port" → "unit.port", resolved to indices once.

All unit outputs live in one float64 *bus* vector, unit after unit, followed by one constant slot
per unconnected input (holding its default). Each unit is bound to its slice of the bus
(:meth:`Unit.bind_outputs`), so outputs land there without a copy; every input is a fixed bus
index with an optional gain and offset. Unconnected inputs are written into the unit's input
buffer once; per step only connected inputs are copied (:meth:`System.gather`).

Ports are typed (cosim.core.port_types); the bus is float64 all the same. A connection is
type-checked here: lossless widening passes, anything else (and a gain/offset into an input
that is not float64) needs ``convert``, which :meth:`System.gather` then applies to the
input's value each step (cosim.core.port_types.convert_value: round to nearest and range
check, non-zero → true).

Execution order: units without direct feedthrough first (their outputs depend on their state
only), then the feedthrough units in topological order of their connections. A cycle through
feedthrough units is an algebraic loop and is rejected with the cycle spelled out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.core import port_types
from cosim.core.port_types import FLOAT64, PortType
from cosim.core.unit import Unit


class WiringError(ValueError):
    """A badly formed system: unknown unit or port, double connection, algebraic loop.
    ``connection``: the Connection at fault, where there is one."""

    connection: "Connection | None" = None


@dataclass(frozen=True)
class Connection:
    """``source`` "unit.port" feeds ``target`` "unit.port" as gain·value + offset;
    ``convert``: explicitly converted to the target's type (where that is not lossless)."""

    source: str
    target: str
    gain: float = 1.0
    offset: float = 0.0
    convert: bool = False


class ConversionError(ValueError):
    """A value a connection with ``convert`` cannot convert (out of the target's range)."""


def split_port(ref: str, what: str) -> tuple[str, str]:
    """"unit.port" → (unit, port); the port may itself contain dots (``plant.lie.b_q``)."""
    unit, sep, port = ref.partition(".")
    if not sep or not unit or not port:
        raise WiringError(f"{what} {ref!r} is not of the form 'unit.port'")
    return unit, port


@dataclass
class UnitWiring:
    """Where one unit's inputs come from and where its outputs go in the bus."""

    unit: Unit
    out_begin: int
    out_end: int
    in_index: np.ndarray      # (n_inputs,) bus indices
    in_gain: np.ndarray | None
    in_offset: np.ndarray | None
    u: np.ndarray             # (n_inputs,) input buffer; unconnected inputs hold their default
    copies: tuple[tuple[int, int], ...]  # (input index, bus index) of the connected inputs
    #: (input index, target type, "source -> target") of the inputs converted each step
    conversions: tuple[tuple[int, PortType, str], ...] = ()


class System:
    """Checked, ordered units and their wiring. ``defaults`` give values of unconnected inputs
    (by "unit.port"); otherwise a unit's ``input_defaults`` attribute, else 0."""

    def __init__(self, units: list[Unit], connections: list[Connection],
                 defaults: dict[str, float] | None = None):
        self.units = list(units)
        self.connections = list(connections)
        names = [u.name for u in self.units]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise WiringError(f"unit name {sorted(dup)[0]!r} is used twice")
        for n in names:
            if not n or "." in n:
                raise WiringError(f"unit name {n!r} must be non-empty and contain no '.'")
        for u in self.units:
            if isinstance(u.period, bool) or not isinstance(u.period, int) or u.period < 1:
                raise WiringError(f"unit {u.name!r}: period must be a whole number of steps "
                                  f">= 1, got {u.period!r}")
        self.by_name = {u.name: u for u in self.units}
        sources = self._resolve(connections)
        self.order = self._order(sources)
        self.wiring, self.bus_outputs, self.bus = self._wire(sources, defaults or {})

    # --- resolution --------------------------------------------------------------------
    def _port(self, ref: str, kind: str) -> tuple[Unit, int]:
        unit_name, port = split_port(ref, f"connection {kind}")
        unit = self.by_name.get(unit_name)
        if unit is None:
            raise WiringError(f"connection {kind} {ref!r}: unknown unit {unit_name!r}; "
                               f"expected one of {sorted(self.by_name)}")
        ports = unit.outputs if kind == "source" else unit.inputs
        unsupported = getattr(unit, "unsupported_ports", {})
        if port in unsupported:
            raise WiringError(f"connection {kind} {ref!r}: "
                              + port_types.not_a_port(unit_name, port, unsupported[port]))
        if port not in ports:
            role = "output" if kind == "source" else "input"
            raise WiringError(f"connection {kind} {ref!r}: unit {unit_name!r} has no {role} "
                               f"{port!r}; its {role}s are {list(ports)}")
        return unit, ports.index(port)

    def _expand(self, c: Connection) -> list[Connection]:
        """"a.pre* -> b.other*" connects each output of a starting with "pre" to the input of
        b named "other" + the same remainder, where b has it; at least one pair must match."""
        if not c.source.endswith("*") and not c.target.endswith("*"):
            return [c]
        if not (c.source.endswith("*") and c.target.endswith("*")):
            raise WiringError(f"connection {c.source!r} -> {c.target!r}: a wildcard '*' must "
                              "end both sides")
        src_unit, src_pre = split_port(c.source[:-1] + "_", "connection source")
        dst_unit, dst_pre = split_port(c.target[:-1] + "_", "connection target")
        src_pre, dst_pre = src_pre[:-1], dst_pre[:-1]
        for unit_name, kind in ((src_unit, "source"), (dst_unit, "target")):
            if unit_name not in self.by_name:
                raise WiringError(f"connection {kind} {getattr(c, kind)!r}: unknown unit "
                                  f"{unit_name!r}; expected one of {sorted(self.by_name)}")
        targets = set(self.by_name[dst_unit].inputs)
        pairs = [Connection(f"{src_unit}.{port}", f"{dst_unit}.{dst_pre}{port[len(src_pre):]}",
                            c.gain, c.offset, c.convert)
                 for port in self.by_name[src_unit].outputs if port.startswith(src_pre)
                 and dst_pre + port[len(src_pre):] in targets]
        if not pairs:
            raise WiringError(f"connection {c.source!r} -> {c.target!r} matches no pair of "
                              f"ports; outputs of {src_unit!r}: "
                              f"{list(self.by_name[src_unit].outputs)}, inputs of "
                              f"{dst_unit!r}: {list(self.by_name[dst_unit].inputs)}")
        return pairs

    def _resolve(self, connections: list[Connection]) -> dict[tuple[str, int], tuple]:
        """(target unit, input index) → (source unit, output index, gain, offset, the
        conversion: (target type, "source -> target") or None)."""
        sources: dict[tuple[str, int], tuple] = {}
        self.expanded: list[Connection] = []  # wildcards expanded, in the given order
        for given in connections:
            try:
                for c in self._expand(given):
                    self.expanded.append(c)
                    src_unit, src_i = self._port(c.source, "source")
                    dst_unit, dst_i = self._port(c.target, "target")
                    key = (dst_unit.name, dst_i)
                    if key in sources:
                        raise WiringError(f"input {c.target!r} is connected twice")
                    conversion = _conversion(c, src_unit.output_types[src_i],
                                             dst_unit.input_types[dst_i])
                    sources[key] = (src_unit.name, src_i, float(c.gain), float(c.offset),
                                    conversion)
            except WiringError as exc:
                exc.connection = given
                raise
        return sources

    def _order(self, sources: dict) -> list[Unit]:
        """Non-feedthrough units, then feedthrough units topologically sorted."""
        ft = [u for u in self.units if u.feedthrough]
        deps = {u.name: set() for u in ft}
        for (dst, _), (src, *_rest) in sources.items():
            if dst in deps and self.by_name[src].feedthrough:
                deps[dst].add(src)
        ordered: list[str] = []
        state: dict[str, int] = {}  # 1 visiting, 2 done

        def visit(name: str, path: list[str]) -> None:
            if state.get(name) == 2:
                return
            if state.get(name) == 1:
                cycle = path[path.index(name):] + [name]
                raise WiringError("algebraic loop through feedthrough units: "
                                   + " -> ".join(cycle))
            state[name] = 1
            for src in sorted(deps[name]):
                visit(src, path + [name])
            state[name] = 2
            ordered.append(name)

        for u in ft:
            visit(u.name, [])
        return [u for u in self.units if not u.feedthrough] + [self.by_name[n] for n in ordered]

    def _wire(self, sources: dict, defaults: dict[str, float]):
        offsets, pos = {}, 0
        for u in self.units:
            offsets[u.name] = pos
            pos += len(u.outputs)
        n_out = pos
        constants: list[float] = []
        wiring: dict[str, UnitWiring] = {}
        for u in self.units:
            unit_defaults = getattr(u, "input_defaults", None) or (0.0,) * len(u.inputs)
            index, gain, offset, conversions = [], [], [], []
            for i, (port, kind) in enumerate(zip(u.inputs, u.input_types)):
                src = sources.get((u.name, i))
                if src is None:
                    index.append(n_out + len(constants))
                    value = defaults.get(f"{u.name}.{port}", unit_defaults[i])
                    if kind != FLOAT64:
                        try:
                            port_types.check_value(value, kind, "value")
                        except ValueError as exc:
                            raise WiringError(f"default of input {u.name}.{port}: {exc}") \
                                from None
                    constants.append(float(value))
                    gain.append(1.0)
                    offset.append(0.0)
                else:
                    index.append(offsets[src[0]] + src[1])
                    gain.append(src[2])
                    offset.append(src[3])
                    if src[4] is not None:
                        conversions.append((i, *src[4]))
            g, o = np.array(gain), np.array(offset)
            scaled = not (np.all(g == 1.0) and np.all(o == 0.0))
            connected = tuple((i, j) for i, j in enumerate(index) if j < n_out)
            wiring[u.name] = UnitWiring(
                u, offsets[u.name], offsets[u.name] + len(u.outputs),
                np.array(index, dtype=np.intp), g if scaled else None, o if scaled else None,
                _input_buffer(u),
                # with a gain/offset every input is re-read, so the affine map applies once
                tuple(enumerate(index)) if scaled else connected, tuple(conversions))
        unknown = sorted(set(defaults) - {f"{u.name}.{p}" for u in self.units for p in u.inputs})
        if unknown:
            raise WiringError(f"default for {unknown[0]!r}: no such unit input")
        bus = np.zeros(n_out + len(constants))
        bus[n_out:] = constants
        for w in wiring.values():
            np.take(bus, w.in_index, out=w.u)  # unconnected inputs never change: set them once
            w.unit.bind_outputs(bus[w.out_begin:w.out_end])
        return wiring, n_out, bus

    def gather(self, w: UnitWiring) -> np.ndarray:
        """The unit's current inputs from the bus, into its buffer (shape (n_inputs,))."""
        bus, u = self.bus, w.u
        for dst, src in w.copies:
            u[dst] = bus[src]
        if w.in_gain is not None:
            u *= w.in_gain
            u += w.in_offset
        for i, kind, label in w.conversions:
            try:
                u[i] = port_types.convert_value(float(u[i]), kind)
            except ValueError as exc:
                raise ConversionError(f"connection {label} (convert = true, to {kind}): "
                                      f"{exc}") from None
        return u


def _conversion(c: Connection, source: PortType, target: PortType):
    """What connection ``c`` from a ``source`` port to a ``target`` port converts each step:
    None (lossless, or into float64), else (target, "source -> target"). WiringError naming
    both ends and their types when it is not lossless and ``c`` does not ask to convert."""
    scaled = c.gain != 1.0 or c.offset != 0.0
    if port_types.lossless(source, target) and not (scaled and target != FLOAT64):
        return None
    if not c.convert:
        why = (f"a gain/offset into a {target} input" if scaled and
               port_types.lossless(source, target) else f"{source} to {target} is not lossless")
        raise WiringError(f"connection {c.source!r} ({source}) -> {c.target!r} ({target}): "
                          f"{why}; add convert = true to the connection (a table: from, to, "
                          "convert) to round to the nearest value and fail when out of range")
    return None if target == FLOAT64 else (target, f"{c.source} -> {c.target}")


def _input_buffer(unit: Unit) -> np.ndarray:
    """The unit's own input array if it offers one (contiguous float64), else a new one."""
    buf = getattr(unit, "input_buffer", None)
    if buf is None:
        return np.zeros(len(unit.inputs))
    if not (isinstance(buf, np.ndarray) and buf.shape == (len(unit.inputs),)
            and buf.dtype == np.float64):
        raise WiringError(f"unit {unit.name!r}: input_buffer must be float64 of shape "
                          f"({len(unit.inputs)},)")
    return buf
