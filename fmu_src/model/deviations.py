"""True-plant deviations: one FMU is the nominal plant or a perturbed one.

For every tunable physical parameter P the FMU has a parameter ``delta.P`` (default 0, same
unit). The plant's dynamics, its physical outputs and its range checks use the true value
P + delta.P; the feedback-linearization outputs (``lie.*``) use the nominal P — they are the
controller's model. Table 2 of [ye_vsj] (ΔH, ΔC, ΔJ_p, …) is this mechanism.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca

from fmu_src.model.lagrange import Output, Parameter, PlantModel, RangeLimit

PREFIX = "delta."


def deviation_name(parameter: str) -> str:
    return f"{PREFIX}{parameter}"


def with_deviations(model: PlantModel) -> PlantModel:
    """A copy of ``model`` whose dynamics use P + delta.P for each tunable parameter P."""
    physical = [(i, prm) for i, prm in enumerate(model.parameters) if prm.tunable]
    deltas = ca.vertcat(*[ca.SX.sym(deviation_name(prm.name)) for _, prm in physical])
    p_true = ca.SX(model.p)
    for k, (i, _) in enumerate(physical):
        p_true[i] = model.p[i] + deltas[k]

    def true(expr: ca.SX) -> ca.SX:
        return ca.substitute(expr, model.p, p_true)

    params = list(model.parameters) + [
        Parameter(deviation_name(prm.name), 0.0, prm.unit,
                  f"true-plant deviation of {prm.name}: the dynamics use {prm.name} + "
                  f"{deviation_name(prm.name)}, the lie.* outputs the nominal {prm.name}",
                  deviation_of=prm.name)
        for _, prm in physical]
    outputs = [Output(o.signal, true(o.expr)) for o in model.outputs]
    limits = [RangeLimit(L.what, true(L.expr), true(L.lo), true(L.hi), L.severity,
                         L.explanation) for L in model.limits]
    return replace(
        model, parameters=params, p=ca.vertcat(model.p, deltas), outputs=outputs,
        limits=limits, M=true(model.M), c=true(model.c), G=true(model.G),
        dissipation_force=true(model.dissipation_force), Q=true(model.Q), f=true(model.f),
        g=true(model.g), g_d=true(model.g_d), h=ca.vertcat(*[o.expr for o in outputs]),
        energy=true(model.energy))
