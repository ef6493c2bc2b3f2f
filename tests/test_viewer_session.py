"""The viewer's step loop without a browser: a live session steps the bench's episode (its
record is the bench's, replays bit for bit with ``pkm-gym replay`` and reports), its
controls start the episode again or refuse a bad change and keep what ran, its Jacobian
panel agrees with finite differences of the features, and a logged episode stepped
through shows what the live one showed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pkm_gym.benchmarks.harness.jobs import JobRunner
from pkm_gym.benchmarks.harness.suites import Suite
from pkm_gym.benchmarks.records import EPISODES, TIMING_FIELDS, read_records
from pkm_gym.cli import main
from pkm_gym.viewer.logged import LoggedEpisode, replayable
from pkm_gym.viewer.session import DEFAULT_ENV, GOAL_BY_HAND, Choice, EpisodeSession
from pkm_gym.viewer.state import cosine

THREE = {"n_joints": 3}


def _played(choice: Choice, image: bool = False) -> tuple[EpisodeSession, list]:
    session = EpisodeSession(choice, image=image)
    states = [session.state()]
    while session.step():
        states.append(session.state())
    return session, states


def _without_timing(record: dict) -> dict:
    return {key: value for key, value in record.items() if key not in TIMING_FIELDS}


def test_the_session_runs_the_bench_episode() -> None:
    session, states = _played(Choice(env_kwargs=THREE, controller="pkm", seed=4))
    runner = JobRunner([Suite(DEFAULT_ENV, THREE, (4,), controllers=("pkm",))])
    try:
        bench = runner(("Puma560EyeToHand 3j", "pkm", 4))
    finally:
        runner.close()
        session.close()
    assert _without_timing(session.record()) == _without_timing(bench)
    assert [s.iteration for s in states] == list(range(bench["iterations"] + 1))
    assert states[-1].done and states[-1].success == bench["success"]
    assert not any(s.done for s in states[:-1])
    for state in states:
        assert len(state.errors_px) == state.iteration + 1 and len(state.phases) == state.iteration
        assert state.rms_px == bench["errors_px"][state.iteration]


def test_a_saved_record_replays_bit_for_bit_and_reports(tmp_path, capsys) -> None:
    session, _ = _played(Choice(env_kwargs=THREE, controller="broyden", seed=1))
    session.save(tmp_path)
    session.reset()
    for _ in range(5):
        session.step()
    session.goal_from_current()
    while session.step():
        pass
    session.save(tmp_path)
    session.save(tmp_path)  # the same key again: replaced, not repeated
    session.close()
    records = read_records(tmp_path / EPISODES)
    assert [r["suite"] for r in records] == [
        "Puma560EyeToHand 3j",
        f"Puma560EyeToHand 3j {GOAL_BY_HAND}",
    ]
    assert set(records[1]["reset_options"]) == {"q_init", "q_goal"}
    assert main(["replay", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert (
        "2 episodes replayed, 2 with every action identical, 2 with the outcome its log gives"
        in out
    )
    assert main(["report", str(tmp_path)]) == 0
    assert (tmp_path / "summary.md").is_file()


def test_the_record_of_an_unfinished_episode_is_refused() -> None:
    session = EpisodeSession(Choice(env_kwargs=THREE), image=False)
    session.step()
    with pytest.raises(ValueError, match="not over"):
        session.record()
    session.close()


def test_the_exact_directional_derivative_matches_finite_differences() -> None:
    """Kinematic control with model features: a step dq moves the features by
    J u |dq| to first order, so the finite difference along the step and the exact J u
    point the same way and have about the same length; the steps here are up to
    0.087 rad (0.05 rad on each of 3 joints), over which J changes by up to 9 %."""
    session, states = _played(Choice(env_kwargs=THREE, controller="pkm", seed=2))
    record = session.record()
    session.close()
    compared = 0
    for before, after in zip(states, states[1:], strict=False):
        if after.exact is None:
            continue
        step = after.q - before.q
        moved = (after.features_px - before.features_px).ravel() / np.linalg.norm(step)
        assert cosine(moved, after.exact) > 0.99
        assert np.linalg.norm(moved) == pytest.approx(np.linalg.norm(after.exact), rel=0.12)
        compared += 1
    assert compared > 3
    shown = [s.cosine for s in states if s.cosine is not None]
    assert shown == [c for c in record["jacobian_cosines"] if c is not None]


def test_the_controls_start_again_or_refuse_and_keep_what_ran() -> None:
    session = EpisodeSession(Choice(env_kwargs=THREE, seed=3), image=False)
    first = session.state()
    for _ in range(4):
        session.step()
    moved = session.state()
    assert moved.iteration == 4
    session.reset()
    again = session.state()
    assert again.iteration == 0 and np.array_equal(again.features_px, first.features_px)

    env, controller = session.env, session.controller
    with pytest.raises(ValueError, match="unknown controller"):
        session.set_controller("nope")
    with pytest.raises(ValueError, match="n_joint"):
        session.set_env(DEFAULT_ENV, {"n_joint": 3})
    with pytest.raises(ValueError, match="seed"):
        session.set_seed(-1)
    assert session.env is env and session.controller is controller
    assert session.choice == Choice(env_kwargs=THREE, seed=3)

    session.new_task()
    assert session.choice.seed == 4
    assert not np.array_equal(session.state().goal_px, first.goal_px)
    session.set_seed(3)
    session.set_controller("broyden")
    assert session.state().iteration == 0 and session.choice.controller == "broyden"
    assert np.array_equal(session.state().goal_px, first.goal_px)
    session.set_env(DEFAULT_ENV, {"n_joints": 2})
    assert session.state().q.shape == (2,)
    session.close()


def test_goal_from_the_current_pose() -> None:
    session = EpisodeSession(Choice(env_kwargs=THREE, seed=5), image=False)
    start = session.state()
    for _ in range(6):
        session.step()
    pose = session.state()
    session.goal_from_current()
    given = session.state()
    assert given.iteration == 0
    np.testing.assert_allclose(given.features_px, start.features_px, atol=1e-9)
    # The goal's features are those the arm showed at the pose (model features, no noise).
    np.testing.assert_allclose(given.goal_px, pose.features_px, atol=1e-6)
    session.set_goal(None)
    np.testing.assert_allclose(session.state().goal_px, start.goal_px, atol=1e-12)
    session.close()


def test_a_logged_episode_shows_what_the_live_one_showed(tmp_path) -> None:
    session, live = _played(Choice(env_kwargs=THREE, controller="pkm", seed=4), image=True)
    session.save(tmp_path)
    session.close()
    (record,) = replayable(tmp_path / EPISODES)
    logged = LoggedEpisode(json.loads(json.dumps(record)))
    shown = [logged.state()]
    while logged.step():
        shown.append(logged.state())
    assert not logged.step() and len(shown) == len(live)
    for a, b in zip(live, shown, strict=True):
        assert (a.iteration, a.done, a.success, a.failure) == (
            b.iteration,
            b.done,
            b.success,
            b.failure,
        )
        assert np.array_equal(a.features_px, b.features_px)
        assert np.array_equal(a.goal_px, b.goal_px)
        np.testing.assert_allclose(b.q, a.q, atol=1e-6)  # the log holds float32 joint readings
        assert b.rms_px == pytest.approx(a.rms_px, abs=1e-3)
        assert a.image.shape == b.image.shape == (480, 640, 3)
        differing = np.any(a.image != b.image, axis=2).mean()
        assert differing < 1e-4  # those readings pose the arm within a pixel's edge
        assert (a.estimated is None) == (b.estimated is None)
        if a.estimated is not None:
            assert np.array_equal(a.estimated, b.estimated)
            np.testing.assert_allclose(b.exact, a.exact, atol=1e-3)
    assert live[0].phase != "start" and shown[0].phase == "start"
    logged.reset()
    assert logged.state().iteration == 0
    logged.close()


def test_a_camera_record_is_drawn_on_a_canvas_and_files_without_logs_are_refused(
    tmp_path,
) -> None:
    session, _ = _played(Choice(env_kwargs=THREE, seed=4))
    record = session.record() | {"env": None}
    session.close()
    logged = LoggedEpisode(record)
    assert logged.model is None and logged.data is None
    image = logged.state().image
    assert image.shape == (480, 640, 3) and len(np.unique(image.reshape(-1, 3), axis=0)) > 2
    path = tmp_path / EPISODES
    path.write_text(json.dumps(record | {"steps": None}) + "\n")
    with pytest.raises(ValueError, match="no record with a step log"):
        replayable(path)
    with pytest.raises(ValueError, match="no episodes file"):
        replayable(tmp_path / "missing.jsonl")
