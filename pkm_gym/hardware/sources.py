"""Feature sources from frames: a camera, a video file or an image folder, through the
same marker detector and tracker as the image-feature envs (``pkm_gym.features``)."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2
import numpy as np

from pkm_gym.envs.occlusion import detect_tracked
from pkm_gym.features import detect_markers
from pkm_gym.files.atomic_files import atomic_path
from pkm_gym.hardware.protocols import FeatureReading
from pkm_gym.registry import MARKER_COLOURS

#: Image files an image folder is read from, in name order.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
#: The most pixels a frame may hold, 36 megapixels (8K UHD, 7680 x 4320, holds 33): a
#: larger image file is refused from its header, a larger camera or video from the size
#: it reports, before any frame is decoded.
MAX_FRAME_PIXELS = 36_000_000

Size = tuple[int, int]  # (width, height) px


def check_frame_size(size: Size, where: str, goal: Size | None = None) -> None:
    """ValueError naming ``where`` when a frame of ``size`` (width, height) px is over
    ``MAX_FRAME_PIXELS`` or, given the goal image's ``goal`` size, of another size."""
    width, height = size
    if width * height > MAX_FRAME_PIXELS:
        raise ValueError(
            f"{where}: a {width}x{height} frame is over MAX_FRAME_PIXELS "
            f"({MAX_FRAME_PIXELS} pixels)"
        )
    if goal is not None and tuple(size) != tuple(goal):
        raise ValueError(
            f"{where}: a {width}x{height} frame, but the goal image is {goal[0]}x{goal[1]}: "
            "features of frames of other sizes cannot be compared"
        )


def capture_frames(source: int | str, goal: Size | None = None) -> Iterator[np.ndarray]:
    """RGB frames (H, W, 3) uint8 from ``cv2.VideoCapture``: a device index (a camera)
    or a video file or stream; ValueError when it cannot be opened or its frames are
    over ``MAX_FRAME_PIXELS`` or not of the goal image's ``goal`` size (width, height)."""
    capture = cv2.VideoCapture(source)
    if not capture.isOpened():
        raise ValueError(f"cannot open the camera or video {source!r}")
    try:
        reported = (
            int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)),
            int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)),
        )
        if min(reported) > 0:  # a source that reports its size: checked before any frame
            check_frame_size(reported, f"camera or video {source!r}", goal)
        while True:
            ok, bgr = capture.read()
            if not ok:
                return
            check_frame_size((bgr.shape[1], bgr.shape[0]), f"camera or video {source!r}", goal)
            yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    finally:
        capture.release()


def folder_frames(folder: str | Path, goal: Size | None = None) -> Iterator[np.ndarray]:
    """RGB frames from the image files of ``folder`` in name order; ValueError when it
    holds none, or for a file over ``MAX_FRAME_PIXELS`` or not of the goal image's
    ``goal`` size (width, height), before it is decoded."""
    paths = sorted(p for p in Path(folder).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not paths:
        raise ValueError(f"no {'/'.join(IMAGE_SUFFIXES)} images in {folder}")
    for path in paths:
        yield read_image(path, goal)


def image_size(path: str | Path) -> Size:
    """(width, height) px of an image file, from its header alone; ValueError when it
    is not an image, or is too large for Pillow to open (over ``MAX_FRAME_PIXELS``)."""
    from PIL import Image, UnidentifiedImageError

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        try:
            with Image.open(path) as image:
                size = image.size
        except Image.DecompressionBombError:  # Pillow's own limit, above MAX_FRAME_PIXELS
            raise ValueError(
                f"{path}: the image is over MAX_FRAME_PIXELS ({MAX_FRAME_PIXELS} pixels)"
            ) from None
        except (OSError, UnidentifiedImageError, SyntaxError, ValueError):
            raise ValueError(f"cannot read an image from {path}") from None
    return size


def read_image(path: str | Path, goal: Size | None = None) -> np.ndarray:
    """An image file as RGB (H, W, 3) uint8; ValueError when it is not one, or is over
    ``MAX_FRAME_PIXELS`` or not of the goal image's ``goal`` size (width, height),
    found from its header before it is decoded."""
    check_frame_size(image_size(path), str(path), goal)
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot read an image from {path}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def write_image(path: str | Path, frame: np.ndarray) -> None:
    """Write the RGB uint8 ``frame`` (H, W, 3) to the image file ``path`` (its suffix
    picks the format: .png keeps every pixel), complete or not at all; OSError when it
    cannot."""
    with atomic_path(path) as temporary:
        if not cv2.imwrite(str(temporary), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)):
            raise OSError(f"could not write {path}")


