"""[hayta_thesis] phase 2: the product units (hebbian_pid, fuzzy_pi, input_shaper, gain,
discrete_transfer_function, pid's derivative weight) against the independent transcriptions of
tests/hayta_reference.py, scipy and hand computations; the experiments' headline claims at a
reduced duration."""

import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

import hayta_reference as ref
from controllers.fuzzy_pi import FuzzyPI, sugeno
from controllers.hebbian_pid import HebbianPID
from controllers.input_shaper import InputShaper
from controllers.pid import PID
from cosim.library.linear import DiscreteTransferFunction, Gain

ROOT = Path(__file__).resolve().parents[1]


def _step(unit, t, dt, x):
    """Outputs of ``unit`` at t for inputs x, then advance it over dt."""
    x = np.asarray(x, float)
    y = unit.output(t, x).copy()
    unit.advance(t, dt, x)
    return y


def test_hebbian_pid_on_the_discrete_plant_is_appendix_b():
    num, den = ref.zoh_oscillator(-7.6, 441.0, 0.84, 0.001)
    y_ref, u_ref, w_ref = ref.hebbian_thesis(num, den, steps=2000)
    plant = DiscreteTransferFunction("p", num=list(num[1:]), den=list(den), y_past=[1.0, 0.0])
    neuron = HebbianPID("n")
    plant.reset(0.0, 0.001)
    neuron.reset(0.0, 0.001)
    ys, us, ws = [], [], []
    for k in range(2000):
        t = k * 0.001
        y = plant.output(t, np.zeros(1))[0]          # strictly proper: y_k from the past
        out = _step(neuron, t, 0.001, [0.0, y])
        plant.advance(t, 0.001, out[:1])
        ys.append(y), us.append(out[0]), ws.append(out[1:])
    assert np.max(np.abs(np.array(ys) - y_ref)) < 1e-9 * np.max(np.abs(y_ref))
    assert np.max(np.abs(np.array(us) - u_ref)) < 1e-8 * 150.0
    assert np.allclose(np.array(ws), w_ref, rtol=1e-9, atol=1e-9 * np.abs(w_ref).max())
    assert np.max(np.abs(y_ref)) > 40 and np.mean(np.abs(u_ref) >= 150.0) > 0.2  # saturates


def test_experiment_plant_is_the_full_precision_zoh_of_eq_7_10():
    data = tomllib.loads((ROOT / "experiments" / "hayta_thesis_hebbian.toml").read_text())
    p = data["scenario"]["units"]["plant"]["parameters"]
    num, den = ref.zoh_oscillator(-7.6, 441.0, 0.84, 0.001)
    assert p["num"] == pytest.approx(list(num[1:]), rel=1e-14)
    assert p["den"] == pytest.approx(list(den), rel=1e-14)
    # the printed eq. (7.11) is not it: its denominator is a double integrator
    assert list(ref.DEN_7_11) == [1.0, -2.0, 1.0] and abs(den[1] + 2.0) > 1e-3


def test_discrete_transfer_function_against_lfilter():
    rng = np.random.default_rng(3)
    u = rng.normal(size=60)
    for num, den in (([0.5, -0.2, 0.1], [1.0, -0.9, 0.2]), ([0.3, 0.1], [2.0, -1.0, 0.3])):
        tf = DiscreteTransferFunction("tf", num=num, den=den)
        tf.reset(0.0, 0.01)
        ours = [_step(tf, k * 0.01, 0.01, [u[k]])[0] for k in range(u.size)]
        b = np.r_[np.zeros(len(den) - len(num)), num]       # descending powers of z
        assert np.allclose(ours, signal.lfilter(b, den, u), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="num needs 1 to 2"):
        DiscreteTransferFunction("tf", num=[1.0, 2.0, 3.0], den=[1.0, 0.5])


def test_gain_by_hand():
    g = Gain("g", ports=["a", "b"], k=[2.0, -0.5], offset=1.0)
    g.reset(0.0, 0.002)
    assert list(g.output(0.0, np.array([3.0, 4.0]))) == [7.0, -1.0]


@pytest.mark.parametrize("half_width", [0.8, 1.0])
@pytest.mark.parametrize("and_op", ["prod", "min"])
def test_sugeno_surface_is_table_6_1(half_width, and_op):
    rng = np.random.default_rng(1)
    for e, de in rng.uniform(-2.0, 2.0, size=(200, 2)):
        assert float(sugeno(e, de, half_width, and_op)) == pytest.approx(
            ref.sugeno_table_6_1(e, de, and_op, half_width), abs=1e-14)


def test_fuzzy_pi_two_samples_by_hand():
    gains = dict(k1_hub=5.0, k2_hub=0.2, k3_hub=0.7, k1_tip=40.0, k2_tip=0.05, k3_tip=-0.3,
                 tip_scale=0.5, mf_half_width=1.0)
    flc, dt = FuzzyPI("f", **gains), 0.002
    flc.reset(0.0, dt)
    x0, x1 = [1.0, 0.1, 0.004], [1.0, 0.12, 0.006]       # setpoint, theta, tip
    y0 = _step(flc, 0.0, dt, x0)
    y1 = flc.output(dt, np.array(x1))
    names = flc.outputs
    f_hub0 = ref.sugeno_table_6_1(5.0 * 0.9, 0.0, "prod", 1.0)           # ė = 0 at sample 0
    f_tip0 = ref.sugeno_table_6_1(40.0 * -0.002, 0.0, "prod", 1.0)
    assert y0[names.index("u")] == 0.0                   # integrals start at 0, no feedthrough
    assert y0[names.index("f_hub")] == pytest.approx(f_hub0, abs=1e-15)
    u1 = 0.7 * dt * f_hub0 + -0.3 * dt * f_tip0
    assert y1[names.index("u")] == pytest.approx(u1, rel=1e-13)
    f_hub1 = ref.sugeno_table_6_1(5.0 * 0.88, 0.2 * (-0.02 / dt), "prod", 1.0)
    assert y1[names.index("f_hub")] == pytest.approx(f_hub1, abs=1e-15)


