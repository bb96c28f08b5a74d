"""C code of a plant: CasADi-generated functions plus the variable table the runtime reads.

``generate(model, directory)`` writes
  ``plant_casadi.c/.h``  the CasADi functions ``plant_rhs``, ``plant_outputs``, ``plant_x0``,
                         ``plant_limits``, ``plant_mass``, ``plant_jac_implicit``,
                         ``plant_fwd_outputs`` (signatures in runtime/fcs_model.h);
  ``model.c``            the const ``fcs_model`` table: sizes, one FcsVariable per value reference.

The generated code grows gently with the model: no dense Jacobian holds the symbolic M(q)⁻¹.
``plant_rhs`` is φ₀ of the mass-matrix form E(q) x' = φ₀, E = diag(I, M(q), I)
(:func:`mass_form`), with M(q), and the runtime (fcs_plant.c) solves the q'' rows by LU —
or, where the symbolic solve is the cheaper (a few coordinates, :data:`MASS_FORM_RATIO`), x'
itself; ``plant_jac_implicit`` is the Jacobian of φ = φ₀ − [0; M(q) a; 0] with the
accelerations a held, whose q'' rows the same LU turns into d q''/d[x; u] = M⁻¹ ∂φ/∂[x; u].
The outputs' derivatives (the Lie outputs hold M⁻¹) are forward-mode products
``plant_fwd_outputs`` = (dy/d[x; u]) v, one column per call (fcs_partials.c).

The value-reference layout (time, parameters, runtime parameters, inputs, outputs, states,
state derivatives) is defined once here, in :func:`variables`, and mirrored by
runtime/fcs_model.h.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
from pathlib import Path

import casadi as ca

from fmu_src.model.lagrange import PlantModel
from fmu_src.model.ranges import Range

#: Embedded solvers: name in a plant's ``solver["method"]`` → value of the runtime parameter
#: ``solver.method`` (FCS_SOLVER_* in runtime/fcs_solver.h; see docs/solvers.md).
SOLVER_METHODS = {"rk4": 0, "radau_iia": 1}


@dataclass(frozen=True)
class RuntimeParameter:
    """A fixed FMU parameter of the runtime. Its start value is the plant's ``solver[key]``
    (method names → codes), or ``default`` when ``key`` is None."""

    name: str
    unit: str
    description: str
    range: Range
    key: str | None = None
    default: float = 0.0


#: Runtime parameters, in the order fixed by FCS_RUNTIME_* in fcs_model.h.
RUNTIME_PARAMETERS = (
    RuntimeParameter("solver.step", "s", "largest internal step of the embedded fixed-step "
                     "solver: each doStep takes ceil(h / solver.step) equal sub-steps",
                     Range.declared(positive=True), key="step"),
    RuntimeParameter("solver.method", "", "embedded solver: "
                     + ", ".join(f"{code} = {name}" for name, code in SOLVER_METHODS.items())
                     + " (explicit Runge-Kutta 4; implicit 3-stage Radau IIA, order 5, "
                     "Newton on the generated Jacobian)",
                     Range(min(SOLVER_METHODS.values()), max(SOLVER_METHODS.values()),
                           integer=True, labels={c: n for n, c in SOLVER_METHODS.items()}),
                     key="method"),
    RuntimeParameter("strict", "", "1: advisory conditions (a range warning, a near-singular "
                     "decoupling matrix, a solver step that does not resolve the dynamics) make "
                     "the call return fmi2Warning/fmi3Warning; 0 (default): they are logged in "
                     "category logStatusWarning and the call returns OK, so importers that stop "
                     "at the first warning run on", Range(0, 1, integer=True, labels={0: "off",
                                                                                       1: "on"})),
    RuntimeParameter("solver.tolerance", "", "0: fixed sub-steps (solver.step); > 0: adaptive "
                     "steps of at most solver.step chosen by the embedded error estimate "
                     "(Radau IIA: Hairer-Wanner; RK4: an order-3 pair), the local error of each "
                     "state at most this times (its peak magnitude so far + 1e-6)",
                     Range.declared(lower=0.0), key="tolerance"),
)


def runtime_start(model: PlantModel, prm: RuntimeParameter) -> float:
    """Start value of a runtime parameter from ``model.solver`` (method names → codes)."""
    if prm.key is None or (prm.key == "tolerance" and prm.key not in model.solver):
        return prm.default
    value = model.solver[prm.key]
    if prm.key != "method":
        return float(value)
    if value not in SOLVER_METHODS:
        raise ValueError(f"plant {model.name!r}: solver method {value!r} is unknown; expected "
                         f"one of {sorted(SOLVER_METHODS)}")
    return float(SOLVER_METHODS[value])


@dataclass(frozen=True)
class Variable:
    """One FMU variable: its value reference is its index in :func:`variables`."""

    name: str
    causality: str      # independent, parameter, input, output
    variability: str    # fixed, tunable, continuous
    start: float
    unit: str
    description: str
    range: Range = Range()
    deviation_of: str = ""   # delta.P: the parameter P it is added to


def variables(model: PlantModel) -> list[Variable]:
    """All FMU variables in value-reference order."""
    out = [Variable("time", "independent", "continuous", 0.0, "s", "simulation time")]
    for prm in model.parameters:
        out.append(Variable(prm.name, "parameter", "tunable" if prm.tunable else "fixed",
                            prm.value, prm.unit, prm.description, prm.range, prm.deviation_of))
    for prm in RUNTIME_PARAMETERS:
        out.append(Variable(prm.name, "parameter", "fixed", runtime_start(model, prm), prm.unit,
                            prm.description, prm.range))
    for sig in model.inputs:
        out.append(Variable(sig.name, "input", "continuous", 0.0, sig.unit, sig.description))
    for sig in model.disturbances:
        out.append(Variable(sig.name, "input", "continuous", 0.0, sig.unit,
                            f"{sig.description} (disturbance)"))
    for o in model.outputs:
        out.append(Variable(o.signal.name, "output", "continuous", 0.0, o.signal.unit,
                            o.signal.description))
    for name, unit in zip(model.state_names, model.state_units):
        out.append(Variable(f"state.{name}", "local", "continuous", 0.0, unit,
                            f"continuous state {name}"))
    for name, unit in zip(model.state_names, model.state_units):
        out.append(Variable(f"der(state.{name})", "local", "continuous", 0.0,
                            _time_derivative_unit(unit), f"time derivative of state.{name}"))
    return out


def _time_derivative_unit(unit: str) -> str:
    """rad -> rad/s, rad/s -> rad/s2 (spelled as in fmu_src.model.si_units)."""
    if not unit:
        return ""
    return f"{unit[:-2]}/s2" if unit.endswith("/s") else f"{unit}/s"


#: The rhs is generated in the mass-matrix form when the explicit x' (its symbolic M(q)⁻¹) has
#: more than this many times the CasADi instructions of φ₀ and M(q) together: below it the
#: expanded solve is cheaper than the runtime's LU (measured per rhs evaluation, gcc -O2: the
#: 2-mode flexible link 1.7× the instructions, explicit 58 ns against 112 ns; the serial arm
#: 1.4×, 65 against 84 ns; the 3-mode link 2.6×, 130 against 86 ns; 6 modes 3.9×, 480 against
#: 284 ns; the continuum robot 3.8×, 521 against 186 ns; docs/solvers.md).
MASS_FORM_RATIO = 2.0


def casadi_functions(model: PlantModel, jacobians: bool = True) -> list[ca.Function]:
    """The generated functions, arguments as in runtime/fcs_model.h. ``jacobians=False``:
    the three derivative functions return nothing (for an FMU that declares no directional
    derivatives and has no implicit solver: a discrete-time unit; the runtime never calls
    them)."""
    x, p = model.x, model.p
    u_all = ca.vertcat(model.u, model.d)
    lim = model.limits
    limit_rows = (ca.vertcat(*[L.expr for L in lim], *[L.lo for L in lim], *[L.hi for L in lim])
                  if lim else ca.SX(0, 1))
    dense = ca.densify  # the runtime reads every output entry: no structural zeros
    xu = ca.vertcat(x, u_all)
    xdot = ca.SX.sym("xdot", model.nx)  # the rhs at (x, u): its accelerations are held
    seed = ca.SX.sym("seed", xu.numel())
    none = ca.SX(0, 1)
    return [
        rhs_function(model),
        ca.Function("plant_outputs", [x, u_all, p], [dense(model.h)]),
        ca.Function("plant_x0", [p], [dense(model.x0)]),
        ca.Function("plant_limits", [x, p], [dense(limit_rows)]),
        ca.Function("plant_mass", [x, u_all, p], [dense(model.M) if jacobians else none]),
        ca.Function("plant_jac_implicit", [x, u_all, p, xdot],
                    [dense(ca.jacobian(implicit_rhs(model, xdot), xu)) if jacobians else none]),
        ca.Function("plant_fwd_outputs", [x, u_all, p, seed],
                    [dense(ca.jtimes(model.h, xu, seed)) if jacobians else none]),
    ]


def rhs_function(model: PlantModel) -> ca.Function:
    """``plant_rhs`` (x, u, p) -> (r, M): in the mass-matrix form r = φ₀ and M = M(q) (nq × nq),
    else r = x' and M empty — whichever is cheaper (:data:`MASS_FORM_RATIO`; the FcsModel's
    ``mass_form`` says which, :func:`uses_mass_form`)."""
    args = [model.x, ca.vertcat(model.u, model.d), model.p]
    if uses_mass_form(model):
        outputs = [ca.densify(mass_form(model)), ca.densify(model.M)]
    else:
        outputs = [ca.densify(model.rhs), ca.SX(0, 0)]
    return ca.Function("plant_rhs", args, outputs)


def uses_mass_form(model: PlantModel) -> bool:
    """Whether ``plant_rhs`` is φ₀ with M(q) (see :data:`MASS_FORM_RATIO`)."""
    if model.nq == 0:
        return False
    args = [model.x, ca.vertcat(model.u, model.d), model.p]
    explicit = ca.Function("explicit", args, [model.rhs]).n_nodes()
    mass = ca.Function("mass_form", args, [mass_form(model), model.M]).n_nodes()
    return explicit > MASS_FORM_RATIO * mass


def mass_form(model: PlantModel) -> ca.SX:
    """φ₀ (nx,) of E(q) x' = φ₀(x, u), E = diag(I, M(q), I): [q'; Q − c − G − D; z'] — the
    right-hand side without M(q)⁻¹ (the runtime solves the q'' rows, fcs_plant.c). A model
    without coordinates (a discrete-time system, nq = 0) has E = I: φ₀ is its rhs."""
    nq = model.nq
    if nq == 0:
        return model.rhs
    return ca.vertcat(model.rhs[:nq], model.Q - model.c - model.G - model.dissipation_force,
                      model.rhs[2 * nq:])


def implicit_rhs(model: PlantModel, xdot: ca.SX) -> ca.SX:
    """φ (nx,) = φ₀ − [0; M(q) a; 0] with a = xdot[nq:2 nq] (nx,) held: zero at the solution
    a = q'' of M(q) q'' = Q − c − G − D, so d xdot / d[x; u] = E⁻¹ ∂φ/∂[x; u]."""
    nq = model.nq
    held = ca.vertcat(ca.SX(nq, 1), ca.mtimes(model.M, xdot[nq:2 * nq]),
                      ca.SX(model.nx - 2 * nq, 1))
    return mass_form(model) - held


def _c_string(text: str) -> str:
    return json.dumps(text)  # a JSON string literal is a valid C string literal for ASCII


def _c_double(value: float) -> str:
    if math.isinf(value):
        return "HUGE_VAL" if value > 0 else "-HUGE_VAL"
    return repr(float(value))


_CAUSALITY = {"independent": "FCS_INDEPENDENT", "parameter": "FCS_PARAMETER",
              "input": "FCS_INPUT", "output": "FCS_OUTPUT", "local": "FCS_LOCAL"}
_VARIABILITY = {"fixed": "FCS_FIXED", "tunable": "FCS_TUNABLE", "continuous": "FCS_CONTINUOUS",
                "discrete": "FCS_DISCRETE"}


def model_table_c(model: PlantModel, token: str, table: list[Variable] | None = None,
                  discrete: tuple[int, int, int, int] | None = None) -> str:
    """Source of model.c: the const variable table and the FcsModel descriptor.

    ``table``: the variables (default :func:`variables` of the plant); ``discrete``: for a
    discrete-time system (fmu_src.export.discrete), its FcsDiscrete entries (n_in, nw, ts_vr,
    seed_vr)."""
    table = variables(model) if table is None else table
    vr = {v.name: k for k, v in enumerate(table)}
    deviation = {v.deviation_of: k for k, v in enumerate(table) if v.deviation_of}
    rows = ",\n".join(
        f"    {{{_c_string(v.name)}, {_CAUSALITY[v.causality]}, {_VARIABILITY[v.variability]}, "
        f"{_c_double(v.start)}, {_c_double(v.range.min)}, {_c_double(v.range.max)}, "
        f"{int(v.range.integer)}, {_c_string(v.range.expected(v.name, v.unit))}, "
        f"{vr[v.deviation_of] if v.deviation_of else 0}, {deviation.get(v.name, 0)}}}"
        for v in table)
    limits = ",\n".join(
        f"    {{{_c_string(L.what)}, {int(L.severity == 'error')}, {_c_string(L.explanation)}}}"
        for L in model.limits) or '    {"", 0, ""}'
    nvars = len(table)
    nu = model.u.numel() + model.d.numel()
    kind = ("static const FcsDiscrete discrete_info = {" + ", ".join(map(str, discrete))
            + "};\n\n") if discrete else ""
    return f"""/* Generated by fmu_src.export.codegen for {model.name}: do not edit. */
