"""System semantics: execution order, algebraic loops, multi-rate units, the one-step delay."""

import numpy as np
import pytest
from sim_units import Clock, Gain, Integrator

import cosim
from cosim.core.master import run_system
from cosim.recording.reader import read_arrays
from cosim.library.references import Step
from cosim.library.sensors import Delay
from cosim.core.system import Connection, System, WiringError

DT = 0.002


def _c(*pairs):
    return [Connection(a, b) for a, b in pairs]


def test_topological_order_and_same_step_propagation(tmp_path):
    plant = Integrator("plant", x0=1.0)
    a, b, c = Gain("a", 2.0), Gain("b", 3.0), Gain("c", 1.0)
    ref = Step("ref", initial=1.0, final=1.0)
    # given in reverse: c depends on b, b on a, a on the plant's state
    system = System([c, b, ref, a, plant], _c(("b.y", "c.u"), ("a.y", "b.u"),
                                             ("plant.x", "a.u"), ("ref.r", "plant.u")))
    order = [u.name for u in system.order]
    # units without feedthrough (the plant, the input-free reference) come first
    assert set(order[:2]) == {"plant", "ref"}
    assert order.index("a") < order.index("b") < order.index("c")
    result = run_system(system, 0.02, tmp_path / "o.mcap", DT)
    assert result.status == "completed"
    data = read_arrays(tmp_path / "o.mcap")
    x = 1.0 + data["plant"]["t"]  # x' = 1
    np.testing.assert_allclose(data["plant"]["x"], x, rtol=1e-12)
    np.testing.assert_allclose(data["c"]["y"], 6.0 * x, rtol=1e-12)  # same t, no lag
    assert [t for t, _ in c.seen] == pytest.approx(list(data["c"]["t"]))


def test_algebraic_loop_prints_the_cycle_and_a_delay_breaks_it():
    def units():
        return [Gain("a"), Gain("b"), Gain("c"), Clock("clk")]
    loop = _c(("a.y", "b.u"), ("b.y", "c.u"), ("c.y", "a.u"))
    with pytest.raises(WiringError, match="algebraic loop") as err:
        System(units(), loop)
    cycle = str(err.value).split(": ", 1)[1].split(" -> ")
    assert cycle[0] == cycle[-1] and sorted(cycle[:-1]) == ["a", "b", "c"]
    broken = [Connection("a.y", "d.y"), Connection("d.y", "b.u"), *loop[1:]]
    system = System(units() + [Delay("d", ["y"], steps=1)], broken)
    assert [u.name for u in system.order][:2] == ["clk", "d"]
    with pytest.raises(WiringError, match=r"unit 'a' has no input 'v'; its inputs are \['u'\]"):
        System(units(), _c(("b.y", "a.v")))
    with pytest.raises(WiringError, match="connected twice"):
        System(units(), _c(("b.y", "a.u"), ("c.y", "a.u")))


