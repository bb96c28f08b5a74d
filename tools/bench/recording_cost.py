"""Recording cost per step of this tree against a baseline tree (another revision's sources),
measured in the same run: each measurement runs in a subprocess per tree, the trees taking
turns, best of ``--repeat`` per subprocess, in process CPU time (both threads; less noisy than
wall time on a shared machine). Measured: ``Recorder.append`` of tools/bench/record.py's bus
(200,000 steps, then close), and the flexible_joint PID example for 200 s at 2 ms without and
with recording — with recording both as the tree records by default (this tree: with the
/scene topic at 50 Hz) and without the scene (``scene_rate=0``; a tree without a scene records
the same either way).

    git archive <rev> | tar -x -C /tmp/base
    .venv/bin/python tools/bench/recording_cost.py --baseline /tmp/base [--rounds 3] [--repeat 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

_MEASURE = r"""
import inspect, sys, tempfile, time
from pathlib import Path
tree, repeat = sys.argv[1], int(sys.argv[2])
sys.path[:0] = [tree, tree + "/tools/bench"]
import numpy as np
import record as bench
import cosim
from cosim.core.scenario import load_scenario
from cosim.recording.writer import Recorder
from fmu_src.export.build import plant_fmu
plant_fmu("flexible_joint")
rows = list(np.cumsum(np.random.default_rng(0).normal(size=(bench.STEPS, 31)), axis=0) * 1e-3)
scenario = load_scenario(Path(tree) / "examples" / "flexible_joint_pid.toml")
best = {"append": 1e9, "bare": 1e9, "recorded": 1e9, "sceneless": 1e9}
no_scene = {"scene_rate": 0} if "scene_rate" in inspect.signature(cosim.run).parameters else {}
with tempfile.TemporaryDirectory() as tmp:
    for _ in range(repeat):
        t = time.process_time()
        recorder = Recorder(Path(tmp, "r.mcap"), bench.STEP, bench.CHANNELS, {})
        for row in rows:
            recorder.append(row)
        recorder.close("completed")
        best["append"] = min(best["append"], (time.process_time() - t) / bench.STEPS)
        t = time.process_time()
        cosim.run(scenario, stop_time=200, record=False)
        best["bare"] = min(best["bare"], (time.process_time() - t) / 100001)
        t = time.process_time()
        cosim.run(scenario, stop_time=200, output=Path(tmp) / "run.mcap")
        best["recorded"] = min(best["recorded"], (time.process_time() - t) / 100001)
        t = time.process_time()
        cosim.run(scenario, stop_time=200, output=Path(tmp) / "plain.mcap", **no_scene)
        best["sceneless"] = min(best["sceneless"], (time.process_time() - t) / 100001)
print(" ".join(f"{k}={v * 1e6:.4f}" for k, v in best.items()))
"""


def measure(tree: Path, repeat: int) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", _MEASURE, str(tree), str(repeat)], cwd="/tmp",
                         capture_output=True, text=True, check=True).stdout.splitlines()[-1].split()
    return {k: float(v) for k, v in (item.split("=") for item in out)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, required=True, help="the other tree's root")
    ap.add_argument("--rounds", type=int, default=3, help="turns per tree")
    ap.add_argument("--repeat", type=int, default=3, help="best of N in each turn")
    args = ap.parse_args()
    best = {"baseline": {}, "this tree": {}}
    for _ in range(args.rounds):
        for name, tree in (("baseline", args.baseline), ("this tree", ROOT)):
            for key, value in measure(tree, args.repeat).items():
                best[name][key] = min(best[name].get(key, 1e9), value)
    base, ours = best["baseline"], best["this tree"]
    print(f"CPU us/step, best of {args.rounds} x {args.repeat}: baseline {args.baseline}")
    for key, what in (("append", "Recorder.append + close (record.py bus)"),
                      ("bare", "closed loop, no recording"),
                      ("recorded", "closed loop, full recording"),
                      ("sceneless", "closed loop, recording without scene")):
        print(f"{what:40s} baseline {base[key]:7.3f}  this tree {ours[key]:7.3f}  "
              f"ratio {ours[key] / base[key]:.3f}")
    print(f"{'recording share of the closed loop':40s} baseline {base['recorded'] - base['bare']:7.3f}"
          f"  this tree {ours['recorded'] - ours['bare']:7.3f}  ratio "
          f"{(ours['recorded'] - ours['bare']) / (base['recorded'] - base['bare']):.3f}")
    print(f"{'the scene in this tree (on - off)':40s} {ours['recorded'] - ours['sceneless']:7.3f}"
          f" us/step = {100 * (ours['recorded'] / ours['sceneless'] - 1):.1f} % of the "
          "recorded closed loop")


if __name__ == "__main__":
    main()
