"""The error contract of every plant FMU, FMI 2 and 3: calls out of sequence, non-finite inputs
and states, non-physical parameters, states leaving their physical range, a diverging or
non-finite right-hand side, Newton failure of the implicit solver, foreign FMU states. Each is
fmi2Error/fmi3Error with a logger message naming the variable and its value; never a crash,
never a NaN output."""

from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmi_helpers import FMI_VERSIONS, Instance
from fmu_src.export.build import build_fmu
from fmu_src.model.lagrange import PlantBuilder
from fmu_src.plants import PLANT_IDS, load_plant

DT = 0.002
ERROR = 3
plants = pytest.mark.parametrize("plant", PLANT_IDS)
versions = pytest.mark.parametrize("version", FMI_VERSIONS)


def fails(call, *args) -> None:
    """``call(*args)`` returns fmi2Error/fmi3Error (fmpy raises on it)."""
    with pytest.raises(FMICallException) as info:
        call(*args)
    assert info.value.status == ERROR


def assert_finite_outputs(fmu: Instance) -> None:
    """The outputs read now are finite, or reading them is an error: never a silent NaN."""
    try:
        y = fmu.get(fmu.d.outputs)
    except FMICallException as exc:
        assert exc.status == ERROR
    else:
        assert np.all(np.isfinite(y)), dict(zip(fmu.d.outputs, y))


@plants
@versions
def test_do_step_before_initialization_is_an_error(plant_fmus, plant, version):
    fmu = Instance(plant_fmus(plant, version))
    fails(fmu.step, 0.0, DT)
    assert f"fmi{version}DoStep must not be called in the current state" in fmu.messages()
    fmu.free()


@plants
@versions
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_an_error_naming_it(plant_fmus, plant, version, bad):
    fmu = Instance(plant_fmus(plant, version))
    fmu.initialize()
    name = fmu.d.inputs[0]
    fails(fmu.set, {name: bad})
    assert f"{name} = {bad:g} is not a finite number" in fmu.messages()
    assert_finite_outputs(fmu)
    fails(fmu.step, 0.0, DT)  # the instance is in its error state now
    fmu.free()


@plants
@versions
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_non_physical_parameter_is_an_error_naming_it(plant_fmus, plant, version, bad):
    positive = [p.name for p in load_plant(plant).parameters if p.positive]
    if not positive:
        pytest.skip(f"{plant} has no strictly positive parameter")
    fmu = Instance(plant_fmus(plant, version))
    with pytest.raises(FMICallException):
        fmu.initialize({positive[0]: bad})
    assert f"{positive[0]} = {bad:g} is out of range: expected {positive[0]} > 0" in (
        fmu.messages())
    fmu.free()


@plants
@versions
def test_step_from_the_wrong_time_is_an_error(plant_fmus, plant, version):
    fmu = Instance(plant_fmus(plant, version))
    fmu.initialize()
    fails(fmu.step, 1.0, DT)
    assert "currentCommunicationPoint = 1 s, but the FMU is at 0 s" in fmu.messages()
    fmu.free()


@plants
@versions
def test_non_finite_continuous_state_is_an_error_naming_it(plant_fmus, plant, version):
    fmu = Instance(plant_fmus(plant, version), "ME")
    fmu.initialize()
    x = fmu.states()
    x[-1] = math.nan
    fails(fmu.set_states, x)
    assert f"{fmu.d.states[-1]} = nan is not a finite number" in fmu.messages()
    fmu.free()


@plants
@versions
def test_foreign_fmu_state_is_rejected(plant_fmus, plant, version):
    fmu = Instance(plant_fmus(plant, version))
    fmu.initialize()
    state = fmu.get_state()
    good = fmu.serialize(state)
    fmu.free_state(state)
    for bad in (good[:-1], b"X" + good[1:], good[:8] + b"{z" + good[10:]):
        fails(fmu.deserialize, bad)
        assert f"{len(bad)} bytes are not a state serialized by this FMU" in fmu.messages()
        fmu.fmu.reset()
        fmu.log.clear()
    me = Instance(plant_fmus(plant, version), "ME", name="me")
    me.initialize()
    state = me.deserialize(good)
    fails(me.set_state, state)   # a co-simulation state into a model-exchange instance
    assert "taken from a co-simulation instance" in me.messages()
    me.free_state(state)
    me.free()
    fmu.free()


@versions
def test_wrong_token_fails_instantiation_with_a_message(plant_fmus, version):
    wrong = "{00000000-0000-0000-0000-000000000000}"
    with pytest.raises(RuntimeError, match=r"does not match this FMU's \((GUID|token) \{0000"):
        Instance(plant_fmus(PLANT_IDS[0], version), token=wrong)


