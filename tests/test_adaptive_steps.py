"""Adaptive steps (solver.tolerance > 0): the complex LU of the transformed Radau IIA system,
accuracy against exact and scipy references as the tolerance falls, RK4's estimate keeping it
stable on a stiff plant, and the flexible link with many modes at its default tolerance."""

import subprocess

import numpy as np
import pytest

from cosim.core.fmu_unit import FmuError
from fmu_src.export.build import CFLAGS, RUNTIME_DIR, build_fmu
from fmu_src.plants import load_plant
from test_solvers import DT, VOLTAGES, exact, motor_spring, run
from zoh import fmu_outputs, radau_outputs, relative_errors

COMPLEX_LU_HARNESS = r"""
#include <stdio.h>
#include "fcs_linalg.h"
/* stdin: n, then re and im of a (column-major), then re and im of b; stdout: status, x */
int main(void) {
    static double ar[32 * 32], ai[32 * 32], br[32], bi[32];
    int piv[32], n, i, status;
    if (scanf("%d", &n) != 1 || n > 32) return 2;
    for (i = 0; i < n * n; i++) if (scanf("%lf", &ar[i]) != 1) return 2;
    for (i = 0; i < n * n; i++) if (scanf("%lf", &ai[i]) != 1) return 2;
    for (i = 0; i < n; i++) if (scanf("%lf", &br[i]) != 1) return 2;
    for (i = 0; i < n; i++) if (scanf("%lf", &bi[i]) != 1) return 2;
    status = fcs_lu_factor_complex(ar, ai, n, piv);
    printf("%d\n", status);
    if (status == 0) {
        fcs_lu_solve_complex(ar, ai, n, piv, br, bi);
        for (i = 0; i < n; i++) printf("%.17g %.17g\n", br[i], bi[i]);
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def complex_lu(tmp_path_factory):
    d = tmp_path_factory.mktemp("clu")
    (d / "main.c").write_text(COMPLEX_LU_HARNESS)
    exe = d / "clu"
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC", "-fvisibility=hidden")]
    subprocess.run(["gcc", *flags, f"-I{RUNTIME_DIR}", str(d / "main.c"),
                    str(RUNTIME_DIR / "fcs_linalg.c"), "-o", str(exe), "-lm"], check=True)

    def solve(a, b):
        numbers = [len(b), *a.real.ravel(order="F"), *a.imag.ravel(order="F"), *b.real,
                   *b.imag]
        out = subprocess.run([str(exe)], input=" ".join(format(v, ".17g") for v in numbers),
                             capture_output=True, text=True, check=True).stdout.split()
        x = np.array(out[1:], float).reshape(-1, 2)
        return int(out[0]), x[:, 0] + 1j * x[:, 1]
    return solve


@pytest.mark.parametrize("n", [1, 3, 15, 19])
def test_complex_lu_solves_random_systems_like_numpy(complex_lu, n):
    rng = np.random.default_rng(100 + n)
    a = rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))
    if n > 1:
        a[0, 0] = 0.0  # forces a row exchange
    b = rng.normal(size=n) + 1j * rng.normal(size=n)
    status, x = complex_lu(a, b)
    assert status == 0
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)


def test_complex_lu_reports_the_singular_column(complex_lu):
    a = np.array([[1, 1j, 0], [2, 2j, 0], [0, 0, 1]], complex)  # column 1 = i column 0
    assert complex_lu(a, np.ones(3, complex))[0] == 2


@pytest.fixture(scope="module")
def motor_spring_fmu(tmp_path_factory, fresh_fmu_cache):
    return build_fmu(motor_spring("radau_iia", DT), tmp_path_factory.mktemp("ms") / "ms.fmu")


def test_radau_error_falls_with_the_tolerance_against_the_exact_solution(motor_spring_fmu):
    """Steps of up to a whole 2 ms doStep, chosen by the Hairer-Wanner estimate: the error
    against the matrix exponential falls with the tolerance and is below it at 1e-8."""
    ref = exact(VOLTAGES)
    scale = np.abs(ref).max(axis=0)
    errors = [(np.abs(run(motor_spring_fmu, VOLTAGES, {"solver.step": DT, "solver.tolerance":
                                                       tol}) - ref).max(axis=0) / scale).max()
              for tol in (1e-4, 1e-6, 1e-8)]
    assert errors[0] > errors[1] > errors[2], errors
    assert errors[2] < 1e-7, errors


def test_rk4_estimate_keeps_it_stable_on_the_stiff_plant(motor_spring_fmu):
    """R/L = 1e6 1/s: fixed RK4 steps of 0.1 ms diverge (test_solvers.py); adaptive steps of
    at most 0.1 ms shrink to RK4's stability limit by themselves and agree with the exact
    solution."""
    y = run(motor_spring_fmu, VOLTAGES[:10], {"solver.method": 0.0, "solver.step": 1e-4,
                                              "solver.tolerance": 1e-8})
    ref = exact(VOLTAGES[:10])
    assert (np.abs(y - ref).max(axis=0) / np.abs(ref).max(axis=0)).max() < 1e-6


def test_negative_tolerance_is_rejected(motor_spring_fmu):
    with pytest.raises(FmuError, match=r"solver.tolerance = -1 is out of range"):
        run(motor_spring_fmu, VOLTAGES[:1], {"solver.tolerance": -1.0})


HOLD = 50


def flexible_link_inputs(n_steps):
    t = (np.arange(n_steps) // HOLD) * HOLD * DT
    return np.column_stack([6.0 * np.sign(np.sin(2.5 * t) + 0.3) * np.cos(t),
                            2e-3 * np.sin(3 * t)])


@pytest.mark.parametrize("drive", ["voltage", "torque"])
def test_six_mode_flexible_link_at_the_default_tolerance_matches_scipy(tmp_path, drive,
                                                                       fresh_fmu_cache):
    """6 modes (the 6th near 1.8e3 rad/s), default solver (Radau IIA with
    solver.tolerance = 1e-6): every output within 1e-6 of its range of scipy Radau
    (rtol 1e-10) over 1 s."""
    model = load_plant("flexible_link", modes=6, drive=drive)
    assert model.solver == {"method": "radau_iia", "step": 5e-4, "tolerance": 1e-6}
    fmu = build_fmu(model, tmp_path / "fl6.fmu")
    inputs = flexible_link_inputs(500)
    if drive == "torque":
        inputs[:, 0] *= 2e-3  # N.m: a hub torque of the size the motor gives
    names = [o.signal.name for o in model.outputs]
    got = fmu_outputs(fmu, inputs, names)
    ref = radau_outputs(model, inputs, names, HOLD, atol=1e-14)
    err = relative_errors(got, ref)
    assert err.max() < 1e-6, dict(zip(names, err))
