"""A training run stopped by a signal and resumed from its checkpoint ends where an
unbroken run of the same options ends: the same env steps, learning curve, weights,
normaliser and actions (PPO and SAC with HER, one env or native vector arms; sbx's SAC
and CrossQ, whose batch statistics the checkpoint holds too, on vector arms; TQC's
state is of the same train states). Resuming
unpickles nothing; a folder without a checkpoint, a checkpoint that fails its sha256, a
complete run and options that contradict the checkpoint are refused in one line."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from resume_guards import no_unpickling  # noqa: E402
from safetensors.numpy import load_file  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

from pkm_gym import cli, controllers  # noqa: E402
from pkm_gym.cli.train.shared import CHECKPOINT_EVERY  # noqa: E402
from pkm_gym.controllers.learning.state.checkpoints import (  # noqa: E402
    CHECKPOINT_DIR,
    DEFAULT_EVERY,
    MANIFEST,
    read_record,
)
from pkm_gym.controllers.learning.training import resume, train  # noqa: E402
from pkm_gym.controllers.models.policy_files import NORMALIZER_FILE, WEIGHTS_FILE  # noqa: E402

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
ENV_KWARGS = {"n_joints": 3, "max_episode_steps": 50}
#: (algo, arms, env steps, test-only hyperparameters): SAC learns after an episode of
#: every arm; PPO rolls out 64 steps an arm, so the budget ends on a rollout boundary.
RUNS = {
    "ppo-1": ("ppo", 1, 384, {"n_steps": 128}),
    "sac-1": ("sac", 1, 300, {"learning_starts": 100}),
    "ppo-4": ("ppo", 4, 768, {"n_steps": 64, "batch_size": 64}),
    "sac-4": ("sac", 4, 600, {"learning_starts": 240}),
    "sbx-sac-4": ("sbx-sac", 4, 600, {"learning_starts": 200}),
    "sbx-crossq-4": ("sbx-crossq", 4, 600, {"learning_starts": 200}),
}
EVERY = 100  # env steps between checkpoints in these runs
STOP_AT = 150  # the interrupted runs get SIGINT at the first step at or after this
#: sbx's runs are stopped once their networks have learned (their JAX state, which a
#: fresh model of the same seed would not have, is then what the resume must restore).
SBX_STOP_AT = 400


class _Interrupt(BaseCallback):
    """Sends this process SIGINT at the first step at or after ``at`` env steps."""

    def __init__(self, at: int) -> None:
        super().__init__()
        self.at, self.sent = at, False

    def _on_step(self) -> bool:
        if not self.sent and self.num_timesteps >= self.at:
            self.sent = True
            os.kill(os.getpid(), signal.SIGINT)
        return True


def _run(name, folder, **kwargs):
    algo, arms, steps, overrides = RUNS[name]
    return train(
        algo,
        ENV_ID,
        ENV_KWARGS,
        steps,
        folder,
        seed=3,
        progress=False,
        overrides=overrides,
        num_envs=arms,
        checkpoint_every=EVERY,
        **kwargs,
    )


def _actions(folder) -> np.ndarray:
    """The policy's deterministic actions on the first observations of three tasks."""
    env = gym.make(ENV_ID, n_joints=3)
    controller = controllers.make(f"sb3:{folder}", env)
    actions = []
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        controller.reset(obs, info)
        actions.append(controller.act(obs, info))
    env.close()
    return np.array(actions)


@pytest.mark.parametrize(
    "name",
    [name if "-1" in name else pytest.param(name, marks=pytest.mark.slow) for name in sorted(RUNS)],
)
def test_a_resumed_run_ends_as_an_unbroken_one(name, tmp_path, monkeypatch) -> None:
    algo, arms, steps, _ = RUNS[name]
    if algo.startswith("sbx-"):
        pytest.importorskip("sbx")
    unbroken = _run(name, tmp_path / "unbroken")
    stop_at = SBX_STOP_AT if algo.startswith("sbx-") else STOP_AT
    stopped = _run(name, tmp_path / "broken", callbacks=[_Interrupt(stop_at)])
    assert stopped.stopped_by == signal.SIGINT
    assert stop_at <= stopped.steps_done < unbroken.steps_done
    assert read_record(tmp_path / "broken")["steps_done"] == stopped.steps_done
    with monkeypatch.context() as patch:
        no_unpickling(patch)
        resumed = resume(tmp_path / "broken", progress=False, checkpoint_every=EVERY)
    assert resumed.stopped_by is None
    assert resumed.steps_done == unbroken.steps_done >= steps
    assert resumed.episodes == unbroken.episodes > 0
    with unbroken.learning_curve_csv.open() as a, resumed.learning_curve_csv.open() as b:
        assert list(csv.reader(a)) == list(csv.reader(b))
    for file in (WEIGHTS_FILE, NORMALIZER_FILE):
        assert (tmp_path / "unbroken" / file).exists()
    weights = load_file(tmp_path / "unbroken" / WEIGHTS_FILE)
    again = load_file(tmp_path / "broken" / WEIGHTS_FILE)
    assert weights.keys() == again.keys()
    for key, value in weights.items():
        np.testing.assert_allclose(again[key], value, rtol=0, atol=1e-6, err_msg=key)
    statistics = [json.loads((r.folder / NORMALIZER_FILE).read_text()) for r in (unbroken, resumed)]
    assert statistics[0] == statistics[1]
    np.testing.assert_allclose(
        _actions(tmp_path / "broken"), _actions(tmp_path / "unbroken"), rtol=0, atol=1e-6
    )
    record = json.loads(resumed.metadata.read_text())
    assert [s["steps_at_end"] for s in record["sessions"]] == [
        stopped.steps_done,
        resumed.steps_done,
    ]
    assert record["stopped_by_signal"] is None


