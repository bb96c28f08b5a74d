"""Per-step cost of FmuUnit with typed ports: the float64 fast path against the FmuUnit of a
git revision (default ``main``), and FMUs with ports of other types.

Each case times ``output(t, u)`` + ``advance(t, dt, u)`` of one unit over ``--steps`` steps of
2 ms (CPU time of the process), best of ``--repeat`` rounds, the cases interleaved in each
round so that the machine's load hits them alike:

* ``flexible_joint``: the plant FMU (float64 inputs and outputs: the fast path), with this
  checkout's FmuUnit and with the one of ``--against`` (its ``cosim/core/fmu_unit.py`` loaded
  from git into a temporary module): the ratio is this checkout's µs per step over the old.
* ``bouncing_ball`` (tests/fmus, float64 outputs, no inputs): the same comparison on an FMU
  whose doStep costs little, so the unit's own overhead shows.
* ``stair`` (tests/fmus, one Int32 output, FMI 2 and 3): this checkout only (the old FmuUnit
  dropped the Integer port); its cost over bouncing_ball's.
* ``typed_feedthrough`` FMI 3 (tests/fmus: 12 inputs and 12 outputs, one of each type, plus
  a Float64 state): 12 type groups a side.

    .venv/bin/python tools/bench/typed_ports.py [--steps 20000] [--repeat 5] [--against main]
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

from cosim.core.fmu_unit import FmuUnit  # noqa: E402
from fmu_src.conventions import DEFAULT_STEP as DT  # noqa: E402


def old_fmu_unit(ref: str, folder: Path) -> type:
    """The FmuUnit class of ``cosim/core/fmu_unit.py`` at git revision ``ref``."""
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{ref}:cosim/core/fmu_unit.py"],
                          check=True, capture_output=True, text=True).stdout
    path = folder / "fmu_unit_old.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("fmu_unit_old", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.FmuUnit


def per_step(unit, steps: int) -> float:
    """CPU µs per step of output + advance from a fresh reset, the inputs (0.1 sin(2t + i))
    copied into the unit's input buffer first, as the System gathers them."""
    unit.reset(0.0, DT)
    t = np.arange(steps) * DT
    inputs = 0.1 * np.sin(2 * t[:, None] + np.arange(len(unit.inputs)))
    output, advance, u = unit.output, unit.advance, unit.input_buffer
    t0 = time.process_time()
    for k in range(steps):
        u[:] = inputs[k]
        output(k * DT, u)
        advance(k * DT, DT, u)
    return (time.process_time() - t0) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--against", default="main", help="git revision of the baseline")
    args = parser.parse_args()
    from fmu_src.export.cached import plant_fmu
    from fmus.build import build_test_fmu
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        Old = old_fmu_unit(args.against, folder)
        plant, ball = plant_fmu("flexible_joint"), build_test_fmu("bouncing_ball", 2, folder)
        cases = {"flexible_joint (float64), this": FmuUnit("p", plant),
                 f"flexible_joint (float64), {args.against}": Old("p", plant),
                 "bouncing_ball (float64), this": FmuUnit("b", ball),
                 f"bouncing_ball (float64), {args.against}": Old("b", ball)}
        for version in (2, 3):
            cases[f"stair FMI {version} (int32)"] = FmuUnit(
                "s", build_test_fmu("stair", version, folder))
        cases["typed_feedthrough FMI 3 (12 types)"] = FmuUnit(
            "t", build_test_fmu("typed_feedthrough", 3, folder))
        best = {name: float("inf") for name in cases}
        for _ in range(args.repeat):
            for name, unit in cases.items():
                best[name] = min(best[name], per_step(unit, args.steps))
        for unit in cases.values():
            unit.close()
    print(f"{'case':40s} {'us/step':>8s}")
    for name, value in best.items():
        print(f"{name:40s} {value:8.3f}")
    for model in ("flexible_joint", "bouncing_ball"):
        ratio = best[f"{model} (float64), this"] / best[f"{model} (float64), {args.against}"]
        print(f"{model}: this / {args.against} = {ratio:.3f}")
    for version in (2, 3):
        ratio = best[f"stair FMI {version} (int32)"] / best["bouncing_ball (float64), this"]
        print(f"stair FMI {version} (int32 output) / bouncing_ball (float64) = {ratio:.2f}")


if __name__ == "__main__":
    main()
