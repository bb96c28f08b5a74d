"""The embedded solvers: dense LU, Radau IIA against an exact solution, RK4 on a stiff plant,
Newton failure as an FMI error, solver.method override and its validation."""

import subprocess

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from cosim.core.fmu_unit import FmuError, FmuUnit
from fmu_src.export.build import CFLAGS, RUNTIME_DIR, build_fmu
from fmu_src.export.codegen import SOLVER_METHODS
from fmu_src.model.lagrange import PlantBuilder

DT = 0.002  # s, communication step
LU_HARNESS = r"""
#include <stdio.h>
#include "fcs_linalg.h"
/* stdin: n, then a (column-major), then b; stdout: status, then x */
int main(void) {
    static double a[64 * 64], b[64];
    int piv[64], n, i, status;
    if (scanf("%d", &n) != 1 || n > 64) return 2;
    for (i = 0; i < n * n; i++) if (scanf("%lf", &a[i]) != 1) return 2;
    for (i = 0; i < n; i++) if (scanf("%lf", &b[i]) != 1) return 2;
    status = fcs_lu_factor(a, n, piv);
    printf("%d\n", status);
    if (status == 0) {
        fcs_lu_solve(a, n, piv, b);
        for (i = 0; i < n; i++) printf("%.17g\n", b[i]);
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def lu_solver(tmp_path_factory):
    """A function (a, b) -> (status, x) running the runtime's LU through a tiny C program."""
    d = tmp_path_factory.mktemp("lu")
    (d / "main.c").write_text(LU_HARNESS)
    exe = d / "lu"
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC", "-fvisibility=hidden")]
    subprocess.run(["gcc", *flags, f"-I{RUNTIME_DIR}", str(d / "main.c"),
                    str(RUNTIME_DIR / "fcs_linalg.c"), "-o", str(exe), "-lm"], check=True)

    def solve(a, b):
        numbers = [len(b), *np.asarray(a, float).ravel(order="F"), *np.asarray(b, float)]
        text = " ".join(format(v, ".17g") for v in numbers)
        out = subprocess.run([str(exe)], input=text, capture_output=True, text=True,
                             check=True).stdout.split()
        return int(out[0]), np.array(out[1:], float)
    return solve


@pytest.mark.parametrize("n", [1, 2, 5, 21, 36])
def test_lu_solves_random_systems_like_numpy(lu_solver, n):
    rng = np.random.default_rng(n)
    a = rng.normal(size=(n, n))
    if n > 1:
        a[0, 0] = 0.0  # forces a row exchange at the first step
    b = rng.normal(size=n)
    status, x = lu_solver(a, b)
    assert status == 0
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)


def test_lu_reports_the_singular_column(lu_solver):
    a = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]])  # column 1 = 2 * column 0
    status, _ = lu_solver(a, [1.0, 2.0, 3.0])
    assert status == 2   # column index 1, reported as k + 1


# --- a stiff linear test plant with an exact solution ------------------------------------------
# A DC motor (first-order current, L/R = 1 µs) drives a mass on a spring (300 rad/s):
#   m q'' + c q' + k q = Kt i,   L i' = V - R i - Kt q'.
PRM = dict(m=1.0, c=0.5, k=9e4, Kt=2.0, R=1.0, L=1e-6)


def motor_spring(method: str, step: float):
    b = PlantBuilder("motor_spring", "stiff linear test plant")
    m, c, k, Kt, R, L = (b.parameter(n, v, "", n, positive=True) for n, v in PRM.items())
    q = b.coordinate("q", "m", "position")
    i = b.first_order_state("i", "A", "current")
    V = b.input("V", "V", "voltage")
    b.T = 0.5 * m * q.vel**2
    b.V = 0.5 * k * q.pos**2
    b.D = 0.5 * c * q.vel**2
    b.Q = ca.vertcat(Kt * i)
    b.rate(i, (V - R * i - Kt * q.vel) / L)
    b.output("q", q.pos, "m", "position")
    b.output("q_dot", q.vel, "m/s", "velocity")
    b.output("i", i, "A", "current")
    b.solver = {"method": method, "step": step}
    return b.derive(initial_state={"q": 1e-3})


def exact(voltages):
    """x = [q, q', i] at every communication point: the matrix exponential of the ZOH system."""
    p = PRM
    A = np.array([[0, 1, 0], [-p["k"] / p["m"], -p["c"] / p["m"], p["Kt"] / p["m"]],
                  [0, -p["Kt"] / p["L"], -p["R"] / p["L"]]])
    B = np.array([0, 0, 1 / p["L"]])
    E = expm(np.block([[A, B[:, None]], [np.zeros((1, 4))]]) * DT)
    x = np.array([1e-3, 0.0, 0.0])
    out = [x]
    for v in voltages:
        x = E[:3, :3] @ x + E[:3, 3] * v
        out.append(x)
    return np.array(out)


