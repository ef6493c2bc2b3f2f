"""pkm-gym dataset: a controller's episodes as a Minari dataset, checked step for step
against the bench's own records of the same seeds (benchmarks.jobs.JobRunner), its
observations against the env's encoding of the records' measurements and its rewards
against the env's goal-conditioned reward; stops keep every finished episode; behaviour
cloning trains from it (controllers.offline)."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

minari = pytest.importorskip(
    "minari", reason="the offline extra is not installed: pip install -e '.[offline]'"
)

from pkm_gym.benchmarks.harness.jobs import JobRunner  # noqa: E402
from pkm_gym.benchmarks.harness.step_log import logged_measurements  # noqa: E402
from pkm_gym.benchmarks.harness.suites import Suite  # noqa: E402
from pkm_gym.benchmarks.learning import dataset as dataset_module  # noqa: E402
from pkm_gym.cli import main  # noqa: E402
from pkm_gym.envs.observation_codec import observation_from  # noqa: E402

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
KWARGS = {"n_joints": 3, "start_within_rad": 1.0, "terminate_on_success": False}
EPISODE_STEPS = 40
SEEDS = (3, 4, 5)
NAME = "pkm_gym/test-puma560-3j/pkm-v0"
SUITE = Suite(ENV_ID, {**KWARGS, "max_episode_steps": EPISODE_STEPS}, SEEDS, controllers=("pkm",))


def _cli(*args: str) -> list[str]:
    kwargs = json.dumps(SUITE.env_kwargs)
    seeds = f"{SEEDS[0]}-{SEEDS[-1]}"
    return ["dataset", "--env", ENV_ID, "--env-kwargs", kwargs, "--seeds", seeds, *args]


@pytest.fixture
def root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Minari's datasets root, in the test's folder."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    return tmp_path / "datasets"


@pytest.fixture(scope="module")
def records() -> list[dict]:
    """The bench's records of the suite's seeds, by its own job runner."""
    runner = JobRunner([SUITE])
    try:
        return [runner((SUITE.name, "pkm", seed)) for seed in SEEDS]
    finally:
        runner.close()


def _servo_steps(records: list[dict]) -> int:
    return sum(phase == "servo" for record in records for phase in record["phases"])


def test_the_dataset_holds_the_bench_records_episodes_step_for_step(
    root: Path, records: list[dict], capsys: pytest.CaptureFixture
) -> None:
    assert main([*_cli("--out", NAME, "--quiet")]) == 0
    assert f"MINARI_DATASETS_PATH={root}" in capsys.readouterr().out
    data = minari.load_dataset(NAME)
    env = gym.make(ENV_ID, **KWARGS)
    assert data.total_episodes == len(SEEDS)
    assert data.observation_space == env.observation_space
    assert data.action_space == env.action_space
    assert data.recover_environment().spec.id == ENV_ID
    metadata = list(data.storage.get_episode_metadata(range(len(SEEDS))))
    for episode, meta, record in zip(data.iterate_episodes(), metadata, records, strict=True):
        assert meta["seed"] == record["seed"]
        spec, measurements, actions = logged_measurements(record["steps"])
        assert len(episode) == record["iterations"] == EPISODE_STEPS
        np.testing.assert_array_equal(episode.actions, actions)
        for t, measurement in enumerate(measurements):
            for key, value in observation_from(spec, measurement).items():
                np.testing.assert_array_equal(episode.observations[key][t], value)
        np.testing.assert_array_equal(episode.infos["rms_px"], record["errors_px"])
        assert episode.infos["rms_px"][-1] == record["final_px"] == meta["final_px"]
        phases = episode.infos["controller_phase"].astype(str)
        assert list(phases) == [*record["phases"], ""]
        # The env's goal-conditioned reward of each step's observation, from the record.
        after = [observation_from(spec, m) for m in measurements[1:]]
        expected = env.unwrapped.compute_reward(
            np.stack([o["achieved_goal"] for o in after]),
            np.stack([o["desired_goal"] for o in after]),
            {},
        )
        np.testing.assert_allclose(episode.rewards, expected, rtol=1e-6)
        assert not episode.terminations.any()
        assert list(episode.truncations) == [False] * (EPISODE_STEPS - 1) + [True]


@pytest.mark.slow
def test_an_existing_dataset_is_refused_unless_forced_and_bad_input_is_one_line(
    root: Path, capsys: pytest.CaptureFixture
) -> None:
    assert main([*_cli("--out", NAME, "--quiet")]) == 0
    for args, message in (
        (_cli("--out", NAME), "holds a dataset: give a new name, --resume"),
        (_cli("--out", "no-version"), "is not a Minari dataset id"),
        (_cli("--out", NAME, "--controller", "nope", "--force"), "unknown controller 'nope'"),
        (["dataset", "--suite", "nope", "--out", NAME], "unknown suite 'nope'"),
        (["dataset", "--suite", "heldout", "--out", NAME], "pick one with --suite-name"),
        (["train", "--algo", "dagger", "--dataset", NAME, "--out", "x"], "--algo bc"),
    ):
        capsys.readouterr()
        with pytest.raises(SystemExit) as stop:
            main(args)
        error = capsys.readouterr().err
        assert stop.value.code == 2 and message in error and error.count("\n") == 1, error
    assert minari.load_dataset(NAME).total_episodes == len(SEEDS)  # the refusals kept it
    assert main([*_cli("--out", NAME, "--force", "--quiet", "--controller", "ibvs-exact")]) == 0
    assert minari.load_dataset(NAME).spec.total_episodes == len(SEEDS)
    assert minari.load_dataset(NAME).storage.metadata["algorithm_name"] == "ibvs-exact"


def _stop_while(monkeypatch: pytest.MonkeyPatch, where: str, episode: int) -> None:
    """SIGINT to this process while episode ``episode`` (from 0) is written (``where`` =
    "writing") or runs its 5th step ("running")."""
    counts = {"writes": 0, "steps": 0}
    update = dataset_module.EpisodeRecorder.buffer
    step = dataset_module.EpisodeRecorder.step

    def buffer(self, *args):  # called inside the write, before the file is touched
        if where == "writing" and counts["writes"] == episode:
            os.kill(os.getpid(), signal.SIGINT)
        counts["writes"] += 1
        return update(self, *args)

    def stepping(self, action):
        counts["steps"] += 1
        if where == "running" and counts["steps"] == episode * EPISODE_STEPS + 5:
            os.kill(os.getpid(), signal.SIGINT)
        return step(self, action)

    monkeypatch.setattr(dataset_module.EpisodeRecorder, "buffer", buffer)
    monkeypatch.setattr(dataset_module.EpisodeRecorder, "step", stepping)


@pytest.mark.parametrize(("where", "kept"), [("writing", 2), ("running", 1)])
def test_a_stop_keeps_every_finished_episode_and_resume_finishes_the_same_dataset(
    root: Path, records: list[dict], monkeypatch: pytest.MonkeyPatch, where: str, kept: int
) -> None:
    with monkeypatch.context() as patch:
        _stop_while(patch, where, episode=1)
        result = dataset_module.write_dataset(SUITE, "pkm", NAME, progress=False)
    # Stopped while writing episode 1: it is written whole, then the run stops; stopped
    # while episode 1 runs: it is dropped.
    assert result.stopped_by == signal.SIGINT and result.written == kept
    assert minari.load_dataset(NAME).total_episodes == kept
    resumed = dataset_module.write_dataset(SUITE, "pkm", NAME, resume=True, progress=False)
    assert (resumed.recovered, resumed.written, resumed.stopped_by) == (kept, 3 - kept, None)
    data = minari.load_dataset(NAME)
    seeds = [meta["seed"] for meta in data.storage.get_episode_metadata(range(3))]
    assert seeds == list(SEEDS)
    for episode, record in zip(data.iterate_episodes(), records, strict=True):
        np.testing.assert_array_equal(episode.infos["rms_px"], record["errors_px"])


@pytest.mark.slow
def test_behaviour_cloning_trains_from_the_dataset(root: Path, records: list[dict]) -> None:
    from pkm_gym import controllers
    from pkm_gym.controllers.learning.imitation import DaggerConfig
    from pkm_gym.controllers.learning.offline import clone_dataset, labelled_pairs, open_dataset

    dataset_module.write_dataset(SUITE, "pkm", NAME, progress=False)
    out = root.parent / "bc"
    config = DaggerConfig(gradient_steps=300)
    record = clone_dataset(NAME, out, minibatches=300, config=config, seed=0)
    # Only the expert's servo steps are labelled, as DAgger's collection labels them.
    assert record["labelled_states"] == _servo_steps(records)
    assert record["dataset"]["episodes"] == len(SEEDS)
    assert set(SEEDS) <= set(record["task_seeds"])
    assert json.loads((out / "training.json").read_text())["env_kwargs"]["error_obs"] is True
    env = gym.make(ENV_ID, **KWARGS)
    student = controllers.make(f"sb3:{out}", env)
    scale = gym.make(ENV_ID, **KWARGS, error_obs=True).unwrapped.reward_fn.scale
    observations, labels, _, _ = labelled_pairs(open_dataset(NAME), scale)
    fitted = np.mean((student.act_batch(observations) - labels) ** 2)
    assert fitted < 0.25 * np.mean(labels**2)  # far closer to the labels than standing still


def test_a_dataset_of_evaluation_tasks_is_refused_for_training(root: Path) -> None:
    from pkm_gym.controllers.learning.offline import clone_dataset

    held_out = Suite(ENV_ID, SUITE.env_kwargs, (1_000_000,), controllers=("pkm",))
    dataset_module.write_dataset(held_out, "pkm", NAME, progress=False)
    with pytest.raises(ValueError, match="evaluation stream"):
        clone_dataset(NAME, root.parent / "bc", minibatches=1)