#include <math.h>
#include <stddef.h>

#include "fcs_model.h"
#include "plant_casadi.h"

static const FcsVariable variables[{nvars}] = {{
{rows}
}};

static const FcsLimit limit_info[] = {{
{limits}
}};

{kind}const FcsModel fcs_model = {{
    {_c_string(model.name)}, {_c_string(token)},
    {model.nx}, {model.nq}, {model.p.numel()}, {nu}, {model.h.numel()}, {len(model.limits)},
    {int(uses_mass_form(model))},
    {nvars}, variables, limit_info,
    {{plant_rhs, plant_rhs_work}},
    {{plant_outputs, plant_outputs_work}},
    {{plant_x0, plant_x0_work}},
    {{plant_limits, plant_limits_work}},
    {{plant_mass, plant_mass_work}},
    {{plant_jac_implicit, plant_jac_implicit_work}},
    {{plant_fwd_outputs, plant_fwd_outputs_work}},
    {"&discrete_info" if discrete else "NULL"},
}};
"""


def write_casadi(functions: list[ca.Function], directory: Path) -> Path:
    """``plant_casadi.c/.h`` with ``functions`` (runtime/fcs_model.h's seven) in ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    cg = ca.CodeGenerator("plant_casadi.c", {"with_header": True, "casadi_real": "double",
                                              "casadi_int": "long long int"})
    for fn in functions:
        cg.add(fn)
    cg.generate(str(directory) + "/")
    return directory / "plant_casadi.c"


def generate(model: PlantModel, directory: Path, token: str) -> list[Path]:
    """Write the plant-specific C sources into ``directory``; returns the .c files written."""
    directory = Path(directory)
    casadi_file = write_casadi(casadi_functions(model), directory)
    (directory / "model.c").write_text(model_table_c(model, token))
    return [casadi_file, directory / "model.c"]
