"""modelDescription.xml of a plant FMU, FMI 2.0 or 3.0, co-simulation and model exchange in one
FMU, from the same variable table as the C code (:func:`fmu_src.export.codegen.variables`); and FMI 3's
``sources/buildDescription.xml``.

The ModelStructure's dependencies are the structural sparsity of the Jacobians the FMU
evaluates (d xdot / d[x; u], d y / d[x; u]): knowns are the states and the inputs.
"""

from __future__ import annotations

import datetime
import math
import xml.etree.ElementTree as ET

import casadi as ca

from fmu_src.conventions import DEFAULT_STEP, fmi_version_number, fmi_version_text
from fmu_src.export import codegen
from fmu_src.model.lagrange import PlantModel
from fmu_src.model.si_units import BASE_UNITS

GENERATION_TOOL = "flexcosim"
LOG_CATEGORIES = (("logStatusWarning", "advisories: a range warning, a near-singular decoupling "
                                      "matrix, a solver step that does not resolve the dynamics "
                                      "(status OK, or Warning with strict = 1)"),
                  ("logStatusError", "errors: invalid calls, inputs, parameters, states"))


def _num(value: float) -> str:
    return repr(float(value))


class _Layout:
    """Value references of the states, derivatives, inputs and outputs, and the structural
    dependencies of every output and derivative on the knowns [x; u]."""

    def __init__(self, model: PlantModel, variables: list[codegen.Variable]):
        local = [vr for vr, v in enumerate(variables) if v.causality == "local"]
        nx = model.nx
        self.states, self.derivatives = local[:nx], local[nx:]
        self.inputs = [vr for vr, v in enumerate(variables) if v.causality == "input"]
        self.outputs = [vr for vr, v in enumerate(variables) if v.causality == "output"]
        knowns = self.states + self.inputs
        xu = ca.vertcat(model.x, model.u, model.d)
        self.depends: dict[int, list[int]] = {}
        for unknowns, expr in ((self.derivatives, model.rhs), (self.outputs, model.h)):
            rows, cols = ca.jacobian_sparsity(expr, xu).get_triplet()
            for vr in unknowns:
                self.depends[vr] = []
            for r, c in sorted(zip(rows, cols)):
                self.depends[unknowns[r]].append(knowns[c])
        self.state_of = dict(zip(self.derivatives, self.states))


def _initial(var: codegen.Variable) -> str | None:
    if var.causality == "parameter":
        return "exact"
    if var.causality in ("output", "local"):
        return "calculated"
    return None


def _attributes(vr: int, var: codegen.Variable) -> tuple[dict[str, str], dict[str, str]]:
    """(variable attributes, type attributes) shared by FMI 2 and FMI 3."""
    attrs = {"name": var.name, "valueReference": str(vr), "description": var.description,
             "causality": var.causality, "variability": var.variability}
    initial = _initial(var)
    if initial:
        attrs["initial"] = initial
    typed = {}
    if var.causality in ("parameter", "input"):
        typed["start"] = _num(var.start)
    if var.unit:
        typed["unit"] = var.unit
    # inclusive, as FMI's min/max: an open "> 0" is the smallest positive normal double
    # (fmu_src.model.ranges), which the FMU checks as written
    if not math.isinf(var.range.min):
        typed["min"] = _num(var.range.min)
    if not math.isinf(var.range.max):
        typed["max"] = _num(var.range.max)
    return attrs, typed


def _exponents(unit: str, where: str) -> dict[str, int]:
    """SI base exponents of ``unit``: from fmu_src.model.si_units.BASE_UNITS, or a time derivative
    ``X/s`` or ``X/s2`` of a unit X there (the unit of a der(state.*) variable)."""
    if unit in BASE_UNITS:
        return BASE_UNITS[unit]
    for suffix, power in (("/s", 1), ("/s2", 2)):
        if unit.endswith(suffix) and unit[:-len(suffix)] in BASE_UNITS:
            exps = dict(BASE_UNITS[unit[:-len(suffix)]])
            exps["s"] = exps.get("s", 0) - power
            return {k: v for k, v in exps.items() if v}
    raise ValueError(f"{where}: unit {unit!r} is not defined in fmu_src.model.si_units.BASE_UNITS "
                     "(nor is it X/s or X/s2 of a unit defined there)")


def _unit_definitions(variables: list[codegen.Variable], plant: str) -> ET.Element:
    defs = ET.Element("UnitDefinitions")
    units = {v.unit: f"plant {plant!r}, variable {v.name!r}" for v in variables if v.unit}
    for name in sorted(units):
        unit = ET.SubElement(defs, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit",
                      {k: str(v) for k, v in _exponents(name, units[name]).items()})
    return defs


#: What the runtime's doStep does (fcs_do_step, docs/solvers.md), per FMI version: it takes any
#: communication step h > 0, in ceil(h / solver.step) equal sub-steps with the inputs held, so
#: the importer may vary h and there is no fixed internal step (fixedInternalStepSize is not
#: declared: the sub-step follows h and the parameter solver.step); inputs are not interpolated
#: and no output derivatives are given; a step never returns early and there is no event mode.
CO_SIMULATION = {
    2: {"canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false"},
    3: {"canHandleVariableCommunicationStepSize": "true", "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false", "hasEventMode": "false"},
}


