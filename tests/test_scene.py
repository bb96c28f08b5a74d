"""The /scene topic (cosim.recording.scene): Foxglove SceneUpdate messages that decode with
foxglove-sdk's own descriptors through the standard mcap reader, drawn from the plants'
geometry on the recorded states — the drawn tips equal the plants' tip outputs — merged into
the file's chunks in log-time order without touching the units' messages, the same bytes as
the live view's, decimated to [run] scene_rate, and shown by the layout's 3D panel."""

import functools
import json

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

import cosim
from cosim.recording.reader import read
from cosim.recording.scene import SceneSource, SceneSpec
from cosim.recording.writer import Recorder
from recordings import CHANNELS, METADATA, STEP, STEP_NS, bus_rows
from scene_runs import CONTINUUM, FLEXIBLE_LINK, row_at

ARM = {"parts": [{"name": "link", "kind": "polyline", "points": 3, "undeflected": "rest",
                  "description": "link"},
                 {"name": "rest", "kind": "polyline", "points": 3, "undeflected": None,
                  "description": "rest"},
                 {"name": "joints", "kind": "points", "points": 2, "undeflected": None,
                  "description": "joints"}],
       "states": {}, "outputs": True, "reach": 0.5}
COLUMNS = np.arange(2, 26)  # 8 points × 3 coordinates, read straight from the bus


@functools.cache
def _foxglove_class():
    """SceneUpdate's message class from foxglove-sdk's own FileDescriptorSet."""
    import foxglove.messages as fm
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(
            fm.SceneUpdate.get_schema().data).file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("foxglove.SceneUpdate"))


def _scene_messages(path):
    """[(log_time, publish_time, decoded SceneUpdate)] of /scene through the mcap reader,
    checking the schema is the SDK's."""
    import foxglove.messages as fm
    cls, out = _foxglove_class(), []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=["/scene"]):
            assert (schema.name, schema.encoding) == ("foxglove.SceneUpdate", "protobuf")
            assert schema.data == fm.SceneUpdate.get_schema().data
            assert channel.message_encoding == "protobuf"
            out.append((message.log_time, message.publish_time, cls.FromString(message.data)))
    return out


def _points(update, entity_id):
    entity = next(e for e in update.entities if e.id == entity_id)
    if entity.spheres:
        return np.array([[s.pose.position.x, s.pose.position.y, s.pose.position.z]
                         for s in entity.spheres])
    return np.array([[p.x, p.y, p.z] for p in entity.lines[0].points])


