"""Euler–Lagrange equations of a plant from its energies, in CasADi SX.

A plant module describes its robot with a :class:`PlantBuilder`: generalized coordinates, named
parameters, control inputs u and disturbance inputs d, kinetic energy T(q, q'), potential energy
V(q), Rayleigh dissipation D(q, q') and generalized forces Q(q, q', z, u, d) (affine in u and
d). Optional first-order states z (e.g. a motor current) have their own equations
z' = r(q, q', z, u, d) (affine in u and d). :meth:`PlantBuilder.derive` forms

    M(q) q'' + c(q, q') + G(q) + ∂D/∂q' = Q(q, q', z, u, d)

with M = ∂²T/∂q'², c = (∂²T/∂q'∂q) q' − ∂T/∂q, G = ∂V/∂q, and the first-order state space with
x = [q; q'; z] (all positions, then all velocities, then the first-order states):

    x' = f(x) + g(x) u + g_d(x) d,      y = h(x).

A coordinate may have its Euler–Lagrange equation formed from energies of its own
(:meth:`PlantBuilder.own_equation`): the rest of the system then does not act back on it
(a one-way coupling such as an imposed hub motion), and M is no longer symmetric.

Nothing here knows about any particular plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import casadi as ca

from fmu_src.model.ranges import Range, check


@dataclass(frozen=True)
class Parameter:
    """A named plant parameter. ``value`` in SI ``unit``.

    Its physical range, declared with it: ``positive`` means strictly > 0 (inertias, lengths,
    stiffnesses that must not vanish), ``lower``/``upper`` are inclusive (damping >= 0); see
    :attr:`range`. The range is in the FMU's modelDescription.xml (min/max), checked by the FMU
    and by the scenario and CLI checks (fmu_src.parameter_check).
    ``tunable`` parameters may change during a run; the others are fixed at initialization.
    ``deviation_of`` names the parameter P of a true-plant deviation ``delta.P``
    (fmu_src.model.deviations): P + delta.P must be in P's range.
    """

    name: str
    value: float
    unit: str
    description: str
    positive: bool = False
    lower: float = -math.inf
    upper: float = math.inf
    tunable: bool = True
    deviation_of: str = ""

    def __post_init__(self):
        check(self.name, self.value, self.range, self.unit)  # ParameterRangeError

    @property
    def range(self) -> Range:
        """The declared physical range (fmu_src.model.ranges)."""
        return Range.declared(self.positive, self.lower, self.upper)


@dataclass(frozen=True)
class Signal:
    """A named input or output port: name, SI unit, description."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True)
class Coordinate:
    """A generalized coordinate with its SX position and velocity symbols."""

    name: str
    unit: str
    description: str
    pos: ca.SX = field(compare=False)
    vel: ca.SX = field(compare=False)

    @property
    def rate_unit(self) -> str:
        return f"{self.unit}/s"


@dataclass(frozen=True)
class FirstOrderState:
    """A state z with a first-order equation z' = rate, appended after [q; q'] in x."""

    name: str
    unit: str
    description: str
    sym: ca.SX = field(compare=False)


@dataclass(frozen=True)
class Output:
    """An output y_i = h_i(x, p) with its port description."""

    signal: Signal
    expr: ca.SX = field(compare=False)


@dataclass(frozen=True)
class RangeLimit:
    """A physical range lo <= expr(x, p) <= hi checked by the FMU after every step.

    ``severity`` is "error" (the step fails) or "warning" (logged once per excursion).
    ``expr``, ``lo`` and ``hi`` are SX expressions of x and p; ``what`` names the checked quantity.
    """

    what: str
    expr: ca.SX = field(compare=False)
    lo: ca.SX = field(compare=False)
    hi: ca.SX = field(compare=False)
    severity: str
    explanation: str


