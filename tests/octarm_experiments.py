"""The [octarm_mfvsc] experiments run on the independent 2 ms sampled-data reference
(tests/octarm_reference.py) with the values of tests/octarm_design.py: the numbers that
docs/controllers/octarm_mfvsc.md reports and that the experiment files' results should match.

    PYTHONPATH=tests:. .venv/bin/python tests/octarm_experiments.py [T_END] [CONTROLLER ...]

prints one block per experiment × controller (metrics per coordinate s1 s2 s3 θ1 θ2 θ3). Each
10 s run takes about 30 s (scipy DOP853 per 2 ms hold, rtol 1e-11).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from cosim.analysis.metrics import step_response
from octarm_design import (LOAD_TIME, PUBLISHED, START, STEP_TIME, T_END, TARGET, controllers,
                           load_forces, reference, uncertain_values)
from octarm_model import ArmModel, plant_values
from octarm_reference import sampled_loop

#: Windows of the metrics [s]: the step response before the load, the settled tail, the load.
RESPONSE = (STEP_TIME, LOAD_TIME)
TAIL = 1.0
CHATTER_BEFORE = (STEP_TIME + 1.0, LOAD_TIME)
CHATTER_AFTER = (LOAD_TIME + 1.0, T_END)


def experiments(values: dict) -> dict:
    """name -> (true plant values, disturbance(t) or None)."""
    payload = load_forces(TARGET, g=values["g"])
    load = (lambda t: payload if t >= LOAD_TIME else np.zeros(6))
    true = uncertain_values(values)
    return {"tracking": (values, None), "load": (values, load),
            "tracking_uncertain": (true, None), "load_uncertain": (true, load)}


def total_variation_rate(t, tau, window) -> np.ndarray:
    """Σ_k |τ_{k+1} − τ_k| / duration over ``window`` (6,) [N/s]: the chattering measure."""
    m = (t >= window[0]) & (t < window[1])
    return np.abs(np.diff(tau[m], axis=0)).sum(axis=0) / (t[m][-1] - t[m][0])


def metrics(run, t_end: float) -> dict:
    """Per-coordinate metrics (6,) of a run of the step experiment; e = q − q_d after the step."""
    e = run.q - TARGET
    resp = (run.t >= RESPONSE[0]) & (run.t < min(RESPONSE[1], t_end))
    out = {k: [] for k in ("overshoot", "overshoot_own", "rise_time")}
    for j in range(6):
        y = run.q[resp, j]
        sr = step_response(run.t[resp], y, TARGET[j], START[j])
        own = step_response(run.t[resp], y, y[-1], START[j])
        out["overshoot"].append(sr["overshoot"])
        out["overshoot_own"].append(own["overshoot"])
        out["rise_time"].append(sr["rise_time"])
    out = {k: np.array(v) for k, v in out.items()}
    tail = run.t >= t_end - TAIL - 1e-9
    out["steady_state_error"] = np.abs(e[-1])
    level = PUBLISHED["steady_state_error"]
    above = [np.flatnonzero(np.abs(e[:, j]) >= level) for j in range(6)]
    out["time_below_published_sse"] = np.array(   # from the step until |e_j| < 1.6e-8 for good
        [run.t[a[-1] + 1] - STEP_TIME if len(a) and a[-1] + 1 < len(run.t) else np.nan
         for a in above])
    out["rms_tail"] = np.sqrt(np.mean(e[tail] ** 2, axis=0))
    after = run.t >= STEP_TIME
    out["rms_after_step"] = np.sqrt(np.mean(e[after] ** 2, axis=0))
    if t_end > CHATTER_AFTER[0] + 0.1:
        loaded = run.t >= LOAD_TIME
        out["max_error_after_load"] = np.abs(e[loaded]).max(axis=0)
        out["load_deflection"] = np.abs(run.q[loaded] - run.q[loaded][0]).max(axis=0)
        out["tv_after_load"] = total_variation_rate(run.t, run.tau, CHATTER_AFTER)
    if t_end > CHATTER_BEFORE[0] + 0.1:
        out["tv_before_load"] = total_variation_rate(run.t, run.tau, CHATTER_BEFORE)
    out["max_force"] = np.abs(run.tau).max(axis=0)
    return out


def main(argv: list[str]) -> None:
    t_end = float(argv[0]) if argv else T_END
    values = plant_values()
    model = ArmModel(values)
    names = argv[1:] or list(controllers(model, values))
    np.set_printoptions(formatter={'float': lambda v: f'{v:10.4g}'}, linewidth=150)
    for exp, (true_values, dist) in experiments(values).items():
        plant = ArmModel(true_values)
        for name in names:
            ctl = controllers(model, values)[name]
            t0 = time.time()
            run = sampled_loop(plant, ctl, reference(), np.r_[START, np.zeros(6)], t_end,
                               disturbance=dist)
            print(f"== {exp} / {name}  ({time.time() - t0:.0f} s wall)")
            for key, val in metrics(run, t_end).items():
                print(f"   {key:22s} {val}")
            sys.stdout.flush()


if __name__ == "__main__":
    main(sys.argv[1:])
