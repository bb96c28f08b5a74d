"""The [zhang_adsc] position-error LSTM (eq. (5)–(10), Fig. 12; controllers/lstm.py): the cell
against a numpy implementation of the document's equations, the unit's online predictions in a
real co-simulation against the offline batch predictions of the same model, a tiny model against
the last-value and linear AR baselines (tests/zhang_lstm_reference.py) on a held-out run, the
model file round trip and the bad-input messages. Runs shortened to 4 s."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the [ml] extra is not installed: pip install '.[ml]'")

from cosim.cli import main  # noqa: E402
from cosim.core.registry import unit_type  # noqa: E402
from cosim.recording.reader import read_arrays  # noqa: E402
from controllers import lstm  # noqa: E402
from zhang_lstm_reference import fit_ar, predict_ar, rmse, windows  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from zhang_lstm_report import adsc_run  # noqa: E402

TINY = lstm.Settings(hidden=8, epochs=80)   # 50-sample window, 10 ahead, decimated by 5
STOP = 4.0
PREDICTOR = ["plant.q -> lstm.q", "plant.q_dot -> lstm.q_dot", "reference.r -> lstm.r",
             "reference.r_d1 -> lstm.r_d1"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """Two training runs (φ = 0, A = 1; φ = π/2, A = 1.2), the tiny model saved, and a held-out
    run (φ = π/3, A = 0.8) recorded with the unit predicting online from that model."""
    d = tmp_path_factory.mktemp("lstm")
    runs = [adsc_run(0.0, 1.0, STOP, d / "a.mcap"), adsc_run(math.pi / 2, 1.2, STOP, d / "b.mcap")]
    assert main([*map(str, ["train-lstm", *runs, "-o", d / "model.pt", "--hidden", 8,
                            "--epochs", TINY.epochs])]) == 0
    model, net = lstm.load(d / "model.pt")
    units = {"lstm": {"type": "lstm_predictor", "parameters": {"model": str(d / "model.pt")}}}
    held = adsc_run(math.pi / 3, 0.8, STOP, d / "held.mcap", units, tuple(PREDICTOR))
    return {"dir": d, "runs": runs, "model": model, "net": net, "held": held}


def _numpy_lstm(net, X: np.ndarray) -> np.ndarray:
    """eq. (5)–(10) in float64 with [h_{t−1}, x_t] concatenated, then the linear head."""
    s = {k: v.detach().numpy().astype(np.float64) for k, v in net.state_dict().items()}
    H = s["lstm.weight_hh_l0"].shape[1]
    W = np.hstack([s["lstm.weight_hh_l0"], s["lstm.weight_ih_l0"]])   # acts on [h, x]
    b = s["lstm.bias_ih_l0"] + s["lstm.bias_hh_l0"]
    gate = {name: (W[i * H:(i + 1) * H], b[i * H:(i + 1) * H])          # torch order i, f, g, o
            for i, name in enumerate("ifco")}
    sigma = lambda z: 1.0 / (1.0 + np.exp(-z))  # noqa: E731
    out = []
    for x_seq in X.astype(np.float64):
        h, c = np.zeros(H), np.zeros(H)
        for x in x_seq:
            hx = np.concatenate([h, x])
            f = sigma(gate["f"][0] @ hx + gate["f"][1])                 # (5)
            i = sigma(gate["i"][0] @ hx + gate["i"][1])                 # (6)
            c_new = np.tanh(gate["c"][0] @ hx + gate["c"][1])           # (7)
            c = f * c + i * c_new                                       # (8)
            o = sigma(gate["o"][0] @ hx + gate["o"][1])                 # (9)
            h = o * np.tanh(c)                                          # (10)
        out.append(s["head.weight"][0] @ h + s["head.bias"][0])
    return np.array(out)


def test_the_cell_is_eq_5_to_10(trained):
    e, e_dot, _ = lstm.error_series(trained["held"])
    m = trained["model"]
    feats = lstm.decimated_features(e, e_dot, m["decimate"], np.array(m["scale"]))
    ends = lstm.window_ends(len(feats), TINY)[::37]
    X = lstm.windows(feats, ends, m["window"])
    with torch.no_grad():
        ours = trained["net"](torch.from_numpy(np.ascontiguousarray(X))).numpy()
    np.testing.assert_allclose(ours, _numpy_lstm(trained["net"], X), atol=1e-6)


def test_online_predictions_equal_the_offline_batch_predictions(trained):
    rec = read_arrays(trained["held"])["lstm"]
    e, e_dot, _ = lstm.error_series(trained["held"])
    ends, offline = lstm.predict(trained["model"], trained["net"], e, e_dot)
    at = {k: i for i, k in enumerate(rec["k"])}
    online = rec["e_pred"][[at[TINY.decimate * k] for k in ends]]
    np.testing.assert_allclose(online, offline, rtol=0, atol=1e-6)
    assert np.abs(offline - e[::TINY.decimate][ends]).max() > 1e-4  # not the last value
    first = rec["k"] < TINY.decimate * (TINY.window - 1)   # no full window yet: the last value
    np.testing.assert_array_equal(rec["e_pred"][first], rec["e"][first])
    np.testing.assert_array_equal(rec["e"], e[rec["k"]])   # recorded at its samples only
    assert rec["horizon_s"][0] == pytest.approx(TINY.horizon * TINY.decimate * 0.002)


def test_a_tiny_model_beats_the_last_value_on_a_held_out_run_but_not_the_ar_model(trained):
    e, e_dot, _ = lstm.error_series(trained["held"])
    X, y = windows(e, TINY.window, TINY.horizon, TINY.decimate)
    fits = [windows(lstm.error_series(p)[0], TINY.window, TINY.horizon, TINY.decimate)
            for p in trained["runs"]]
    w = fit_ar(np.vstack([a for a, _ in fits]), np.concatenate([b for _, b in fits]))
    _, pred = lstm.predict(trained["model"], trained["net"], e, e_dot)
    assert rmse(predict_ar(w, X), y) < rmse(pred, y) < 0.7 * rmse(X[:, -1], y)


def test_model_file_round_trip(trained, tmp_path):
    m = trained["model"]
    assert m["runs"] == [str(p) for p in trained["runs"]] and m["step"] == pytest.approx(0.002)
    assert (m["window"], m["horizon"], m["decimate"], m["hidden"]) == (50, 10, 5, 8)
    lstm.save(m, tmp_path / "copy.pt")
    again, net = lstm.load(tmp_path / "copy.pt")
    for k, v in trained["net"].state_dict().items():
        assert torch.equal(v, net.state_dict()[k]), k
    e, e_dot, _ = lstm.error_series(trained["held"])
    np.testing.assert_array_equal(lstm.predict(again, net, e, e_dot)[1],
                                  lstm.predict(m, trained["net"], e, e_dot)[1])


def test_training_is_deterministic(trained):
    first = lstm.train(trained["runs"][:1], lstm.Settings(hidden=4, epochs=2))
    second = lstm.train(trained["runs"][:1], lstm.Settings(hidden=4, epochs=2))
    for k, v in first["state"].items():
        assert torch.equal(v, second["state"][k]), k


def _error(capsys, argv) -> str:
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


def test_bad_input_is_one_line_naming_the_file_or_flag(trained, tmp_path, capsys):
    d, out = trained["dir"], tmp_path / "m.pt"
    assert "nothing.mcap: recording does not exist" in _error(
        capsys, ["train-lstm", tmp_path / "nothing.mcap", "-o", out])
    with pytest.raises(SystemExit) as exit_:
        main(["train-lstm", str(d / "a.mcap"), "-o", str(out), "--window", "1"])
    assert exit_.value.code == 2 and "--window" in capsys.readouterr().err
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not a recording")
    assert f"{garbage}: not a readable recording" in _error(capsys, ["train-lstm", garbage,
                                                                     "-o", out])
    assert "a.mcap: shorter than --window + --horizon decimated samples" in _error(
        capsys, ["train-lstm", d / "a.mcap", "-o", out, "--horizon", 1000])
    with pytest.raises(ValueError, match=r"unit 'p' \(lstm_predictor\): .*none.pt: model file "
                                         "does not exist"):
        unit_type("lstm_predictor").build("p", {"model": str(tmp_path / "none.pt")})
    unit = unit_type("lstm_predictor").build("p", {"model": str(d / "model.pt")})
    with pytest.raises(ValueError, match=r"unit 'p' \(lstm_predictor\): the model was trained "
                                         r"on 0.002 s recordings, the run's step is 0.001 s"):
        unit.reset(0.0, 0.001)
    bad_model = tmp_path / "bad.pt"
    bad_model.write_bytes(b"\0" * 64)
    with pytest.raises(ValueError, match=r"unit 'p' \(lstm_predictor\): .*bad.pt: not an LSTM "
                                         "model file"):
        unit_type("lstm_predictor").build("p", {"model": str(bad_model)})


def test_a_missing_channel_and_a_missing_torch_are_named(trained, tmp_path, monkeypatch):
    only_reference = tmp_path / "ref.mcap"
    import cosim
    from cosim.core.scenario import parse_scenario
    cosim.run(parse_scenario(tmp_path / "s.toml", {
        "run": {"stop_time": 0.1, "step": 0.002},
        "units": {"reference": {"type": "sine", "parameters": {"amplitude": 1.0}}}}),
        output=only_reference)
    with pytest.raises(lstm.LstmInputError, match=r"ref.mcap: needs ports plant.q, plant.q_dot; "
                                                  "missing q, q_dot"):
        lstm.error_series(only_reference)
    monkeypatch.setitem(sys.modules, "torch", None)   # as if the extra were not installed
    with pytest.raises(lstm.LstmInputError, match=r"train-lstm needs torch.*pip install '\.\[ml\]'"):
        lstm.train(trained["runs"], TINY)
    no_model = unit_type("lstm_predictor").build("p", {})    # no model: the last value, no torch
    no_model.reset(0.0, 0.002)
    assert no_model.output(0.0, np.array([0.3, 0.0, 0.1, 0.0])).tolist() == [
        pytest.approx(0.2), pytest.approx(0.2), 0.0]
