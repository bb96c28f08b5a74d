"""Which operation gives [pena_sfanfis] Table 4's new individual I_{1,2} from I_1 and I_2, with the
printed F^(k−1) = −0.78488. Reference for docs/controllers/eda_mago.md.

Genes in the order of eq. (25): ρ1, ρ2, θ1, σ1, θ2, σ2 (Table 4's header is garbled,
"ρ1 ρ2 [blank] σ2 θ2 σ2"; read by position)."""

import numpy as np
import pytest

I1 = np.array([-0.04572, -0.05135, -0.08105, 0.00709, -0.00120, 0.09885])
I2 = np.array([0.03784, 0.04906, 0.03211, 0.02320, -0.09113, -0.09955])
I12 = np.array([-0.02775, -0.02875, -0.05671, 0.01055, -0.02054, 0.05617])
FITNESS = {"I1": 0.39155, "I2": 3.47947, "I12": 2.78956}
F_PRINTED = -0.78488
HALF_DIGIT = 5e-6  # the genes are printed to 5 decimals


def test_best_individual_is_i2():
    """eq. (26): f = kou / Σ e², larger is better."""
    assert max(FITNESS, key=FITNESS.get) == "I2"


def test_best_plus_f_times_best_minus_other_reproduces_five_genes():
    """x_new = x_B + F (x_B − x_1), x_B = I2: five genes within rounding, ρ2 off by 1e-3."""
    new = I2 + F_PRINTED * (I2 - I1)
    err = np.abs(new - I12)
    others = np.delete(err, 1)
    assert np.all(others <= 2 * HALF_DIGIT + 1e-12)
    assert err[1] == pytest.approx(1.0e-3, abs=2e-5)  # −0.02975 computed, −0.02875 printed
    # eq. (37) uses ρ2 = 0.0297: the computed |ρ2| to 4 decimals, not the printed −0.02875
    assert abs(new[1]) == pytest.approx(0.0297, abs=1e-4)
    assert abs(I12[1]) != pytest.approx(0.0297, abs=1e-4)


def test_it_is_the_interpolation_between_the_two_individuals():
    """x_B + F (x_B − x_1) = (1 + F) x_B − F x_1: with F = −0.78488 a point on the segment,
    78.5 % of the way from I2 to I1."""
    new = I2 + F_PRINTED * (I2 - I1)
    assert np.allclose(new, (1 + F_PRINTED) * I2 - F_PRINTED * I1, atol=1e-15)
    assert 0 < -F_PRINTED < 1


def test_f_is_the_pearson_correlation_of_the_two_individuals():
    """F = corr(I1, I2) over the six genes: −0.784854 from the printed genes, 3e-5 from the
    printed −0.78488; genes anywhere in their rounding intervals (±5e-6) give correlations
    from −0.78491 to −0.78480, which cover the printed value."""
    r = np.corrcoef(I1, I2)[0, 1]
    assert r == pytest.approx(F_PRINTED, abs=5e-5)
    rng = np.random.default_rng(25)
    rs = [np.corrcoef(I1 + rng.uniform(-HALF_DIGIT, HALF_DIGIT, 6),
                      I2 + rng.uniform(-HALF_DIGIT, HALF_DIGIT, 6))[0, 1] for _ in range(4000)]
    assert min(rs) <= F_PRINTED <= max(rs)


def test_other_readings_do_not_reproduce_table_4():
    """eq. (27) with x_m the population mean (scalar F or eq. 28's matrix F = S/‖S‖), moving
    the other individual, or using the cosine instead of the correlation: all miss."""
    mean = (I1 + I2) / 2
    cov = np.cov(np.vstack([I1, I2]), rowvar=False)  # 6×6 sample covariance over the population
    f_matrix = cov / np.linalg.norm(cov)
    cosine = I1 @ I2 / np.linalg.norm(I1) / np.linalg.norm(I2)
    candidates = {
        "best + F (best − mean)": I2 + F_PRINTED * (I2 - mean),
        "best + S/|S| (best − mean)": I2 + f_matrix @ (I2 - mean),
        "best + S/|S| (best − other)": I2 + f_matrix @ (I2 - I1),
        "other + F (other − best)": I1 + F_PRINTED * (I1 - I2),
        "other + F (best − other)": I1 + F_PRINTED * (I2 - I1),
        "best + cos (best − other)": I2 + cosine * (I2 - I1),
    }
    for name, new in candidates.items():
        assert np.max(np.abs(new - I12)) > 5e-3, name
