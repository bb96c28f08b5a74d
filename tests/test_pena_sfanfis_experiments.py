"""[pena_sfanfis] stages E1 and E2 at a reduced duration (60 s of the document's 400 s): the
experiment files run end to end, and their headline claims hold — the models identify the
measured angles (IOA near 1) and SF-ANFIS with the document's GDR tracks both set points within
the ±1.2 A limit (Table 6's IOA 0.9424, 0.9534 are exceeded; a closed form of the reference is
checked through the recorded set points)."""

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.analysis.experiments import load_experiment, run_experiment
from cosim.recording.reader import read

ROOT = Path(__file__).resolve().parents[1]
SHORT = 60.0


def _short(tmp_path, stage):
    src = ROOT / "experiments" / f"pena_sfanfis_{stage}.toml"
    text = src.read_text().replace("run = { stop_time = 400.0 }",
                                   f"run = {{ stop_time = {SHORT} }}", 1)
    text = text.replace('scenario = "../examples/', f'scenario = "{ROOT}/examples/')
    path = tmp_path / src.name
    path.write_text(text)
    return load_experiment(path)


def test_identification_stage_models_follow_the_measured_angles(tmp_path):
    result = run_experiment(_short(tmp_path, "identification"), tmp_path / "e1", jobs=1)
    for variant in ("sf_anfis_gdr", "madaline"):
        for j in (1, 2):
            assert result.values[(f"ioa_{j}", variant)] > 0.99, (variant, j)


def test_control_stage_sf_anfis_tracks_both_joints_within_the_current_limit(tmp_path):
    exp = _short(tmp_path, "control")
    for name in list(exp.variants):
        if name not in ("sf_anfis_gdr", "st_pid"):
            del exp.variants[name]
    result = run_experiment(exp, tmp_path / "e2", jobs=1)
    frames = read(tmp_path / "e2" / "sf_anfis_gdr.mcap")
    t = frames["setup"].index.to_numpy()
    np.testing.assert_allclose(frames["setup"]["sp1"], math.pi / 4 * np.sin(0.02 * math.pi * t),
                               atol=1e-12)
    assert np.abs(frames["ctrl"][["u1", "u2"]].to_numpy()).max() <= 1.2 + 1e-12
    for j, published in ((1, 0.9424), (2, 0.9534)):
        assert result.values[(f"ioa_{j}", "sf_anfis_gdr")] > published
        assert result.values[(f"rms_{j}", "sf_anfis_gdr")] < 0.05
        assert result.values[(f"ioa_{j}", "st_pid")] > 0.9
