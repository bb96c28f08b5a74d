"""The Unit contract: every block of a closed loop (FMU, controller, reference, sensor) is a Unit.

The contract is the FMI co-simulation contract, so a Python unit and an FMU are interchangeable.
Signals are float64 numpy vectors; ports are named once, at construction, and never change.
Each port has a type (cosim.core.port_types: float64 unless the unit declares
``input_types``/``output_types``, as an FMU does); its values travel as float64 all the same.

Timing, per communication step k (t = k·dt):
  1. ``output(t, u)`` is called on every unit in feedthrough order, with ``u`` its inputs at t;
     it returns y(t). A unit with ``feedthrough = False`` must not use ``u`` there.
  2. ``advance(t, dt, u)`` is called on every unit with the same ``u``; the unit moves its internal
     state from t to t + dt, holding ``u`` constant (zero-order hold).

Buffers: the array ``output`` returns may be reused by the unit at its next call (the master
copies it). To save that copy, the System hands each unit its slice of the signal bus with
:meth:`Unit.bind_outputs`; a unit that writes its outputs into ``self.y`` and returns it is then
copied nothing. A unit may likewise offer ``input_buffer``: the array the System gathers its
inputs into (an FMU's ctypes-backed input array).
"""

from __future__ import annotations

import numpy as np

from cosim.core.port_types import FLOAT64, PortType


class Terminated(Exception):
    """A unit asks to end the run at the step it was advancing (an FMU's terminateSimulation):
    the run ends with status "terminated", every sample before kept; not an error."""


class Unit:
    """Base class of the co-simulation blocks.

    Subclasses set ``inputs``/``outputs`` (port names) and ``feedthrough`` and implement
    :meth:`output` and, if they have state, :meth:`advance` and :meth:`reset`.
    ``period`` is the unit's sample period in communication steps (1: every step).
    """

    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    feedthrough: bool = True
    period: int = 1
    #: Units of each output port (same order as ``outputs``), "" where dimensionless/unknown.
    output_units: tuple[str, ...] = ()
    #: What the unit is (cosim.core.registry.ROLES) and its registered type name; set by
    #: the registry for registered unit types.
    role: str = "other"
    type_name: str = ""

    def __init__(self, name: str):
        self.name = name

    @property
    def input_types(self) -> tuple[PortType, ...]:
        """The type of each input (same order as ``inputs``): float64 unless set."""
        return getattr(self, "_input_types", None) or (FLOAT64,) * len(self.inputs)

    @input_types.setter
    def input_types(self, types) -> None:
        self._input_types = tuple(types)

    @property
    def output_types(self) -> tuple[PortType, ...]:
        """The type of each output (same order as ``outputs``): float64 unless set."""
        return getattr(self, "_output_types", None) or (FLOAT64,) * len(self.outputs)

    @output_types.setter
    def output_types(self, types) -> None:
        self._output_types = tuple(types)

    #: Output buffer, shape (len(outputs),); replaced by a view of the bus by bind_outputs.
    y: np.ndarray

    def bind_outputs(self, y: np.ndarray) -> None:
        """Write outputs into ``y`` (a view of the system's bus) from now on."""
        y[:] = getattr(self, "y", 0.0)
        self.y = y

    def reset(self, t0: float, dt: float) -> None:
        """Return to the initial state at time ``t0`` [s] with communication step ``dt`` [s]."""

    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        """Outputs y(t), shape (len(outputs),), given inputs ``u`` at t, shape (len(inputs),)."""
        raise NotImplementedError

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        """Move internal state from t to t + dt [s] with inputs ``u`` held constant."""

    def close(self) -> None:
        """Release external resources (FMU instances, files)."""

    def describe(self) -> dict:
        """Parameters worth recording in the run metadata (JSON-serializable)."""
        return {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
