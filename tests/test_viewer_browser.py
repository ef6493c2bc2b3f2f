"""The viewer in a real browser: headless Chromium (Debian's chromium and chromium-driver,
installed by .ci/run) opens the page, plays an episode, pauses, steps once, changes the
controller and the seed, and the page shows the server's state; the screenshot (the docs'
one comes from the same tour) holds the 3D arm and the camera image."""

from __future__ import annotations

from functools import partial

import pytest

pytest.importorskip("viser")
pytest.importorskip("selenium")

from pkm_gym.benchmarks.checks.viewer_browser import (  # noqa: E402
    SLOW,
    WINDOW,
    Page,
    chromium_paths,
    served,
    tour,
)
from pkm_gym.viewer.session import Choice, EpisodeSession  # noqa: E402

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(chromium_paths() is None, reason="needs chromium and chromium-driver"),
]


def test_the_page_plays_pauses_steps_and_changes_controller_and_seed() -> None:
    with served(partial(EpisodeSession, Choice(env_kwargs=SLOW, seed=1))) as app:
        page = Page(app.url)
        try:
            seen = tour(app, page, iterations=3, controller="broyden", seed=3)
        finally:
            page.close()
    assert seen.paused >= 3 and seen.still == seen.paused  # paused: no step after Pause
    assert seen.stepped == seen.paused + 1
    assert seen.image_changed
    assert "Puma560EyeToHand 6j max_step=0.01 / broyden / seed 3" in seen.changed_status
    assert "iteration 0 " in seen.changed_status
    assert seen.changed == ("broyden", 3, 0)

    shot = seen.screenshot.astype(int)
    assert shot.shape[1] == WINDOW[0] and shot.std() > 20  # the viewport; not blank
    scene, panel = shot[:, : WINDOW[0] // 2], shot[:, -WINDOW[0] // 4 :]
    bluish = shot[..., 2] - shot[..., 0] > 40  # the ghost and the arm's blue links
    # The 3D view (a near-white page, gray grid) holds the arm's dark base and its ghost
    # (0.09 % and 0.13 % of the left half in the docs' screenshot) ...
    assert (scene.max(axis=2) < 90).mean() > 0.0004
    assert bluish[:, : WINDOW[0] // 2].mean() > 0.0004
    # ... and the control panel the camera image's dark floor (34 % of the right quarter).
    assert (panel.max(axis=2) < 110).mean() > 0.1
