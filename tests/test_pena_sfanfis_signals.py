"""[pena_sfanfis] Table 1's signals, the set-point amplitude recovered from eq. (35), the
activation f(qs) of eq. (12) read on the crossings of Table 1's delayed signals, what Table 3
implies for the delayed amplitude, and the ±1.2 A control limit as joint torques. Reference for
docs/controllers/pena_sfanfis_setup.md."""

import numpy as np
import pytest
from scipy.optimize import brentq

from fmu_src.plants import serial_flexible_joint as sfj

OMEGA = {1: 0.01 * 2 * np.pi, 2: 0.015 * 2 * np.pi}  # Table 1, rad/s
DELAY = {1: 12.500, 2: 8.333}                          # Table 1, printed "ms/s"
SP_EQ35 = {1: 0.57251, 2: 0.73958}                     # eq. (35), "after 13 secs"


def test_table1_delays_are_one_eighth_of_each_period_in_seconds():
    for joint, w in OMEGA.items():
        period = 2 * np.pi / w
        assert DELAY[joint] == pytest.approx(period / 8, abs=5e-4)
        assert w * DELAY[joint] == pytest.approx(np.pi / 4, abs=1e-4)  # a 45° lag


def test_eq35_set_points_give_an_amplitude_of_pi_over_4_at_13_s():
    """Both eq. (35) values from one sine pair A sin(ω_l t): the exact solution is
    A = 0.78698 rad at t = 12.965 s, 0.2 % above π/4; with A = π/4 they are the values at
    t = 12.999 s and 13.025 s (13 samples of 2 ms apart)."""
    ratio = SP_EQ35[2] / SP_EQ35[1]
    t = brentq(lambda s: np.sin(OMEGA[2] * s) / np.sin(OMEGA[1] * s) - ratio, 5, 15)
    amp = SP_EQ35[1] / np.sin(OMEGA[1] * t)
    assert t == pytest.approx(12.965, abs=1e-3)
    assert amp == pytest.approx(0.78698, abs=1e-5)
    assert amp / (np.pi / 4) - 1 == pytest.approx(0.002, abs=5e-4)
    for joint, expect in ((1, 12.999), (2, 13.025)):
        assert np.arcsin(SP_EQ35[joint] / (np.pi / 4)) / OMEGA[joint] == pytest.approx(
            expect, abs=1e-3)
    # and Table 2's universe of the angle inputs is ±0.78
    assert np.pi / 4 == pytest.approx(0.78, abs=6e-3)


def _crossings(w, amp, amp_delayed, t_end):
    """Roots of A sin ωt − B sin ω(t − T/8) on [0, t_end], by brentq on a fine grid."""
    f = lambda t: amp * np.sin(w * t) - amp_delayed * np.sin(w * t - np.pi / 4)
    grid = np.linspace(1e-9, t_end, 20001)
    v = f(grid)
    return np.array([brentq(f, a, b) for a, b, fa, fb in
                     zip(grid[:-1], grid[1:], v[:-1], v[1:]) if fa * fb < 0])


@pytest.mark.parametrize("joint", [1, 2])
def test_equal_amplitude_crossings_are_a_sixteenth_period_after_each_extremum(joint):
    """sin x = sin(x − π/4) at x = 5π/8 + nπ: T/16 after every maximum and minimum of the set
    point, where the joint changes direction. 400 s: 8 (joint 1) and 12 (joint 2) OPCDs."""
    w = OMEGA[joint]
    period = 2 * np.pi / w
    roots = _crossings(w, 1.0, 1.0, 400.0)
    expected = (5 * np.pi / 8 + np.pi * np.arange(len(roots))) / w
    assert np.allclose(roots, expected, atol=1e-7)
    assert len(roots) == {1: 8, 2: 12}[joint]
    assert np.allclose((roots - period / 4) % (period / 2), period / 16, atol=1e-7)


def test_gate_reading_delayed_at_least_as_large_is_on_half_the_time():
    """Reading f = 1 while |B sin(x − π/4)| ≥ |A sin x| (eq. 12 with qs the delayed signal and
    |SP| for SP): for A = B it holds on x ∈ [5π/8, 9π/8] mod π, from the crossing after each
    extremum to the one after each zero crossing; half of the time."""
    x = np.linspace(0, 4 * np.pi, 400001)
    on = np.abs(np.sin(x - np.pi / 4)) >= np.abs(np.sin(x))
    assert on.mean() == pytest.approx(0.5, abs=1e-4)
    r = x % np.pi
    inside = (r >= 5 * np.pi / 8) | (r <= np.pi / 8)
    assert np.mean(on == inside) > 0.9999


def test_table3_active_joint2_at_13_s_needs_a_delayed_amplitude_over_2_2_times_the_sine():
    """Table 3: f(qs2) = 1 and f(qs1) = 0 at 13 s. Under either reading of eq. (12) (from the
    crossing on, or while the delayed signal is the larger) joint 2 is off at 13 s for equal
    amplitudes; it is on when B2/A2 ≥ sin(ω2 13)/|sin(ω2 13 − π/4)| = 2.21."""
    t = 13.0
    x2, x1 = OMEGA[2] * t, OMEGA[1] * t
    assert abs(np.sin(x2 - np.pi / 4)) < abs(np.sin(x2))  # off for B = A
    ratio = np.sin(x2) / abs(np.sin(x2 - np.pi / 4))
    assert ratio == pytest.approx(2.21, abs=0.01)
    # "from the crossing on": the first crossing, tan x_c = B/(B − √2 A), must come before
    # 13 s; its bound on B/A is the same number (at the bound the crossing is at 13 s)
    b_over_a = np.sqrt(2) * np.tan(x2) / (np.tan(x2) - 1)
    assert b_over_a == pytest.approx(ratio, rel=1e-12)
    # joint 1 stays off at 13 s for any B1/A1 < 23
    assert np.sin(x1) / abs(np.sin(x1 - np.pi / 4)) > 23


def test_the_current_limit_reading_gives_torque_to_hold_the_joint_range_against_gravity():
    """u in A (Table 1 "Amplitude (A)", "[−1.2A, 1.2A]") through Quanser's torque constants at
    the drive output, Ktg = 0.75 Kt Kg (config_2dslf.m): 8.925 and 0.87 N·m/A. ±1.2 A then
    gives 10.7 and 1.04 N·m, above the static gravity torques at q1 = q2 = π/4 with the plant's
    defaults (2.74 and 0.31 N·m, eq. (1)–(2) at rest); read as ±1.2 N·m, joint 1 could not reach π/4."""
    ktg1, ktg2 = 0.75 * 0.119 * 100, 0.75 * 0.0232 * 50
    g, l = 9.81, sfj.LINK
    q1 = q2 = np.pi / 4
    grav2 = sfj.M2 * g * l * np.sin(q1 + q2)  # eq. (2), lc2 = l2 = l
    grav1 = (sfj.M1 * l + sfj.M2 * l) * g * np.sin(q1) + sfj.M2 * g * l * np.sin(q1 + q2)
    assert ktg1 == pytest.approx(8.925) and ktg2 == pytest.approx(0.87)
    assert 1.2 * ktg1 > grav1 > 1.2
    assert 1.2 * ktg2 > grav2
