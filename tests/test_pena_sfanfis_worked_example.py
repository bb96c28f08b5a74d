"""The worked example of [pena_sfanfis] at 13 s (Table 2, Table 3, eq. (33), (35), (37)) checked
against itself and against the C-ARMA(1,1,1,1) input vector of eq. (31). What reproduces and
what does not is recorded in docs/controllers/sf_anfis.md."""

import numpy as np
import pytest

# Table 2: five Gaussian sets (VL, L, M, H, VH), centres and widths, angles and control
XC_ANGLE = np.array([-0.31749, -0.14064, -0.02799, 0.13933, 0.36400])
D_ANGLE = np.array([0.31968, 0.14475, 0.13998, 0.19599, 0.32033])
XC_U = np.array([-0.48928, -0.22295, -0.02691, 0.15265, 0.38341])
D_U = np.array([0.48852, 0.23118, 0.18779, 0.20516, 0.52367])
# Table 3 at 13 s (joint 1 read in joint 2's column order q, u, e, f, qou; f blank = 0 for
# joint 1, 1 for joint 2 by the text)
STATE = dict(q1=0.52230, u1=0.53830, e1=-0.03583, f1=0, qou1=0.02346,
             q2=0.89430, u2=0.12670, e2=-0.01363, f2=1, qou2=0.0116)
# eq. (31): x = [q1, e1, u1, q2, e2, u2, f1 qou1, f2 qou2]; u inputs use the control sets
IS_CONTROL = np.array([0, 0, 1, 0, 0, 1, 0, 0], bool)
H_EQ33 = np.array([0.80640, 0.76228, 0.92067, 0.92067, 0.53629])
HN_EQ33 = np.array([0.23021, 0.19577, 0.23644, 0.19822])  # one entry lost
S_EQ37 = 3.8937


def _x():
    s = STATE
    return np.array([s["q1"], s["e1"], s["u1"], s["q2"], s["e2"], s["u2"],
                     s["f1"] * s["qou1"], s["f2"] * s["qou2"]])


def test_input_vector_has_eight_entries_two_of_them_controls():
    assert _x().size == 8 and IS_CONTROL.sum() == 2


def test_product_memberships_at_table3_with_table2_sets_are_far_below_eq33():
    """Π_i exp(−½((XC_ji − x_i)/D_ji)²) over the 8 inputs: the largest of the five is 0.0125,
    the smallest printed h is 0.536; q2 = 0.894 lies beyond every angle centre (z ≥ 1.7).
    The printed h are not Table 2's initial sets at Table 3's state (they may have been
    learned; the document does not say). Products this small also mean S_n can underflow:
    normalise through log-memberships."""
    x = _x()
    centres = np.where(IS_CONTROL[None, :], XC_U[:, None], XC_ANGLE[:, None])
    widths = np.where(IS_CONTROL[None, :], D_U[:, None], D_ANGLE[:, None])
    h = np.exp(-0.5 * np.sum(((centres - x[None, :]) / widths) ** 2, axis=1))
    assert h.max() < 0.02 < H_EQ33.min()
    assert np.min(np.abs(XC_ANGLE - STATE["q2"]) / D_ANGLE) > 1.6


def test_eq33_normalisation_is_consistent_only_with_one_h_corrected():
    """hn_j = h_j / S with S = 3.8937 (eq. 37) holds for h2, h3 (to 2e-5) and h5 (0.1377 in
    eq. 37); h1 = 0.80640 gives 0.2071, not 0.23021 — 0.89640 would; the printed h sum to
    3.9463 ≠ S; h4 is printed twice (0.92067) while hn4 = 0.19822 needs h4 ≈ 0.7718."""
    assert H_EQ33[1] / S_EQ37 == pytest.approx(HN_EQ33[1], abs=2e-5)
    assert H_EQ33[2] / S_EQ37 == pytest.approx(HN_EQ33[2], abs=2e-5)
    assert H_EQ33[4] / S_EQ37 == pytest.approx(0.1377, abs=1e-4)
    assert abs(H_EQ33[0] / S_EQ37 - HN_EQ33[0]) > 0.02
    assert 0.89640 / S_EQ37 == pytest.approx(HN_EQ33[0], abs=2e-5)
    assert abs(H_EQ33.sum() - S_EQ37) > 0.05
    assert HN_EQ33[3] * S_EQ37 == pytest.approx(0.7718, abs=1e-4)


