"""Fuzz cases of ``pkm-gym servo``'s files (``pkm_gym.benchmarks.checks.fuzz.files``): camera
folders of marker frames drawn here, of other sizes, formats, depths or channels, broken
or truncated images, headers claiming huge frames and files that are no image, with a
goal image that is usually good."""

from __future__ import annotations

import json
import math
import tempfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from hypothesis import strategies as st

from .classes import (
    ACCEPTED,
    CaseTimeout,
    bounded,
    unclear,
)
from .cli import judge_usage, run_cli

SIZE = (160, 120)  # (width, height) px of the drawn frames
MARKER_BGR = ((0, 0, 255), (0, 255, 0), (255, 0, 0), (0, 255, 255))  # red, green, blue, yellow


def marker_frame(
    size: tuple[int, int], shift: tuple[int, int] = (0, 0), count: int = 4
) -> np.ndarray:
    """A BGR frame of ``size`` (width, height) px: grey, with ``count`` marker discs of
    the marker colours on a square, moved by ``shift`` px."""
    width, height = size
    frame = np.full((height, width, 3), 90, dtype=np.uint8)
    corners = ((0.35, 0.35), (0.65, 0.35), (0.65, 0.65), (0.35, 0.65))
    for (x, y), colour in list(zip(corners, MARKER_BGR, strict=True))[:count]:
        centre = (int(x * width) + shift[0], int(y * height) + shift[1])
        cv2.circle(frame, centre, max(3, width // 40), colour, -1)
    return frame


def _png(frame: np.ndarray) -> bytes:
    return cv2.imencode(".png", frame)[1].tobytes()


def _huge_header_png(width: int, height: int) -> bytes:
    """A PNG whose header claims ``width`` x ``height`` px (its data a few bytes)."""

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body).to_bytes(4, "big")
        return len(body).to_bytes(4, "big") + kind + body + crc

    header = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([8, 2, 0, 0, 0])
    data = zlib.compress(b"\x00" * 64)
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", data) + chunk(b"IEND", b"")
    )


@st.composite
def image_file(draw) -> tuple[str, bytes]:
    """(file name, bytes) of one file of a camera folder: a marker frame (moved a
    little), another size, another format, colour depth or channel count, a broken or
    truncated image, a header claiming a huge frame, or no image at all."""
    name = f"{draw(st.integers(0, 99)):03d}"
    shift = (draw(st.integers(-6, 6)), draw(st.integers(-6, 6)))
    choice = draw(st.integers(0, 11))
    frame = marker_frame(SIZE, shift)
    if choice <= 4:
        suffix = draw(st.sampled_from([".png", ".jpg", ".bmp", ".PNG"]))
        return name + suffix, cv2.imencode(suffix.lower(), frame)[1].tobytes()
    if choice == 5:
        return name + ".png", _png(marker_frame((SIZE[0] * 2, SIZE[1]), shift))
    if choice == 6:
        return name + ".png", _png(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
    if choice == 7:
        converted = draw(st.sampled_from(["rgba", "16bit"]))
        image = (
            cv2.cvtColor(frame, cv2.COLOR_BGR2BGRA)
            if converted == "rgba"
            else frame.astype(np.uint16) * 257
        )
        return name + ".png", _png(image)
    if choice == 8:
        return name + ".png", _png(frame)[: draw(st.integers(0, 200))]
    if choice == 9:
        side = draw(st.sampled_from([(16000, 16000), (70000, 70000), (1, 1), (2**31 - 1, 1)]))
        return name + ".png", _huge_header_png(*side)
    if choice == 10:
        return name + draw(st.sampled_from([".png", ".txt", ".jpg"])), b"not an image"
    return name + ".png", _png(marker_frame(SIZE, shift, count=draw(st.integers(0, 3))))


@dataclass
class ServoCase:
    """The files of one servo case: the camera folder's, the goal image (None: no goal
    file), and the command's marker count."""

    frames: list[tuple[str, bytes]] = field(default_factory=list)
    goal: tuple[str, bytes] | None = None
    markers: int = 4
    steps: int = 3

    def __repr__(self) -> str:
        names = [(name, len(data)) for name, data in self.frames]
        goal = self.goal and (self.goal[0], len(self.goal[1]))
        return f"ServoCase(frames={names}, goal={goal}, markers={self.markers})"


@st.composite
def servo_case(draw) -> ServoCase:
    """A camera folder of up to four files and a goal image (usually a good one)."""
    frames = draw(st.lists(image_file(), max_size=4, unique_by=lambda item: item[0]))
    goal_choice = draw(st.integers(0, 9))
    if goal_choice <= 5:
        goal = ("goal.png", _png(marker_frame(SIZE)))
    elif goal_choice == 9:
        goal = None
    else:
        goal = draw(image_file())
    return ServoCase(frames, goal, draw(st.sampled_from([4, 4, 3, 1])), draw(st.integers(1, 4)))


def classify_servo(case: ServoCase) -> str:
    """``pkm-gym servo --camera FOLDER --goal IMAGE`` on the case's files; accepted:
    status 0 with one record in episodes.jsonl whose final error is finite or None."""
    kind = "servo images"
    try:
        with bounded(), tempfile.TemporaryDirectory() as name:
            folder, out = Path(name) / "camera", Path(name) / "out"
            folder.mkdir()
            for file_name, data in case.frames:
                (folder / file_name).write_bytes(data)
            goal = Path(name) / (case.goal[0] if case.goal else "goal.png")
            if case.goal:
                goal.write_bytes(case.goal[1])
            outcome = run_cli(
                [
                    "servo",
                    "--camera",
                    str(folder),
                    "--goal",
                    str(goal),
                    "--markers",
                    str(case.markers),
                    "--steps",
                    str(case.steps),
                    "--out",
                    str(out),
                    "--quiet",
                ]
            )
            judged = judge_usage(kind, case, outcome)
            if judged is not None:
                return judged
            if outcome.status != 0:
                return unclear(kind, case, f"status {outcome.status}: {outcome.err[-300:]!r}")
            records = (out / "episodes.jsonl").read_text().splitlines()
            final = json.loads(records[0]).get("final_px") if len(records) == 1 else "missing"
            if final is not None and not (isinstance(final, float) and math.isfinite(final)):
                return unclear(kind, case, f"final_px {final!r} in {len(records)} records")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, case, error)
    return ACCEPTED
