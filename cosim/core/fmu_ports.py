"""An FMU's typed ports as groups: one FMI get/set function and one ctypes buffer per type.

cosim.core.fmu_unit.FmuUnit reads an all-float64 side (inputs or outputs) with one
``fmi2GetReal``/``fmi3GetFloat64`` straight into the bus; a side with other types is split
into :class:`PortGroup` s, gathered once: each holds its value references, its typed ctypes
buffer, a float64 scratch array and the ports' positions on the side. Per step a group is a
few numpy calls into preallocated arrays and one FMI call (no allocation):
set: take the float64 inputs at the positions → cast into the typed buffer → ``fmi?Set*``;
get: ``fmi?Get*`` → cast to float64 (a bool: non-zero → 1.0) → check that a 64-bit integer
is within ±2^53 (cosim.core.port_types.check_exact) → put at the positions.

FMI 2: Real, Integer (int32 and enumerations), Boolean (``fmi2Boolean`` is a C int);
FMI 3: Float32/64, Int8…UInt64, Boolean (C ``bool``), enumerations through Int64.
"""

from __future__ import annotations

import ctypes

import numpy as np

from cosim.core.port_types import EXACT_LIMIT, NOT_PORTS, PortType, check_exact

#: Per FMI version: port type name → (suffix of the get/set function, ctypes value type).
_FMI2 = {"float64": ("Real", ctypes.c_double), "int32": ("Integer", ctypes.c_int),
         "enum": ("Integer", ctypes.c_int), "bool": ("Boolean", ctypes.c_int)}
_FMI3 = {"float32": ("Float32", ctypes.c_float), "float64": ("Float64", ctypes.c_double),
         "bool": ("Boolean", ctypes.c_bool), "enum": ("Int64", ctypes.c_int64),
         **{f"{u}int{b}": (f"{u.upper()}Int{b}", getattr(ctypes, f"c_{u}int{b}"))
            for b in (8, 16, 32, 64) for u in ("", "u")}}


def port_variables(md, unit: str):
    """(inputs, outputs, {name: FMI type} of the inputs/outputs that are no ports, warnings)
    of fmpy model description ``md``: Binary/Clock/String variables and FMI 3 arrays are left
    out, with one warning naming them."""
    left_out = {v.name: f"{v.type} array" if v.dimensions else v.type
                for v in md.modelVariables if v.causality in ("input", "output")
                and (v.type in NOT_PORTS or v.dimensions)}
    warnings = [f"unit {unit!r}: variables {list(left_out)} are "
                f"{'/'.join(sorted(set(left_out.values())))}: not supported as ports, "
                "left out"] if left_out else []
    ins, outs = ([v for v in md.modelVariables if v.causality == causality
                  and v.name not in left_out] for causality in ("input", "output"))
    return ins, outs, left_out, warnings


def start_value(variable):
    """fmpy ``variable``'s start value as a Python number or bool (0 without one)."""
    return 0 if variable.start is None else parse_value(variable.start, variable.type)


def parse_value(text, fmi_type: str):
    """A start value's ``text`` of FMI type ``fmi_type`` as a Python number or bool."""
    if fmi_type == "Boolean":
        return text in (True, "true", "1", 1)
    try:
        return int(text)
    except ValueError:
        return float(text)


def fmi_suffix(fmi_version: str, port_type: PortType) -> str:
    """"Real", "Integer", "Int8", … : the FMI function suffix that reads/writes the type."""
    return (_FMI2 if fmi_version.startswith("2") else _FMI3)[port_type.name][0]


