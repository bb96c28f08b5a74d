"""The statistical indices of [pena_sfanfis] (FB, NMSE, MG, VG, FAC2, IOA of
cosim.analysis.metrics) on zero-mean sinusoids, against closed forms; the shift transform
chosen for them; and checks of the printed Table 6 and Table 7 (duplicated column, score
arithmetic, sign conventions, rankings). Reference for docs/controllers/pena_sfanfis_indices.md."""

import itertools

import numpy as np
import pytest

from cosim.analysis import metrics

A = np.pi / 4            # set-point amplitude, rad
W1 = 0.01 * 2 * np.pi    # Table 1, joint 1, rad/s
DT = 0.002
T = np.arange(0.0, 400.0, DT)  # 400 s at 2 ms: 4 periods of joint 1
SHIFT = np.pi            # the chosen transform O' = O + π, P' = P + π


def _sp(t=T):
    return A * np.sin(W1 * t)


def test_fb_of_a_zero_mean_reference_is_minus_two_for_any_bias():
    """Ō = 0 over whole periods, so FB = (0 − b)/(b/2) = −2 whatever the bias b ≠ 0."""
    o = _sp()
    assert abs(o.mean()) < 1e-12
    for bias in (1e-2, 1e-5):
        assert metrics.fractional_bias(o, o + bias) == pytest.approx(-2.0, abs=1e-6)


def test_nmse_of_zero_mean_signals_is_undefined_or_meaningless():
    o = _sp()
    p = A * np.sin(W1 * T - 0.05)  # a 0.8 s lag
    try:
        value = metrics.nmse(o, p)
    except ValueError:
        return
    assert abs(value) > 1e6  # mean((O − P)²) ≈ 1e-3 over Ō·P̄ ≈ 0


def test_mg_and_vg_refuse_signals_that_cross_zero():
    o = _sp()
    for fn in (metrics.geometric_mean_bias, metrics.geometric_variance):
        with pytest.raises(ValueError):
            fn(o, o)


def _fac2_lag(phi):
    """FAC2 of P = A sin(x − φ) against O = A sin x over whole periods: P/O = cos φ − sin φ
    cot x ∈ [0.5, 2] ⇔ cot x ∈ [(cos φ − 2)/sin φ, (cos φ − 0.5)/sin φ]; cot is monotonic on
    each half period, so the fraction is (arctan b − arctan a)/π."""
    a, b = (np.cos(phi) - 2) / np.sin(phi), (np.cos(phi) - 0.5) / np.sin(phi)
    return (np.arctan(b) - np.arctan(a)) / np.pi


def _ioa_lag(phi):
    """IOA of a pure phase lag φ (Ō = 0): 1 − (1 − cos φ)/(1 + (2 sin φ + (π − 2φ) cos φ)/π),
    from mean (P − O)² = A²(1 − cos φ) and mean |sin x sin(x − φ)| = (2 sin φ + (π − 2φ) cos φ)/(2π)."""
    return 1 - (1 - np.cos(phi)) / (1 + (2 * np.sin(phi) + (np.pi - 2 * phi) * np.cos(phi)) / np.pi)


@pytest.mark.parametrize("phi", [0.02, 0.2, 1.0])
def test_fac2_and_ioa_of_a_lagged_sinusoid_match_their_closed_forms(phi):
    o, p = _sp(), A * np.sin(W1 * T - phi)
    assert metrics.fac2(o, p) == pytest.approx(_fac2_lag(phi), abs=2e-4)
    assert metrics.index_of_agreement(o, p) == pytest.approx(_ioa_lag(phi), abs=1e-6)


def test_raw_fac2_is_below_one_for_any_lag_so_table6_is_not_raw_angles():
    """Table 6 prints FAC2 = 1.0000 for all ten columns; on raw angles even a 0.1 s lag at
    joint 1 (φ = 0.0063 rad) gives FAC2 = 0.994."""
    assert _fac2_lag(W1 * 0.1) < 0.995


def test_ioa_is_shift_invariant_and_fac2_fb_are_not():
    o, p = _sp(), 0.97 * A * np.sin(W1 * T - 0.1) + 0.01
    assert metrics.index_of_agreement(o + SHIFT, p + SHIFT) == pytest.approx(
        metrics.index_of_agreement(o, p), abs=1e-12)
    assert metrics.fac2(o + SHIFT, p + SHIFT) != pytest.approx(metrics.fac2(o, p), abs=1e-3)


