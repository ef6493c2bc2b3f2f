"""Episode videos: text on frames, two views side by side, and mp4 or GIF files.

Frames are RGB uint8 arrays (H, W, 3), pixel rows top to bottom. An mp4 is H.264 in
yuv420p through imageio's ffmpeg plugin (imageio-ffmpeg ships its own ffmpeg binary), or
MPEG-4 Part 2 ("mp4v") through OpenCV when imageio is missing; a GIF goes through Pillow,
each run of frames that look the same in it stored once and shown for the run's length.
"""

from __future__ import annotations

import importlib.util
import itertools
import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pkm_gym.files.atomic_files import atomic_path

SUFFIXES = (".mp4", ".gif")
MIN_SECONDS = 4.0  # the shortest episode video: first and last frames are held to reach it, s
HOLD_FIRST_S = 0.5  # the first frame is shown this long, s
HOLD_LAST_S = 1.0  # and the last frame at least this long, s
MOTION_S = MIN_SECONDS - HOLD_FIRST_S - HOLD_LAST_S  # a short episode's motion is slowed to this
MIN_FPS = 4.0  # slowed no further than this, frames per second
STRIP_PX = 30  # height of a panel's title strip, px
TEXT_SCALE = 0.5  # OpenCV font scale: about 11 px tall glyphs
TEXT_LINE_PX = 18  # baseline-to-baseline distance of annotation lines, px
TEXT_MARGIN_PX = 6  # gap between the frame's corner and the text box, px
GIF_MAX_FPS = 50.0  # a GIF's delays are whole centiseconds, and viewers slow those under 2


@dataclass(frozen=True)
class VideoFile:
    """A video as written: its path, the frames the file holds and how long it plays, s."""

    path: Path
    frames: int
    seconds: float


def _check_frame(frame: np.ndarray) -> np.ndarray:
    frame = np.asarray(frame)
    if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"a frame must be RGB uint8 (H, W, 3), got {frame.dtype} {frame.shape}")
    return frame


