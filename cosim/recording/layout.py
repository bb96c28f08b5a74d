"""The Foxglove layout written next to a run's MCAP file (``run.mcap`` → ``run.layout.json``).

Built with foxglove-sdk's ``foxglove.layouts`` (the Foxglove app's layout JSON: a versioned
``content`` tree of containers and panels). Layout: a tab container with

* "scene" (a run that draws the plants, cosim.recording.scene): a 3D panel of ``/scene`` in
  the first plant's frame, seen from +z in an orthographic top view (the plane of motion x–y,
  x to the right, y up), beside the overview's plots;
* "overview": one Plot per tracking pair (output and its reference) and per control signal;
* one tab per recorded unit that is not a reference: one Plot per output (ports without a dot;
  nested groups such as ``lie.*`` are left to the user), the output's reference in the same
  Plot where the output is tracked.

Series are Foxglove message paths ``/unit.port`` (cosim.recording.protobuf_schema nests dotted ports),
plotted against the messages' log time (= k·step).
"""

from __future__ import annotations

from pathlib import Path

from cosim.recording.channels import ChannelSpec


def layout_path(mcap: str | Path) -> Path:
    """``dir/name.mcap`` → ``dir/name.layout.json``."""
    mcap = Path(mcap)
    return mcap.with_name(mcap.stem + ".layout.json")


def _series(ref: str):
    import foxglove.layouts as fl
    return fl.PlotSeries(value="/" + ref, label=ref, timestamp_method="receiveTime")


def _plot(title: str, refs: list[str]):
    import foxglove.layouts as fl
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[_series(r) for r in refs], show_legend=True, is_synced=True))


def _stack(title: str, panels: list):
    import foxglove.layouts as fl
    size = 1.0 / min(len(panels), 3)  # three plots a screen, scroll for more
    return fl.TabItem(title=title, content=fl.StackContainer(
        title=title, panels=[fl.StackItem(panel=p, size=size) for p in panels]))


def _three_dee(frame: str, reach: float):
    """The 3D panel of the scene in ``frame``: a top view 2.4 ``reach`` [m] high around the
    frame's origin."""
    import foxglove.layouts as fl
    from cosim.recording.scene import TOPIC
    return fl.ThreeDeePanel(title="scene", config=fl.ThreeDeeConfig(
        follow_tf=frame, follow_mode="follow-pose",
        topics={TOPIC: fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
        camera_state=fl.ThreeDeeCameraState(
            perspective=False, distance=2.4 * reach, phi=0.0, theta_offset=0.0,
            target_offset=(0.0, 0.0, 0.0), near=0.001, far=100.0 * reach)))


def build_layout(channels: list[ChannelSpec], signals: dict, references: set[str],
                 scene: dict[str, float] | None = None):
    """The foxglove.layouts.Layout of a run recording ``channels``; ``signals`` as from
    cosim.analysis.tracking.signals (only recorded signals are plotted); ``references``: names of the
    reference units; ``scene``: {frame id: reach [m]} of the plants the scene draws
    (cosim.recording.scene.scene_units), none: no scene tab."""
    import foxglove.layouts as fl
    recorded = {f"{c.unit}.{f}" for c in channels for f in c.fields}
    pairs = [(o, r) for o, r in signals.get("tracking", []) if o in recorded]
    ref_of: dict[str, list[str]] = {}
    for out, ref in pairs:
        ref_of.setdefault(out, []).append(ref)
    overview = [_plot(f"{o} vs {', '.join(rs)}", [o, *[r for r in rs if r in recorded]])
                for o, rs in ref_of.items()]
    overview += [_plot(c, [c]) for c in signals.get("controls", []) if c in recorded]
    tabs = [_stack("overview", overview)] if overview else []
    for c in channels:
        if c.unit in references:
            continue
        panels = [_plot(f"{c.unit}.{f}", [f"{c.unit}.{f}",
                                          *[r for r in ref_of.get(f"{c.unit}.{f}", [])
                                            if r in recorded]])
                  for f in c.fields if "." not in f]
        if panels:
            tabs.append(_stack(c.unit, panels))
    if not tabs:  # only references (or only nested ports) recorded: plot whatever there is
        tabs = [_stack(c.unit, [_plot(f"{c.unit}.{f}", [f"{c.unit}.{f}"]) for f in c.fields])
                for c in channels if c.fields]
    if scene:
        frame, reach = next(iter(scene.items()))
        view = _three_dee(frame, reach)
        content = view if not tabs else fl.SplitContainer(direction="row", items=[
            fl.SplitItem(proportion=0.5, content=view),
            fl.SplitItem(proportion=0.5, content=tabs[0].content)])
        tabs.insert(0, fl.TabItem(title="scene", content=content))
    return fl.Layout(content=fl.TabContainer(tabs=tabs, selected_tab_index=0))


def write_layout(mcap: str | Path, channels: list[ChannelSpec], signals: dict,
                 references: set[str], scene: dict[str, float] | None = None) -> Path:
    """Writes the layout next to ``mcap``; returns its path."""
    path = layout_path(mcap)
    path.write_text(build_layout(channels, signals, references, scene).to_json())
    return path