class PortGroup:
    """The ports of one FMI function on one side, in side order: ``positions`` (n,) intp
    indices into the side's float64 vector, ``ports``/``types`` their names and types."""

    def __init__(self, fmi_version: str, kind: PortType, positions, ports, vrs):
        suffix, ctype = (_FMI2 if fmi_version.startswith("2") else _FMI3)[kind.name]
        self.suffix, self.fmi3 = suffix, not fmi_version.startswith("2")
        self.positions = np.array(positions, np.intp)
        self.ports, self.types = tuple(ports), (kind,) * len(ports)
        n = len(ports)
        self.vr = (ctypes.c_uint * n)(*vrs)
        self.n = ctypes.c_size_t(n)
        self.values = (ctype * n)()
        self.view = np.ctypeslib.as_array(self.values)
        self.scratch = np.zeros(n)
        self.boolean = kind.kind == "bool"
        #: a 64-bit integer type: read values are checked against ±2^53
        self.wide = kind.bits == 64 and kind.kind == "int"
        self.signed = kind.signed
        self.fn = None
        self.args: tuple = ()

    def bind(self, dll: ctypes.CDLL, component: ctypes.c_void_p, action: str) -> None:
        """The raw ``fmi?{action}{suffix}`` of ``dll`` and its argument tuple (``action``:
        "Get" or "Set")."""
        self.fn = raw_function(dll, f"fmi{3 if self.fmi3 else 2}{action}{self.suffix}")
        self.args = (component, self.vr, self.n, self.values, *((self.n,) if self.fmi3 else ()))


def groups(fmi_version: str, types, vrs, ports) -> list[PortGroup]:
    """The groups of one side (``types``, ``vrs``, ``ports``: per port), one per FMI function,
    in order of first appearance."""
    by_fn: dict[tuple[str, PortType], list[int]] = {}
    for i, kind in enumerate(types):
        by_fn.setdefault((fmi_suffix(fmi_version, kind), kind), []).append(i)
    return [PortGroup(fmi_version, kind, idx, [ports[i] for i in idx], [vrs[i] for i in idx])
            for (_, kind), idx in by_fn.items()]


def set_groups(groups: list[PortGroup], inputs: np.ndarray) -> int:
    """``inputs`` (n_inputs,) float64 into each group's buffer and to the FMU; the worst
    status."""
    status = 0
    for g in groups:
        np.take(inputs, g.positions, out=g.scratch, mode="clip")
        np.copyto(g.view, g.scratch, casting="unsafe")
        s = g.fn(*g.args)
        if s > status:
            status = s
    return status


def get_groups(groups: list[PortGroup], y: np.ndarray, unit: str) -> int:
    """Each group's outputs from the FMU into ``y`` (n_outputs,) float64; the worst status
    (reading stops at one above Warning). ValueError (cosim.core.port_types.check_exact) for
    a 64-bit integer beyond ±2^53."""
    status = 0
    for g in groups:
        s = g.fn(*g.args)
        if s > status:
            status = s
            if s > 1:
                return s
        if g.boolean:
            np.not_equal(g.view, 0, out=g.scratch)
        else:
            np.copyto(g.scratch, g.view, casting="unsafe")
        if g.wide and (g.view.max() > EXACT_LIMIT
                       or g.signed and g.view.min() < -EXACT_LIMIT):
            check_exact(unit, g.ports, g.types, g.view.tolist())
        np.put(y, g.positions, g.scratch, mode="clip")
    return status


def feedthrough(md, has_inputs: bool) -> bool:
    """Whether an output depends on an input, by the ModelStructure (an output without
    ``dependencies`` depends on every known, inputs included)."""
    return has_inputs and any(
        u.dependencies is None or any(d.causality == "input" for d in u.dependencies)
        for u in md.outputs)


def raw_function(dll: ctypes.CDLL, name: str):
    """``name`` from ``dll`` as a ctypes function without argtypes, returning int."""
    fn = dll._FuncPtr((name, dll))
    fn.restype = ctypes.c_int
    return fn


def float64_buffers(vrs: list[int]):
    """ctypes value-reference array, ctypes double array, numpy view of the doubles."""
    n = len(vrs)
    vr = (ctypes.c_uint * max(n, 1))(*vrs)
    buf = (ctypes.c_double * max(n, 1))()
    view = np.ctypeslib.as_array(buf)[:n]
    return vr, buf, view
