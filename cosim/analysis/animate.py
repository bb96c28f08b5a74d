"""``flexcosim animate``: the robot of a recorded run moving, beside its main signals.

The robot is the recording's ``/scene`` topic (cosim.recording.scene_reader), drawn in the x–y
plane of the plant's frame (metres, y up) with the colours of the scene; beside it up to three
signal plots (the run's tracking pairs, else its control signals, else the drawn plants' first
outputs) with a time cursor. Each frame shows the last scene sample at or before its time.
``exaggerate`` multiplies every deflected part's deflection from its undeflected shape (the
frame says so). Output: a GIF (Pillow), an MP4 (ffmpeg, if installed) or, with ``time``, one
frame as PNG. matplotlib's Agg backend: no display needed.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

from cosim.core.params import Param  # numpy and matplotlib: imported where used (CLI start-up)

SPEED = Param("speed", "float", 1.0, "playback speed: simulated seconds per second of "
              "animation", lower=0.0, lower_open=True)
FPS = Param("fps", "int", 20, "frames per second of the animation", unit="1/s", lower=1,
            upper=100)
EXAGGERATE = Param("exaggerate", "float", 1.0, "multiply each part's deflection from its "
                   "undeflected shape by this factor (stated on the frame)", lower=0.0,
                   lower_open=True)
TIME = Param("time", "float", None, "draw the one frame at this time into a .png", unit="s",
             lower=0.0, nullable=True)
SUFFIXES = (".gif", ".mp4", ".png")
_PANELS = 3


class AnimationError(ValueError):
    """An output the animation cannot write (its suffix, a missing encoder)."""


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


class Animator:
    """The figure of a recorded run and :meth:`draw` of its frame at time t [s].

    ``track``: the scene (cosim.recording.scene_reader.SceneTrack); ``frames``: the units'
    tables (cosim.recording.reader.read); ``panels``: per signal plot its "unit.port" refs.
    ``artists[entity id]`` is the Line2D of each scene entity, ``cursors`` the time cursors.
    """

    def __init__(self, track, frames, panels: list[list[str]], exaggerate: float = 1.0,
                 title: str = ""):
        from cosim.analysis.run_metrics import series
        plt = _pyplot()
        self.track, self.exaggerate, self.title = track, float(exaggerate), title
        self.figure = fig = plt.figure(figsize=(10.0, 4.6))
        grid = fig.add_gridspec(max(len(panels), 1), 2, width_ratios=(1.0, 1.2),
                                left=0.06, right=0.98, top=0.9, bottom=0.11, wspace=0.22,
                                hspace=0.15)
        self.robot = ax = fig.add_subplot(grid[:, 0])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, alpha=0.3)
        self.artists = {}
        references = set(track.undeflected.values())
        for entity in track.points:
            color = track.color.get(entity, (0.2, 0.2, 0.2))
            if track.kind[entity] == "points":
                style = dict(linestyle="none", marker="o", markersize=6, color=color)
            elif entity in references:
                style = dict(linestyle="--", linewidth=1.0, color=color)
            else:
                style = dict(linewidth=2.5, color=color, solid_capstyle="round")
            (self.artists[entity],) = ax.plot([], [], label=entity.partition("/")[2], **style)
        self._limits()
        if self.exaggerate != 1.0:
            ax.text(0.02, 0.98, f"deflections × {self.exaggerate:g}", transform=ax.transAxes,
                    va="top", fontsize=9, color="C3")
        self.cursors = []
        for row, refs in enumerate(panels):
            plot = fig.add_subplot(grid[row, 1])
            for ref in refs:
                s = series(frames, ref)
                plot.plot(s.index, s.to_numpy(), label=ref, linewidth=1.2)
            plot.legend(loc="upper right", fontsize=7)
            plot.grid(True, alpha=0.3)
            if row < len(panels) - 1:
                plot.tick_params(labelbottom=False)
            self.cursors.append(plot.axvline(track.t[0], color="0.3", linewidth=1.0))
        if panels:
            plot.set_xlabel("t [s]")
        self._title = fig.suptitle("")

    def _limits(self) -> None:
        import numpy as np
        drawn = [self.track.drawn(e, i, self.exaggerate)[:, :2]
                 for e in self.track.points for i in range(len(self.track.t))]
        low, high = np.min([d.min(0) for d in drawn], 0), np.max([d.max(0) for d in drawn], 0)
        margin = 0.08 * max(float(np.max(high - low)), 1e-9)
        self.robot.set_xlim(low[0] - margin, high[0] + margin)
        self.robot.set_ylim(low[1] - margin, high[1] + margin)

    def draw(self, t: float) -> list:
        """Sets every artist to the scene at ``t`` [s]; returns the artists changed."""
        i = self.track.at(t)
        for entity, artist in self.artists.items():
            points = self.track.drawn(entity, i, self.exaggerate)
            artist.set_data(points[:, 0], points[:, 1])
        for cursor in self.cursors:
            cursor.set_xdata([t, t])
        self._title.set_text(f"{self.title}   t = {t:.2f} s".strip())
        return [*self.artists.values(), *self.cursors, self._title]


def panels_of(frames, meta, units) -> list[list[str]]:
    """Up to three signal plots: the tracking pairs (output and reference), else the control
    signals, else the first outputs (ports without a dot) of ``units``."""
    from cosim.analysis.run_metrics import signals
    recorded = {f"{u}.{c}" for u, df in frames.items() for c in df.columns}
    sig = signals(meta)
    panels = [[o, r] for o, r in sig["tracking"] if o in recorded and r in recorded]
    panels += [[c] for c in sig["controls"] if c in recorded]
    if not panels:
        panels = [[f"{u}.{c}"] for u in units if u in frames
                  for c in frames[u].columns if "." not in c]
    return panels[:_PANELS]


def animator(path: str | PathLike, exaggerate: float = 1.0,
             damage: list | None = None) -> Animator:
    """The Animator of recording ``path`` (NoSceneError if it has no scene)."""
    from cosim.recording.reader import read, read_metadata
    from cosim.recording.scene_reader import read_scene
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"MCAP file {str(path)!r} does not exist")
    track = read_scene(path, damage)
    frames = read(path, None if damage is None else [])
    meta = read_metadata(path, None if damage is None else [])
    units = sorted(set(track.frame.values()))
    return Animator(track, frames, panels_of(frames, meta, units), EXAGGERATE.check(exaggerate),
                    path.name)


def animate(path: str | PathLike, output: str | PathLike | None = None, speed: float = 1.0,
            exaggerate: float = 1.0, fps: int = 20, time: float | None = None,
            damage: list | None = None) -> Path:
    """Writes the animation of recording ``path`` to ``output`` (default ``<name>.gif`` next
    to it): a .gif, a .mp4 (needs ffmpeg) or, at ``time`` [s], one frame as .png. ``speed``:
    simulated seconds per second; ``fps``: frames per second; ``exaggerate``: deflection
    factor; ``damage``: None reads strictly, a list receives the damaged parts. Returns the
    file written."""
    path = Path(path)
    output = Path(output) if output is not None else path.with_suffix(".gif")
    speed, fps, time = SPEED.check(speed), FPS.check(fps), TIME.check(time)
    suffix = output.suffix.lower()
    if suffix not in SUFFIXES:
        raise AnimationError(f"{output}: the output must end in one of {', '.join(SUFFIXES)}")
    if (suffix == ".png") != (time is not None):
        raise AnimationError(f"{output}: a .png is one frame and needs a time; a .gif or .mp4 "
                             "takes none")
    writer = _writer(suffix, fps, output)
    anim = animator(path, exaggerate, damage)
    output.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".png":
        anim.draw(time)
        anim.figure.savefig(output, dpi=100)
    else:
        import numpy as np
        from matplotlib.animation import FuncAnimation
        t = anim.track.t
        times = np.arange(t[0], t[-1] + 1e-9, speed / fps)
        movie = FuncAnimation(anim.figure, anim.draw, frames=times, blit=False)
        movie.save(output, writer=writer, dpi=80)
    _pyplot().close(anim.figure)
    return output


def _writer(suffix: str, fps: int, output: Path):
    """The matplotlib writer of ``suffix`` (None for a .png); AnimationError without ffmpeg."""
    if suffix == ".png":
        return None
    from matplotlib import animation
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if not animation.writers.is_available("ffmpeg"):
        raise AnimationError(f"{output}: writing MP4 needs ffmpeg on the PATH, which is not "
                             "installed; write a .gif instead")
    return animation.FFMpegWriter(fps=fps)