def test_shifted_indices_have_closed_forms():
    """O' = O + c, P' = P + c, c = π: a bias b gives FB = −2b/(2c + b), NMSE = b²/(c(c + b));
    a lag φ gives FB = 0, NMSE = A²(1 − cos φ)/c², FAC2 = 1 (|A| < c/2)."""
    o, c = _sp(), SHIFT
    b = 0.02
    assert metrics.fractional_bias(o + c, o + b + c) == pytest.approx(-2 * b / (2 * c + b),
                                                                      rel=1e-9)
    assert metrics.nmse(o + c, o + b + c) == pytest.approx(b**2 / (c * (c + b)), rel=1e-9)
    phi = 0.3
    p = A * np.sin(W1 * T - phi)
    assert metrics.fractional_bias(o + c, p + c) == pytest.approx(0.0, abs=1e-12)
    assert metrics.nmse(o + c, p + c) == pytest.approx(A**2 * (1 - np.cos(phi)) / c**2,
                                                       rel=1e-9)
    assert metrics.fac2(o + c, p + c) == 1.0
    # MG and VG are defined and near 1 for small errors: ln VG ≈ NMSE, ln MG ≈ FB
    assert np.log(metrics.geometric_variance(o + c, p + c)) == pytest.approx(
        A**2 * (1 - np.cos(phi)) / c**2, rel=0.1)


# --- Table 6 as printed: (FB, NMSE, MG, VG, FAC2, IOA, UAPC2, MRE), grades, score ---------
INDEX_NAMES = ("FB", "NMSE", "MG", "VG", "FAC2", "IOA", "UAPC2", "MRE")
TABLE6 = {
    "yr11": (-0.0157, 0.0362, 0.9835, 1.0402, 1.0000, 0.4487, -0.0210, -0.0366),
    "yr12": (-0.0004, 0.0001, 1.0027, 1.0012, 1.0000, 0.9898, -0.0280, 0.0021),
    "yr13": (-0.0094, 0.0048, 0.9946, 1.0052, 1.0000, 0.9424, -0.0830, -0.0080),
    "yr14": (-0.0013, 0.0019, 1.0031, 1.0021, 1.0000, 0.9801, -0.0670, 0.0020),
    "yr1_PID": (-0.0348, 0.0048, 0.9590, 1.0061, 1.0000, 0.9518, -0.0460, -0.0450),
    "yr21": (-0.0348, 0.0048, 0.9590, 1.0061, 1.0000, 0.9518, -0.0460, -0.0450),
    "yr22": (-0.0034, 0.0029, 0.9963, 1.0033, 1.0000, 0.9547, -0.0430, -0.0053),
    "yr23": (0.0015, 0.0034, 1.0041, 1.0037, 1.0000, 0.9534, -0.1410, 0.0022),
    "yr24": (-0.0003, 0.0016, 1.0008, 1.0019, 1.0000, 0.9766, -0.0460, -0.0001),
    "yr2_PID": (0.0015, 0.0007, 1.0019, 1.0007, 1.0000, 0.9892, -0.0580, 0.0015),
}
GRADES = {k: "GGGGGGGG" for k in TABLE6} | {"yr11": "GGGGGFGG"}
SCORES = {k: 68.0 for k in TABLE6} | {"yr11": 65.5}


def test_table6_yr1_pid_column_is_a_copy_of_yr21_and_no_other_columns_coincide():
    assert TABLE6["yr1_PID"] == TABLE6["yr21"]
    pairs = [(a, b) for a, b in itertools.combinations(TABLE6, 2) if TABLE6[a] == TABLE6[b]]
    assert pairs == [("yr1_PID", "yr21")]


def test_table6_scores_follow_from_the_text_values_not_eq38s_list():
    """Good 8.5, Over Fair 6 (text): every printed score. eq. (38)'s list {8.5, 5.5, 6.5,
    2.5}: eight values each ending in .5 sum to a whole number, so 65.5 is unreachable."""
    q = {"G": 8.5, "F": 6.0}
    for col, grades in GRADES.items():
        assert sum(q[g] for g in grades) == SCORES[col]
    sums = {sum(c) for c in itertools.combinations_with_replacement((8.5, 5.5, 6.5, 2.5), 8)}
    assert 65.5 not in sums and 68.0 in sums


def test_table6_nmse_vg_pairs_point_to_signals_offset_by_about_pi():
    """For positive signals O' = c + A sin, small errors ε: ln VG / NMSE ≈ c² mean(ε²/O'²)
    / mean(ε²), between ≈1.05 (ε ∝ cos, a lag) and ≈1.15 (ε ∝ sin, a gain error) for c = π,
    1.01–1.04 for c = 2π, 2–6 for c = 1. The printed columns with NMSE ≥ 0.0015 (the others
    are rounding-limited) have a median ratio inside the band of c = π."""
    ratios = [np.log(v[3]) / v[1] for k, v in TABLE6.items() if v[1] >= 0.0015 and k != "yr1_PID"]
    med = float(np.median(ratios))
    th = np.linspace(0, 2 * np.pi, 20001)[:-1]

    def band(c):
        out = []
        for shape in (np.cos(th), np.sin(th)):
            o = c + A * np.sin(th)
            eps = 1e-4 * shape
            out.append(c**2 * np.mean(eps**2 / o**2) / np.mean(eps**2))
        return min(out), max(out)

    lo, hi = band(np.pi)
    assert lo <= med <= hi
    assert med > band(2 * np.pi)[1]
    assert med < band(1.0)[0]


