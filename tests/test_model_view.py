"""``pkm-gym render-model``'s labels: one column beside the points, stacked in their
vertical order, overlapping neither each other, nor a point's circle, nor the title and
caption bands, inside the frame."""

from __future__ import annotations

import numpy as np
import pytest

from pkm_gym.model_view import BAND_PX, CIRCLE_PX, label_boxes

NAMES = ["marker0", "marker1", "marker2", "marker3"]


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


@pytest.mark.parametrize(
    "points",
    [
        [[450, 240], [452, 208], [442, 229], [470, 234]],  # the fixed camera's cluster
        [[620, 240], [622, 236], [615, 244], [630, 238]],  # at the right edge: labels go left
        [[100, 10], [104, 12], [98, 14], [102, 16]],  # at the top, under the title band
        [[300, 470], [304, 472], [298, 474], [302, 476]],  # at the bottom, over the caption
    ],
)
def test_labels_overlap_nothing_and_stay_in_the_frame(points) -> None:
    points = np.array(points, float)
    boxes = label_boxes(points, NAMES, (640, 480))
    for i, a in enumerate(boxes):
        assert a[0] >= 0 and a[2] <= 640
        assert a[1] >= BAND_PX and a[3] <= 480 - BAND_PX
        for b in boxes[i + 1 :]:
            assert not _overlap(a, b), (a, b)
        for x, y in points:
            circle = (x - CIRCLE_PX, y - CIRCLE_PX, x + CIRCLE_PX, y + CIRCLE_PX)
            assert not _overlap(a, circle), (a, (x, y))
    tops = [boxes[i][1] for i in np.argsort(points[:, 1], kind="stable")]
    assert tops == sorted(tops)  # in the points' vertical order


def test_no_points_no_labels() -> None:
    assert label_boxes(np.zeros((0, 2)), [], (640, 480)) == []