@dataclass
class PlantModel:
    """The derived plant: symbols, expressions and CasADi Functions of every piece.

    Shapes: x (nx,) = [q (nq,); q' (nq,); z (nx − 2 nq,)], u (nu,), d (nd,), p (np,), f (nx,),
    g (nx, nu), g_d (nx, nd), h (ny,). Functions take (x, p) or (x, u, d, p) as noted on each
    attribute.
    """

    name: str
    description: str
    coordinates: list[Coordinate]
    parameters: list[Parameter]
    inputs: list[Signal]
    disturbances: list[Signal]
    outputs: list[Output]
    limits: list[RangeLimit]
    solver: dict
    x: ca.SX
    u: ca.SX
    d: ca.SX
    p: ca.SX
    M: ca.SX
    c: ca.SX
    G: ca.SX
    dissipation_force: ca.SX
    Q: ca.SX
    f: ca.SX
    g: ca.SX
    g_d: ca.SX
    h: ca.SX
    x0: ca.SX
    energy: ca.SX
    #: Outputs to feedback-linearize (one per control input); None: the first nu outputs.
    controlled_outputs: list[str] | None = None
    #: First-order states z, in their order in x after [q; q'].
    first_order: list[FirstOrderState] = field(default_factory=list)

    @property
    def nx(self) -> int:
        return self.x.numel()

    @property
    def nq(self) -> int:
        """Number of generalized coordinates."""
        return len(self.coordinates)

    @property
    def state_names(self) -> list[str]:
        return ([c.name for c in self.coordinates] + [f"{c.name}_dot" for c in self.coordinates]
                + [z.name for z in self.first_order])

    @property
    def state_units(self) -> list[str]:
        return ([c.unit for c in self.coordinates] + [c.rate_unit for c in self.coordinates]
                + [z.unit for z in self.first_order])

    @property
    def parameter_values(self) -> list[float]:
        return [prm.value for prm in self.parameters]

    @property
    def rhs(self) -> ca.SX:
        """x' = f + g u + g_d d, shape (nx,)."""
        return self.f + ca.mtimes(self.g, self.u) + ca.mtimes(self.g_d, self.d)

    def function(self, name: str) -> ca.Function:
        """CasADi Function of one piece: M, c, G, D (∂D/∂q'), Q, f, g, g_d, rhs, h, x0, energy."""
        xp, xudp = ("x", "p"), ("x", "u", "d", "p")
        table = {
            "M": (xp, self.M), "c": (xp, self.c), "G": (xp, self.G),
            "D": (xp, self.dissipation_force), "Q": (xudp, self.Q), "f": (xp, self.f),
            "g": (xp, self.g), "g_d": (xp, self.g_d), "rhs": (xudp, self.rhs),
            "h": (xp, self.h), "x0": (("p",), self.x0), "energy": (xp, self.energy),
        }
        if name not in table:
            raise KeyError(f"unknown model function {name!r}; expected one of {sorted(table)}")
        arg_names, expr = table[name]
        symbols = {"x": self.x, "u": self.u, "d": self.d, "p": self.p}
        return ca.Function(name, [symbols[a] for a in arg_names], [expr], list(arg_names), [name])

    def parameter(self, name: str) -> Parameter:
        for prm in self.parameters:
            if prm.name == name:
                return prm
        raise KeyError(f"plant {self.name!r} has no parameter {name!r}; "
                       f"expected one of {[q.name for q in self.parameters]}")

    def with_values(self, values: dict[str, float]) -> "PlantModel":
        """A copy whose parameter defaults are replaced by ``values`` (unknown names raise)."""
        known = {prm.name for prm in self.parameters}
        unknown = sorted(set(values) - known)
        if unknown:
            raise KeyError(f"plant {self.name!r} has no parameter {unknown[0]!r}; "
                           f"expected one of {sorted(known)}")
        new = [Parameter(**{**prm.__dict__, "value": float(values.get(prm.name, prm.value))})
               for prm in self.parameters]
        clone = PlantModel(**self.__dict__)
        clone.parameters = new
        return clone


