"""Marker detector on synthetic frames with known sub-pixel centres."""

from __future__ import annotations

import numpy as np
import pytest

from pkm_gym.features import colour_mask, detect_markers

RGB = {"red": (255, 0, 0), "green": (0, 255, 0), "blue": (0, 0, 255), "yellow": (255, 255, 0)}


def _disc_image(centres: dict[str, tuple[float, float]], radius: float = 8.0) -> np.ndarray:
    """A grey frame with flat discs, each pixel filled when its centre lies inside."""
    image = np.full((120, 160, 3), 110, dtype=np.uint8)
    cols, rows = np.meshgrid(np.arange(160) + 0.5, np.arange(120) + 0.5)
    for colour, (x, y) in centres.items():
        image[(cols - x) ** 2 + (rows - y) ** 2 <= radius**2] = RGB[colour]
    return image


def test_centroids_are_subpixel_in_top_left_corner_convention() -> None:
    centres = {
        "red": (30.3, 40.7),
        "green": (80.55, 20.25),
        "blue": (120.1, 90.9),
        "yellow": (50.8, 100.4),
    }
    detection = detect_markers(_disc_image(centres))
    assert detection.visible.all()
    expected = np.array(list(centres.values()))
    # A binary disc quantises its centroid by ~0.1 px; the half-pixel convention is 0.5.
    np.testing.assert_allclose(detection.centroids, expected, atol=0.15)


def test_missing_colour_is_reported_not_visible() -> None:
    detection = detect_markers(_disc_image({"red": (30.0, 40.0), "blue": (100.0, 60.0)}))
    assert detection.visible.tolist() == [True, False, True, False]
    assert np.isnan(detection.centroids[1]).all() and np.isnan(detection.centroids[3]).all()


def test_largest_blob_wins_and_tiny_specks_are_ignored() -> None:
    image = _disc_image({"red": (40.0, 40.0)})
    image[100, 150] = RGB["red"]  # a one-pixel speck elsewhere
    image[5, 5] = RGB["green"]
    detection = detect_markers(image)
    np.testing.assert_allclose(detection.centroids[0], [40.0, 40.0], atol=0.05)
    assert not detection.visible[1]


def test_unsaturated_arm_colours_are_not_markers() -> None:
    image = np.full((40, 40, 3), (219, 214, 199), dtype=np.uint8)  # the arm's ivory
    for colour in RGB:
        assert colour_mask(image, colour).sum() == 0


def test_bad_inputs_raise() -> None:
    with pytest.raises(ValueError, match="RGB uint8"):
        detect_markers(np.zeros((10, 10), dtype=np.uint8))
    with pytest.raises(ValueError, match="RGB uint8"):
        detect_markers(np.zeros((10, 10, 3), dtype=np.float32))
    with pytest.raises(ValueError, match="known"):
        colour_mask(np.zeros((4, 4, 3), dtype=np.uint8), "purple")


def test_tracking_window_finds_what_the_whole_frame_finds() -> None:
    """Along an episode, detection in the window around the previous centroids gives the
    same centroids as detection over the whole frame; a wrong previous position (marker
    outside the window) falls back to the whole frame."""
    import gymnasium as gym

    from pkm_gym.features import track_markers

    env = gym.make("pkm_gym/Puma560EyeToHand-v0", n_joints=3, features="image").unwrapped
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(8):
        previous = env.features_px.reshape(-1, 2).copy()
        env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        frame = env._feature_frame(env.data)
        full = detect_markers(frame)
        tracked = track_markers(frame, previous)
        np.testing.assert_allclose(tracked.centroids, full.centroids, rtol=0, atol=1e-9)
        far_off = previous + np.array([200.0, 150.0])
        np.testing.assert_allclose(
            track_markers(frame, far_off).centroids, full.centroids, rtol=0, atol=1e-9
        )
