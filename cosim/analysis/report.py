"""``flexcosim report``: PNG plots and a Markdown summary of a recorded run.

Into the output folder (default: ``<name>_report`` next to ``name.mcap``):

* ``tracking_<output>.png`` per tracking pair: the output with its reference, and the error
  e = r − y below it;
* ``controls.png``: the control signals (sources of the FMU inputs);
* ``outputs_<unit>.png`` per unit, for runs without tracking pairs (ports without a dot);
* ``animation.gif`` with ``animate``: the robot moving beside its signals
  (cosim.analysis.animate; the run must have recorded a scene);
* ``report.md``: how the run ended, the tracking-metrics table (cosim.analysis.run_metrics, formulas in
  cosim.analysis.metrics), the statistical indices, and the plots.

Plots use matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

import math
import re
from os import PathLike
from pathlib import Path

import pandas as pd

from cosim.analysis.run_metrics import aligned, run_indices, run_metrics, series, signals
from cosim.recording.reader import read, read_metadata

_MAX_PANELS = 8  # per figure

_HEADERS = {"rms": "RMS", "iae": "IAE", "ise": "ISE", "itae": "ITAE",
            "max_error": "max error", "final_error": "final error",
            "overshoot": "overshoot [%]", "rise_time": "rise time [s]",
            "settling_time": "settling time (2 %) [s]"}


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _file_name(ref: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", ref)


def _markdown_table(df: pd.DataFrame, headers: dict[str, str]) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(headers.get(c, c) for c in cols) + " |",
             "|" + "|".join("---" for _ in cols) + "|"]
    for _, row in df.iterrows():
        cells = []
        for c in cols:
            v = row[c]
            cells.append("—" if isinstance(v, float) and math.isnan(v) else
                         f"{v:.4g}" if isinstance(v, float) else f"`{v}`")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _tracking_figure(plt, frames, output: str, reference: str, path: Path) -> None:
    t, y, r = aligned(frames, output, reference)
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
    top.plot(t, r, "--", label=reference)
    top.plot(t, y, label=output)
    top.set_ylabel(output)
    top.legend(loc="best")
    top.grid(True, alpha=0.3)
    bottom.plot(t, r - y, color="C3")
    bottom.set_ylabel(f"e = {reference} − {output}")
    bottom.set_xlabel("t [s]")
    bottom.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _signals_figure(plt, frames, refs: list[str], path: Path, title: str) -> None:
    refs = refs[:_MAX_PANELS]
    fig, axes = plt.subplots(len(refs), 1, sharex=True, figsize=(8, 1.2 + 1.8 * len(refs)),
                             squeeze=False)
    for ax, ref in zip(axes[:, 0], refs):
        s = series(frames, ref)
        ax.plot(s.index, s.to_numpy(), drawstyle="steps-post")
        ax.set_ylabel(ref)
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(path: str | PathLike, folder: str | PathLike | None = None,
           damage: list | None = None, animate: bool = False) -> Path:
    """Writes the plots and ``report.md`` of MCAP ``path`` into ``folder``; returns report.md.
    ``damage``: None reads strictly (a damaged file raises DamagedFileError); a list receives
    the damaged parts, the report covers the intact ones and lists the damage. ``animate``:
    add ``animation.gif`` (cosim.analysis.animate.animate with its defaults)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"MCAP file {str(path)!r} does not exist")
    folder = Path(folder) if folder is not None else path.with_name(path.stem + "_report")
    folder.mkdir(parents=True, exist_ok=True)
    found: list = []
    strict = damage is None
    frames = read(path, None if strict else found)
    meta = read_metadata(path, None if strict else [])
    if not strict:
        damage.extend(found)
    sig = signals(meta)
    recorded = {f"{u}.{c}" for u, df in frames.items() for c in df.columns}
    pairs = [(o, r) for o, r in sig["tracking"] if o in recorded and r in recorded]
    controls = [c for c in sig["controls"] if c in recorded]
    plt = _pyplot()
    images = []
    for output, reference in pairs:
        png = folder / f"tracking_{_file_name(output)}.png"
        _tracking_figure(plt, frames, output, reference, png)
        images.append((f"{output} tracking {reference}", png))
    if controls:
        png = folder / "controls.png"
        _signals_figure(plt, frames, controls, png, "control signals")
        images.append(("control signals", png))
    if not pairs:
        for unit, df in frames.items():
            refs = [f"{unit}.{c}" for c in df.columns if "." not in c]
            if refs and len(df):
                png = folder / f"outputs_{_file_name(unit)}.png"
                _signals_figure(plt, frames, refs, png, unit)
                images.append((f"outputs of {unit}", png))
    if animate:
        from cosim.analysis.animate import animate as write_animation
        gif = write_animation(path, folder / "animation.gif",
                              damage=None if strict else [])
        images.insert(0, ("the robot moving (flexcosim animate)", gif))
    stop = meta.get("stop", {})
    lines = [f"# Run report: {path.name}", "",
             f"- status: **{stop.get('status', 'unknown (no stop record)')}** — "
             f"{stop.get('reason', '')}",
             f"- samples: {stop.get('steps', '?')}, last t = {stop.get('t_end', '?')} s", ""]
    if found:
        lines += ["## Damaged parts (skipped)", ""] + [f"- {part}" for part in found] + [""]
    if pairs:
        lines += ["## Tracking metrics", "",
                  "e = r − y over the whole run; integrals by the trapezoidal rule "
                  "(cosim.analysis.metrics). Step references: from the step time on, rise time "
                  "10–90 % of the step, settling time to stay within ±2 % of the step size "
                  "around the final value, overshoot relative to the step size "
                  "(python-control's step_info convention).", "",
                  _markdown_table(run_metrics(path, None if strict else []), _HEADERS), "",
                  "## Statistical indices", "",
                  "O = reference, P = output (Chang & Hanna 2004; IOA: Willmott 1981); — "
                  "where undefined (MG and VG need positive signals).", "",
                  _markdown_table(run_indices(path, None if strict else []), {}), ""]
    else:
        lines += ["No tracking pairs (reference → controller ← output) in this run.", ""]
    lines += ["## Plots", ""] + [f"![{title}]({png.name})" for title, png in images]
    out = folder / "report.md"
    out.write_text("\n".join(lines) + "\n")
    return out
