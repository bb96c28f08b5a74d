"""What a run records: ``[run] record`` selectors → the recorder's channels (bus columns).

A selector is ``"unit"`` (every output of the unit), ``"unit.port"`` (one output; the port may
contain dots) or ``"unit.prefix*"`` (every output starting with prefix). Each selected unit is
one MCAP topic ``/unit`` with the selected ports in the unit's port order; a unit nothing
selects is not recorded. No selectors (None): every output of every unit; a unit without
outputs then has nothing to record (:func:`unrecordable` says so, a warning of the run).
"""

from __future__ import annotations

from dataclasses import dataclass

from cosim.core.port_types import FLOAT64, PortType, not_a_port
from cosim.core.system import System


@dataclass(frozen=True)
class ChannelSpec:
    """One recorded unit: topic ``/<unit>``, ports ``fields`` with physical ``units``, read from
    bus columns ``offset .. offset + len(fields) - 1`` (or ``columns``, one per field, when
    given) every ``period`` steps (k % period == 0). ``types``: each field's
    cosim.core.port_types type (None: every one float64)."""

    unit: str
    fields: tuple[str, ...]
    units: tuple[str, ...]
    offset: int
    period: int = 1
    columns: tuple[int, ...] | None = None
    types: tuple[PortType, ...] | None = None

    def bus_columns(self) -> tuple[int, ...]:
        """The bus column of each field."""
        if self.columns is not None:
            return self.columns
        return tuple(range(self.offset, self.offset + len(self.fields)))


def select(system: System, selectors: list[str] | None) -> dict[str, list[int]]:
    """{unit name: indices of its selected output ports}, in the system's unit order.
    ValueError naming the selector for an unknown unit or port (listing the valid ones)."""
    if selectors is None:
        return {u.name: list(range(len(u.outputs))) for u in system.units}
    chosen: dict[str, set[int]] = {}
    for sel in selectors:
        unit_name, dot, port = sel.partition(".")
        unit = system.by_name.get(unit_name)
        if unit is None:
            raise ValueError(f"selector {sel!r}: unknown unit {unit_name!r}; expected one of "
                             f"{sorted(system.by_name)}")
        if not dot:
            hits = range(len(unit.outputs))
        elif port.endswith("*"):
            hits = [i for i, p in enumerate(unit.outputs) if p.startswith(port[:-1])]
        elif port in getattr(unit, "unsupported_ports", {}):
            raise ValueError(f"selector {sel!r}: "
                             + not_a_port(unit_name, port, unit.unsupported_ports[port]))
        else:
            hits = [unit.outputs.index(port)] if port in unit.outputs else []
        if not hits:
            raise ValueError(f"selector {sel!r}: unit {unit_name!r} has no output matching "
                             f"{port!r}; its outputs are {list(unit.outputs)}")
        chosen.setdefault(unit_name, set()).update(hits)
    return {u.name: sorted(chosen[u.name]) for u in system.units if u.name in chosen}


def channel_specs(system: System, selectors: list[str] | None = None) -> list[ChannelSpec]:
    """One ChannelSpec per recorded unit: its selected ports, their physical units and bus
    columns, and the unit's period (one message per sample of the unit)."""
    specs = []
    for name, ports in select(system, selectors).items():
        u, w = system.by_name[name], system.wiring[name]
        if not ports:
            continue
        units = tuple(u.output_units) if len(u.output_units) == len(u.outputs) \
            else ("",) * len(u.outputs)
        types = tuple(u.output_types[i] for i in ports)
        specs.append(ChannelSpec(name, tuple(u.outputs[i] for i in ports),
                                 tuple(units[i] for i in ports), w.out_begin, u.period,
                                 tuple(w.out_begin + i for i in ports),
                                 None if set(types) <= {FLOAT64} else types))
    return specs


def unrecordable(system: System, selectors: list[str] | None) -> list[str]:
    """One warning per unit that recording everything (``selectors`` None) leaves out because
    it has no outputs (of a type that can be a port: cosim.core.port_types)."""
    if selectors is not None:
        return []
    return [f"unit {u.name!r} has nothing recordable: no outputs"
            + (f" (its {sorted(u.unsupported_ports)} are no ports)"
               if getattr(u, "unsupported_ports", None) else "")
            for u in system.units if not u.outputs]
