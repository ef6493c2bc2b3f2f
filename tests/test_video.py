"""Episode videos: mp4 (imageio/H.264 and the OpenCV fallback) and GIF files decode to the
frames written, odd sizes are padded, text lands in the corner only, bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import decode_video

from pkm_gym.files import video


def _frames(count: int, width: int, height: int) -> list[np.ndarray]:
    """Frames of uniform gray levels 0, 30, 60, ... (RGB uint8)."""
    return [np.full((height, width, 3), 30 * i, np.uint8) for i in range(count)]


@pytest.mark.parametrize(("size", "padded"), [((160, 120), (160, 120)), ((161, 121), (162, 122))])
def test_mp4_decodes_to_every_frame_at_even_size(tmp_path, size, padded) -> None:
    frames = _frames(7, *size)
    written = video.write_video(iter(frames), tmp_path / "episode.mp4", fps=20)
    assert (written.frames, written.seconds) == (7, 7 / 20)
    decoded, codec = decode_video(written.path)
    assert codec.lower() in ("h264", "avc1")
    assert len(decoded) == 7
    assert decoded[0].shape == (padded[1], padded[0], 3)
    levels = [float(np.median(frame)) for frame in decoded]
    np.testing.assert_allclose(levels, [30 * i for i in range(7)], atol=4)
    assert [p.name for p in tmp_path.iterdir()] == ["episode.mp4"]


def test_mp4_falls_back_to_opencv_without_imageio(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(video, "_imageio_available", lambda: False)
    written = video.write_video(_frames(5, 161, 121), tmp_path / "episode.mp4", fps=20)
    decoded, codec = decode_video(written.path)
    assert written.frames == 5
    assert codec == "FMP4"  # how OpenCV reports the mp4v codec it writes
    assert len(decoded) == 5
    assert decoded[0].shape == (122, 162, 3)


def test_gif_round_trip(tmp_path) -> None:
    iio = pytest.importorskip("imageio.v3")
    frames = _frames(6, 161, 121)
    path = video.write_video(frames, tmp_path / "episode.gif", fps=10).path
    decoded = iio.imread(path)
    assert decoded.shape == (6, 121, 161, 3)
    np.testing.assert_array_equal(decoded[:, 60, 80, 0], [30 * i for i in range(6)])
    assert iio.immeta(path)["duration"] == pytest.approx(100)  # ms per frame


def _gif_delays_ms(path) -> list[int]:
    from PIL import Image

    with Image.open(path) as gif:
        delays = []
        for index in range(gif.n_frames):
            gif.seek(index)
            delays.append(gif.info["duration"])
    return delays


@pytest.mark.parametrize("fps", [None, 10.8, 20.0])
def test_a_gif_holds_the_frames_it_reports_and_lasts_what_it_says(tmp_path, fps) -> None:
    rate, frames = video.paced(_frames(9, 32, 24), fps, natural_fps=20)  # held: duplicates
    written = video.write_video(frames, tmp_path / "held.gif", rate)
    delays = _gif_delays_ms(written.path)
    assert written.frames == len(delays) == 9  # each held run stored once
    assert written.seconds == pytest.approx(sum(delays) / 1000)
    assert abs(written.seconds - video.MIN_SECONDS) <= 0.01 + 1 / rate
    assert delays[0] == pytest.approx(1000 * video.HOLD_FIRST_S, abs=10 + 1000 / rate)


def test_a_gif_faster_than_viewers_play_is_refused(tmp_path) -> None:
    with pytest.raises(ValueError, match="at most 50 fps"):
        video.write_video(_frames(3, 16, 16), tmp_path / "fast.gif", fps=60)
    assert not list(tmp_path.iterdir())


def test_annotate_draws_in_the_top_left_corner_only() -> None:
    frame = np.full((120, 200, 3), 128, np.uint8)
    out = video.annotate(frame, ["frame 12", "error 3.41 px"])
    changed = np.any(out != frame, axis=2)
    rows, cols = np.nonzero(changed)
    assert changed.any()
    assert rows.max() < 60 and cols.max() < 120
    assert out.dtype == np.uint8 and out.shape == frame.shape
    assert np.all(frame == 128)  # input untouched
    white = np.all(out == 255, axis=2)
    assert white.any()  # the text is drawn bright on the dark box


def test_side_by_side_scales_the_right_frame_to_the_left_height() -> None:
    left = np.zeros((100, 160, 3), np.uint8)
    right = np.full((50, 40, 3), 200, np.uint8)
    joined = video.side_by_side(left, right)
    assert joined.shape == (100, 240, 3)
    assert np.all(joined[:, :160] == 0)
    assert np.all(joined[:, 160:] == 200)


def test_bad_input_is_refused_and_leaves_no_file(tmp_path) -> None:
    with pytest.raises(ValueError, match="suffix"):
        video.write_video(_frames(2, 32, 32), tmp_path / "episode.avi", fps=20)
    with pytest.raises(ValueError, match="no frames"):
        video.write_video([], tmp_path / "episode.mp4", fps=20)
    with pytest.raises(ValueError, match="fps"):
        video.write_video(_frames(2, 32, 32), tmp_path / "episode.mp4", fps=0)
    mixed = [*_frames(2, 32, 32), np.zeros((16, 16, 3), np.uint8)]
    for suffix in (".mp4", ".gif"):
        with pytest.raises(ValueError, match="differs"):
            video.write_video(mixed, tmp_path / f"episode{suffix}", fps=20)
    with pytest.raises(ValueError, match="RGB uint8"):
        video.write_video([np.zeros((32, 32), np.float32)], tmp_path / "episode.gif", fps=20)
    assert list(tmp_path.iterdir()) == []


def test_held_shows_the_first_and_last_frames_long_enough() -> None:
    short = [int(f[0, 0, 0]) for f in video.held(_frames(5, 16, 16), fps=20)]
    assert len(short) == 20 * video.MIN_SECONDS  # 5 frames stretched to 4 s at 20 fps
    held_first = round(20 * video.HOLD_FIRST_S)
    assert short[: held_first + 4] == [0] * held_first + [30, 60, 90, 120]
    assert short[held_first + 4 :] == [120] * (len(short) - held_first - 4)  # the last, held
    long = list(video.held(_frames(8, 16, 16) * 25, fps=20))  # 200 frames: 10 s already
    assert len(long) == 200 + (held_first - 1) + 20 * video.HOLD_LAST_S


@pytest.mark.parametrize(
    ("count", "fps", "rate"),
    [
        (23, None, 23 / video.MOTION_S),  # a short episode is slowed
        (100, None, 20.0),  # a long one plays at the env's rate
        (3, None, video.MIN_FPS),  # but never slower than MIN_FPS
        (23, 30.0, 30.0),  # a rate given is kept
    ],
)
def test_paced_videos_last_at_least_min_seconds(count, fps, rate) -> None:
    got, frames = video.paced([np.zeros((16, 16, 3), np.uint8)] * count, fps, natural_fps=20)
    frames = list(frames)
    assert got == pytest.approx(rate)
    assert len(frames) / got >= video.MIN_SECONDS - 1e-9
    assert len(frames) >= count


def test_titled_writes_its_title_in_a_strip_above_the_frame() -> None:
    frame = np.full((60, 200, 3), 100, np.uint8)
    out = video.titled(frame, "task camera")
    assert out.shape == (60 + video.STRIP_PX, 200, 3)
    np.testing.assert_array_equal(out[video.STRIP_PX :], frame)
    title, blank = out[: video.STRIP_PX], video.strip(200, [""])
    assert np.count_nonzero(np.any(title != blank, axis=2)) > 100  # glyph pixels
    assert np.all(title.max(axis=2) < 256) and title.max() > 200  # bright text on dark
    left = np.nonzero(np.any(title != blank, axis=2))[1]
    assert abs((left.min() + left.max()) / 2 - 100) < 10  # centred


def test_crop_scales_the_box_back_to_the_frame_size() -> None:
    frame = np.zeros((40, 80, 3), np.uint8)
    frame[10:20, 20:40] = 255
    out = video.crop(frame, (20, 10, 40, 20))
    assert out.shape == frame.shape and out.min() == 255
