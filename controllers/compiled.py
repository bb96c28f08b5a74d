"""SymbolicUnit: a unit written as a symbolic Definition (controllers.symbolic), compiled to C by
the same code generation and runtime as the plants, and run in-process as an FMU.

One definition gives three things:

* the in-process unit: ``PID("pid", kp=2.0)`` builds (once per structure, cached by content in
  ``$FLEXCOSIM_CACHE/units``) the unit's co-simulation FMU and steps it through its FMI
  functions exactly as a plant FMU is stepped (cosim.core.fmu_unit.FmuUnit: ctypes buffers
  allocated once, no Python allocation per step); the unit's parameter values are set before
  initialization, the sample period Ts is the communication step × the unit's ``period``
  (the FMU is found in the cache by a key made of the system's expressions and variables, so
  a cached unit generates and compiles no code);
* the exported FMU (:func:`controller_fmu`, ``flexcosim gen-controller``), FMI 2.0 or 3.0,
  the parameter values given as start values;
* its documentation (documentation/index.html in the FMU): the law, its discretization, the
  parameters.

A unit type subclasses :class:`SymbolicUnit`, registers with ``@register(name, role=...,
params=(...))`` and implements ``define(self, b)``; ``check(self, values)`` may test values
against each other (``ValueError``). Parameters are read in ``define`` through ``b.param``
only, so one build serves every value of the numeric parameters; a unit's values are
``unit.values``. (No ``__getattr__``: it would slow every attribute access of the per-step
path.)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import inspect
import json
import math
from pathlib import Path

import numpy as np

from cosim.core.fmu_unit import FmuUnit
from cosim.core.native import Clock, NativeUnit
from cosim.core.params import Param, check_all
from fmu_src.conventions import DEFAULT_STEP
from fmu_src.export.discrete import build_discrete_fmu, discrete_fmu
from fmu_src.model.discrete import SAMPLE_PERIOD, SEED, DiscreteSystem
from controllers.symbolic import Binding, Definition, NUMERIC_TYPES

#: A unit's Ts before its first reset with the run's step, and an exported FMU's default.
DEFAULT_SAMPLE_PERIOD = DEFAULT_STEP
#: A declared parameter of this name gives the Ts a unit's exact discretizations are built for.
SAMPLE_PERIOD_PARAM = "ts"


@dataclass(frozen=True)
class Build:
    """A definition compiled: its system, FMU file, parameter bindings and ports."""

    system: DiscreteSystem
    path: Path
    bindings: tuple[Binding, ...]
    input_ports: tuple[str, ...]
    output_ports: tuple[str, ...]
    output_units: tuple[str, ...]


_BUILDS: dict[str, Build] = {}


class SymbolicUnit(FmuUnit):
    """Base of units defined symbolically; see the module docstring."""

    #: Names of float parameters that shape the system (their values are built in).
    structural: tuple[str, ...] = ()

    def define(self, b: Definition) -> None:
        """Declare the unit's inputs, outputs, states, updates on ``b``."""
        raise NotImplementedError

    def check(self, values: dict) -> None:
        """Raise ValueError for values that each pass their declaration but not together."""

    def __init__(self, name: str, **values):
        values = _prepared(type(self), values)
        build = _build(type(self), values)
        self.values = values
        self._build = build
        super().__init__(name, build.path, {b.fmu_name: b.value(values) for b in build.bindings})
        self.inputs, self.outputs = build.input_ports, build.output_ports
        self.output_units = build.output_units
        self._stateless = build.system.nx == 0
        self._t = self._reset_dt = math.nan
        self.reset(0.0, build.system.sample_period)

    @property
    def seed(self) -> int | None:
        """The seed of a random unit (drawn at construction if none was given)."""
        return self.values.get(SEED)

    @property
    def system(self) -> DiscreteSystem:
        return self._build.system

    # --- stepping: FmuUnit's, with Ts from the step and the unit's own time ----------------
    def reset(self, t0: float, dt: float) -> None:
        """Initialize at ``t0`` with Ts = ``dt`` × period."""
        ts = dt * self.period
        system = self.system
        if system.fixed_sample_period and not math.isclose(ts, system.sample_period,
                                                           rel_tol=1e-12):
            raise ValueError(
                f"unit {self.name!r}: its exact zero-order-hold discretization was built for "
                f"Ts = {system.sample_period:g} s (parameter {SAMPLE_PERIOD_PARAM!r}), but it "
                f"runs at {ts:g} s (step {dt:g} s x period {self.period})")
        self.parameters[SAMPLE_PERIOD] = ts
        super().reset(t0, dt)
        self._t0, self._ts, self._k, self._reset_dt = t0, ts, 0, dt
        self._t = t0

    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        """Outputs at t. A unit without state may be asked at any t (it restarts there); one
        with state only at its own time (the time of its last reset or advance)."""
        if t != self._t:
            self._move_to(t)
        return FmuUnit.output(self, t, u)  # not super(): no object made per step

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        FmuUnit.advance(self, t, dt, u)
        self._k += 1 if dt == self._ts else round(dt / self._ts)
        self._t = self._t0 + self._k * self._ts  # the FMU's own t_k (runtime/fcs_discrete.h)

    def _move_to(self, t: float) -> None:
        if self._stateless:
            self.reset(t, self._reset_dt)
        elif abs(t - self._t) <= 1e-9 * max(1.0, abs(t)):  # the same sample, up to round-off
            self._t = t
        else:
            raise ValueError(f"unit {self.name!r}: outputs asked at t = {t:.9g} s, but the unit "
                             f"is at t = {self._t:.9g} s (a unit with state moves by advance)")

    def native(self) -> NativeUnit:
        """FmuUnit's, with the unit's own time (a loop in C keeps it as :meth:`advance`)."""
        return replace(FmuUnit.native(self), clock=Clock(
            self._t0, self._ts, self._k, self._stateless, self._stand_at, self._move_to))

    def _stand_at(self, k: int) -> None:
        self._k = k
        self._t = self._t0 + k * self._ts

    def describe(self) -> dict:
        """The parameter values (infinities as None) and the FMU behind the unit."""
        return {"type": self.type_name, **{k: _json(v) for k, v in self.values.items()},
                "fmu": super().describe()}