# --- test plants for the physical-range and solver errors ----------------------------------

def range_plant():
    """A unit mass pushed by u: q_dot leaves [-1, 1] (warning) at 0.1 s, q leaves [-1, 1]
    (error) at 0.447 s for u = 10 N."""
    b = PlantBuilder("range_plant", "test plant for range limits")
    q = b.coordinate("q", "m", "position")
    u = b.input("u", "N", "force")
    b.T = 0.5 * q.vel**2
    b.Q = ca.vertcat(u)
    b.output("q", q.pos, "m", "position")
    b.output("q_dot", q.vel, "m/s", "velocity")
    b.limit("q", q.pos, -1.0, 1.0, "error", "end stop of the test rail")
    b.limit("q_dot", q.vel, -1.0, 1.0, "warning", "speed limit of the test rail")
    return b.derive()


def blow_up_plant():
    """z' = z^2 + w: from z(0) = 1 it reaches infinity at t = 1 s (seed of test_solvers)."""
    b = PlantBuilder("blow_up", "test plant for divergence and Newton failure")
    q = b.coordinate("q", "m", "unused coordinate")
    z = b.first_order_state("z", "", "blows up at t = 1 s")
    w = b.input("w", "", "added to z'")
    b.T = 0.5 * q.vel**2
    b.rate(z, z**2 + w)
    b.output("z", z, "", "z")
    b.solver = {"method": "radau_iia", "step": 0.5}
    return b.derive(initial_state={"z": 1.0})


@pytest.fixture(scope="module")
def test_plants(tmp_path_factory):
    """(plant name, FMI version) -> FMU of the test plants above."""
    d = tmp_path_factory.mktemp("error-plants")
    return {(make.__name__, v): build_fmu(make(), d / f"{make.__name__}{v}.fmu", fmi_version=v)
            for make in (range_plant, blow_up_plant) for v in FMI_VERSIONS}


@versions
def test_state_leaving_its_physical_range_is_an_error_naming_it(test_plants, version):
    fmu = Instance(test_plants["range_plant", version])
    fmu.initialize()
    fmu.set({"u": 10.0})
    k = 0
    with pytest.raises(FMICallException) as info:
        while k < 1000:
            fmu.step(k * DT, DT)
            k += 1
    assert info.value.status == ERROR and k == 223   # q = 5 t^2 > 1 from t = 0.4472 s
    text = fmu.messages()
    assert text.count("q_dot = ") == 1  # the warning, once per excursion
    assert re.search(r"q_dot = 1(\.0\d*)? exceeds its range \[-1, 1\] at t = 0\.1\d* s", text)
    assert re.search(r"q = 1\.00\d* left its physical range \[-1, 1\] at t = 0\.448 s "
                     r"\(end stop of the test rail\)", text)
    assert_finite_outputs(fmu)
    fmu.free()


@versions
def test_newton_failure_is_an_error_naming_the_solver_and_the_step(test_plants, version):
    fmu = Instance(test_plants["blow_up_plant", version])
    fmu.initialize()
    fmu.step(0.0, DT)
    fails(fmu.step, DT, 1.0)
    assert "solver.method = 1 (radau_iia): Newton iteration failed in sub-step 1 of 2" in (
        fmu.messages())
    assert_finite_outputs(fmu)
    assert fmu.get(["z"])[0] == pytest.approx(1 / (1 - DT), rel=1e-9)  # left at t = DT
    fmu.free()


@versions
def test_diverged_state_is_an_error_naming_it(test_plants, version):
    fmu = Instance(test_plants["blow_up_plant", version])
    fmu.initialize({"z_0": 1e150, "solver.method": 0})   # RK4: z^2 overflows in a stage
    fails(fmu.step, 0.0, DT)
    assert re.search(r"state\.z became -?(inf|nan) at t = 0.002 s: the simulation diverged",
                     fmu.messages())
    assert_finite_outputs(fmu)
    fmu.free()


@versions
def test_non_finite_output_is_an_error_naming_it(test_plants, version):
    fmu = Instance(test_plants["blow_up_plant", version])
    with pytest.raises(FMICallException):
        fmu.initialize({"z_0": 1e200})   # lie.b_z = z^2 overflows
    assert "output lie.b_z = inf at t = 0 s" in fmu.messages()
    assert_finite_outputs(fmu)
    fmu.free()


@versions
def test_non_finite_derivative_is_an_error_naming_it(test_plants, version):
    fmu = Instance(test_plants["blow_up_plant", version], "ME")
    fmu.initialize()
    fmu.set_states([0.0, 0.0, 1e200])
    fails(fmu.derivatives)
    assert "der(state.z) = inf at t = 0 s" in fmu.messages()
    fmu.free()