def open_frames(source: str, goal: Size | None = None) -> Iterator[np.ndarray]:
    """Frames from a device index ("0"), an image folder or a video file, each checked
    against ``MAX_FRAME_PIXELS`` and, given, the goal image's ``goal`` size (width,
    height) px before it is decoded."""
    if source.isdigit():
        return capture_frames(int(source), goal)
    if Path(source).is_dir():
        return folder_frames(source, goal)
    if not Path(source).exists():
        raise ValueError(f"{source!r} is not a camera index, an image folder or a video file")
    return capture_frames(source, goal)


def detect_goal(frame: np.ndarray, n_points: int) -> np.ndarray:
    """Goal features (2k,) px: the markers found in a goal frame; ValueError naming the
    colours it misses."""
    colours = MARKER_COLOURS[:n_points]
    found = detect_markers(frame, colours)
    if not found.visible.all():
        missing = [c for c, seen in zip(colours, found.visible, strict=True) if not seen]
        raise ValueError(f"the goal frame does not show the markers {missing}")
    return found.centroids.ravel()


class MarkerFeatures:
    """The markers of ``colours`` (default: the first ``n_points`` marker colours)
    tracked across ``frames`` (a callable giving the next RGB frame, or an iterator of
    them): detected in the whole first
    frame, then searched around the last centroids (``occlusion.detect_tracked``, the
    image envs' tracker); a hidden marker keeps its last
    value. ``image_size`` (width, height) px is checked on every frame."""

    def __init__(
        self,
        frames: Callable[[], np.ndarray] | Iterator[np.ndarray],
        n_points: int,
        image_size: tuple[int, int],
        colours: tuple[str, ...] | None = None,
    ) -> None:
        if not 1 <= n_points <= len(MARKER_COLOURS):
            raise ValueError(f"n_points must be 1 to {len(MARKER_COLOURS)}, got {n_points}")
        self._next = frames if callable(frames) else lambda: next(frames)
        self.n_points, self.image_size = int(n_points), tuple(image_size)
        self.colours = MARKER_COLOURS[: self.n_points] if colours is None else tuple(colours)
        if len(self.colours) != self.n_points:
            raise ValueError(f"{len(self.colours)} colours for {self.n_points} points")
        self._last: np.ndarray | None = None
        self._hidden = np.zeros(self.n_points, dtype=bool)

    def restart(self) -> None:
        """Forget the tracked markers (a new episode): search the whole next frame."""
        self._last, self._hidden = None, np.zeros(self.n_points, dtype=bool)

    def read(self) -> FeatureReading:
        try:
            frame = self._next()
        except StopIteration:
            raise EOFError("the frame source has no more frames") from None
        height, width = frame.shape[:2]
        if (width, height) != self.image_size:
            raise ValueError(f"a {width}x{height} frame from a {self.image_size} source")
        found = detect_tracked(frame, self._last, self._hidden, self.colours)
        last = self._last if self._last is not None else np.full((self.n_points, 2), np.nan)
        centroids = np.where(found.visible[:, None], found.centroids, last)
        if np.all(np.isfinite(centroids)):
            self._last = centroids
        self._hidden = ~found.visible
        return FeatureReading(centroids.ravel(), found.visible.copy(), frame)
