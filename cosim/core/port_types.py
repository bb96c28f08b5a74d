"""Port types: what a port's values are (float32/64, int8…uint64, bool, enum), how FMI variable
types map onto them, and which connections between them are lossless.

The signal bus stays float64 (docs/architecture.md, typed ports): every type but int64/uint64
is exact in a double, and an int64/uint64 value beyond ±2^53 is an error where it is read
(:func:`check_exact`). A bool is 0.0/1.0 on the bus, an enumeration its item's integer value.

FMI 2: Real → float64, Integer → int32, Boolean → bool, Enumeration → enum; FMI 3: one to one.
Binary, Clock and String variables are not ports (:data:`NOT_PORTS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Integer values a double holds exactly: |v| <= 2^53.
EXACT_LIMIT = 2 ** 53


@dataclass(frozen=True)
class PortType:
    """A port's value type. ``kind``: "float", "int", "bool" or "enum"; ``bits``: width;
    ``signed``; for "enum": ``enum`` (the enumeration type's name) and ``items``
    ((name, value) pairs from the model description)."""

    name: str
    kind: str
    bits: int
    signed: bool = True
    enum: str = ""
    items: tuple[tuple[str, int], ...] = ()

    @property
    def bounds(self) -> tuple[int, int] | None:
        """(lowest, highest) value of an integer type (enum: int64), None for float and bool."""
        if self.kind not in ("int", "enum"):
            return None
        if self.signed:
            return -2 ** (self.bits - 1), 2 ** (self.bits - 1) - 1
        return 0, 2 ** self.bits - 1

    def __str__(self) -> str:
        return f"enum {self.enum}" if self.kind == "enum" else self.name


FLOAT32 = PortType("float32", "float", 32)
FLOAT64 = PortType("float64", "float", 64)
BOOL = PortType("bool", "bool", 1, signed=False)
INTS = {f"{'u' if not s else ''}int{b}": PortType(f"{'u' if not s else ''}int{b}", "int", b, s)
        for b in (8, 16, 32, 64) for s in (True, False)}
#: Every type by name, except enum (one per enumeration: :func:`enum_type`).
TYPES = {"float32": FLOAT32, "float64": FLOAT64, "bool": BOOL, **INTS}


def enum_type(name: str, items) -> PortType:
    """The port type of enumeration ``name`` with ``items`` ((name, value) pairs)."""
    return PortType("enum", "enum", 64, True, name, tuple((n, int(v)) for n, v in items))


#: FMI variable types by version that are not ports.
NOT_PORTS = ("Binary", "Clock", "String")
_FMI2 = {"Real": FLOAT64, "Integer": INTS["int32"], "Boolean": BOOL}
_FMI3 = {"Float32": FLOAT32, "Float64": FLOAT64, "Boolean": BOOL,
         **{name.capitalize().replace("Uint", "UInt"): t for name, t in INTS.items()}}


class UnsupportedPort(ValueError):
    """An FMI variable of a type that cannot be a port (Binary, Clock, String)."""


def fmi_type(variable, fmi_version: str, unit: str) -> PortType:
    """The port type of fmpy ``variable`` of an FMU of ``fmi_version`` ("2.0"/"3.0");
    UnsupportedPort naming ``unit`` and the variable for Binary/Clock/String."""
    if variable.type == "Enumeration":
        declared = variable.declaredType
        return enum_type(declared.name if declared else "",
                         ((i.name, i.value) for i in (declared.items if declared else ())))
    found = (_FMI2 if fmi_version.startswith("2") else _FMI3).get(variable.type)
    if found is None:
        raise UnsupportedPort(not_a_port(unit, variable.name, variable.type))
    return found


def not_a_port(unit: str, variable: str, fmi: str) -> str:
    """The one-line refusal of variable ``variable`` (FMI type ``fmi``) of ``unit`` as a port."""
    what = "Binary/Clock" if fmi in ("Binary", "Clock") else fmi
    return (f"unit {unit!r}: variable {variable!r} is {fmi}: {what} variables are not "
            "supported as ports")


def lossless(source: PortType, target: PortType) -> bool:
    """Whether every value of ``source`` is a value of ``target``: the same type; intN → intM
    (M > N); uintN → uintM (M > N) or intM (M > N); any ≤ 32-bit integer → float64;
    ≤ 16-bit integer → float32; float32 → float64. Bool and enum only to the same type."""
    if source == target:
        return True
    if source.kind == "enum" or target.kind == "enum":
        return source.kind == target.kind == "enum" and source.enum == target.enum
    if source.kind == "bool" or target.kind == "bool":
        return False
    if target.kind == "float":
        if source.kind == "float":
            return source.bits < target.bits
        return source.bits <= (32 if target.bits == 64 else 16)
    if source.kind == "float":
        return False
    return source.bits < target.bits and (target.signed or not source.signed)


def convert_value(value: float, target: PortType) -> float:
    """``value`` as explicitly converted to ``target`` (a connection with ``convert = true``):
    to an integer or enum, rounded to the nearest integer (ties to even) and required in the
    type's range (an enum's: one of its items' values); to bool, non-zero → 1.0; to float32,
    rounded to the nearest float32 (finite). ValueError saying what does not fit."""
    if target.kind == "bool":
        return 1.0 if value != 0.0 else 0.0
    if target.kind == "float":
        if target.bits == 64:
            return value
        import numpy as np
        with np.errstate(over="ignore"):
            narrowed = float(np.float32(value))
        if math.isinf(narrowed) and not math.isinf(value):
            raise ValueError(f"{value!r} is beyond the range of float32")
        return narrowed
    if not math.isfinite(value):
        raise ValueError(f"{value!r} is not a finite number, expected {target}")
    rounded = round(value)
    check_value(rounded, target)
    return float(rounded)


def check_value(value, target: PortType, what: str = "value"):
    """``value`` (a Python number or bool) if it is a value of ``target`` — a bool for bool,
    a whole number in range for an integer type, an item's value for an enum, a real number
    for a float type (float32: in its range) — else ValueError naming ``what``."""
    if target.kind == "bool":
        if isinstance(value, bool) or value in (0, 1):
            return bool(value)
        raise ValueError(f"{what} {value!r}: expected true or false ({target})")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{what} {value!r}: expected a number ({target})")
    if target.kind == "float":
        if target.bits == 32 and math.isfinite(value) and abs(value) > 3.4028234663852886e38:
            raise ValueError(f"{what} {value!r}: beyond the range of float32")
        return float(value)
    if isinstance(value, float) and not value.is_integer():
        raise ValueError(f"{what} {value!r}: expected a whole number ({target})")
    value = int(value)
    if target.kind == "enum" and target.items:
        values = [v for _, v in target.items]
        if value not in values:
            raise ValueError(f"{what} {value!r}: expected one of the values of enumeration "
                             f"{target.enum} {dict(target.items)}")
        return value
    lo, hi = target.bounds
    if not lo <= value <= hi:
        raise ValueError(f"{what} {value!r}: out of the range of {target} [{lo}, {hi}]")
    return value


def check_exact(unit: str, ports, types, values) -> None:
    """ValueError naming ``unit``, the port and the value if any 64-bit integer of ``values``
    (its ports ``ports``, of ``types``) is beyond ±2^53: the float64 bus cannot carry it."""
    for port, kind, value in zip(ports, types, values):
        if kind.kind == "int" and kind.bits == 64 and abs(int(value)) > EXACT_LIMIT:
            raise ValueError(f"unit {unit!r}: output {port!r} = {int(value)} ({kind}) is "
                             "beyond ±2^53: the float64 signal bus cannot carry it exactly")
