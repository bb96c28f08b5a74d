"""modelDescription.xml (FMI 2.0 or 3.0, co-simulation only) and documentation/index.html of a
discrete-time FMU, from the variable table of fmu_src.export.discrete.

Co-simulation metadata, true to what the runtime does (runtime/fcs_discrete.h): a doStep must
be a whole multiple of Ts, so ``canHandleVariableCommunicationStepSize`` is false and FMI 3's
``fixedInternalStepSize`` is Ts; the default experiment's step is Ts. The ModelStructure lists,
for every output, the inputs it depends on (the structural sparsity of dG/du): an output with
dependencies on inputs is direct feedthrough, and an importer must set those inputs before it
reads the output.
"""

from __future__ import annotations

import datetime
import html
import xml.etree.ElementTree as ET

from fmu_src.export.discrete import exposed, variables
from fmu_src.export.documentation import _STYLE, _matrix, _variables_table
from fmu_src.export.model_description import (GENERATION_TOOL, LOG_CATEGORIES, _attributes,
                                              _num, _unit_definitions)
from fmu_src.model.discrete import SAMPLE_PERIOD, SEED, DiscreteSystem


def _cosimulation(system: DiscreteSystem, fmi_version: int,
                  source_files: list[str]) -> ET.Element:
    common = {"modelIdentifier": system.name, "canBeInstantiatedOnlyOncePerProcess": "false",
              "canHandleVariableCommunicationStepSize": "false"}
    if fmi_version == 2:
        cs = ET.Element("CoSimulation", {
            **common, "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false", "canInterpolateInputs": "false"})
        files = ET.SubElement(cs, "SourceFiles")
        for name in source_files:
            ET.SubElement(files, "File", name=name)
        return cs
    return ET.Element("CoSimulation", {
        **common, "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
        "fixedInternalStepSize": _num(system.sample_period), "hasEventMode": "false"})


def _dependencies(system: DiscreteSystem, table) -> dict[int, list[int]]:
    """Output vr → the vrs of the inputs it depends on."""
    inputs = [vr for vr, v in enumerate(table) if v.causality == "input"]
    outputs = [vr for vr, v in enumerate(table) if v.causality == "output"]
    return {vr: [inputs[i] for i in deps] for vr, deps in zip(outputs, system.feedthrough())}


def model_description_xml(system: DiscreteSystem, token: str, source_files: list[str],
                          generated: datetime.datetime, fmi_version: int = 2) -> str:
    """The XML text; ``token`` is the GUID (FMI 2) or instantiationToken (FMI 3)."""
    table = variables(system)
    shown = exposed(system)
    index = {vr: i for i, vr in enumerate(shown)}  # FMI 2 indices are positions in the list
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": f"{fmi_version}.0", "modelName": system.name,
        **({"guid": token} if fmi_version == 2 else {"instantiationToken": token}),
        "description": system.description, "generationTool": GENERATION_TOOL,
        "generationDateAndTime": generated.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "variableNamingConvention": "structured",
        **({"numberOfEventIndicators": "0"} if fmi_version == 2 else {})})
    root.append(_cosimulation(system, fmi_version, source_files))
    root.append(_unit_definitions([table[vr] for vr in shown], system.name))
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime="10",
                  stepSize=_num(system.sample_period))
    mv = ET.SubElement(root, "ModelVariables")
    for vr in shown:
        attrs, typed = _attributes(vr, table[vr])
        if fmi_version == 2:
            mv.append(ET.Comment(f" index {index[vr] + 1} "))
            ET.SubElement(ET.SubElement(mv, "ScalarVariable", attrs), "Real", typed)
        else:
            ET.SubElement(mv, "Float64", {**attrs, **typed})
    ms = ET.SubElement(root, "ModelStructure")
    depends = _dependencies(system, table)
    if fmi_version == 2:
        outputs = ET.SubElement(ms, "Outputs")
        for vr, deps in depends.items():
            ET.SubElement(outputs, "Unknown", index=str(index[vr] + 1),
                          dependencies=" ".join(str(index[d] + 1) for d in deps))
        initial = ET.SubElement(ms, "InitialUnknowns")
        for vr in depends:
            ET.SubElement(initial, "Unknown", index=str(index[vr] + 1))
    else:
        for vr, deps in depends.items():
            ET.SubElement(ms, "Output", valueReference=str(vr),
                          dependencies=" ".join(map(str, deps)))
        for vr in depends:
            ET.SubElement(ms, "InitialUnknown", valueReference=str(vr))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