def run(fmu, voltages, parameters=None):
    unit = FmuUnit("plant", fmu, parameters)
    unit.reset(0.0, DT)
    ys = [unit.output(0.0, None)[:3].copy()]
    try:
        for k, v in enumerate(voltages):
            unit.advance(k * DT, DT, np.array([v]))
            ys.append(unit.output(0.0, None)[:3].copy())
    finally:
        unit.close()
    return np.array(ys)


@pytest.fixture(scope="module")
def motor_spring_fmu(tmp_path_factory, fresh_fmu_cache):
    return build_fmu(motor_spring("radau_iia", DT), tmp_path_factory.mktemp("ms") / "ms.fmu")


VOLTAGES = np.repeat([1.0, -0.5, 2.0, 0.0], 50)  # 0.4 s, steps every 0.1 s


def test_radau_matches_the_exact_solution_with_fifth_order_convergence(motor_spring_fmu):
    ref = exact(VOLTAGES)
    scale = np.abs(ref).max(axis=0)
    errors = []
    for sub in (2, 4, 8):   # omega h = 0.3, 0.15, 0.075
        y = run(motor_spring_fmu, VOLTAGES, {"solver.step": DT / sub})
        errors.append((np.abs(y - ref).max(axis=0) / scale).max())
    assert errors[0] < 1e-4 and errors[2] < 1e-7, errors
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((rates > 4.3) & (rates < 5.7)), (errors, rates)  # order 5


def test_rk4_override_on_the_stiff_plant_diverges_with_an_fmi_error(motor_spring_fmu):
    with pytest.raises(FmuError, match=r"diverged"):
        run(motor_spring_fmu, VOLTAGES, {"solver.method": SOLVER_METHODS["rk4"],
                                         "solver.step": 1e-4})


def test_rk4_override_below_its_stability_limit_agrees(motor_spring_fmu):
    # |lambda| = R/L = 1e6 1/s: RK4 is stable for dt < 2.78e-6 s
    y = run(motor_spring_fmu, VOLTAGES[:20], {"solver.method": 0.0, "solver.step": 2e-6})
    ref = exact(VOLTAGES[:20])
    assert (np.abs(y - ref).max(axis=0) / np.abs(ref).max(axis=0)).max() < 1e-9


def test_unknown_solver_code_is_rejected_at_initialization(motor_spring_fmu):
    unit = FmuUnit("plant", motor_spring_fmu, {"solver.method": 0.5})
    with pytest.raises(FmuError, match=r"solver.method = 0.5 is out of range: expected solver.method one of 0 \(rk4\), 1 \(radau_iia\)"):
        unit.reset(0.0, DT)
    unit.close()


def test_unknown_solver_name_in_a_plant_module_is_a_build_error(tmp_path):
    with pytest.raises(ValueError, match=r"solver method 'euler' is unknown"):
        build_fmu(motor_spring("euler", DT), tmp_path / "x.fmu")


def test_newton_failure_is_an_fmi_error_naming_the_sub_step(tmp_path):
    """z' = z^2 from z = 1 blows up at t = 1 s: the stage equations of a 0.5 s sub-step have
    no real solution, so Newton cannot converge."""
    b = PlantBuilder("blow_up", "test plant")
    q = b.coordinate("q", "m", "unused coordinate")
    z = b.first_order_state("z", "", "blows up at t = 1 s")
    u = b.input("u", "", "added to z'")
    b.T = 0.5 * q.vel**2
    b.rate(z, z**2 + u)
    b.output("z", z, "", "z")
    b.solver = {"method": "radau_iia", "step": 0.5}
    fmu = build_fmu(b.derive(initial_state={"z": 1.0}), tmp_path / "blow_up.fmu")
    unit = FmuUnit("plant", fmu)
    unit.reset(0.0, DT)
    for k in range(5):                      # 2 ms steps: fine
        unit.advance(k * DT, DT, np.zeros(1))
    assert unit.output(0, None)[0] == pytest.approx(1 / (1 - 5 * DT), rel=1e-9)
    with pytest.raises(FmuError, match=r"Newton iteration failed in sub-step 1 of 2 of the "
                                       r"doStep from t = 0.01\d* s \(sub-step 0.5 s\)"):
        unit.advance(5 * DT, 1.0, np.zeros(1))
    unit.close()
    # the same plant with 10 sub-steps per 0.5 s doStep: the Jacobian of the doStep's start
    # serves every sub-step (z' = z^2 changes it by 4x) and the result is still order 5
    unit = FmuUnit("plant", fmu, {"solver.step": 0.05})
    unit.reset(0.0, 0.5)
    unit.advance(0.0, 0.5, np.zeros(1))
    assert unit.output(0, None)[0] == pytest.approx(2.0, rel=1e-6)   # 1 / (1 - 0.5)
    unit.close()
