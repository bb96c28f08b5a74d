"""The self-tuning PID chosen for [pena_sfanfis]'s ST-PID comparator (docs/controllers/st_pid.md):
pole placement on the identified model y_k = −a1 y_{k−1} − a2 y_{k−2} + b u_{k−1} with the
incremental PID u_k = u_{k−1} + q0 e_k + q1 e_{k−1} + q2 e_{k−2}. Checked here: the closed-form
solution of the Diophantine equation (sympy), the closed-loop poles it places on the rigid
joint's exact ZOH model (numpy), and why the design runs at 20 ms rather than 2 ms."""

import numpy as np
import pytest
from scipy.signal import cont2discrete

from fmu_src.plants import serial_flexible_joint as sfj

sp = pytest.importorskip("sympy")


def design(a1, a2, b, d1, d2, d3):
    """q0, q1, q2 with A(z⁻¹)(1 − z⁻¹) + b z⁻¹ Q(z⁻¹) = 1 + d1 z⁻¹ + d2 z⁻² + d3 z⁻³."""
    return (d1 + 1 - a1) / b, (d2 - a2 + a1) / b, (d3 + a2) / b


def test_closed_form_solves_the_diophantine_equation():
    z, a1, a2, b, d1, d2, d3 = sp.symbols("z a1 a2 b d1 d2 d3")  # z stands for z⁻¹
    q0, q1, q2 = design(a1, a2, b, d1, d2, d3)
    lhs = (1 + a1 * z + a2 * z**2) * (1 - z) + b * z * (q0 + q1 * z + q2 * z**2)
    assert sp.expand(lhs - (1 + d1 * z + d2 * z**2 + d3 * z**3)) == 0


def _joint1_arx(dt):
    """Rigid joint 1 at rest, J q'' + B q' + k_g q = Ktg u, ZOH at dt, as 2nd-order ARX with
    b = b1 + b2 (same static gain; the lumping is a half-sample delay)."""
    l, g = sfj.LINK, 9.81
    j = sfj.M1 * l**2 + sfj.M2 * (2 * l) ** 2 + sfj.I1 + sfj.I2 + sfj.JM1
    bdamp, kg, ktg = 4.0, (sfj.M1 * l + 2 * sfj.M2 * l) * g, 0.75 * 0.119 * 100
    a = np.array([[0.0, 1.0], [-kg / j, -bdamp / j]])
    bb = np.array([[0.0], [ktg / j]])
    ad, bd, cd, _, _ = cont2discrete((a, bb, np.array([[1.0, 0.0]]), np.zeros((1, 1))), dt)
    den = np.poly(np.linalg.eigvals(ad)).real          # 1 + a1 z⁻¹ + a2 z⁻²
    num = cd @ np.array([bd[:, 0], ad @ bd[:, 0] + den[1] * bd[:, 0]]).T  # b1, b2
    return den[1], den[2], float(num[0, 0]), float(num[0, 1])


def _desired(omega_c, dt):
    p = np.exp(-omega_c * dt)
    return -3 * p, 3 * p**2, -p**3   # (1 − p z⁻¹)³


def _closed_loop_radius(a1, a2, b1, b2, q):
    """Largest |root| of A Δ + (b1 z⁻¹ + b2 z⁻²) Q (degree 4)."""
    a_delta = np.polymul([1, a1, a2], [1, -1])
    bq = np.polymul([0, b1, b2], q)
    return max(abs(np.roots(np.polyadd(np.concatenate([a_delta, [0]]), bq))))


@pytest.mark.parametrize("dt", [0.002, 0.02])
def test_design_places_the_poles_and_the_lumped_b_costs_little(dt):
    """On the design model (b2 folded into b) the triple pole is exactly e^{−ω_c Δ}; on the
    exact ZOH model (b1, b2 separate) the loop stays stable and at least half as fast (a
    triple pole splits under perturbation, hence the margin)."""
    a1, a2, b1, b2 = _joint1_arx(dt)
    target = np.exp(-5.0 * dt)
    q = design(a1, a2, b1 + b2, *_desired(5.0, dt))
    assert _closed_loop_radius(a1, a2, b1 + b2, 0.0, q) == pytest.approx(target, abs=1e-3)
    exact = _closed_loop_radius(a1, a2, b1, b2, q)
    assert exact < np.exp(-0.5 * 5.0 * dt) < 1


def test_at_2_ms_an_a1_error_of_1e_3_destabilises_the_loop_at_20_ms_1e_2_does_not():
    """Near z = 1 the design divides small differences of O(1) coefficients by a small b: at
    2 ms an error of 1e-3 in the estimated a1 makes the exact loop unstable; at 20 ms an
    error of 1e-2 leaves it stable. Hence the 20 ms design rate."""
    for dt, da, stable in ((0.002, 1e-3, False), (0.02, 1e-2, True)):
        a1, a2, b1, b2 = _joint1_arx(dt)
        q = design(a1 + da, a2, b1 + b2, *_desired(5.0, dt))
        assert (_closed_loop_radius(a1, a2, b1, b2, q) < 1) == stable
