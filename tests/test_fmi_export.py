"""Every plant FMU as a standard artifact, FMI 2.0 and 3.0: fmpy's validator, exported symbols,
sources that rebuild the binary, documentation, model exchange under CVode against the embedded
solver, FMU state snapshots, directional derivatives, FMI 3 in FmuUnit, libcosim (FMI 2).

Parametrized over fmu_src.plants.PLANT_IDS: plants added later are covered automatically."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from cosim.core.fmu_unit import FmuUnit
from fmi_helpers import FMI_VERSIONS, Description, Instance, libcosim_single
from fmu_src.plants import PLANT_IDS

DT = 0.002    # s, communication step
HOLD = 25     # input changes every HOLD steps; zero-order hold in between
HEADERS = Path(fmpy.__file__).parent / "c-code"

plants = pytest.mark.parametrize("plant", PLANT_IDS)
versions = pytest.mark.parametrize("version", FMI_VERSIONS)


def inputs(n_steps: int, n_inputs: int) -> np.ndarray:
    """Piecewise-constant inputs, 0.1 * sin, one phase per input."""
    t = (np.arange(n_steps) // HOLD) * HOLD * DT
    return np.column_stack([0.1 * np.sin(2.0 * t + i) for i in range(n_inputs)])


def trajectory(path, n_steps: int) -> np.ndarray:
    """Outputs at t = 0, DT, ... from FmuUnit (the master's per-step path)."""
    unit = FmuUnit("plant", path)
    unit.reset(0.0, DT)
    u = inputs(n_steps, len(unit.inputs))
    ys = [unit.output(0.0, None).copy()]
    for k in range(n_steps):
        unit.advance(k * DT, DT, u[k])
        ys.append(unit.output(0.0, None).copy())
    unit.close()
    return np.array(ys)


def api_functions(version: int) -> set[str]:
    """Every function the FMI headers declare for export."""
    text = (HEADERS / f"fmi{version}Functions.h").read_text()
    return set(re.findall(rf"FMI{version}_Export\s+fmi{version}\w+TYPE\s+(fmi{version}\w+);",
                          text))


@plants
@versions
def test_validate_fmu_reports_no_problems(plant_fmus, plant, version):
    path = plant_fmus(plant, version)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.fmiVersion == f"{version}.0"
    assert md.coSimulation and md.modelExchange  # both interfaces, one binary
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier


@plants
@versions
def test_binary_exports_exactly_the_fmi_api(plant_fmus, plant, version, tmp_path):
    with zipfile.ZipFile(plant_fmus(plant, version)) as zf:
        zf.extractall(tmp_path)
    (library,) = tmp_path.glob("binaries/*/*.so")
    out = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True,
                         text=True, check=True).stdout
    exported = {line.split()[-1] for line in out.splitlines() if line.strip()}
    assert exported == api_functions(version)
    assert len(exported) == (44 if version == 2 else 75)


