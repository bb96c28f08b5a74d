"""A DiscreteSystem (fmu_src.model.discrete) as a co-simulation FMU, FMI 2.0 or 3.0: the same
code generation, runtime, compiler and cache as the plants (codegen, build), a variable table of
its own.

Value references (the layout of runtime/fcs_model.h):
  time; the system's parameters (its own, then Ts, then seed); the runtime parameters (the
  plants' solver settings: present in the value array, not in modelDescription.xml, since a
  discrete-time FMU has no solver); the inputs, then the runtime's auxiliaries ``sample.t``
  (t_k) and ``noise.<name>`` (w_k) (local, not in modelDescription.xml); the outputs; the
  states ``state.<name>`` (local, discrete).

``build_discrete_fmu(system, path)`` writes one FMU; ``discrete_fmu(system)`` takes it from the
content-addressed cache (fmu_src.cache, ``$FLEXCOSIM_CACHE/units``) or builds it there.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
from pathlib import Path
from types import SimpleNamespace

from fmu_src.export import codegen
from fmu_src.conventions import FMU_SUFFIX, fmi_version_number
from fmu_src.model.ranges import Range
from fmu_src.export.build import SOURCE_FILES, built_fmu, with_runtime, write_descriptions
from fmu_src.export.model_description import _exponents
from fmu_src.model.discrete import SAMPLE_PERIOD, SEED, DiscreteSystem

#: The Python modules that write a discrete-time FMU's files: part of its token.
GENERATORS = ("codegen.py", "discrete.py", "discrete_description.py", "model_description.py",
              "build.py")
#: Start values of the runtime's solver parameters in a discrete-time FMU (never read).
_UNUSED_SOLVER = {"method": "rk4", "step": 1.0}


def _unit(unit: str, description: str) -> tuple[str, str]:
    """(FMI unit, description): a unit modelDescription.xml can define is kept; another (a
    free-form unit of a reference, e.g. "rad/s^3") moves into the description."""
    if not unit:
        return "", description
    try:
        _exponents(unit, "")
        return unit, description
    except ValueError:
        return "", f"{description} [{unit}]"


def _variable(name, causality, variability, start, unit, description, lower=-math.inf,
              upper=math.inf, positive=False) -> codegen.Variable:
    unit, description = _unit(unit, description)
    return codegen.Variable(name, causality, variability, start, unit, description,
                            Range.declared(positive, lower, upper))


def variables(system: DiscreteSystem) -> list[codegen.Variable]:
    """Every variable of the FMU in value-reference order (hidden ones included)."""
    out = [codegen.Variable("time", "independent", "continuous", 0.0, "s", "simulation time")]
    for prm in system.parameters:
        out.append(_variable(prm.name, "parameter", "tunable" if prm.tunable else "fixed",
                             prm.value, prm.unit, prm.description, prm.lower, prm.upper,
                             prm.positive))
    solver = SimpleNamespace(name=system.name, solver=_UNUSED_SOLVER)
    for prm in codegen.RUNTIME_PARAMETERS:
        out.append(codegen.Variable(prm.name, "parameter", "fixed",
                                    codegen.runtime_start(solver, prm), prm.unit,
                                    "not used by a discrete-time FMU"))
    for sig in system.inputs:
        out.append(_variable(sig.name, "input", "continuous", 0.0, sig.unit, sig.description))
    out.append(codegen.Variable("sample.t", "local", "discrete", 0.0, "s",
                                "t_k, the time of the current sample (runtime)"))
    for sig in system.noises:
        out.append(codegen.Variable(f"noise.{sig.name}", "local", "discrete", 0.0, "",
                                    f"N(0, 1) draw of the current sample (runtime): "
                                    f"{sig.description}"))
    for sig in system.outputs:
        out.append(_variable(sig.name, "output", "continuous", 0.0, sig.unit, sig.description))
    for sig in system.states:
        out.append(_variable(f"state.{sig.name}", "local", "discrete", 0.0, sig.unit,
                             sig.description))
    return out


def exposed(system: DiscreteSystem) -> list[int]:
    """Value references listed in modelDescription.xml: all but the runtime's solver
    parameters and auxiliaries."""
    table = variables(system)
    hidden = {p.name for p in codegen.RUNTIME_PARAMETERS} | {"sample.t"} | {
        f"noise.{s.name}" for s in system.noises}
    return [vr for vr, v in enumerate(table) if v.name not in hidden or vr == 0]


def discrete_entries(system: DiscreteSystem) -> tuple[int, int, int, int]:
    """FcsDiscrete (n_in, nw, ts_vr, seed_vr) of runtime/fcs_model.h."""
    ts_vr = 1 + system.parameter_index(SAMPLE_PERIOD)
    seed_vr = 1 + system.parameter_index(SEED) if system.random else 0
    return system.n_inputs, system.nw, ts_vr, seed_vr


def write_sources(system: DiscreteSystem, directory: Path, fmi_version: int = 2) -> str:
    """Every C source into ``directory``; returns the instantiation token, derived from the
    sources, the variable table, the FMI version and the generators."""
    directory.mkdir(parents=True, exist_ok=True)
    # providesDirectionalDerivative = false (discrete_description): no Jacobians are evaluated
    casadi_file = codegen.write_casadi(codegen.casadi_functions(system, jacobians=False),
                                       directory)
    table = variables(system)
    digest = hashlib.sha256(f"FMI {fmi_version} discrete".encode())
    digest.update(casadi_file.read_bytes())
    digest.update(json.dumps([v.__dict__ for v in table], default=str).encode())
    digest.update(json.dumps([system.law, [d.__dict__ for d in system.discretizations],
                              system.fixed_sample_period, exposed(system)]).encode())
    token = with_runtime(directory, fmi_version, digest, GENERATORS)
    (directory / "model.c").write_text(
        codegen.model_table_c(system, token, table, discrete_entries(system)))
    return token


def stage(system: DiscreteSystem, root: Path, fmi_version: int = 2) -> str:
    """Everything of the FMU but its binary, in folder ``root``; returns its token."""
    from fmu_src.export.discrete_description import documentation_html, model_description_xml
    token = write_sources(system, root / "sources", fmi_version)
    xml = model_description_xml(system, token, SOURCE_FILES,
                                datetime.datetime.now(datetime.timezone.utc), fmi_version)
    write_descriptions(root, system.name, fmi_version, xml,
                       documentation_html(system, fmi_version, token))
    return token


def build_discrete_fmu(system: DiscreteSystem, path: Path | str,
                       fmi_version: int | str = 2) -> Path:
    """The FMU of ``system`` (co-simulation, FMI ``fmi_version``) at ``path``."""
    fmi_version = fmi_version_number(fmi_version)
    return built_fmu(lambda root: stage(system, root, fmi_version), system.name, fmi_version,
                     path)


def cache_key(system: DiscreteSystem, fmi_version: int) -> str:
    """The key of the system's FMU in the content-addressed cache: its expressions as CasADi
    prints them, its variable table and texts, the FMI version and the generator's sources
    (fmu_src.cache.content_key) — nothing generated or compiled."""
    from fmu_src import cache
    return cache.content_key(
        what="unit", fmi_version=fmi_version, F=str(system.F), G=str(system.G),
        x0=str(system.x0), symbols=[str(v) for v in (system.x, system.u, system.p, system.t,
                                                      system.w)],
        variables=[v.__dict__ for v in variables(system)], exposed=exposed(system),
        law=system.law, discretizations=[d.__dict__ for d in system.discretizations],
        fixed_sample_period=system.fixed_sample_period, description=system.description)


def discrete_fmu(system: DiscreteSystem, fmi_version: int | str = 2) -> Path:
    """The FMU of ``system`` from the content-addressed cache (fmu_src.cache, kind ``units``),
    built and stored there if missing: a cached unit generates and compiles nothing."""
    from fmu_src import cache
    fmi_version = fmi_version_number(fmi_version)
    key, file = cache_key(system, fmi_version), system.name + FMU_SUFFIX
    cached = cache.lookup("units", key, file)
    if cached is not None:
        return cached
    return cache.store("units", key, file,
                       lambda path: build_discrete_fmu(system, path, fmi_version))