@pytest.mark.parametrize("kind", ["ZV", "ZVD", "EI"])
def test_input_shaper_is_the_interpolated_impulse_sum(kind):
    ts, omega, zeta = 0.01, 21.206, 0.02                # a coarse Ts keeps the build small
    shaper = InputShaper("s", ports=["r"], kind=kind, omega=omega, zeta=zeta, ts=ts)
    a_ref, t_ref = ref.shaper(kind, omega, zeta)
    assert np.allclose(shaper.impulses[0], a_ref, rtol=1e-14)
    assert np.allclose(shaper.impulses[1], t_ref, rtol=1e-14)
    shaper.reset(0.0, ts)
    t = np.arange(80) * ts
    u = np.where(t >= 0.05, 1.0, 0.0) + 0.3 * np.sin(7.0 * t)
    ours = [_step(shaper, tk, ts, [uk])[0] for tk, uk in zip(t, u)]
    # the command between samples is the line through them; before t = 0 it is 0
    expected = [sum(a * np.interp(tk - ti, t, u, left=0.0) for a, ti in zip(a_ref, t_ref))
                for tk in t]
    assert np.allclose(ours, expected, rtol=1e-12, atol=1e-12)


def test_input_shaper_refuses_another_sample_period():
    shaper = InputShaper("s", ports=["r"], kind="ZV", ts=0.01)
    with pytest.raises(ValueError, match="built for"):
        shaper.reset(0.0, 0.002)


def test_pid_derivative_on_the_error_by_hand():
    pid, dt, tf = PID("c", kp=2.0, kd=0.5, setpoint_weight_c=1.0, derivative_filter=0.01), \
        0.002, 0.01
    pid.reset(0.0, dt)
    u0 = _step(pid, 0.0, dt, [0.0, 0.0])[0]
    u1 = _step(pid, dt, dt, [1.0, 0.1])[0]                   # setpoint step: the kick
    d1 = (tf * 0.0 + ((1.0 - 0.1) - 0.0)) / (tf + dt)
    assert u0 == 0.0 and u1 == pytest.approx(2.0 * 0.9 + 0.5 * d1, rel=1e-14)
    u2 = _step(pid, 2 * dt, dt, [1.0, 0.15])[0]
    d2 = (tf * d1 + (0.85 - 0.9)) / (tf + dt)
    assert u2 == pytest.approx(2.0 * 0.85 + 0.5 * d2, rel=1e-14)


def test_shaping_and_hebbian_headlines_short(tmp_path):
    """Chapter 5's 'residual vibration eliminated' (3-period profile) and chapter 7's Appendix
    B run on the FMU in thesis constants, both on the real FMU, shortened."""
    import cosim
    from cosim.core.scenario import parse_scenario

    def run(file, variant, stop_time):
        """The experiment's base scenario with the variant's units, connections, parameters
        and run keys (the variants used here need nothing else), shortened."""
        path = ROOT / "experiments" / file
        data = tomllib.loads(path.read_text())
        scenario, v = data["scenario"], data["variants"][variant]
        scenario["units"].update(v.get("units", {}))
        scenario["connections"] = v.get("connections", scenario["connections"])
        for key, value in v.get("parameters", {}).items():
            unit, name = key.split(".", 1)
            scenario["units"][unit].setdefault("parameters", {})[name] = value
        scenario["run"] = {**scenario["run"], **v.get("run", {}), "stop_time": stop_time}
        result = cosim.run(parse_scenario(path, scenario), output=tmp_path / f"{variant}.mcap")
        assert result.status == "completed", result.reason
        return cosim.read(result.output)

    frames = run("hayta_thesis_shaping.toml", "p3_matched", 1.6)
    tip = frames["plant"]["tip_deflection"]
    late, peak = tip[tip.index > 1.0].abs().max(), tip.abs().max()
    assert peak / 6.625 == pytest.approx(0.0027068, rel=1e-3)         # the thesis' 0.0025
    assert late < 0.01 * peak
    frames = run("hayta_thesis_hebbian.toml", "fmu_thesis_units", 0.5)
    num, den = ref.zoh_oscillator(-7.6, 441.0, 0.84, 0.001)
    y_ref, _, _ = ref.hebbian_thesis(num, den, steps=500)
    q = frames["plant"]["tip_deflection"].to_numpy()[:500] / 6.625
    assert np.max(np.abs(q[:300] - y_ref[:300])) < 1e-3 * np.max(np.abs(y_ref))
    assert np.max(np.abs(q)) == pytest.approx(np.max(np.abs(y_ref)), rel=1e-2)
