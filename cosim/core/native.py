"""What a loop written in C needs to step a compiled unit itself (cosim.core.fmu_unit.FmuUnit
and the symbolic units built on it, controllers.compiled.SymbolicUnit).

Every compiled unit is an FMU instance in this process: a loop in C calls its FMI functions
through the pointers given here, with the value references and buffers the Python path uses,
in the System's order and with the master's timing (cosim.core.master): per step, outputs of
non-feedthrough units were read after their last doStep; feedthrough units get their inputs
set and their outputs read in feedthrough order; then every unit steps over ``period`` · dt
with its inputs held (docs/architecture.md, "The controller path").
"""

from __future__ import annotations

from collections.abc import Callable
import ctypes
from dataclasses import dataclass


@dataclass(frozen=True)
class Clock:
    """The own time of a symbolic unit (controllers.compiled.SymbolicUnit): t0 + k·ts [s] at
    its sample k, which its outputs are asked at. Asked at another time t, a ``stateless`` unit
    restarts at t, one with state accepts only round-off (1e-9 relative) and raises otherwise.

    ``samples``: k now; ``stand_at(k)`` tells the unit it stands at its sample k (a loop in C
    stepped it); ``move_to(t)``: what its ``output(t)`` does first when t is not its time (a
    restart at t, or the error).
    """

    t0: float
    ts: float
    samples: int
    stateless: bool
    stand_at: Callable[[int], None]
    move_to: Callable[[float], None]


@dataclass(frozen=True)
class NativeUnit:
    """One compiled unit as seen from C.

    ``library``: the shared library's dlopen handle; ``instance``: the fmi2Component /
    fmi3Instance; ``functions``: addresses of (set, doStep, get) — fmi2SetReal, fmi2DoStep,
    fmi2GetReal or fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64; ``input_vrs``/``output_vrs``:
    ctypes arrays of value references, in port order; ``inputs``: the ctypes double array the
    System gathers the unit's inputs into; ``outputs``: address of the unit's slice of the
    signal bus (float64, ``n_outputs`` entries), which its get call writes (a private buffer
    while the unit holds its outputs between samples); ``clock``: a symbolic unit's own time.
    """

    name: str
    fmi_version: int
    library: int
    instance: int
    input_vrs: ctypes.Array
    n_inputs: int
    output_vrs: ctypes.Array
    n_outputs: int
    feedthrough: bool
    period: int
    functions: tuple[int, int, int]
    inputs: ctypes.Array
    outputs: int
    clock: Clock | None = None
