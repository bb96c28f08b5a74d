"""What a model-based law takes from the plant: its Lie terms (as inputs connected from the
plant FMU's ``lie.*`` outputs) or its symbolic model terms (M, c, G, … of fmu_src's PlantModel,
with the plant's nominal parameters as the controller's own parameters).

Used through controllers.symbolic.Definition: ``b.lie(...)`` and ``b.plant(...)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from fmu_src.model.lagrange import PlantModel
from fmu_src.model.lie_outputs import PREFIX as LIE_PREFIX, a_name, b_name, xi_name


@dataclass(frozen=True)
class LieInputs:
    """The Lie terms of one controlled output y of relative degree r, as input symbols:
    xi (r,) = [y, L_f y, …, L_f^{r−1} y], b = L_f^r y, A (1, m) = the decoupling row, so that
    y^(r) = b + A u."""

    xi: ca.SX
    b: ca.SX
    A: ca.SX


def lie_inputs(b, output: str, relative_degree: int, controls: list[str],
               unit: str = "") -> LieInputs:
    """Declare the inputs ``lie.xi_<y>_<k>``, ``lie.b_<y>``, ``lie.A_<y>_<u>`` on definition
    ``b`` (names as the plant FMU's outputs, fmu_src.model.lie_outputs)."""
    per = unit or "1"
    xi = [b.input(xi_name(output, k), unit if k == 0 else f"{per}/s^{k}",
                  f"L_f^{k} {output} from the plant") for k in range(relative_degree)]
    drift = b.input(b_name(output), f"{per}/s^{relative_degree}",
                    f"L_f^{relative_degree} {output} from the plant")
    row = [b.input(a_name(output, c), "", f"L_g{c} L_f^{relative_degree - 1} {output} from "
                   "the plant") for c in controls]
    return LieInputs(ca.vertcat(*xi), drift, ca.horzcat(*row))


def lie_term(b, name: str, unit: str = "", doc: str = "") -> ca.SX:
    """One plant Lie output by its name without the prefix (e.g. ``"det_A"``), as an input."""
    return b.input(f"{LIE_PREFIX}{name}", unit, doc or f"{LIE_PREFIX}{name} from the plant")


class PlantTerms:
    """A plant's symbolic model evaluated at the controller's symbols.

    Every tunable plant parameter P becomes the controller parameter ``plant.P`` (its nominal
    value as the default, its unit and bounds); the start-value parameters of the plant enter
    as their nominal constants. Methods return SX expressions: ``M(q)`` (nq, nq), ``c(q, qd)``,
    ``G(q)``, ``D(q, qd)`` (∂D/∂q'), ``input_matrix(q)`` (nq, nu), ``f(x)``, ``g(x)`` (nx, nu),
    ``rhs(x, u, d)``, ``h(x)``.
    """

    def __init__(self, b, model: PlantModel):
        self.model = model
        entries = []
        for prm in model.parameters:
            if prm.tunable:
                entries.append(b.parameter(f"plant.{prm.name}", prm.value, prm.unit,
                                           f"nominal {prm.description} (plant {model.name})",
                                           lower=prm.lower, upper=prm.upper,
                                           positive=prm.positive))
            else:
                entries.append(ca.SX(prm.value))
        self.p = ca.vertcat(*entries)

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nx(self) -> int:
        return self.model.nx

    def parameter(self, name: str) -> ca.SX:
        """The controller's symbol for plant parameter ``name``."""
        return self.p[[prm.name for prm in self.model.parameters].index(name)]

    def _x(self, q, qd=None) -> ca.SX:
        rest = self.model.nx - 2 * self.nq
        qd = ca.SX.zeros(self.nq) if qd is None else ca.vertcat(qd)
        return ca.vertcat(ca.vertcat(q), qd, ca.SX.zeros(rest))

    def _call(self, name: str, *args) -> ca.SX:
        return self.model.function(name)(*args, self.p)

    def M(self, q) -> ca.SX:
        return self._call("M", self._x(q))

    def c(self, q, qd) -> ca.SX:
        return self._call("c", self._x(q, qd))

    def G(self, q) -> ca.SX:
        return self._call("G", self._x(q))

    def D(self, q, qd) -> ca.SX:
        return self._call("D", self._x(q, qd))

    def input_matrix(self, q) -> ca.SX:
        """∂Q/∂u (nq, nu): the generalized forces per unit of each plant input (Q is affine in
        u, so this is exact)."""
        u = ca.SX.sym("u", self.model.u.numel())
        d = ca.SX.zeros(self.model.d.numel())
        return ca.jacobian(self._call("Q", self._x(q), u, d), u)

    def f(self, x) -> ca.SX:
        return self._call("f", ca.vertcat(x))

    def g(self, x) -> ca.SX:
        return self._call("g", ca.vertcat(x))

    def h(self, x) -> ca.SX:
        return self._call("h", ca.vertcat(x))

    def rhs(self, x, u, d=None) -> ca.SX:
        d = ca.SX.zeros(self.model.d.numel()) if d is None else ca.vertcat(d)
        return self._call("rhs", ca.vertcat(x), ca.vertcat(u), d)
