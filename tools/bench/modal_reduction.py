"""Modal reduction of the flexible link: tip-deflection error and cost against the full model.

For ``--modes`` N (default 6) and each ``static_above`` frequency, the reduced plant (modes
above it kept quasi-statically, docs/plants/flexible_link.md) and, for comparison, the plain
truncation to the same dynamic modes, against the full N-mode model: max |tip − tip_full| /
max |tip_full| of ``tip_deflection`` (scipy Radau, rtol 1e-10, of each model's equations, the
same held inputs as tools/bench/scaling.py), then µs per 2 ms doStep of each FMU at its
default solver (best of ``--repeat``), ratio to the full model's in the same run.

    .venv/bin/python tools/bench/modal_reduction.py [--modes 6] [--above 1571 800 400 200]
                                                    [--seconds 2] [--repeat 3]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import tempfile

import numpy as np

from cosim.core.fmu_unit import FmuUnit
from fmu_src.plants.flexible_link import clamped_free_frequencies

import scaling  # tools/bench/scaling.py: builds, inputs, timing, the scipy reference

DT = scaling.DT


def tip_and_cost(options: dict, inputs: np.ndarray, repeat: int, tmp: Path):
    """(tip deflection from scipy, µs per doStep of the FMU, dynamic modes) of one variant."""
    path, row = scaling.build_timed("flexible_link", options, tmp / str(len(list(tmp.iterdir()))))
    model = row["model"]
    tip = scaling.radau_outputs(model, inputs, ["tip_deflection"], scaling.HOLD, atol=1e-14)[:, 0]
    unit = FmuUnit("plant", path)
    try:
        seconds = min(scaling.run_units([unit], inputs)[0] for _ in range(repeat))
    finally:
        unit.close()
    return tip, 1e6 * seconds / len(inputs), (model.nq - 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", type=int, default=6)
    ap.add_argument("--above", type=float, nargs="+", default=[1571.0, 800.0, 400.0, 200.0],
                    help="static_above frequencies [rad/s]")
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    steps = int(round(args.seconds / DT))
    inputs = scaling.inputs_for("flexible_link", 2, steps)
    omega = clamped_free_frequencies(args.modes)
    print(f"flexible_link, {args.modes} modes (clamped-free rad/s: "
          f"{', '.join(f'{w:.0f}' for w in omega)}), voltage drive, {args.seconds:g} s")
    with tempfile.TemporaryDirectory(prefix="modal-") as tmp:
        tmp = Path(tmp)
        base = {"modes": args.modes}
        full, full_us, _ = tip_and_cost(base, inputs, args.repeat, tmp)
        scale = np.abs(full).max()
        print(f"{'variant':34s} {'dynamic':>7s} {'tip error':>10s} {'us/step':>8s} {'ratio':>6s}")
        print(f"{'full':34s} {args.modes:7d} {0.0:10.1e} {full_us:8.1f} {1.0:6.2f}")
        for above in args.above:
            for label, options in (
                    (f"static_above = {above:g}", {**base, "static_above": above}),
                    ("  truncated to the same modes",
                     {**base, "modes": int(np.sum(omega <= above))})):
                if options.get("modes", 1) < 1:
                    continue
                tip, us, dynamic = tip_and_cost(options, inputs, args.repeat, tmp)
                print(f"{label:34s} {dynamic:7d} {np.abs(tip - full).max() / scale:10.1e} "
                      f"{us:8.1f} {us / full_us:6.2f}")


if __name__ == "__main__":
    main()