def _interfaces(fmi_version: int, identifier: str, source_files: list[str]) -> list[ET.Element]:
    """<ModelExchange> and <CoSimulation>: one binary, both interfaces."""
    if fmi_version == 2:
        common = {"modelIdentifier": identifier, "canBeInstantiatedOnlyOncePerProcess": "false",
                  "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
                  "canSerializeFMUstate": "true", "providesDirectionalDerivative": "true"}
        me = ET.Element("ModelExchange", {**common, "completedIntegratorStepNotNeeded": "false"})
        cs = ET.Element("CoSimulation", {**common, **CO_SIMULATION[2]})
        for element in (me, cs):
            files = ET.SubElement(element, "SourceFiles")
            for name in source_files:
                ET.SubElement(files, "File", name=name)
        return [me, cs]
    common = {"modelIdentifier": identifier, "canBeInstantiatedOnlyOncePerProcess": "false",
              "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
              "providesDirectionalDerivatives": "true", "providesAdjointDerivatives": "true"}
    return [ET.Element("ModelExchange", {**common, "needsCompletedIntegratorStep": "true"}),
            ET.Element("CoSimulation", {**common, **CO_SIMULATION[3]})]


def _variables_fmi2(variables, layout: _Layout) -> ET.Element:
    mv = ET.Element("ModelVariables")
    for vr, var in enumerate(variables):
        attrs, typed = _attributes(vr, var)
        if vr in layout.state_of:
            typed["derivative"] = str(layout.state_of[vr] + 1)  # FMI 2: index, 1-based
        mv.append(ET.Comment(f" index {vr + 1} "))
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        ET.SubElement(sv, "Real", typed)
    return mv


def _variables_fmi3(variables, layout: _Layout) -> ET.Element:
    mv = ET.Element("ModelVariables")
    for vr, var in enumerate(variables):
        attrs, typed = _attributes(vr, var)
        if vr in layout.state_of:
            typed["derivative"] = str(layout.state_of[vr])  # FMI 3: value reference
        ET.SubElement(mv, "Float64", {**attrs, **typed})
    return mv


def _structure_fmi2(layout: _Layout) -> ET.Element:
    ms = ET.Element("ModelStructure")

    def unknown(parent, vr, with_dependencies=True):
        attrs = {"index": str(vr + 1)}
        if with_dependencies:
            attrs["dependencies"] = " ".join(str(k + 1) for k in layout.depends[vr])
        ET.SubElement(parent, "Unknown", attrs)

    outputs = ET.SubElement(ms, "Outputs")
    for vr in layout.outputs:
        unknown(outputs, vr)
    derivatives = ET.SubElement(ms, "Derivatives")
    for vr in layout.derivatives:
        unknown(derivatives, vr)
    initial = ET.SubElement(ms, "InitialUnknowns")
    for vr in sorted(layout.outputs + layout.states + layout.derivatives):
        unknown(initial, vr, with_dependencies=False)  # on all parameters
    return ms


def _structure_fmi3(layout: _Layout) -> ET.Element:
    ms = ET.Element("ModelStructure")
    for tag, vrs in (("Output", layout.outputs), ("ContinuousStateDerivative",
                                                  layout.derivatives)):
        for vr in vrs:
            ET.SubElement(ms, tag, valueReference=str(vr),
                          dependencies=" ".join(str(k) for k in layout.depends[vr]))
    for vr in sorted(layout.outputs + layout.states + layout.derivatives):
        ET.SubElement(ms, "InitialUnknown", valueReference=str(vr))
    return ms


def model_description_xml(model: PlantModel, token: str, source_files: list[str],
                          generated: datetime.datetime, fmi_version: int = 2) -> str:
    """The XML text. ``token`` is the GUID (FMI 2) or instantiationToken (FMI 3) compiled into
    the binary; ``source_files`` are listed in FMI 2's <SourceFiles> (FMI 3 keeps them in
    buildDescription.xml)."""
    fmi_version = fmi_version_number(fmi_version)
    variables = codegen.variables(model)
    layout = _Layout(model, variables)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": fmi_version_text(fmi_version), "modelName": model.name,
        **({"guid": token} if fmi_version == 2 else {"instantiationToken": token}),
        "description": model.description, "generationTool": GENERATION_TOOL,
        "generationDateAndTime": generated.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "variableNamingConvention": "structured",
        **({"numberOfEventIndicators": "0"} if fmi_version == 2 else {})})
    root.extend(_interfaces(fmi_version, model.name, source_files))
    root.append(_unit_definitions(variables, model.name))
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime="10",
                  stepSize=_num(DEFAULT_STEP))
    if fmi_version == 2:
        root.append(_variables_fmi2(variables, layout))
        root.append(_structure_fmi2(layout))
    else:
        root.append(_variables_fmi3(variables, layout))
        root.append(_structure_fmi3(layout))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


def build_description_xml(identifier: str, source_files: list[str]) -> str:
    """FMI 3's sources/buildDescription.xml: one C99 source file set."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in source_files:
        ET.SubElement(files, "SourceFile", name=name)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")