def test_eq35_error_is_set_point_minus_model_output():
    L, sp_, e = np.array([0.56180, 0.58943]), np.array([0.57251, 0.73958]), \
        np.array([0.01071, 0.15015])
    assert np.allclose(sp_ - L, e, atol=1e-12)


def test_table3_error_is_not_set_point_minus_angle():
    """Table 3's e (−0.03583, −0.01363) is neither SP − q (0.0502, −0.1547) nor eq. (35)'s e."""
    for joint, sp_ in ((1, 0.57251), (2, 0.73958)):
        e, q = STATE[f"e{joint}"], STATE[f"q{joint}"]
        assert abs((sp_ - q) - e) > 0.05


def test_eq37_ou_term_is_the_increment_of_eq11_and_the_total_does_not_follow():
    """eq. (37)'s last two terms are θ2 (SP2 − qou2) Δk + σ2 √Δk randn with SP2 = 0.7396,
    qou2 = 0.0116 (Table 3), Δk = 0.002, √Δk = 0.0447, randn = 1.1152: the increment of the OU
    process, 6.4e-4, not qou itself. The printed result needs an increment of 0.01217; the
    ρ2 e2 terms (ρ2 e2 = 4.0e-4 times vectors of entries below 1) cannot supply the rest."""
    ou = (0.1160 - 0.0205) * (0.7396 - 0.0116) * 0.002 + 0.0100 * 0.0447 * 1.1152
    assert np.sqrt(0.002) == pytest.approx(0.0447, abs=5e-5)
    assert ou == pytest.approx(6.375e-4, rel=1e-3)
    needed = 0.13887 - 0.12670
    rho_e = 0.0297 * 0.0136
    hn = np.array([0.2302, 0.1958, 0.1998, 0.1377])
    lu = np.array([-0.5999, 0.9234, 0.6978, -0.5783])
    # the largest the gradient terms can be with every printed factor at its largest
    bound = rho_e * (S_EQ37 * 0.058 * 0.6899 * 5 + hn.sum() * np.abs(lu).max())
    assert ou + bound < needed / 5


def test_eq37_parameters_come_from_table4s_new_individual():
    """θ2 appears as (0.1160 − 0.0205): −0.0205 is θ2 of I_{1,2} (−0.02054, Table 4); ρ2 = 0.0297
    is |ρ2| of I_{1,2} as computed (−0.02975), not as printed (−0.02875); σ2 = 0.0100 is no
    σ2 gene of Table 4 (the nearest gene of any kind is σ1 of I_{1,2}, 0.01055). The genes look like increments (θ, σ of an OU process are ≥ 0, yet Table 4
    has negative ones)."""
    i1 = np.array([-0.04572, -0.05135, -0.08105, 0.00709, -0.00120, 0.09885])
    i2 = np.array([0.03784, 0.04906, 0.03211, 0.02320, -0.09113, -0.09955])
    i12 = np.array([-0.02775, -0.02875, -0.05671, 0.01055, -0.02054, 0.05617])
    assert round(i12[4], 4) == -0.0205
    assert round(abs(i2[1] - 0.78488 * (i2[1] - i1[1])), 4) == 0.0297
    table4 = np.concatenate([i1, i2, i12])
    assert np.min(np.abs(np.abs(table4[[5, 11, 17]]) - 0.0100)) > 0.04
    assert np.any(table4[[2, 3, 4, 5, 8, 9, 10, 11, 14, 15, 16, 17]] < 0)
