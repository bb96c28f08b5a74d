"""flexcosim animate (cosim.analysis.animate): the frames' artists draw the recorded tips (flexible
link, continuum robot) at chosen times, exaggerated deflections exactly scaled and stated on
the frame; GIF and PNG files written; bad outputs and recordings without a scene are one-line
errors (exit 2); report --animate adds the animation."""

import numpy as np
import pytest
from PIL import Image

import cosim
from cosim.analysis.animate import AnimationError, animate, animator
from cosim.cli import main
from cosim.recording.reader import read
from scene_runs import CONTINUUM, FLEXIBLE_LINK, row_at


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, plant_fmus):
    """A function (name, scenario text, run arguments) -> recording, each made once."""
    made = {}

    def run(name, text, **kwargs):
        if name not in made:
            folder = tmp_path_factory.mktemp(name)
            (folder / "s.toml").write_text(text)
            out = folder / f"{name}.mcap"
            assert cosim.run(folder / "s.toml", output=out, **kwargs).status == "completed"
            made[name] = out
        return made[name]
    return run


def _row(path, t):
    return row_at(read(path)["plant"], t)


@pytest.mark.parametrize("exaggerate", [1.0, 4.0])
def test_flexible_link_frames_draw_the_recorded_tip(recorded, exaggerate):
    path = recorded("flexible_link", FLEXIBLE_LINK)
    anim = animator(path, exaggerate=exaggerate)
    for t, sample in ((0.1, 0.1), (0.13, 0.12), (0.3, 0.3)):  # scene samples every 20 ms
        anim.draw(t)
        x, y = anim.artists["plant/beam"].get_data()
        row = _row(path, sample)
        c, s = np.cos(row["theta"]), np.sin(row["theta"])
        np.testing.assert_allclose(np.array([[c, s], [-s, c]]) @ [x[-1], y[-1]],
                                   [0.7, exaggerate * row["tip_deflection"]],
                                   rtol=1e-12, atol=1e-15)
        assert all(cursor.get_xdata()[0] == t for cursor in anim.cursors)
        assert f"t = {t:.2f} s" in anim.figure.texts[0].get_text()
    stated = [text.get_text() for text in anim.robot.texts]
    assert stated == ([] if exaggerate == 1.0 else ["deflections × 4"])
    # beside the robot (no tracking pair, no controller): the plant's first three outputs
    assert [line.get_label() for ax in anim.figure.axes[1:] for line in ax.lines
            if not line.get_label().startswith("_")] == [
        "plant.theta", "plant.theta_dot", "plant.tip_deflection"]


def test_continuum_frames_draw_the_recorded_section_tip(recorded):
    path = recorded("continuum", CONTINUUM)
    anim = animator(path)
    for t in (0.2, 0.4):
        anim.draw(t)
        x, y = anim.artists["plant/backbone"].get_data()
        row = _row(path, t)
        np.testing.assert_allclose([x[-1], y[-1]], [row["tip3_x"], -row["tip3_z"]],
                                   rtol=1e-12, atol=1e-15)
    assert abs(x[-1]) > 1e-3
    lo, hi = anim.robot.get_ylim()
    assert lo < -0.8 < 0 < hi  # the whole hanging arm is in view


def test_gif_and_png_files(recorded, tmp_path):
    path = recorded("flexible_link", FLEXIBLE_LINK)
    gif = animate(path, tmp_path / "run.gif", speed=1.0, fps=10)
    with Image.open(gif) as image:
        assert image.n_frames == 4  # t = 0, 0.1, 0.2, 0.3 s
        assert image.info["duration"] == 100
    png = animate(path, tmp_path / "frame.png", time=0.2, exaggerate=2.0)
    with Image.open(png) as image:
        assert image.size == (1000, 460)


def test_bad_outputs_and_recordings_without_a_scene_are_one_line_errors(recorded, tmp_path,
                                                                        capsys):
    import shutil
    path = recorded("flexible_link", FLEXIBLE_LINK)
    with pytest.raises(AnimationError, match="needs a time"):
        animate(path, tmp_path / "a.png")
    with pytest.raises(AnimationError, match="must end in one of .gif, .mp4, .png"):
        animate(path, tmp_path / "a.avi")
    if shutil.which("ffmpeg") is None:
        assert main(["animate", str(path), "-o", str(tmp_path / "a.mp4")]) == 2
        assert "writing MP4 needs ffmpeg on the PATH" in capsys.readouterr().err
    else:
        assert animate(path, tmp_path / "a.mp4", speed=3.0).stat().st_size > 0
    plain = recorded("no_scene", FLEXIBLE_LINK, scene_rate=0.0)
    assert main(["animate", str(plain)]) == 2
    err = capsys.readouterr().err
    assert "has no /scene topic of foxglove.SceneUpdate messages" in err
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(SystemExit) as usage:
        main(["animate", str(path), "--speed", "0"])
    assert usage.value.code == 2
    assert "argument --speed: expected a real number > 0" in capsys.readouterr().err


def test_report_animate_adds_the_animation(recorded, tmp_path):
    from cosim.analysis.report import report
    path = recorded("flexible_link", FLEXIBLE_LINK)
    md = report(path, tmp_path / "rep", animate=True)
    assert (tmp_path / "rep" / "animation.gif").is_file()
    assert "![the robot moving (flexcosim animate)](animation.gif)" in md.read_text()
