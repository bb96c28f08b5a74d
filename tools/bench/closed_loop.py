"""Closed loop vs fmpy: examples/flexible_joint_pid.toml, 400 s at 2 ms, full MCAP recording
(with the /scene topic at its default 50 Hz, and without it: scene_rate 0), against fmpy's
simulate_fmu of the same plant FMU alone (no controller, output_interval 2 ms), in the same
process run. Prints µs per step of each and the ratios closed-loop / fmpy, scene on / off.

    .venv/bin/python tools/bench/closed_loop.py [--stop-time 400] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from fmpy import simulate_fmu

import cosim
from cosim.core.scenario import load_scenario
from fmu_src.conventions import DEFAULT_STEP
from fmu_src.export.cached import plant_fmu

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "examples" / "flexible_joint_pid.toml"
STEP = DEFAULT_STEP


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=400.0)
    ap.add_argument("--repeat", type=int, default=3, help="best of N for each side")
    args = ap.parse_args()
    steps = int(round(args.stop_time / STEP))
    fmu = plant_fmu("flexible_joint")
    scenario = load_scenario(SCENARIO)
    ours, sceneless, bare, theirs = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            t0 = time.perf_counter()
            result = cosim.run(scenario, stop_time=args.stop_time, output=Path(tmp) / "run.mcap")
            ours.append(time.perf_counter() - t0)
            assert result.status == "completed", result.reason
            t0 = time.perf_counter()
            cosim.run(scenario, stop_time=args.stop_time, output=Path(tmp) / "plain.mcap",
                      scene_rate=0)
            sceneless.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            cosim.run(scenario, stop_time=args.stop_time, record=False)
            bare.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            simulate_fmu(str(fmu), stop_time=args.stop_time, output_interval=STEP)
            theirs.append(time.perf_counter() - t0)
        size = (Path(tmp) / "run.mcap").stat().st_size
    a, b, c, d = min(ours), min(theirs), min(bare), min(sceneless)
    print(f"{steps} steps of {STEP * 1e3:g} ms ({args.stop_time:g} s), best of {args.repeat}")
    print(f"closed loop (plant FMU + PID + sine + MCAP, {size / 1e6:.1f} MB): "
          f"{a:.2f} s = {1e6 * a / steps:.2f} us/step")
    print(f"closed loop, MCAP without the scene (scene_rate 0):     "
          f"{d:.2f} s = {1e6 * d / steps:.2f} us/step")
    print(f"closed loop without recording:                         "
          f"{c:.2f} s = {1e6 * c / steps:.2f} us/step (recording: {100 * (a - c) / a:.0f} % "
          "of the step)")
    print(f"fmpy simulate_fmu (plant FMU alone):                   "
          f"{b:.2f} s = {1e6 * b / steps:.2f} us/step")
    print(f"ratio closed-loop / fmpy: {a / b:.3f}  (target <= 1.0)")
    print(f"ratio scene on / off: {a / d:.3f}; the scene's share of the recorded step: "
          f"{100 * (a - d) / max(a - c, 1e-12):.0f} % of the recording")


if __name__ == "__main__":
    main()