def annotate(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """A copy of ``frame`` with ``lines`` (e.g. ``"error 3.41 px"``) written in white on a
    dark box in the top-left corner, one line per row."""
    canvas = np.ascontiguousarray(_check_frame(frame)).copy()
    if not lines:
        return canvas
    font = cv2.FONT_HERSHEY_SIMPLEX
    widths = [cv2.getTextSize(line, font, TEXT_SCALE, 1)[0][0] for line in lines]
    box_right = TEXT_MARGIN_PX + max(widths) + 2 * TEXT_MARGIN_PX
    box_bottom = TEXT_MARGIN_PX + len(lines) * TEXT_LINE_PX + TEXT_MARGIN_PX
    cv2.rectangle(canvas, (TEXT_MARGIN_PX, TEXT_MARGIN_PX), (box_right, box_bottom), (0, 0, 0), -1)
    for i, line in enumerate(lines):
        origin = (2 * TEXT_MARGIN_PX, TEXT_MARGIN_PX + (i + 1) * TEXT_LINE_PX - 4)
        cv2.putText(canvas, line, origin, font, TEXT_SCALE, (255, 255, 255), 1, cv2.LINE_AA)
    return canvas


def _text_width(line: str, scale: float) -> int:
    return cv2.getTextSize(line, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]


def strip(width: int, lines: list[str], centred: bool = False) -> np.ndarray:
    """A dark band ``width`` px wide with ``lines`` of white text, one per
    ``STRIP_PX`` rows (RGB uint8): a panel's title, or a video's status line."""
    band = np.full((STRIP_PX * max(1, len(lines)), width, 3), 32, np.uint8)
    scale = 0.6
    for i, line in enumerate(lines):
        while scale > 0.3 and _text_width(line, scale) > width - 2 * TEXT_MARGIN_PX:
            scale -= 0.05
        left = (width - _text_width(line, scale)) // 2 if centred else 2 * TEXT_MARGIN_PX
        baseline = i * STRIP_PX + STRIP_PX // 2 + 6
        cv2.putText(
            band,
            line,
            (left, baseline),
            cv2.FONT_HERSHEY_SIMPLEX,
            scale,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
    return band


def titled(frame: np.ndarray, title: str) -> np.ndarray:
    """``frame`` with ``title`` centred in a dark strip above it."""
    frame = _check_frame(frame)
    return np.vstack([strip(frame.shape[1], [title], centred=True), frame])


def crop(frame: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """The part ``box`` = (left, top, right, bottom) px of ``frame``, scaled back to the
    frame's size."""
    frame = _check_frame(frame)
    left, top, right, bottom = box
    part = frame[top:bottom, left:right]
    return cv2.resize(part, (frame.shape[1], frame.shape[0]), interpolation=cv2.INTER_LINEAR)


def held(frames: Iterable[np.ndarray], fps: float) -> Iterator[np.ndarray]:
    """``frames`` with the first one shown ``HOLD_FIRST_S`` and the last one at least
    ``HOLD_LAST_S``, and longer where that makes the video ``MIN_SECONDS`` long at
    ``fps``."""
    count, last = 0, None
    for frame in frames:
        repeats = max(1, round(fps * HOLD_FIRST_S)) if count == 0 else 1
        for _ in range(repeats):
            yield frame
        count, last = count + repeats, frame
    if last is None:
        return
    shortest = math.ceil(fps * MIN_SECONDS - 1e-9)
    for _ in range(max(round(fps * HOLD_LAST_S), shortest - count)):
        yield last


def paced(
    frames: Iterable[np.ndarray], fps: float | None, natural_fps: float
) -> tuple[float, Iterator[np.ndarray]]:
    """The frame rate and the frames (held: ``held``) of an episode video. With ``fps``
    None, an episode too short to last ``MOTION_S`` at ``natural_fps`` is slowed to last
    that long (at ``MIN_FPS`` at the slowest); it reads its first frames ahead to know."""
    stream = iter(frames)
    if fps is not None:
        return float(fps), held(stream, fps)
    enough = math.ceil(natural_fps * MOTION_S)
    head = list(itertools.islice(stream, enough))
    rate = float(natural_fps)
    if len(head) < enough:
        rate = max(MIN_FPS, min(rate, len(head) / MOTION_S))
    return rate, held(itertools.chain(head, stream), rate)


def side_by_side(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """``left`` and ``right`` joined horizontally; ``right`` is first scaled, aspect kept,
    to ``left``'s height when the heights differ."""
    left, right = _check_frame(left), _check_frame(right)
    height = left.shape[0]
    if right.shape[0] != height:
        width = max(1, round(right.shape[1] * height / right.shape[0]))
        right = cv2.resize(right, (width, height), interpolation=cv2.INTER_AREA)
    return np.hstack([left, right])


def _pad_to_even(frame: np.ndarray) -> np.ndarray:
    """``frame`` with one black row and/or column added at the bottom/right where its
    height/width is odd (H.264 in yuv420p needs even sizes)."""
    pad_rows, pad_cols = frame.shape[0] % 2, frame.shape[1] % 2
    if not pad_rows and not pad_cols:
        return frame
    return np.pad(frame, ((0, pad_rows), (0, pad_cols), (0, 0)))


def _imageio_available() -> bool:
    return all(importlib.util.find_spec(name) for name in ("imageio", "imageio_ffmpeg"))


def _frames_of_one_size(first: np.ndarray, rest: Iterator[np.ndarray]) -> Iterator[np.ndarray]:
    yield first
    for frame in rest:
        frame = _check_frame(frame)
        if frame.shape != first.shape:
            raise ValueError(f"frame size {frame.shape} differs from the first {first.shape}")
        yield frame


def _write_mp4_imageio(frames: Iterable[np.ndarray], path: Path, fps: float) -> int:
    """The frames written (every one: the file's rate is constant)."""
    import imageio.v2 as imageio

    writer = imageio.get_writer(
        path,
        format="FFMPEG",
        mode="I",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=2,
        ffmpeg_log_level="error",
    )
    count = 0
    try:
        for frame in frames:
            writer.append_data(_pad_to_even(frame))
            count += 1
    finally:
        writer.close()  # also on error: the writer's own exit leaves ffmpeg running then
    return count


def _write_mp4_opencv(frames: Iterable[np.ndarray], path: Path, fps: float) -> int:
    """The frames written (every one)."""
    writer: cv2.VideoWriter | None = None
    count = 0
    try:
        for frame in frames:
            frame = _pad_to_even(frame)
            if writer is None:
                size = (frame.shape[1], frame.shape[0])
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
                if not writer.isOpened():
                    raise RuntimeError(f"OpenCV could not open an mp4v writer for {path}")
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
            count += 1
    finally:
        if writer is not None:
            writer.release()
    return count


def _write_gif(frames: Iterable[np.ndarray], path: Path, fps: float) -> tuple[int, float]:
    """The frames the GIF holds and how long it plays (s). Each frame is put in its own
    palette as Pillow does; a frame that then looks like the one before (a held frame)
    lengthens that one instead of being stored again, as Pillow would do unasked. The
    delays are rounded on the running time, so the whole lasts the frames' count / fps
    to 10 ms."""
    from PIL import Image

    stored: list[Image.Image] = []
    runs: list[int] = []
    previous: np.ndarray | None = None
    for frame in frames:
        image = Image.fromarray(frame).convert("P", palette=Image.Palette.ADAPTIVE)
        look = np.asarray(image.convert("RGB"))
        if previous is not None and np.array_equal(look, previous):
            runs[-1] += 1
            continue
        stored.append(image)
        runs.append(1)
        previous = look
    ends_cs = np.round(np.cumsum(runs) * 100.0 / fps)  # centiseconds
    delays_ms = (np.diff(ends_cs, prepend=0.0) * 10).astype(int).tolist()
    stored[0].save(
        path, format="GIF", save_all=True, append_images=stored[1:], duration=delays_ms, loop=0
    )
    return len(stored), float(ends_cs[-1]) / 100.0


def write_video(frames: Iterable[np.ndarray], path: str | os.PathLike, fps: float) -> VideoFile:
    """Write ``frames`` (RGB uint8, all one size; a sequence or any iterable, read once)
    to ``path`` at ``fps`` frames per second: ``.mp4`` (odd sizes padded to even with
    black) or ``.gif`` (held frames stored once: ``_write_gif``), and say what the file
    holds. The file appears only when complete. ValueError for another suffix, no
    frames, frames of mixed sizes, fps <= 0 or, for a GIF, over ``GIF_MAX_FPS``."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"unsupported video suffix {path.suffix!r}; use one of {SUFFIXES}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    if suffix == ".gif" and fps > GIF_MAX_FPS:
        raise ValueError(f"a GIF plays at most {GIF_MAX_FPS:g} fps, got {fps:g}")
    stream = iter(frames)
    first = next(stream, None)
    if first is None:
        raise ValueError(f"no frames to write to {path}")
    checked = _frames_of_one_size(_check_frame(first), stream)
    with atomic_path(path) as temporary:
        if suffix == ".gif":
            count, seconds = _write_gif(checked, temporary, float(fps))
        else:
            writer = _write_mp4_imageio if _imageio_available() else _write_mp4_opencv
            count = writer(checked, temporary, float(fps))
            seconds = count / fps
    return VideoFile(path, count, seconds)
