"""Closed loop vs fmpy: examples/flexible_joint_pid.toml, 400 s at 2 ms, full MCAP recording
(with the /scene topic at its default 50 Hz, and without it: scene_rate 0), against fmpy's
simulate_fmu of the same plant FMU alone (no controller, output_interval 2 ms), in the same
process run. Prints µs per step of each and the ratios closed-loop / fmpy, scene on / off.

Then the same loop with the Python PID and sine reference of before the symbolic form
(tools/bench/legacy_units.py, from git history) in place of the compiled ones, with and without
recording (both by cosim.core.master.run_system on systems built beforehand), and the two units
alone (output + advance per step, no master): µs per step and the ratio compiled / Python,
measured in the same run.

    .venv/bin/python tools/bench/closed_loop.py [--stop-time 400] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

import cosim
from cosim.core.master import run_system
from cosim.core.scenario import load_scenario
from cosim.core.system import System
from fmu_src.conventions import DEFAULT_STEP
from fmu_src.export.cached import plant_fmu

sys.path.insert(0, str(Path(__file__).resolve().parent))
from legacy_units import legacy_unit  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "examples" / "flexible_joint_pid.toml"
STEP = DEFAULT_STEP


def _best(runs: dict, repeat: int) -> dict:
    """Best wall time [s] of each of ``runs`` (name → function), the runs interleaved so that
    a slower phase of a shared machine hits all of them alike."""
    times = {name: [] for name in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: min(ts) for name, ts in times.items()}


def _python_system(scenario) -> System:
    """The scenario's system with the PID and the reference as the Python units of before."""
    units = scenario.build_units()
    pid, ref = (scenario.units[n]["parameters"] for n in ("pid", "reference"))
    replace = {"pid": legacy_unit("controllers/pid.py", "PID")("pid", **pid),
               "reference": legacy_unit("cosim/library/references.py", "Sine")("reference",
                                                                               **ref)}
    return System([replace.get(u.name, u) for u in units], scenario.connections)


def _units_alone(pid, ref, steps: int) -> float:
    """Wall time of ``steps`` steps of reference → PID (measurement 0), outputs and advances,
    the PID's inputs in its own input buffer where it has one (as the System gathers them)."""
    pid.reset(0.0, STEP)
    ref.reset(0.0, STEP)
    u = getattr(pid, "input_buffer", None)
    u, none = (np.zeros(2) if u is None else u), np.zeros(0)
    u[:] = 0.0
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * STEP
        u[0] = ref.output(t, none)[0]
        pid.output(t, u)
        ref.advance(t, STEP, none)
        pid.advance(t, STEP, u)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=400.0)
    ap.add_argument("--repeat", type=int, default=3, help="best of N for each side")
    args = ap.parse_args()
    steps = int(round(args.stop_time / STEP))
    fmu = plant_fmu("flexible_joint")
    scenario = load_scenario(SCENARIO)
    compiled, python = scenario.build_system(), _python_system(scenario)
    pid_c, ref_c = (compiled.by_name[n] for n in ("pid", "reference"))
    pid_p, ref_p = (python.by_name[n] for n in ("pid", "reference"))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.mcap"
        best = _best({
            "run": lambda: cosim.run(scenario, stop_time=args.stop_time, output=out),
            "run_plain": lambda: cosim.run(scenario, stop_time=args.stop_time, output=out,
                                           scene_rate=0),
            "run_bare": lambda: cosim.run(scenario, stop_time=args.stop_time, record=False),
            "fmpy": lambda: simulate_fmu(str(fmu), stop_time=args.stop_time,
                                         output_interval=STEP),
            # both loops by run_system on systems built beforehand (construction untimed)
            "c_rec": lambda: run_system(compiled, args.stop_time, out, STEP),
            "p_rec": lambda: run_system(python, args.stop_time, out, STEP),
            "c_bare": lambda: run_system(compiled, args.stop_time, None, STEP),
            "p_bare": lambda: run_system(python, args.stop_time, None, STEP),
            "c_alone": lambda: _units_alone(pid_c, ref_c, steps),
            "p_alone": lambda: _units_alone(pid_p, ref_p, steps),
        }, args.repeat)
        size = out.stat().st_size
    a, c, b, d = best["run"], best["run_bare"], best["fmpy"], best["run_plain"]
    c_rec, p_rec, c_bare, p_bare = best["c_rec"], best["p_rec"], best["c_bare"], best["p_bare"]
    alone_c, alone_p = best["c_alone"], best["p_alone"]

    def us(seconds):
        return f"{seconds:.2f} s = {1e6 * seconds / steps:.2f} us/step"
    print(f"{steps} steps of {STEP * 1e3:g} ms ({args.stop_time:g} s), best of {args.repeat}")
    print(f"closed loop (plant FMU + PID + sine + MCAP, {size / 1e6:.1f} MB): {us(a)}")
    print(f"closed loop, MCAP without the scene (scene_rate 0):     {us(d)}")
    print(f"closed loop without recording:                         {us(c)} (recording: "
          f"{100 * (a - c) / a:.0f} % of the step)")
    print(f"fmpy simulate_fmu (plant FMU alone):                   {us(b)}")
    print(f"ratio closed-loop / fmpy: {a / b:.3f}  (target <= 1.0)")
    print(f"ratio scene on / off: {a / d:.3f}; the scene's share of the recorded step: "
          f"{100 * (a - d) / max(a - c, 1e-12):.0f} % of the recording")
    print("compiled PID + sine (symbolic units) vs the Python units of before:")
    print(f"  loop with recording:    compiled {us(c_rec)}, Python {us(p_rec)}, "
          f"ratio compiled / Python {c_rec / p_rec:.3f}")
    print(f"  loop without recording: compiled {us(c_bare)}, Python {us(p_bare)}, "
          f"ratio compiled / Python {c_bare / p_bare:.3f}")
    print(f"  the two units alone:    compiled {us(alone_c)}, Python {us(alone_p)}, "
          f"ratio compiled / Python {alone_c / alone_p:.3f}")


if __name__ == "__main__":
    main()