@plants
@versions
def test_fmu_rebuilt_from_its_own_sources_gives_the_same_results(plant_fmus, plant, version,
                                                                  tmp_path, monkeypatch):
    from fmpy.build import build_platform_binary
    # fmpy's CMake build runs `cmake`: the one fmpy depends on lives next to this Python
    monkeypatch.setenv("PATH", f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    original = plant_fmus(plant, version)
    root = tmp_path / "fmu"
    with zipfile.ZipFile(original) as zf:
        zf.extractall(root)
    names = zipfile.ZipFile(original).namelist()
    assert ("sources/buildDescription.xml" in names) == (version == 3)
    (library,) = root.glob("binaries/*/*.so")
    library.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(root, build_dir=tmp_path / "build")
    assert library.is_file()
    rebuilt = tmp_path / f"{plant}.fmu"
    with zipfile.ZipFile(rebuilt, "w") as zf:
        for file in sorted(root.rglob("*")):
            if file.is_file():
                zf.write(file, file.relative_to(root).as_posix())
    np.testing.assert_allclose(trajectory(rebuilt, 250), trajectory(original, 250),
                               rtol=1e-12, atol=1e-12)
    derivatives = []
    for path in (original, rebuilt):   # the same binary serves model exchange
        fmu, unknowns, _ = _model_exchange_point(path)
        derivatives.append(_values(fmu, unknowns))
        fmu.free()
    np.testing.assert_allclose(derivatives[1], derivatives[0], rtol=1e-12, atol=1e-12)


@plants
@versions
def test_documentation_shows_equations_variables_solver_and_lie_outputs(plant_fmus, plant,
                                                                        version):
    path = plant_fmus(plant, version)
    with zipfile.ZipFile(path) as zf:
        page = zf.read("documentation/index.html").decode()
    d = Description(path)
    for heading in ("<code>M</code>", "<code>c</code>", "<code>G</code>", "<code>f</code>",
                    "Solver", "Lie outputs", "Errors"):
        assert heading in page
    for v in d.md.modelVariables:
        assert f"<code>{v.name}</code>" in page
        if v.unit:
            assert f"<td>{v.unit}</td>" in page
    assert "u = A<sup>-1</sup>(v - b)" in page


@plants
@versions
def test_model_exchange_under_cvode_matches_co_simulation(plant_fmus, plant, version):
    """Every output to 1e-6 of its largest magnitude over the run (at least 1e-6: outputs that
    are round-off around zero, like structurally zero decoupling terms, compare to 1e-12).
    The embedded solver runs at a quarter of the plant's solver.step, so that the comparison
    measures the two interfaces rather than the plant's choice of step (at its default 1 ms
    Radau IIA step flexible_link differs from CVode by 5.6e-6)."""
    path = plant_fmus(plant, version)
    d = Description(path)
    start = {name: 0.1 for name in d.inputs}
    common = dict(stop_time=1.0, output_interval=DT, output=d.outputs)
    step = float(d.variables["solver.step"].start) / 4
    cs = simulate_fmu(str(path), fmi_type="CoSimulation", step_size=DT,
                      start_values={**start, "solver.step": step}, **common)
    me = simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode",
                      relative_tolerance=1e-10, start_values=start, **common)
    assert len(cs) == len(me) == 501
    worst = {}
    for name in d.outputs:
        scale = max(np.abs(me[name]).max(), 1e-6)
        worst[name] = np.abs(cs[name] - me[name]).max() / scale
    assert max(worst.values()) < 1e-6, worst


@plants
@versions
def test_fmu_state_restored_reproduces_the_trajectory_bit_for_bit(plant_fmus, plant, version):
    path = plant_fmus(plant, version)
    fmu = Instance(path)
    fmu.initialize()
    d = fmu.d
    u = inputs(200, len(d.inputs))

    def run(instance, steps):
        ys = []
        for k in steps:
            instance.set(dict(zip(d.inputs, u[k])))
            instance.step(k * DT, DT)
            ys.append(instance.get(d.outputs + d.states))
        return np.array(ys)

    run(fmu, range(100))
    snapshot = fmu.get_state()
    first = run(fmu, range(100, 200))
    fmu.set_state(snapshot)
    again = run(fmu, range(100, 200))
    data = fmu.serialize(snapshot)
    fmu.free_state(snapshot)
    fmu.free()
    np.testing.assert_array_equal(again, first)

    other = Instance(path, name="other")   # a fresh instance, restored from the bytes
    other.initialize()
    restored = other.deserialize(data)
    other.set_state(restored)
    assert other.get(["time"])[0] == pytest.approx(100 * DT, abs=1e-15)
    np.testing.assert_array_equal(run(other, range(100, 200)), first)
    other.free_state(restored)
    other.free()


def _model_exchange_point(path):
    """An ME instance at x0 + a perturbation with nonzero inputs, and its knowns/unknowns."""
    fmu = Instance(path, "ME")
    fmu.initialize()
    d = fmu.d
    rng = np.random.default_rng(1)
    x = fmu.states() + 0.01 * rng.uniform(-1, 1, fmu.nx)
    fmu.set_states(x)
    if d.inputs:
        fmu.set({name: 0.1 + 0.05 * i for i, name in enumerate(d.inputs)})
    return fmu, d.derivatives + d.outputs, d.states + d.inputs


def _values(fmu, unknowns):
    return np.concatenate([fmu.derivatives(), fmu.get(unknowns[fmu.nx:])])