def test_scene_messages_are_merged_in_log_time_order_and_are_the_live_view_s(tmp_path):
    from cosim.recording.encoder import Encoding
    bus = bus_rows(2300)
    spec = SceneSpec((SceneSource("arm", ARM, COLUMNS),), period=3)
    with_scene, without = tmp_path / "scene.mcap", tmp_path / "plain.mcap"
    for path, scene in ((with_scene, spec), (without, None)):
        recorder = Recorder(path, STEP, CHANNELS, METADATA, block_steps=1000, scene=scene)
        for row in bus:
            recorder.append(row)
        recorder.close("completed")

    def messages(path, topics=None):
        with open(path, "rb") as f:
            return [(c.topic, m.log_time, m.sequence, m.data)
                    for _, c, m in make_reader(f).iter_messages(topics=topics)]

    units = ["/ctrl", "/ref", "/plant"]
    assert messages(with_scene, units) == messages(without, units)  # untouched
    scene = messages(with_scene, ["/scene"])
    ks = np.arange(0, len(bus), 3)
    assert [t for _, t, _, _ in scene] == list(ks * STEP_NS)
    assert [s for _, _, s, _ in scene] == list(ks)
    live = Encoding(CHANNELS, STEP, spec).scene  # what the live view sends at step k
    assert [d for _, _, _, d in scene] == [live.message(bus[k], int(k)) for k in ks]
    cls = _foxglove_class()
    for k in (0, 999, 1200, 2298):
        update = cls.FromString(scene[k // 3][3])
        drawn = np.concatenate([_points(update, f"arm/{p}") for p in ("link", "rest", "joints")])
        np.testing.assert_array_equal(drawn.ravel(), bus[k - k % 3, COLUMNS])
        link = next(e for e in update.entities if e.id == "arm/link")
        assert {kv.key: kv.value for kv in link.metadata} == {
            "unit": "arm", "part": "link", "undeflected": "arm/rest"}
    # in the file, each scene message precedes the records of its step: log times never drop
    with open(with_scene, "rb") as f:
        times = [r.log_time for r in StreamReader(f).records if type(r).__name__ == "Message"]
    assert times == sorted(times) and len(times) == sum(1 for _ in messages(with_scene))


def _scenario(tmp_path, text):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_flexible_link_scene_draws_the_recorded_tip(plant_fmus, tmp_path):
    plant_fmus("flexible_link")
    out = tmp_path / "fl.mcap"
    assert cosim.run(_scenario(tmp_path, FLEXIBLE_LINK), output=out).status == "completed"
    scene, frames = _scene_messages(out), read(out)
    period = 10  # 50 Hz at 2 ms
    assert [t for t, _, _ in scene] == [k * 2_000_000 for k in range(0, 151, period)]
    for log_time, publish_time, update in scene:
        assert publish_time == log_time
        for entity in update.entities:
            assert entity.timestamp.seconds * 10**9 + entity.timestamp.nanos == log_time
            assert entity.frame_id == "plant" and entity.id.startswith("plant/")
    assert [e.id for e in scene[0][2].entities] == [
        "plant/hub", "plant/beam_undeflected", "plant/beam"]
    for t, _, update in scene[3::4]:
        row = row_at(frames["plant"], t / 1e9)
        theta, c, s = row["theta"], np.cos(row["theta"]), np.sin(row["theta"])
        tip = _points(update, "plant/beam")[-1]
        assert tip[2] == 0.0
        np.testing.assert_allclose(np.array([[c, s], [-s, c]]) @ tip[:2],
                                   [0.7, row["tip_deflection"]], rtol=1e-12, atol=1e-15)
        assert abs(theta) > 0 or t == 0
    assert abs(row_at(frames["plant"], 0.3)["tip_deflection"]) > 1e-4  # the beam did bend


def test_continuum_scene_draws_the_recorded_section_tips(plant_fmus, tmp_path):
    plant_fmus("continuum_robot")
    out = tmp_path / "cr.mcap"
    assert cosim.run(_scenario(tmp_path, CONTINUUM), output=out,
                     scene_rate=25.0).status == "completed"
    scene, frames = _scene_messages(out), read(out)
    assert [t for t, _, _ in scene] == [k * 2_000_000 for k in range(0, 201, 20)]  # 25 Hz
    for t, _, update in scene[2:]:
        row = row_at(frames["plant"], t / 1e9)
        backbone = _points(update, "plant/backbone")
        for i in range(3):  # drawn x = n1, y = -n3
            np.testing.assert_allclose(backbone[i + 1, :2],
                                       [row[f"tip{i + 1}_x"], -row[f"tip{i + 1}_z"]],
                                       rtol=1e-12, atol=1e-15)
    assert abs(row_at(frames["plant"], 0.4)["tip3_x"]) > 1e-3  # the arm did bend


def test_scene_from_geometry_outputs_equals_the_scene_from_the_states(flexible_joint_fmu,
                                                                      tmp_path):
    """An FMU built with geometry outputs is drawn from them; without, through the geometry
    function on its state outputs: the same points. Off with scene_rate = 0."""
    text = """
connections = ["torque.r -> plant.u"]
[run]
stop_time = 0.2
[units.plant]
plant = "flexible_joint"
{extra}
[units.torque]
type = "sine"
parameters = {{ amplitude = 20.0, omega = 15.0 }}
"""
    runs = {}
    for name, extra in (("outputs", "geometry_outputs = true"), ("states", "")):
        out = tmp_path / f"{name}.mcap"
        assert cosim.run(_scenario(tmp_path, text.format(extra=extra)),
                         output=out).status == "completed"
        runs[name] = out
    frames = read(runs["outputs"])["plant"]
    assert "geometry.link.x1" in frames.columns
    assert "geometry.link.x1" not in read(runs["states"])["plant"].columns
    a, b = _scene_messages(runs["outputs"]), _scene_messages(runs["states"])
    assert [t for t, _, _ in a] == [t for t, _, _ in b]
    for (t, _, ua), (_, _, ub) in zip(a, b):
        link = _points(ua, "plant/link")
        np.testing.assert_allclose(link, _points(ub, "plant/link"), rtol=0, atol=1e-15)
        row = row_at(frames, t / 1e9)
        assert tuple(link[1, :2]) == (row["geometry.link.x1"], row["geometry.link.y1"])
        np.testing.assert_allclose(link[1, :2], [np.sin(row["q"]), -np.cos(row["q"])],
                                   atol=1e-15)
    off = tmp_path / "off.mcap"
    cosim.run(_scenario(tmp_path, text.format(extra="")), output=off, scene_rate=0)
    with open(off, "rb") as f:
        assert "/scene" not in {c.topic for c in make_reader(f).get_summary().channels.values()}
    layout = json.loads((tmp_path / "off.layout.json").read_text())
    assert "ThreeDee" not in json.dumps(layout)
    layout = json.loads((tmp_path / "states.layout.json").read_text())
    first = layout["content"]["tabs"][0]
    assert first["title"] == "scene"
    view = first["content"]["items"][0]["content"]
    assert view["panelType"] == "ThreeDee" and view["config"]["followTf"] == "plant"
    assert view["config"]["topics"] == {"/scene": {"visible": True}}
    assert view["config"]["cameraState"]["perspective"] is False


def test_the_template_encoding_is_what_the_sdk_encodes(flexible_joint_fmu, tmp_path):
    """One message rebuilt with foxglove-sdk's message classes from its decoded content
    decodes to the same SceneUpdate (the template writes explicit zeros; equal content)."""
    import foxglove.messages as fm
    out = tmp_path / "fj.mcap"
    text = '[run]\nstop_time = 0.1\n[units.plant]\nplant = "flexible_joint"\n'
    cosim.run(_scenario(tmp_path, text), output=out)
    _, _, ours = _scene_messages(out)[3]
    entities = []
    for e in ours.entities:
        common = dict(timestamp=fm.Timestamp(sec=e.timestamp.seconds, nsec=e.timestamp.nanos),
                      frame_id=e.frame_id, id=e.id,
                      metadata=[fm.KeyValuePair(key=kv.key, value=kv.value) for kv in e.metadata])
        color = (e.spheres or e.lines)[0].color
        rgba = fm.Color(r=color.r, g=color.g, b=color.b, a=color.a)
        if e.spheres:
            common["spheres"] = [fm.SpherePrimitive(
                pose=fm.Pose(position=fm.Vector3(x=s.pose.position.x, y=s.pose.position.y,
                                                 z=s.pose.position.z),
                             orientation=fm.Quaternion(x=0, y=0, z=0, w=1)),
                size=fm.Vector3(x=s.size.x, y=s.size.y, z=s.size.z), color=rgba)
                for s in e.spheres]
        else:
            line = e.lines[0]
            common["lines"] = [fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineStrip, thickness=line.thickness,
                scale_invariant=False, points=[fm.Point3(x=p.x, y=p.y, z=p.z)
                                               for p in line.points], color=rgba)]
        entities.append(fm.SceneEntity(**common))
    assert _foxglove_class().FromString(fm.SceneUpdate(entities=entities).encode()) == ours