def _json(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, tuple):
        return [_json(v) for v in value]
    return value


def _declared(cls) -> dict[str, Param]:
    from cosim.core.registry import unit_type
    if not getattr(cls, "type_name", ""):
        raise TypeError(f"{cls.__name__} is not a registered unit type (decorate it with "
                        "cosim.core.registry.register)")
    return {p.name: p for p in unit_type(cls.type_name).params}


def _prepared(cls, values: dict) -> dict:
    """The checked values after the unit's own cross-checks, with a seed drawn if none."""
    values = dict(values)
    cls.check(cls.__new__(cls), values)
    if SEED in _declared(cls) and values.get(SEED) is None:
        from cosim.library.randomness import fresh_seed
        values[SEED] = fresh_seed()
    return values


def _structure_key(cls, values: dict) -> str:
    """What shapes the system: structural values, the lengths of numeric lists, None-ness."""
    parts = [cls.__module__, cls.__qualname__]
    for name, decl in _declared(cls).items():
        value = values.get(name)
        if name == SEED:
            continue
        if name in cls.structural or decl.type not in NUMERIC_TYPES or value is None:
            parts.append([name, value])
        else:
            parts.append([name, len(value) if isinstance(value, (list, tuple)) else "scalar"])
    return json.dumps(parts, default=repr)


def definition(cls, values: dict, given: bool = False,
               sample_period: float | None = None) -> Definition:
    """The filled Definition of unit type ``cls`` for ``values`` (checked)."""
    if sample_period is None:
        sample_period = values.get(SAMPLE_PERIOD_PARAM) or DEFAULT_SAMPLE_PERIOD
    doc = inspect.cleandoc(cls.__doc__ or cls.type_name)
    summary = " ".join(doc.split("\n\n")[0].split())  # the first paragraph, one line
    b = Definition(cls.type_name, summary, _declared(cls), values, cls.structural,
                   sample_period, given)
    b.law(doc)
    cls.define(cls.__new__(cls), b)
    return b


def _build(cls, values: dict) -> Build:
    key = _structure_key(cls, values)
    if key not in _BUILDS:
        b = definition(cls, values)
        system = b.system()
        bindings = list(b.bindings) + ([Binding(SEED, SEED)] if system.random else [])
        path = discrete_fmu(system)
        _BUILDS[key] = Build(system, path, tuple(bindings), b.input_ports, b.output_ports,
                             b.output_units)
    return _BUILDS[key]


def controller_fmu(type_name: str, values: dict, output: Path | str,
                   fmi_version: int | str = 2) -> Path:
    """The FMU of symbolic unit type ``type_name`` with parameter ``values`` as start values
    (``Ts`` among them sets the sample period, default 2 ms) at ``output``."""
    from cosim.core.registry import unit_type
    entry = unit_type(type_name)
    if not (isinstance(entry.factory, type) and issubclass(entry.factory, SymbolicUnit)):
        raise ValueError(f"unit type {type_name!r} is a Python unit ({entry.module}); only "
                         "symbolic units can be exported as FMUs")
    values = dict(values)
    sample_period = float(values.pop(SAMPLE_PERIOD, DEFAULT_SAMPLE_PERIOD))
    if not (sample_period > 0 and math.isfinite(sample_period)):
        raise ValueError(f"Ts must be a finite number of seconds > 0, got {sample_period!r}")
    values = check_all(entry.params, values, f"unit type {type_name!r}")
    entry.factory.check(entry.factory.__new__(entry.factory), values)
    b = definition(entry.factory, values, given=True, sample_period=sample_period)
    return build_discrete_fmu(b.system(seed=values.get(SEED) or 0), output, fmi_version)
