"""A unit's law written once, symbolically: the :class:`Definition` a unit's ``define`` fills.

A symbolic unit (controllers.compiled.SymbolicUnit) is a discrete-time system at sample period
Ts (fmu_src.model.discrete)::

    y_k = G(x_k, u_k, p, t_k, w_k),     x_{k+1} = F(x_k, u_k, p, t_k, w_k)

Its ``define(b)`` declares, on the Definition ``b``, in CasADi SX:

* ``b.param(name)``: a declared parameter (cosim.core.params.Param). A number or a list of
  numbers (types float, floats, float_or_floats) becomes FMU parameter(s) and ``b.param``
  returns its symbol(s) (``per=ports``: one per port, named ``<name>.<port>``; a list:
  ``<name>[1]`` … ``<name>[n]``); anything else (ports, flags, strings, whole numbers, None) is
  *structural* — it shapes the system and ``b.param`` returns its value. A unit lists floats
  that must be structural in ``SymbolicUnit.structural``.
* ``b.parameter(...)``: an FMU parameter computed from structural values (e.g. gains from poles).
* ``b.input``, ``b.output``, ``b.state`` / ``b.update``, ``b.normal`` (an N(0, 1) draw per
  sample, from the FMU's seeded generator), ``b.t`` (t_k) and ``b.Ts`` (the sample period).
* ``b.continuous`` / ``b.zoh``: continuous-time dynamics of some states, discretized by a
  declared method (controllers.discretize), recorded for the unit's docs.
* ``b.lie(...)`` / ``b.plant(...)``: the plant's Lie terms as inputs, or its model terms
  (controllers.plant_terms).

Helpers for saturation, sign with boundary layer, dead zone, switching, fuzzy sets and RBF
networks are in controllers.blocks.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import sys

import casadi as ca

from cosim.core.params import Param
from fmu_src.model.discrete import (SAMPLE_PERIOD, SEED, Discretization, DiscreteSystem,
                                    MAX_SEED)
from fmu_src.model.lagrange import Parameter, Signal
from controllers import discretize
from controllers.plant_terms import LieInputs, PlantTerms, lie_inputs, lie_term

#: Declared parameter types that become FMU parameters (numbers); the others are structural.
NUMERIC_TYPES = ("float", "floats", "float_or_floats")
#: FMU variable names of the runtime; a declared parameter of such a name (a step's ``time``)
#: is the FMU parameter ``<name>_parameter``.
RESERVED = ("time", SAMPLE_PERIOD, SEED)
#: An infinite parameter value is stored in the FMU as the largest double (FMU values are
#: finite): clipping, comparing and scaling by it behave as with infinity for finite signals.
LARGEST = sys.float_info.max


def fmu_value(value: float) -> float:
    """``value`` as an FMU parameter value: ±inf → ±LARGEST."""
    return math.copysign(LARGEST, value) if math.isinf(value) else float(value)


@dataclass(frozen=True)
class Binding:
    """FMU parameter ``fmu_name`` takes entry ``index`` (None: the scalar) of declared
    parameter ``param``, broadcast to ``per`` ports when ``per`` is given."""

    fmu_name: str
    param: str
    index: int | None = None
    per: int | None = None

    def value(self, values: dict) -> float:
        v = values[self.param]
        if self.per is not None and not isinstance(v, (list, tuple)):
            return fmu_value(v)
        return fmu_value(v if self.index is None else v[self.index])


class Definition:
    """Collects a symbolic unit's system; :meth:`system` returns it (a DiscreteSystem).

    ``values`` are the unit's parameter values: structural ones are read by ``define``,
    numeric ones only give the start values of the FMU parameters. ``declared``: the unit's
    Params by name; ``structural``: names of floats treated as structural; ``sample_period``:
    Ts's start value [s] (the one exact zero-order holds are computed for); ``given``: the
    FMU parameters start at ``values`` (an exported FMU) instead of the declared defaults.
    """

    def __init__(self, name: str, description: str, declared: dict[str, Param],
                 values: dict, structural=(), sample_period: float = 0.002,
                 given: bool = False):
        self.name, self.description, self._given = name, description, given
        self._declared, self._values, self._structural = declared, values, set(structural)
        self.sample_period = float(sample_period)
        self._params: list[tuple[Parameter, ca.SX]] = []
        self.bindings: list[Binding] = []
        self._inputs: list[list] = []   # [Signal, SX, port name]
        self._outputs: list[tuple[Signal, ca.SX]] = []
        self._states: list[tuple[Signal, ca.SX, ca.SX]] = []  # signal, symbol, initial
        self._updates: dict[str, ca.SX] = {}
        self._noises: list[tuple[Signal, ca.SX]] = []
        self._discretizations: list[Discretization] = []
        self._law: list[str] = []
        self._fixed_ts = False
        self.t = ca.SX.sym("t")
        self.Ts = ca.SX.sym(SAMPLE_PERIOD)

    # --- parameters ----------------------------------------------------------------------
    def is_structural(self, name: str) -> bool:
        decl = self._declared[name]
        return (name in self._structural or decl.type not in NUMERIC_TYPES
                or self._values[name] is None)

    def param(self, name: str, per: tuple[str, ...] | list[str] | None = None):
        """Declared parameter ``name``: its symbol(s) if numeric, its value if structural."""
        if name not in self._declared:
            raise KeyError(f"unit {self.name!r} declares no parameter {name!r}; expected one "
                           f"of {sorted(self._declared)}")
        if self.is_structural(name):
            return self._values[name]
        decl, value = self._declared[name], self._values[name]
        bounds = dict(lower=decl.lower if not (decl.lower_open and decl.lower == 0) else
                      -math.inf, upper=decl.upper,
                      positive=decl.lower_open and decl.lower == 0)
        if per is None and not isinstance(value, (list, tuple)):
            fmu_name = f"{name}_parameter" if name in RESERVED else name
            self.bindings.append(Binding(fmu_name, name))
            start = _start(decl, value, None, None, self._given)
            return self._new_parameter(fmu_name, start, decl.unit, decl.doc, **bounds)
        if per is not None:
            if isinstance(value, (list, tuple)) and len(value) != len(per):
                raise ValueError(f"{name} needs one value or {len(per)} values (one per port), "
                                 f"got {list(value)!r}")
            names = [f"{name}.{port}" for port in per]
            starts = [_start(decl, value, i, len(per), self._given) for i in range(len(per))]
        else:
            names = [f"{name}[{i + 1}]" for i in range(len(value))]
            starts = [_start(decl, value, i, len(value), self._given)
                      for i in range(len(value))]
        symbols = []
        for i, fmu_name in enumerate(names):
            self.bindings.append(Binding(fmu_name, name, i, len(per) if per else None))
            symbols.append(self._new_parameter(fmu_name, starts[i], decl.unit,
                                               f"{decl.doc} (entry {i + 1})", **bounds))
        return ca.vertcat(*symbols)

    def parameter(self, name: str, value: float, unit: str = "", doc: str = "",
                  lower: float = -math.inf, upper: float = math.inf, positive: bool = False,
                  tunable: bool = True) -> ca.SX:
        """An FMU parameter not declared as a Param (computed from structural values)."""
        return self._new_parameter(name, fmu_value(value), unit, doc, lower=lower,
                                   upper=upper, positive=positive, tunable=tunable)

    def _new_parameter(self, name, value, unit, doc, lower=-math.inf, upper=math.inf,
                       positive=False, tunable=True) -> ca.SX:
        self._check_name(name)
        sym = ca.SX.sym(name)
        self._params.append((Parameter(name, value, unit, doc, positive=positive, lower=lower,
                                       upper=upper, tunable=tunable), sym))
        return sym

    # --- signals and states --------------------------------------------------------------
    def input(self, name: str, unit: str = "", doc: str = "") -> ca.SX:
        """An input port; its symbol is u_k's entry."""
        self._check_name(name)
        sym = ca.SX.sym(f"in.{name}")
        self._inputs.append([Signal(name, unit, doc), sym, name])
        return sym

    def output(self, name: str, expr, unit: str = "", doc: str = "") -> None:
        """An output port y = expr (of inputs, states, parameters, t, draws). An output that
        has the name of an input (element-wise units) names the FMU's input ``in.<name>``."""
        for entry in self._inputs:
            if entry[2] == name:
                entry[0] = Signal(f"in.{name}", entry[0].unit, entry[0].description)
        if name in {s.name for s, _ in self._outputs}:
            raise ValueError(f"unit {self.name!r}: output {name!r} is declared twice")
        self._outputs.append((Signal(name, unit, doc), ca.SX(expr)))

    def state(self, name: str, initial=0.0, unit: str = "", doc: str = "") -> ca.SX:
        """A state x with x_0 = ``initial`` (a number or an expression of parameters); give
        x_{k+1} with :meth:`update`, :meth:`continuous` or :meth:`zoh`."""
        if name in {s.name for s, _, _ in self._states}:
            raise ValueError(f"unit {self.name!r}: state {name!r} is declared twice")
        sym = ca.SX.sym(f"state.{name}")
        self._states.append((Signal(name, unit, doc), sym, ca.SX(initial)))
        return sym

    def states(self, name: str, size: int, initial=0.0, unit: str = "", doc: str = "") -> ca.SX:
        """``size`` states ``name[1]`` … ``name[size]`` (e.g. adaptive weights), shape
        (size,); ``initial`` a number or ``size`` numbers/expressions."""
        init = list(initial) if isinstance(initial, (list, tuple)) else [initial] * size
        return ca.vertcat(*[self.state(f"{name}[{i + 1}]", init[i], unit,
                                       f"{doc} (entry {i + 1})") for i in range(size)])

    def update(self, state: ca.SX, expr) -> None:
        """x_{k+1} = expr for the state(s) ``state`` (a symbol of :meth:`state`, or a vector
        of them and an expression of the same shape)."""
        state, expr = ca.vertcat(state), ca.vertcat(expr)
        if expr.numel() != state.numel():
            raise ValueError(f"unit {self.name!r}: update of {state.numel()} states with "
                             f"{expr.numel()} expressions")
        known = {sym.name() for _, sym, _ in self._states}
        for i in range(state.numel()):
            if not state[i].is_symbolic() or state[i].name() not in known:
                raise ValueError(f"unit {self.name!r}: update() of {state[i]}, which is not "
                                 "a state of this unit")
            name = state[i].name()
            if name in self._updates:
                raise ValueError(f"unit {self.name!r}: {name} has two updates")
            self._updates[name] = expr[i]

    def normal(self, name: str, doc: str = "") -> ca.SX:
        """An N(0, 1) draw, new at every sample (the FMU's generator, seeded by the unit's
        ``seed`` parameter)."""
        if SEED not in self._declared:
            raise ValueError(f"unit {self.name!r} draws random numbers: it must declare the "
                             "parameter 'seed' (cosim.library.randomness.SEED)")
        sym = ca.SX.sym(f"noise.{name}")
        self._noises.append((Signal(name, "", doc), sym))
        return sym

    def law(self, text: str) -> None:
        """Text added to the law in the unit's generated documentation."""
        self._law.append(text)

    # --- continuous-time parts -----------------------------------------------------------
    def continuous(self, states, rates, method: str = "rk4", substeps: int = 1,
                   why: str = "", start=None, jump=None) -> None:
        """States with dynamics x' = rates(x, inputs, parameters, t), inputs held over the
        sample, discretized by ``method`` "rk4" or "euler" in ``substeps`` steps of Ts/n.
        ``start``: the value the sample's integration starts from (an expression of the
        states and inputs, same shape; default the states themselves), e.g. a filter state
        set to its input at the first sample. ``jump`` (same shape): an impulse at the
        sample, added to the start (an event that resets the state, e.g. a kick)."""
        x, f = ca.vertcat(states), ca.vertcat(rates)
        if method not in ("rk4", "euler") or substeps < 1:
            raise ValueError(f"unit {self.name!r}: continuous() takes method 'rk4' or 'euler' "
                             f"and substeps >= 1, got {method!r}, {substeps!r}")
        step = discretize.rk4 if method == "rk4" else discretize.euler
        x_next = step(x, f, self.t, self.Ts, substeps)
        begin = x
        if start is not None:
            begin = ca.vertcat(start)
            if begin.shape != x.shape:
                raise ValueError(f"unit {self.name!r}: continuous() start has shape "
                                 f"{begin.shape}, the states {x.shape}")
        if jump is not None:
            begin = begin + ca.vertcat(jump)
        if start is not None or jump is not None:
            x_next = ca.substitute([x_next], [x], [begin])[0]
        self.update(x, x_next)
        self._record(x, method, substeps, why)

    def zoh(self, states, A, B, v, why: str = "") -> None:
        """States with linear dynamics x' = A x + B v, A and B constant numbers, v held over
        the sample: exact zero-order hold at the build's Ts (the unit is valid at it only)."""
        x, v = ca.vertcat(states), ca.vertcat(v)
        Ad, Bd = discretize.zoh_matrices(A, B, self.sample_period)
        self.update(x, ca.mtimes(ca.DM(Ad), x) + ca.mtimes(ca.DM(Bd), v))
        self._fixed_ts = True
        self._record(x, "zoh", 1, why)

    def fixed_sample_period(self) -> float:
        """The build's Ts [s] as a number, for laws whose structure depends on it (a delay
        line's length); the unit then runs at that sample period only, as with :meth:`zoh`."""
        self._fixed_ts = True
        return self.sample_period

    def _record(self, x: ca.SX, method: str, substeps: int, why: str) -> None:
        names = tuple(x[i].name().removeprefix("state.") for i in range(x.numel()))
        self._discretizations.append(Discretization(names, method, substeps, why))

    # --- plant information -----------------------------------------------------------------
    def lie(self, output: str, relative_degree: int, controls, unit: str = "") -> LieInputs:
        """The plant's Lie terms of ``output`` as inputs ``lie.*`` (connect ``plant.lie.* ->
        <unit>.lie.*``)."""
        return lie_inputs(self, output, relative_degree, list(controls), unit)

    def lie_term(self, name: str, unit: str = "", doc: str = "") -> ca.SX:
        """One plant Lie output (e.g. "det_A") as input ``lie.<name>``."""
        return lie_term(self, name, unit, doc)

    def plant(self, plant_id: str, **options) -> PlantTerms:
        """The symbolic model of plant ``plant_id``, its nominal parameters as parameters
        ``plant.<P>`` of this unit."""
        from fmu_src.plants import load_plant
        return PlantTerms(self, load_plant(plant_id, **options))

    # --- result --------------------------------------------------------------------------
    def _check_name(self, name: str) -> None:
        taken = ({p.name for p, _ in self._params} | {e[2] for e in self._inputs}
                 | set(RESERVED))
        if name in taken:
            raise ValueError(f"unit {self.name!r}: name {name!r} is declared twice (or is "
                             "reserved)")

    @property
    def input_ports(self) -> tuple[str, ...]:
        return tuple(e[2] for e in self._inputs)

    @property
    def output_ports(self) -> tuple[str, ...]:
        return tuple(s.name for s, _ in self._outputs)

    @property
    def output_units(self) -> tuple[str, ...]:
        return tuple(s.unit for s, _ in self._outputs)

    def system(self, seed: int = 0) -> DiscreteSystem:
        """The DiscreteSystem declared so far; ``seed``: the seed parameter's start value."""
        missing = [s.name for s, sym, _ in self._states if sym.name() not in self._updates]
        if missing:
            raise ValueError(f"unit {self.name!r}: state {missing[0]!r} has no update")
        params = [p for p, _ in self._params]
        symbols = [s for _, s in self._params] + [self.Ts]
        params.append(Parameter(SAMPLE_PERIOD, self.sample_period, "s",
                                "sample period: one update of the state per Ts",
                                positive=not self._fixed_ts,
                                lower=self.sample_period if self._fixed_ts else -math.inf,
                                upper=self.sample_period if self._fixed_ts else math.inf,
                                tunable=False))
        if self._noises:
            seed_sym = ca.SX.sym(SEED)
            symbols.append(seed_sym)
            params.append(Parameter(SEED, float(seed), "", "seed of the N(0, 1) generator",
                                    lower=0.0, upper=float(MAX_SEED), tunable=False))
        x = ca.vertcat(*[sym for _, sym, _ in self._states])
        return DiscreteSystem(
            name=self.name, description=self.description, parameters=params,
            inputs=[e[0] for e in self._inputs], outputs=[s for s, _ in self._outputs],
            states=[s for s, _, _ in self._states], noises=[s for s, _ in self._noises],
            x=x, u=ca.vertcat(*[e[1] for e in self._inputs]), p=ca.vertcat(*symbols),
            t=self.t, w=ca.vertcat(*[s for _, s in self._noises]),
            F=ca.vertcat(*[self._updates[sym.name()] for _, sym, _ in self._states]),
            G=ca.vertcat(*[e for _, e in self._outputs]),
            x0=ca.vertcat(*[init for _, _, init in self._states]),
            sample_period=self.sample_period, fixed_sample_period=self._fixed_ts,
            law="\n\n".join(self._law), discretizations=list(self._discretizations))


def _start(decl: Param, value, index: int | None, n: int | None, given: bool) -> float:
    """Start value of an FMU parameter built from ``decl``: the ``value`` given if ``given``,
    else the declared default (or example) where it has the shape, else the value given. (A
    unit sets every value before initialization, so its shared build takes the defaults; an
    exported FMU takes the values asked for.)"""
    for candidate in ((value,) if given else (decl.default, decl.example, value)):
        if isinstance(candidate, (int, float)) and not isinstance(candidate, bool):
            return fmu_value(candidate)
        if index is not None and isinstance(candidate, (list, tuple)) and len(candidate) == n:
            return fmu_value(candidate[index])
    raise ValueError(f"parameter {decl.name!r}: no start value for entry {index}")