def test_multirate_zero_order_hold_and_one_message_per_sample(tmp_path):
    clock, slow = Clock("clock"), Gain("slow", 1.0)
    slow.period = 5
    plant = Integrator("plant")
    plant.period = 3
    one = Step("one", initial=1.0, final=1.0)
    system = System([clock, slow, plant, one],
                    _c(("clock.time", "slow.u"), ("one.r", "plant.u")))
    run_system(system, 0.1, tmp_path / "m.mcap", DT)
    data = read_arrays(tmp_path / "m.mcap")
    np.testing.assert_array_equal(data["clock"]["k"], np.arange(51))
    np.testing.assert_array_equal(data["slow"]["k"], np.arange(0, 51, 5))  # one per sample
    np.testing.assert_allclose(data["slow"]["y"], data["slow"]["k"] * DT)  # sampled t
    np.testing.assert_array_equal(data["plant"]["k"], np.arange(0, 51, 3))
    np.testing.assert_allclose(data["plant"]["x"], data["plant"]["k"] * DT, rtol=1e-12)
    assert [dt for _, dt, _ in plant.calls] == pytest.approx([3 * DT] * 17)  # advances by p·dt
    # a fast unit downstream of the slow one sees the held value between samples
    fast = Gain("fast")
    clock2, slow2 = Clock("clock"), Gain("slow")
    slow2.period = 4
    run_system(System([clock2, slow2, fast], _c(("clock.time", "slow.u"), ("slow.y", "fast.u"))),
               0.02, tmp_path / "h.mcap", DT)
    held = read_arrays(tmp_path / "h.mcap")["fast"]
    np.testing.assert_allclose(held["y"], (held["k"] // 4) * 4 * DT)


def test_one_step_delay_python_plant(tmp_path):
    """An input computed at t_k acts on the plant over [t_k, t_k+1): the output read at t_k
    reflects the state at t_k, which depends on inputs up to t_(k-1) only."""
    plant = Integrator("plant")
    step = Step("u", initial=0.0, final=1.0, time=5 * DT)
    probe = Gain("probe")
    run_system(System([plant, step, probe], _c(("u.r", "plant.u"), ("plant.x", "probe.u"))),
               0.02, tmp_path / "d.mcap", DT)
    data = read_arrays(tmp_path / "d.mcap")
    k = data["plant"]["k"]
    np.testing.assert_allclose(data["plant"]["x"], np.maximum(k - 5, 0) * DT, atol=1e-15)
    np.testing.assert_allclose([(t, u) for t, _, u in plant.calls][:7],
                               [(j * DT, 0.0 if j < 5 else 1.0) for j in range(7)])
    assert probe.seen[6] == pytest.approx((6 * DT, DT))  # x(t) seen at the same t


def test_one_step_delay_fmu(tmp_path, flexible_joint_fmu):
    """The FMU's qm at t reflects its state at t: a torque step at t_s changes qm first at
    t_s + dt (by ≈ u·dt²/(2J)), and the output at t = 0 is the initial state."""
    from cosim.core.fmu_unit import FmuUnit

    def run(final):
        plant = FmuUnit("plant", flexible_joint_fmu)
        step = Step("u", initial=0.0, final=final, time=0.1)
        out = tmp_path / f"fmu{final}.mcap"
        result = run_system(System([plant, step], _c(("u.r", "plant.u"))), 0.2, out, DT)
        assert result.status == "completed", result.reason
        return read_arrays(out)["plant"]
    free, pushed = run(0.0), run(100.0)
    assert free["q"][0] == 0.1 and free["qm"][0] == 0.0  # x(0) of [zhang_adsc]
    ks = 50  # t_s = 0.1 s
    np.testing.assert_array_equal(free["qm"][: ks + 1], pushed["qm"][: ks + 1])
    assert pushed["qm"][ks + 1] - free["qm"][ks + 1] == pytest.approx(100 * DT**2 / 2, rel=0.02)


def test_exception_in_unit_is_reported_with_its_name(tmp_path):
    from sim_units import Failing
    system = System([Failing("bad", at=0.01), Clock("clk")], [])
    result = cosim.run(system, stop_time=0.1, output=tmp_path / "f.mcap")
    assert result.status == "error"
    assert "unit 'bad' (Failing): ZeroDivisionError" in result.reason
    data = read_arrays(tmp_path / "f.mcap")
    np.testing.assert_array_equal(data["clk"]["k"], np.arange(5))  # t = 0 … 8 ms


def test_multirate_fmu_holds_its_sampled_output(tmp_path, flexible_joint_fmu):
    """An FMU of period p writes its next outputs while it advances; units reading it between
    its samples must see the held sample, not the state p steps ahead."""
    from cosim.core.fmu_unit import FmuUnit
    plant = FmuUnit("plant", flexible_joint_fmu)
    plant.period = 5
    probe = Gain("probe")
    run_system(System([plant, probe], _c(("plant.q", "probe.u"))), 0.1, tmp_path / "p.mcap", DT)
    data = read_arrays(tmp_path / "p.mcap")
    np.testing.assert_array_equal(data["plant"]["k"], np.arange(0, 51, 5))
    held = np.repeat(data["plant"]["q"], 5)[:51]
    np.testing.assert_array_equal(data["probe"]["y"], held)
    assert len(set(held)) > 5  # the plant moves (gravity): the test can tell the two apart


def test_unconnected_inputs_hold_their_defaults(tmp_path):
    gain = Gain("g", 2.0)
    run_system(System([gain, Clock("clk")], [], defaults={"g.u": 3.0}), 0.01,
               tmp_path / "u.mcap", DT)
    np.testing.assert_array_equal(read_arrays(tmp_path / "u.mcap")["g"]["y"], [6.0] * 6)
    assert gain.seen == [(k * DT, 3.0) for k in range(6)]


def test_run_in_a_worker_thread(tmp_path):
    """Signal handlers are installed only in the main thread: a run in a thread (a Dask
    worker, a notebook executor) works."""
    import threading
    results = []
    thread = threading.Thread(target=lambda: results.append(cosim.run(
        System([Clock("clk")], []), stop_time=0.01, output=tmp_path / "th.mcap")))
    thread.start()
    thread.join(30)
    assert results and results[0].status == "completed" and results[0].steps == 6
