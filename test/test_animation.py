"""``car report RUN --animate``: an MP4 or GIF of a short headless run, frames picked in sim time,
and bad arguments refused with a clear message (car_tools/animation.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_tools import cli
from car_tools.animation import HEIGHT_PX, MAX_FRAMES, WIDTH_PX, frame_indices, output_path

RUN_FILES = ("trajectory.csv", "scenario.yaml", "metrics.json", "diagnostics.csv")


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """A 3 s headless run of the default scenario (3001 rows at 1 kHz), without figures."""
    run = tmp_path_factory.mktemp("anim") / "run"
    assert cli.main(["run", "default", "--headless", "--no-figures", "--set", "duration=3.0",
                     "--out", str(run)]) == 0
    return run


def _snapshot(run):
    return {name: (run / name).read_bytes() for name in RUN_FILES if (run / name).is_file()}


def test_mp4_of_a_headless_run(run_folder, capsys):
    import imageio_ffmpeg

    before = _snapshot(run_folder)
    assert cli.main(["report", str(run_folder), "--animate"]) == 0
    out = capsys.readouterr().out
    mp4 = run_folder / "animation.mp4"
    assert f"wrote {mp4}" in out
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    # 3 s in real time at the default 20 fps: one frame every 0.05 s of sim time, first and last
    assert frames == 61 and f"{frames} frames at 20 fps" in out
    assert seconds == pytest.approx(frames / 20.0, abs=0.06)
    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(reader)
    assert tuple(meta["size"]) == (WIDTH_PX, HEIGHT_PX)
    pixels = [np.frombuffer(f, dtype=np.uint8) for f in reader]
    reader.close()
    assert len(pixels) == frames
    assert np.mean(np.abs(pixels[0].astype(int) - pixels[-1].astype(int))) > 0.1  # the car moved
    assert _snapshot(run_folder) == before  # the run's files are untouched
    assert not list(run_folder.glob(".*partial*"))


def test_gif_with_a_stride(run_folder, tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "car.gif"
    assert cli.main(["report", str(run_folder), "--animate", "--out", str(gif), "--stride", "50",
                     "--fps", "10"]) == 0
    assert "61 frames at 10 fps" in capsys.readouterr().out
    with Image.open(gif) as im:
        assert im.size == (WIDTH_PX, HEIGHT_PX)
        assert im.n_frames == 61  # rows 0, 50, ..., 3000
        assert im.info["duration"] == 100  # ms per frame at 10 fps
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=int)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"), dtype=int)
    assert np.mean(np.abs(first - last)) > 0.1


def test_format_from_the_flag_into_a_folder(run_folder, tmp_path):
    from PIL import Image

    assert cli.main(["report", str(run_folder), "--animate", "--format", "gif", "--out", str(tmp_path),
                     "--stride", "60"]) == 0
    with Image.open(tmp_path / "animation.gif") as im:
        assert im.n_frames == 51  # rows 0, 60, ..., 3000


@pytest.mark.parametrize("argv, message", [
    (["--fps", "0"], "--fps must be a number in [1, 60]"),
    (["--fps", "500"], "--fps must be a number in [1, 60]"),
    (["--fps", "nan"], "--fps must be a number in [1, 60]"),
    (["--stride", "0"], "--stride must be an integer >= 1"),
    (["--stride", "5000"], "use a smaller --stride"),
    (["--out", "{tmp}/car.avi"], "must end in .mp4 or .gif"),
    (["--out", "{tmp}/car.gif", "--format", "mp4"], "is a .gif file but --format is mp4"),
    (["--out", "{tmp}/missing/car.mp4"], "does not exist"),
])
def test_bad_arguments_are_refused(run_folder, tmp_path, capsys, argv, message):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert cli.main(["report", str(run_folder), "--animate", *argv]) == 2
    err = capsys.readouterr().err
    assert "car report: error:" in err and message in err
    assert not list(tmp_path.rglob("*.mp4")) and not list(tmp_path.rglob("*.gif"))


def test_animation_flags_need_animate(run_folder, capsys):
    assert cli.main(["report", str(run_folder), "--fps", "10"]) == 2
    assert "need --animate" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["report", str(run_folder), "--animate", "--format", "avi"])


def test_frame_indices_in_sim_time():
    t = np.arange(60001) * 0.001  # 60 s at 1 kHz
    idx = frame_indices(t, fps=20)
    assert idx.size == MAX_FRAMES and idx[0] == 0 and idx[-1] == t.size - 1
    assert np.allclose(np.diff(t[idx]), 60.0 / (MAX_FRAMES - 1), atol=1e-3)
    short = frame_indices(t[:2001], fps=20)  # 2 s: real time, one frame per 0.05 s
    assert short.size == 41 and np.allclose(np.diff(t[short]), 0.05)
    uneven = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.0005, 0.0015, 3999)])
    picks = frame_indices(uneven, fps=10)
    assert np.all(np.diff(picks) > 0) and picks[-1] == uneven.size - 1
    assert np.max(np.abs(np.diff(uneven[picks])[:-1] - 0.1)) < 0.002
    assert list(frame_indices(t[:10], stride=4)) == [0, 4, 8, 9]
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="--stride"):
            frame_indices(t[:10], stride=bad)
    with pytest.raises(ValueError, match="at least 2"):
        frame_indices(t[:1])
    with pytest.raises(ValueError, match="--fps"):
        frame_indices(t, fps=math.inf)


def test_output_path(tmp_path):
    assert output_path(None, None, tmp_path) == (tmp_path / "animation.mp4", "mp4")
    assert output_path(None, "gif", tmp_path) == (tmp_path / "animation.gif", "gif")
    assert output_path(tmp_path / "a.GIF", None, tmp_path) == (tmp_path / "a.GIF", "gif")
    with pytest.raises(ValueError, match="--format"):
        output_path(None, "avi", tmp_path)


def test_a_folder_without_scenario_draws_the_motion_only(run_folder, tmp_path, capsys):
    from PIL import Image

    (tmp_path / "trajectory.csv").write_bytes((run_folder / "trajectory.csv").read_bytes())
    assert cli.main(["report", str(tmp_path), "--animate", "--format", "gif", "--stride", "60",
                     "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "animating the motion only" in captured.out and "frame" not in captured.err
    with Image.open(tmp_path / "animation.gif") as im:
        assert im.n_frames == 51
