"""[pena_sfanfis] Tables 5-6 as our runs give them: the eight indices per model and joint, their
fuzzy grades and the score of eq. (38), and the radar plot of Fig. 10 (PNG).

    .venv/bin/python tools/pena_sfanfis_scores.py docs/results/pena_sfanfis/control \
        --observed "setup.sp{j}" --predicted "setup.y{j}" --png fig10_radar.png

Reads every variant's MCAP in the folder (as `flexcosim experiment` writes them), computes
FB, NMSE, MG, VG, FAC2, UAPC2, MRE on O + π, P + π and IOA on the raw angles
(cosim.analysis.metrics; docs/controllers/pena_sfanfis_indices.md), grades each index Good
(8.5) within the Chang & Hanna acceptance margin g, Over Fair (6) within 1.5 g, Under Fair (5)
within 2 g, Poor (2.5) beyond, sums the eight grades (eq. 38 with the text's values) and prints
a Markdown table.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

SHIFT = math.pi
ORDER = ("FB", "NMSE", "MG", "VG", "FAC2", "IOA", "UAPC2", "MRE")
#: distance from the ideal value and the Good margin g of each index
MARGINS = {"FB": (lambda v: abs(v), 0.3), "NMSE": (lambda v: abs(v), 1.5),
           "MG": (lambda v: abs(v - 1), 0.3), "VG": (lambda v: v - 1, 3.0),
           "FAC2": (lambda v: 1 - v, 0.5), "IOA": (lambda v: 1 - v, 0.5),
           "UAPC2": (lambda v: abs(v), 0.2), "MRE": (lambda v: abs(v), 0.3)}
GRADES = (("G", 8.5, 1.0), ("OF", 6.0, 1.5), ("UF", 5.0, 2.0))


def indices(o: np.ndarray, p: np.ndarray) -> dict[str, float]:
    from cosim.analysis.metrics import INDICES
    out = {}
    for name in ORDER:
        a, b = (o, p) if name == "IOA" else (o + SHIFT, p + SHIFT)
        try:
            out[name] = INDICES[name](a, b)
        except ValueError:
            out[name] = math.nan
    return out


def grade(name: str, value: float) -> tuple[str, float]:
    distance, g = MARGINS[name]
    d = distance(value)
    for label, q, factor in GRADES:
        if d <= factor * g:
            return label, q
    return "P", 2.5


def radar(rows: dict[str, dict[str, float]], path: Path, title: str) -> dict[str, float]:
    """One polygon of grades per model; returns each polygon's area."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    angles = np.linspace(0, 2 * np.pi, len(ORDER), endpoint=False)
    fig, ax = plt.subplots(subplot_kw={"polar": True}, figsize=(6, 6))
    areas = {}
    for model, values in rows.items():
        r = np.array([grade(k, values[k])[1] for k in ORDER])
        areas[model] = float(0.5 * np.sin(2 * np.pi / len(ORDER)) * np.sum(r * np.roll(r, -1)))
        ax.plot(np.r_[angles, angles[0]], np.r_[r, r[0]], label=model)
    ax.set_xticks(angles, ORDER)
    ax.set_ylim(0, 9)
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=7, bbox_to_anchor=(1.25, -0.1))
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return areas


def main(argv=None) -> None:
    from cosim.recording.reader import read
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--observed", default="setup.sp{j}")
    ap.add_argument("--predicted", default="setup.y{j}")
    ap.add_argument("--png", default="fig10_radar.png")
    args = ap.parse_args(argv)
    rows, recordings = {}, {m: read(m) for m in sorted(args.folder.glob("*.mcap"))}
    ends = {m: max(f.index[-1] for f in frames.values() if len(f)) for m, frames in
            recordings.items()}
    failed = [f"{m.stem} (run ended at t = {t:.2f} s)" for m, t in ends.items()
              if t < max(ends.values()) - 1.0]
    for mcap, frames in recordings.items():
        if ends[mcap] < max(ends.values()) - 1.0:
            continue
        for j in (1, 2):
            (uo, po), (up, pp) = (s.format(j=j).split(".") for s in (args.observed,
                                                                      args.predicted))
            if uo not in frames or up not in frames or pp not in frames[up]:
                continue
            o, p = frames[uo][po].to_numpy(), frames[up][pp].to_numpy()
            n = min(len(o), len(p))
            rows[f"{mcap.stem} j{j}"] = indices(o[:n], p[:n])
    print("| model, joint | " + " | ".join(ORDER) + " | score |")
    print("|---|" + "---|" * (len(ORDER) + 1))
    for model, values in rows.items():
        cells = [f"{values[k]:.4f} {grade(k, values[k])[0]}" for k in ORDER]
        score = sum(grade(k, values[k])[1] for k in ORDER)
        print(f"| {model} | " + " | ".join(cells) + f" | {score:g} |")
    if failed:
        print("\nnot scored (the run failed): " + ", ".join(failed))
    areas = radar(rows, args.folder / args.png,
                  f"Fig. 10: grades of the indices ({args.folder.name})")
    print("\nradar areas: " + ", ".join(f"{k} {v:.1f}" for k, v in areas.items()))


if __name__ == "__main__":
    main()
