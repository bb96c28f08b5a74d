"""The control law of [pena_sfanfis] eq. (20)–(21) in its linear limit: with a frozen model whose
sensitivity ∂ŷ/∂u is Ĵ, u_k = u_{k−1} + ρ Ĵ e_k is a discrete integral controller. On a joint
linearised about rest, J q'' + B q' + k_g q = Ktg u (k_g the gravity stiffness of eq. (1)–(2)),
Routh's criterion on J s³ + B s² + k_g s + K, K = Ktg ρ Ĵ / Δ, bounds the loop gain by
K < B k_g / J; without gravity (k_g = 0) no K > 0 is stable. Checked here on the exact
zero-order-hold discretisation at Δ = 2 ms (scipy), as guidance for choosing ρ
(docs/controllers/sf_anfis.md)."""

import numpy as np
import pytest
from scipy.signal import cont2discrete

from fmu_src.plants import serial_flexible_joint as sfj

DT = 0.002
G = 9.81
L = sfj.LINK
# joint 1 about q = 0 with link 2 straight: inertia M11 + Jm1, drive + link damping, gravity
J1 = sfj.M1 * L**2 + sfj.M2 * (2 * L) ** 2 + sfj.I1 + sfj.I2 + sfj.JM1
B1 = 4.0 + 0.0                          # Bm1 + f1f (Quanser B11, B12)
KG1 = (sfj.M1 * L + sfj.M2 * L + sfj.M2 * L) * G  # ∂/∂q1 of eq. (1)'s gravity terms at 0
KTG1 = 0.75 * 0.119 * 100               # N·m/A at the drive output (config_2dslf.m)


def _closed_loop_radius(inertia, damping, k_grav, ktg, rho_jhat):
    """Spectral radius of plant (ZOH, Δ) + u_k = u_{k−1} + ρĴ (r − q_k), τ = Ktg u_k held."""
    a = np.array([[0.0, 1.0], [-k_grav / inertia, -damping / inertia]])
    b = np.array([[0.0], [ktg / inertia]])
    ad, bd, *_ = cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), DT, method="zoh")
    # state [q, q', u_{k−1}]; u_k = u_{k−1} − ρĴ q_k (r = 0); x_{k+1} = Ad x + Bd u_k
    k = rho_jhat
    row_u = np.array([-k, 0.0, 1.0])
    top = np.hstack([ad, np.zeros((2, 1))]) + bd @ row_u[None, :]
    m = np.vstack([top, row_u])
    return max(abs(np.linalg.eigvals(m)))


def test_routh_bound_holds_at_2_ms():
    k_max = B1 * KG1 / J1                      # N·m/(rad·s)
    rho_jhat_max = k_max * DT / KTG1           # the matching ρĴ [A/rad]
    assert _closed_loop_radius(J1, B1, KG1, KTG1, 0.9 * rho_jhat_max) < 1
    assert _closed_loop_radius(J1, B1, KG1, KTG1, 1.1 * rho_jhat_max) > 1
    assert k_max == pytest.approx(64, rel=0.05)


def test_without_gravity_the_integral_law_is_never_stable():
    for rho_jhat in (1e-6, 1e-4, 1e-2):
        assert _closed_loop_radius(J1, B1, 0.0, KTG1, rho_jhat) >= 1 - 1e-12


def test_tracking_error_of_the_slow_set_point_is_about_omega_kg_over_k():
    """|e/r| ≈ ω k_g / K at ω = 0.02π rad/s: with K = K_max/2 about 0.7 %, the size of the
    errors behind Table 6's IOA ≈ 0.98–0.99."""
    k = 0.5 * B1 * KG1 / J1
    w = 0.02 * np.pi
    s = 1j * w
    plant = 1 / (J1 * s**2 + B1 * s + KG1)
    ctrl = k / s  # K/s on τ per rad of error
    e_over_r = abs(1 / (1 + ctrl * plant))
    assert e_over_r == pytest.approx(w * KG1 / k, rel=0.05)
    assert e_over_r < 0.01