class PlantBuilder:
    """Collects a plant's symbols and energies, then :meth:`derive` gives its PlantModel."""

    def __init__(self, name: str, description: str):
        self.name = name
        self.description = description
        self._parameters: list[Parameter] = []
        self._psyms: list[ca.SX] = []
        self._coordinates: list[Coordinate] = []
        self._first_order: list[FirstOrderState] = []
        self._rates: dict[str, ca.SX] = {}
        self._own_energies: dict[str, tuple[ca.SX, ca.SX, ca.SX]] = {}
        self._inputs: list[tuple[Signal, ca.SX]] = []
        self._disturbances: list[tuple[Signal, ca.SX]] = []
        self._outputs: list[Output] = []
        self._limits: list[RangeLimit] = []
        self.T = ca.SX(0)
        self.V = ca.SX(0)
        self.D = ca.SX(0)
        self.Q: ca.SX | None = None
        self.solver = {"method": "rk4", "step": 5e-4}
        self.controlled_outputs: list[str] | None = None

    # --- symbols -------------------------------------------------------------------------
    def parameter(self, name: str, value: float, unit: str, description: str, **kw) -> ca.SX:
        """Declare a parameter and return its SX symbol."""
        self._check_name(name)
        sym = ca.SX.sym(name)
        self._parameters.append(Parameter(name, float(value), unit, description, **kw))
        self._psyms.append(sym)
        return sym

    def coordinate(self, name: str, unit: str, description: str) -> Coordinate:
        """Declare a generalized coordinate; its velocity is named ``<name>_dot``."""
        self._check_name(name, coordinate=True)
        c = Coordinate(name, unit, description, ca.SX.sym(name), ca.SX.sym(f"{name}_dot"))
        self._coordinates.append(c)
        return c

    def first_order_state(self, name: str, unit: str, description: str) -> ca.SX:
        """Declare a first-order state z (after [q; q'] in x) and return its SX symbol; give its
        equation with :meth:`rate`. Q, V, D and the outputs may use it; T may not."""
        self._check_name(name, coordinate=True)
        z = FirstOrderState(name, unit, description, ca.SX.sym(name))
        self._first_order.append(z)
        return z.sym

    def rate(self, state: ca.SX, expr) -> None:
        """z' = expr(q, q', z, u, d, p) for a first-order state z (affine in u and d)."""
        found = [z for z in self._first_order if ca.is_equal(z.sym, state)]
        if not found:
            raise ValueError(f"plant {self.name!r}: rate() of {state}, which is not a "
                             "first-order state of this plant")
        self._rates[found[0].name] = ca.SX(expr)

    def own_equation(self, coordinate: Coordinate, T=0, V=0, D=0) -> None:
        """Form the Euler–Lagrange equation of ``coordinate`` from the energies T, V, D given
        here instead of the plant's (its generalized force stays Q). The other coordinates do
        not act back on it unless these energies couple them: e.g. a hub whose motion is
        imposed on a beam that does not react on it."""
        if coordinate not in self._coordinates:
            raise ValueError(f"plant {self.name!r}: own_equation() of an undeclared coordinate")
        self._own_energies[coordinate.name] = (ca.SX(T), ca.SX(V), ca.SX(D))

    def input(self, name: str, unit: str, description: str) -> ca.SX:
        """Declare a control input (enters g(x) u)."""
        self._check_name(name)
        sym = ca.SX.sym(name)
        self._inputs.append((Signal(name, unit, description), sym))
        return sym

    def disturbance(self, name: str, unit: str, description: str) -> ca.SX:
        """Declare a disturbance input (enters g_d(x) d; default 0 in the FMU)."""
        self._check_name(name)
        sym = ca.SX.sym(name)
        self._disturbances.append((Signal(name, unit, description), sym))
        return sym

    def output(self, name: str, expr, unit: str, description: str) -> None:
        """Declare an output y = expr(x, p)."""
        self._check_name(name)
        self._outputs.append(Output(Signal(name, unit, description), ca.SX(expr)))

    def limit(self, what: str, expr, lo, hi, severity: str, explanation: str) -> None:
        """Declare a physical range lo <= expr <= hi (see :class:`RangeLimit`)."""
        if severity not in ("error", "warning"):
            raise ValueError(f"limit {what!r}: severity must be 'error' or 'warning'")
        self._limits.append(RangeLimit(what, ca.SX(expr), ca.SX(lo), ca.SX(hi), severity,
                                       explanation))

    def _check_name(self, name: str, coordinate: bool = False) -> None:
        """FMU variables (parameters, inputs, outputs) and coordinates are two namespaces."""
        if coordinate:
            taken = ({c.name for c in self._coordinates}
                     | {f"{c.name}_dot" for c in self._coordinates}
                     | {z.name for z in self._first_order})
        else:
            taken = ({p.name for p in self._parameters}
                     | {s.name for s, _ in self._inputs + self._disturbances}
                     | {o.signal.name for o in self._outputs})
        if name in taken:
            raise ValueError(f"plant {self.name!r}: name {name!r} is declared twice")

    # --- derivation ----------------------------------------------------------------------
    def derive(self, initial_state: dict[str, float] | None = None) -> PlantModel:
        """Form the Euler–Lagrange equations and the state space.

        ``initial_state`` gives defaults of the start-value parameters ``<state>_0``
        (missing ones are 0).
        """
        coords = self._coordinates
        if not coords:
            raise ValueError(f"plant {self.name!r} declares no coordinates")
        q = ca.vertcat(*[c.pos for c in coords])
        qd = ca.vertcat(*[c.vel for c in coords])
        z = ca.vertcat(*[s.sym for s in self._first_order])
        x = ca.vertcat(q, qd, z)
        u = ca.vertcat(*[s for _, s in self._inputs])
        d = ca.vertcat(*[s for _, s in self._disturbances])
        n = q.numel()
        Q = ca.SX.zeros(n) if self.Q is None else ca.vertcat(self.Q)
        if Q.shape != (n, 1):
            raise ValueError(f"plant {self.name!r}: Q has shape {Q.shape}, expected ({n}, 1)")
        missing = [s.name for s in self._first_order if s.name not in self._rates]
        if missing:
            raise ValueError(f"plant {self.name!r}: first-order state {missing[0]!r} has no "
                             "rate()")
        if z.numel() and any(ca.depends_on(T, z) for T in
                             [self.T] + [e[0] for e in self._own_energies.values()]):
            raise ValueError(f"plant {self.name!r}: the kinetic energy depends on a first-order "
                             "state")

        M, c, G, Dq = _lagrange_terms(self.T, self.V, self.D, q, qd)
        for k, cc in enumerate(coords):
            if cc.name in self._own_energies:
                own = _lagrange_terms(*self._own_energies[cc.name], q, qd)
                for full, row in zip((M, c, G, Dq), own):
                    full[k, :] = row[k, :]
        uw = ca.vertcat(u, d)
        rates = ca.vertcat(*[self._rates[s.name] for s in self._first_order])
        forces = ca.vertcat(Q, rates)  # the parts of the state space that take the inputs
        B_all = ca.jacobian(forces, uw) if uw.numel() else ca.SX.zeros(forces.numel(), 0)
        if uw.numel() and ca.depends_on(B_all, uw):
            raise ValueError(f"plant {self.name!r}: generalized forces Q or first-order rates "
                             "are not affine in the inputs and disturbances")
        forces0 = (ca.substitute(forces, uw, ca.DM.zeros(uw.numel())) if uw.numel()
                   else forces)
        Minv_rhs = ca.solve(M, ca.horzcat(forces0[:n, :] - c - G - Dq, B_all[:n, :]))
        nu = u.numel()
        f = ca.vertcat(qd, Minv_rhs[:, 0], forces0[n:, :])
        B_x = ca.vertcat(ca.SX.zeros(n, uw.numel()), Minv_rhs[:, 1:], B_all[n:, :])
        g, g_d = B_x[:, :nu], B_x[:, nu:]

        initial_state = dict(initial_state or {})
        names = ([cc.name for cc in coords] + [f"{cc.name}_dot" for cc in coords]
                 + [s.name for s in self._first_order])
        units = ([cc.unit for cc in coords] + [cc.rate_unit for cc in coords]
                 + [s.unit for s in self._first_order])
        unknown = sorted(set(initial_state) - set(names))
        if unknown:
            raise KeyError(f"plant {self.name!r}: initial state names unknown state "
                           f"{unknown[0]!r}; expected one of {names}")
        x0 = [self.parameter(f"{nm}_0", initial_state.get(nm, 0.0), un,
                             f"initial value of {nm}", tunable=False)
              for nm, un in zip(names, units)]

        p = ca.vertcat(*self._psyms)
        return PlantModel(
            name=self.name, description=self.description, coordinates=list(coords),
            parameters=list(self._parameters), inputs=[s for s, _ in self._inputs],
            disturbances=[s for s, _ in self._disturbances], outputs=list(self._outputs),
            limits=list(self._limits), solver=dict(self.solver),
            x=x, u=u, d=d, p=p, M=M, c=c, G=G, dissipation_force=Dq, Q=Q,
            f=ca.simplify(f), g=ca.simplify(g), g_d=ca.simplify(g_d),
            h=ca.vertcat(*[o.expr for o in self._outputs]), x0=ca.vertcat(*x0),
            energy=self.T + self.V, controlled_outputs=self.controlled_outputs,
            first_order=list(self._first_order),
        )


def _lagrange_terms(T: ca.SX, V: ca.SX, D: ca.SX, q: ca.SX, qd: ca.SX
                    ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """M (n, n), c (n,), G (n,), ∂D/∂q' (n,) of the energies T, V, D in coordinates q (n,)."""
    dT_dqd = ca.gradient(T, qd)
    M = ca.jacobian(dT_dqd, qd)
    c = ca.mtimes(ca.jacobian(dT_dqd, q), qd) - ca.gradient(T, q)
    return M, c, ca.gradient(V, q), ca.gradient(D, qd)