@plants
@versions
def test_directional_derivatives_match_central_differences(plant_fmus, plant, version):
    path = plant_fmus(plant, version)
    fmu, unknowns, knowns = _model_exchange_point(path)
    n = len(knowns)
    J = np.column_stack([fmu.directional(unknowns, knowns, np.eye(n)[j]) for j in range(n)])
    x0 = fmu.states()
    u0 = fmu.get(fmu.d.inputs)
    fd = np.empty_like(J)
    for j, name in enumerate(knowns):
        value = x0[j] if j < fmu.nx else u0[j - fmu.nx]
        h = 1e-6 * max(1.0, abs(value))
        cols = []
        for sign in (1, -1):
            if j < fmu.nx:
                fmu.set_states(x0 + sign * h * np.eye(fmu.nx)[j])
            else:
                fmu.set({name: value + sign * h})
            cols.append(_values(fmu, unknowns))
        fmu.set_states(x0)
        if j >= fmu.nx:
            fmu.set({name: value})
        fd[:, j] = (cols[0] - cols[1]) / (2 * h)
    f0 = _values(fmu, unknowns)
    tol = 1e-6 * (np.abs(J).max(axis=1, keepdims=True) + np.abs(f0)[:, None]) + 1e-7
    bad = np.argwhere(np.abs(J - fd) > tol)
    assert bad.size == 0, [(unknowns[i], knowns[j], J[i, j], fd[i, j]) for i, j in bad[:5]]

    # the ModelStructure lists every dependency the Jacobian has
    md = fmu.d.md
    listed = {u.variable.name: {v.name for v in (u.dependencies or [])}
              for u in list(md.outputs) + list(md.derivatives)}
    for i, j in np.argwhere(J != 0):
        assert knowns[j] in listed[unknowns[i]], (unknowns[i], knowns[j])

    if version == 3:   # adjoint: v^T J
        seed = np.linspace(-1, 1, len(unknowns))
        np.testing.assert_allclose(fmu.adjoint(unknowns, knowns, seed), seed @ J, rtol=1e-12,
                                   atol=1e-12 * np.abs(J).max())
    fmu.free()


@plants
def test_directional_derivatives_equal_the_symbolic_jacobian_of_the_explicit_equations(
        plant_fmus, plant):
    """The FMU's partials (the rhs's from the implicit form M(q) q'' = Q - c - G - D solved in C,
    the outputs' by forward-mode products) against CasADi's dense Jacobian of the explicit
    equations x' = rhs(x, u), y = h(x, u) (symbolic M(q)^-1), evaluated by CasADi in Python."""
    import casadi as ca
    from fmu_src.export.build import exported_model
    from fmu_src.plants import load_plant

    fmu, unknowns, knowns = _model_exchange_point(plant_fmus(plant, 2))
    n = len(knowns)
    J = np.column_stack([fmu.directional(unknowns, knowns, np.eye(n)[j]) for j in range(n)])
    model = exported_model(load_plant(plant))
    u = ca.vertcat(model.u, model.d)
    jac = ca.Function("explicit_jacobian", [model.x, u, model.p],
                      [ca.jacobian(ca.vertcat(model.rhs, model.h), ca.vertcat(model.x, u))])
    ref = np.array(jac(fmu.states(), fmu.get(fmu.d.inputs), model.parameter_values))
    scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-300
    worst = np.abs(J - ref) / scale
    assert worst.max() <= 1e-10, (unknowns[np.argmax(worst.max(axis=1))], worst.max())
    fmu.free()


@plants
def test_fmi3_co_simulation_in_fmu_unit_equals_fmi2(plant_fmus, plant):
    np.testing.assert_array_equal(trajectory(plant_fmus(plant, 3), 300),
                                  trajectory(plant_fmus(plant, 2), 300))


@plants
def test_libcosim_runs_the_fmi2_fmu_with_the_outputs_of_fmpy(plant_fmus, plant):
    """Bit for bit, with fmpy given libcosim's communication points: libcosim counts time in
    integer ns and passes t = ns / 1e9, h = (ns + step) / 1e9 - t (some plants amplify the
    last-bit differences of k * DT to 1e-6 in 1 s)."""
    path = plant_fmus(plant, 2)
    d = Description(path)
    n = 500
    step_ns = int(round(DT * 1e9))
    u = inputs(n, len(d.inputs))
    unit = FmuUnit("plant", path)
    unit.reset(0.0, DT)
    y_fmpy = []
    for k in range(n):
        t = k * step_ns / 1e9
        unit.advance(t, (k + 1) * step_ns / 1e9 - t, u[k])
        y_fmpy.append(unit.output(0.0, None).copy())
    unit.close()
    ex, idx, obs, man, _ = libcosim_single(path, "plant", step_ns)
    out_vr = [d.vr[name] for name in d.outputs]
    in_vr = [d.vr[name] for name in d.inputs]
    y_cosim = []
    for k in range(n):
        if in_vr:
            man.slave_real_values(idx, in_vr, list(u[k]))
        assert ex.step()
        y_cosim.append(obs.last_real_values(idx, out_vr))
    np.testing.assert_array_equal(np.array(y_cosim), np.array(y_fmpy))


def test_runtime_is_built_with_strict_warnings_and_hidden_symbols():
    from fmu_src.export.build import CFLAGS
    for flag in ("-Wall", "-Wextra", "-Wpedantic", "-Werror", "-fvisibility=hidden"):
        assert flag in CFLAGS
    assert shutil.which("nm"), "binutils' nm is needed by the export tests"