def _e(text) -> str:
    return html.escape(str(text))


def documentation_html(system: DiscreteSystem, fmi_version: int, token: str) -> str:
    """The page: the law, its discretization, the variables, the sampling and the errors."""
    table = variables(system)
    shown = set(exposed(system))
    names = {v.name for v in table}
    inputs = [s.name for s in system.inputs]
    depends = dict(zip([s.name for s in system.outputs], system.feedthrough()))
    feedthrough = "".join(
        f"<tr><td><code>{_e(y)}</code></td><td>"
        + (_e(", ".join(inputs[i] for i in deps)) if deps else "none (state only)")
        + "</td></tr>" for y, deps in depends.items())
    methods = "".join(
        f"<tr><td>{_e(', '.join(d.states))}</td><td>{_e(d.method)}</td><td>{d.substeps}</td>"
        f"<td>{_e(d.reason)}</td></tr>" for d in system.discretizations)
    ts = "fixed at this value (an exact zero-order-hold discretization was computed for it)" \
        if system.fixed_sample_period else "a parameter (fixed before initialization)"
    randomness = (
        f"<p>Each sample k draws {system.nw} independent N(0, 1) numbers w_k "
        f"(<code>{_e(', '.join(s.name for s in system.noises))}</code>) from a generator "
        f"seeded by the parameter <code>{SEED}</code>: draw j of sample k is Box–Muller "
        "(cosine branch) on the words 2(k·nw + j) and 2(k·nw + j) + 1 of splitmix64 started at "
        "the seed. A draw depends on (seed, k, j) only, so getting and setting the FMU state "
        "reproduces the stream.</p>") if system.random else "<p>None.</p>"
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{_e(system.name)}</title>"
        f"<style>{_STYLE}</style></head><body>",
        f"<h1>{_e(system.name)}</h1><p>{_e(system.description)}</p>",
        f"<p>FMI {fmi_version}.0 co-simulation FMU of a discrete-time system; instantiation "
        f"token <code>{_e(token)}</code>; generated by flexcosim from its symbolic definition "
        "(<code>controllers/symbolic.py</code>).</p>",
        "<h2>Law</h2>", f"<pre>{_e(system.law)}</pre>",
        "<h2>Discrete-time system</h2>",
        "<pre>y_k = G(x_k, u_k, p, t_k, w_k)      x_{k+1} = F(x_k, u_k, p, t_k, w_k)      "
        "t_k = t_0 + k Ts</pre>",
        f"<p>Sample period <code>{SAMPLE_PERIOD}</code> = {system.sample_period:g} s, {ts}. "
        "A doStep of h = n·Ts applies F n times with the inputs held and then computes the "
        "outputs at the new sample; any other h is an error. Outputs are computed from the "
        "inputs set last whenever they are read (direct feedthrough).</p>",
        "<h3>Discretization of continuous-time dynamics</h3>",
        ("<table><tr><th>states</th><th>method</th><th>sub-steps per sample</th>"
         "<th>why</th></tr>" + methods + "</table>") if methods
        else "<p>None: the law is discrete-time as written.</p>",
        "<h3>Direct feedthrough (ModelStructure)</h3>",
        "<table><tr><th>output</th><th>depends on the inputs</th></tr>" + feedthrough
        + "</table>",
        _matrix("G", system.G, [s.name for s in system.outputs], None)
        if system.outputs else "",
        _matrix("F", system.F, [s.name for s in system.states], None)
        if system.states else "<p>No state: F is empty.</p>",
        "<h2>Variables</h2><h3>Parameters</h3>",
        _variables_table(table, lambda v: v.causality == "parameter" and v.name in names
                         and table.index(v) in shown),
        "<h3>Inputs and outputs</h3>",
        _variables_table(table, lambda v: v.causality in ("input", "output")),
        "<h3>States (FMU state, readable as locals)</h3>",
        _variables_table(table, lambda v: v.name.startswith("state.")),
        "<h2>Random numbers</h2>", randomness,
        "<h2>Errors</h2>",
        "<p>Calls out of sequence, non-finite inputs or parameters, parameters outside their "
        "bounds, a step that is not a whole multiple of Ts, and non-finite outputs or states "
        "return fmi2Error/fmi3Error with a logger message naming the variable and its value.</p>",
        "</body></html>\n",
    ]
    return "\n".join(parts)