def test_the_checkpoint_folder_holds_one_committed_checkpoint(tmp_path) -> None:
    result = _run("ppo-1", tmp_path)
    files = sorted(path.name for path in (tmp_path / CHECKPOINT_DIR).iterdir())
    assert files == [MANIFEST, f"state-{result.steps_done:012d}.safetensors"]
    record = read_record(tmp_path)
    assert record["steps_done"] == result.steps_done
    assert record["run"]["algo"] == "ppo" and record["run"]["seed"] == 3


def test_resume_refuses_what_it_cannot_continue(tmp_path) -> None:
    with pytest.raises(ValueError, match="holds no checkpoint"):
        resume(tmp_path)
    _run("ppo-1", tmp_path / "run")
    with pytest.raises(ValueError, match="give --steps above that"):
        resume(tmp_path / "run")
    state = next((tmp_path / "run" / CHECKPOINT_DIR).glob("state-*"))
    data = bytearray(state.read_bytes())
    data[-1] ^= 1
    state.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="does not match the sha256"):
        resume(tmp_path / "run", steps=10_000)


def _cli_error(argv, capsys) -> str:
    with pytest.raises(SystemExit) as stopped:
        cli.main(argv)
    assert stopped.value.code == 2
    return capsys.readouterr().err


def test_the_cli_refuses_options_that_contradict_the_checkpoint(tmp_path, capsys) -> None:
    _run("sac-1", tmp_path / "run")
    folder = str(tmp_path / "run")
    cases = [
        (["--algo", "ppo"], "--algo ppo: the run in"),
        (["--env-kwargs", '{"n_joints": 6}'], "has {'n_joints': 3"),
        (["--seed", "4"], "--seed 4: the run in"),
        (["--num-envs", "2"], "--num-envs 2"),
        (["--out", str(tmp_path / "other")], "leave out --out"),
        (["--force"], "leave out --force"),
        (["--hp", '{"batch_size": 64}'], "leave out --hp, --utd and --expert"),
        (["--utd", "2"], "leave out --hp, --utd and --expert"),
        (["--expert", "ibvs-exact"], "leave out --hp, --utd and --expert"),
    ]
    for extra, words in cases:
        assert words in _cli_error(["train", "--resume", folder, "--quiet", *extra], capsys)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "holds no checkpoint" in _cli_error(["train", "--resume", str(empty)], capsys)
    error = _cli_error(["train", "--algo", "sac", "--steps", "10"], capsys)
    assert "the following arguments are required: --env, --out (or --resume DIR)" in error
    again = ["train", "--algo", "sac", "--env", ENV_ID, "--steps", "10", "--out", folder]
    assert f"--resume {folder} to finish its run" in _cli_error(again, capsys)


def test_the_cli_default_is_the_trainers() -> None:
    assert CHECKPOINT_EVERY == DEFAULT_EVERY


def test_sigterm_stops_the_cli_at_a_checkpoint_and_resume_finishes(tmp_path) -> None:
    out = tmp_path / "run"
    command = [sys.executable, "-m", "pkm_gym.cli", "train", "--algo", "ppo", "--env", ENV_ID]
    command += ["--env-kwargs", json.dumps(ENV_KWARGS), "--quiet", "--out", str(out)]
    process = subprocess.Popen([*command, "--steps", "100000"], stderr=subprocess.PIPE, text=True)
    manifest = out / CHECKPOINT_DIR / MANIFEST
    while not manifest.exists() and process.poll() is None:  # the checkpoint at step 0
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 128 + signal.SIGTERM, stderr
    assert f"resume with: pkm-gym train --resume {out}" in stderr
    stopped = read_record(out)["steps_done"]
    assert 0 < stopped < 100_000 and stopped % 512 == 0  # a rollout boundary
    steps = str(stopped + 512)
    again = [sys.executable, "-m", "pkm_gym.cli", "train", "--resume", str(out), "--steps", steps]
    finished = subprocess.run([*again, "--quiet"], capture_output=True, text=True, timeout=300)
    assert finished.returncode == 0, finished.stderr
    record = json.loads((out / "training.json").read_text())
    assert record["steps_done"] == stopped + 512 and len(record["sessions"]) == 2
    assert record["stopped_by_signal"] is None


def test_the_vector_envs_state_holds_the_tasks_drawn_ahead() -> None:
    """Autoresets take tasks drawn ahead in bulk (pkm_gym.tasks.task_bank): a vector env put in
    the state of another mid-run starts the same next episodes."""
    from pkm_gym.envs.vector.sb3_vector import make_sb3_vector_env

    kwargs = {"n_joints": 3, "max_episode_steps": 5}
    first = make_sb3_vector_env(ENV_ID, 4, **kwargs)
    first.seed(1)
    first.reset()
    actions = np.zeros((4, 3))
    for _ in range(7):  # past every arm's first autoreset
        first.step(actions)
    assert len(first.vector._bank) > 0
    record, arrays = first.state()
    second = make_sb3_vector_env(ENV_ID, 4, **kwargs)
    second.reset()
    second.set_state(json.loads(json.dumps(record)), arrays)
    for _ in range(12):  # two more autoresets
        ours, theirs = first.step(actions)[0], second.step(actions)[0]
        for key, value in ours.items():
            np.testing.assert_array_equal(theirs[key], value, err_msg=key)
