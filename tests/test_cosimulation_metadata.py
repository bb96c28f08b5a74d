"""The co-simulation attributes of modelDescription.xml say what the runtime does: it takes any
communication step (canHandleVariableCommunicationStepSize), splitting it into equal sub-steps
no longer than solver.step, so it has no fixed internal step (no fixedInternalStepSize), and
it holds its inputs (no interpolation, no output derivatives, no early return)."""

from __future__ import annotations

import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from fmi_helpers import FMI_VERSIONS
from fmu_src.plants import load_plant
from zoh import fmu_outputs

PLANT = "flexible_joint"


def co_simulation(path) -> dict[str, str]:
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    return dict(root.find("CoSimulation").attrib)


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_co_simulation_attributes(plant_fmus, version):
    path = plant_fmus(PLANT, version)
    cs = co_simulation(path)
    assert cs["canHandleVariableCommunicationStepSize"] == "true"
    assert "fixedInternalStepSize" not in cs
    assert cs["maxOutputDerivativeOrder"] == "0"
    if version == 2:
        assert cs["canInterpolateInputs"] == "false"
    else:
        assert cs["mightReturnEarlyFromDoStep"] == "false"
        assert cs["providesIntermediateUpdate"] == "false"
        assert cs["hasEventMode"] == "false"
    assert validate_fmu(str(path)) == []


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_varying_communication_steps_follow_the_exact_solution(plant_fmus, version):
    """Steps of 0.5, 1, 2.5, 3 and 0.7 ms (not multiples of solver.step = 1 ms) against scipy
    Radau (rtol 1e-11) of the same equations with the same constant input."""
    model = load_plant(PLANT)
    steps = np.tile([5e-4, 1e-3, 2.5e-3, 3e-3, 7e-4], 40)
    times = np.concatenate([[0.0], np.cumsum(steps)])
    u = np.array([0.5, 0.0, 0.0])   # u, delta1, delta2
    got = fmu_outputs(plant_fmus(PLANT, version), np.tile(u, (len(steps), 1)), ["q", "qm"],
                      times=times)
    rhs, p = model.function("rhs"), model.parameter_values
    x0 = np.array(model.function("x0")(p)).ravel()
    ref = solve_ivp(lambda t, x: np.array(rhs(x, u[:1], u[1:], p)).ravel(), (0, times[-1]), x0,
                    method="Radau", rtol=1e-11, atol=1e-13, t_eval=times).y[[0, 1]].T
    assert np.abs(got - ref).max() / np.abs(ref).max() < 1e-7
