"""A discrete-time system at sample period Ts, in CasADi SX: what a controller FMU computes.

At sample k (time t_k = t_0 + k·Ts), with state x_k, inputs u_k, parameters p and the draws
w_k (nw independent N(0, 1) numbers of sample k, supplied by the runtime)::

    y_k     = G(x_k, u_k, p, t_k, w_k)        outputs, computed from the current inputs
    x_{k+1} = F(x_k, u_k, p, t_k, w_k)        state update, inputs held over the sample
    x_0     = x0(p)

The sample period ``Ts`` and, where the system draws random numbers, the generator's ``seed``
are parameters like the others (the last two of p). :class:`DiscreteSystem` is built by
controllers.symbolic.Definition and exported by fmu_src.export.discrete_build; it offers the
attributes the shared code generation reads from a plant (``x``, ``u``, ``d``, ``p``, ``rhs``,
``h``, ``x0``, ``limits``), with F in the place of the right-hand side, G in that of the
outputs, and the runtime's auxiliary inputs [t_k; w_k] in that of the disturbances.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from fmu_src.model.lagrange import Parameter, Signal

#: Names of the parameters every discrete-time system may have besides its own.
SAMPLE_PERIOD = "Ts"
SEED = "seed"
#: Largest seed: seeds are FMU parameters (doubles), whole numbers up to 2^53 are exact.
MAX_SEED = 2**53


@dataclass(frozen=True)
class Discretization:
    """How some states' continuous-time dynamics became part of F: ``method`` (zoh, rk4,
    euler), ``substeps`` per sample, the states, and why this method was chosen."""

    states: tuple[str, ...]
    method: str
    substeps: int
    reason: str


@dataclass
class DiscreteSystem:
    """The symbols and expressions of a discrete-time system; shapes x (nx,), u (nu,),
    p (np,), w (nw,), F (nx,), G (ny,), x0 (nx,).

    ``inputs``, ``outputs`` and ``states`` describe the entries of u, G and x (FMU variable
    names); ``parameters`` those of p. ``sample_period`` is Ts's start value; with
    ``fixed_sample_period`` the system is valid at that Ts only (an exact zero-order-hold
    discretization was computed for it) and Ts may not be changed. ``law`` is the text of the
    law for the generated documentation, ``discretizations`` how continuous dynamics were
    discretized.
    """

    name: str
    description: str
    parameters: list[Parameter]
    inputs: list[Signal]
    outputs: list[Signal]
    states: list[Signal]
    noises: list[Signal]
    x: ca.SX
    u: ca.SX
    p: ca.SX
    t: ca.SX
    w: ca.SX
    F: ca.SX
    G: ca.SX
    x0: ca.SX
    sample_period: float
    fixed_sample_period: bool = False
    law: str = ""
    discretizations: list[Discretization] = field(default_factory=list)

    # --- sizes ---------------------------------------------------------------------------
    @property
    def nx(self) -> int:
        return self.x.numel()

    @property
    def nq(self) -> int:
        """No generalized coordinates (read by the shared model table)."""
        return 0

    @property
    def n_inputs(self) -> int:
        """Inputs set by the importer (the first entries of the functions' u argument)."""
        return self.u.numel()

    @property
    def nw(self) -> int:
        return self.w.numel()

    # --- what the shared code generation reads, in a plant's terms -----------------------
    @property
    def d(self) -> ca.SX:
        """The runtime's auxiliary inputs [t_k; w_k], after the inputs in the u argument."""
        return ca.vertcat(self.t, self.w)

    @property
    def rhs(self) -> ca.SX:
        """F: in the place of a plant's right-hand side."""
        return self.F

    @property
    def h(self) -> ca.SX:
        """G: in the place of a plant's outputs."""
        return self.G

    @property
    def limits(self) -> list:
        return []

    # --- parameters ----------------------------------------------------------------------
    def parameter_index(self, name: str) -> int:
        """Index of parameter ``name`` in p (KeyError naming the known ones otherwise)."""
        for i, prm in enumerate(self.parameters):
            if prm.name == name:
                return i
        raise KeyError(f"system {self.name!r} has no parameter {name!r}; expected one of "
                       f"{[q.name for q in self.parameters]}")

    @property
    def random(self) -> bool:
        return self.nw > 0

    @property
    def parameter_values(self) -> list[float]:
        return [prm.value for prm in self.parameters]

    def functions(self) -> tuple[ca.Function, ca.Function, ca.Function]:
        """CasADi Functions G(x, u, p, t, w), F(x, u, p, t, w) and x0(p)."""
        args = [self.x, self.u, self.p, self.t, self.w]
        names = ["x", "u", "p", "t", "w"]
        return (ca.Function("G", args, [self.G], names, ["y"]),
                ca.Function("F", args, [self.F], names, ["x_next"]),
                ca.Function("x0", [self.p], [self.x0], ["p"], ["x0"]))

    def feedthrough(self) -> list[list[int]]:
        """For each output, the indices of the inputs it depends on (structurally)."""
        if self.n_inputs == 0:
            return [[] for _ in self.outputs]
        rows, cols = ca.jacobian_sparsity(self.G, self.u).get_triplet()
        deps: list[list[int]] = [[] for _ in self.outputs]
        for r, c in sorted(zip(rows, cols)):
            deps[r].append(c)
        return deps