def test_table6_mre_has_the_sign_of_fb_in_seven_of_nine_distinct_columns():
    """Supports MRE = mean((O − P)/O) (under-prediction positive, like FB)."""
    cols = [v for k, v in TABLE6.items() if k != "yr1_PID"]
    same = sum(np.sign(v[0]) == np.sign(v[7]) for v in cols)
    assert (same, len(cols)) == (7, 9)


def test_table6_joint2_sf_anfis_against_st_pid_is_a_split_decision():
    """Text: SF-ANFIS (yr24) best, followed by ST-PID. Closer to the ideal value (FB, NMSE,
    UAPC2, MRE → 0; MG, VG, FAC2, IOA → 1): yr24 on FB, MG, UAPC2, MRE; ST-PID on NMSE, VG,
    IOA (the two the text quotes for it); FAC2 tied."""
    ideal = dict(zip(INDEX_NAMES, (0, 0, 1, 1, 1, 1, 0, 0)))
    wins = {"yr24": [], "yr2_PID": [], "tie": []}
    for i, name in enumerate(INDEX_NAMES):
        d24 = abs(TABLE6["yr24"][i] - ideal[name])
        dpid = abs(TABLE6["yr2_PID"][i] - ideal[name])
        wins["tie" if d24 == dpid else ("yr24" if d24 < dpid else "yr2_PID")].append(name)
    assert wins == {"yr24": ["FB", "MG", "UAPC2", "MRE"], "yr2_PID": ["NMSE", "VG", "IOA"],
                    "tie": ["FAC2"]}


def test_table6_ioa_of_madaline_joint1_is_a_pure_lag_of_about_23_s():
    """IOA is shift invariant, so Table 6's IOA can be read on raw angles: 0.4487 is the IOA
    of a pure lag φ = 1.47 rad, 23.5 s of the 100 s period ("presented a delay")."""
    from scipy.optimize import brentq
    phi = brentq(lambda p: _ioa_lag(p) - 0.4487, 1e-6, 3.0)
    assert phi / W1 == pytest.approx(23.47, abs=0.05)


# --- Table 7 as printed, columns in the printed header order --------------------------------
TABLE7_UAPC2 = {
    1: dict(zip(("ycou1_PID", "ycou11", "ycou13", "ycou12", "ycou14"),
                (0.2075, 0.6700, 0.6975, 0.9525, 0.9100))),
    2: dict(zip(("ycou2_PID", "ycou21", "ycou23", "ycou24", "ycou22"),
                (0.8375, 0.6200, 0.9450, 0.8825, 0.8725))),
}


def test_table7_text_and_headers_agree_for_joint2_but_not_joint1():
    """Text: SF-ANFIS best, UAPC2 0.9525 (joint 1), 0.9450 and 0.8825 (joint 2). With the
    printed header the joint-1 maximum 0.9525 sits under ycou12 (the FSM model), the joint-2
    values 0.9450, 0.8825 under ycou23, ycou24 (SF-ANFIS). ST-PID is the lowest for joint 1
    under any order (first column in both)."""
    j1, j2 = TABLE7_UAPC2[1], TABLE7_UAPC2[2]
    assert max(j1, key=j1.get) == "ycou12"
    assert (j2["ycou23"], j2["ycou24"]) == (0.9450, 0.8825)
    assert max(j2, key=j2.get) == "ycou23"
    assert min(j1, key=j1.get) == "ycou1_PID"


def test_table6_ioa_lies_between_the_pure_lag_ioa_implied_by_nmse_for_shifts_pi_and_2pi():
    """IOA is shift invariant, NMSE is not. Read NMSE as shifted by c and the error as a pure
    lag: 1 − cos φ = NMSE c²/A² gives an IOA. For every column with NMSE ≥ 0.0015 the printed
    IOA lies between the value for c = π (above it: other errors than lag lower the IOA) and
    for c = 2π (below it, or no lag large enough) — a second hint that the data were offset
    by a few radians."""
    for name, v in TABLE6.items():
        if v[1] < 0.0015 or name == "yr1_PID":
            continue
        bounds = []
        for c in (np.pi, 2 * np.pi):
            x = v[1] * c**2 / A**2
            bounds.append(_ioa_lag(np.arccos(1 - x)) if x < 2 else -np.inf)
        assert bounds[0] >= v[5] >= bounds[1], name
