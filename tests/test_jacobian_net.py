"""Learned perceptual kinematics (controllers.jacobian_net, controllers.jacobian_training):
the logged moves are finite differences of the exact map, a small network fitted to them
is close to the simulator's exact Jacobian and servoes without privileged information, its
files load without running code and are refused when doctored, and its tasks come from a
stream no evaluation seed shares."""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("torch")

from pkm_gym import controllers  # noqa: E402
from pkm_gym.benchmarks.harness.suites import get_suite  # noqa: E402
from pkm_gym.controllers.jacobian_net import (  # noqa: E402
    DESCRIPTION_FILE,
    WEIGHTS_FILE,
    load_jacobian_net,
)
from pkm_gym.controllers.learning.jacobian.training import (  # noqa: E402
    JacobianConfig,
    collect_moves,
    exact_jacobians,
    relative_errors,
    teach_jacobian,
    training_seeds,
)
from pkm_gym.controllers.models.shipped_models import shipped_models  # noqa: E402
from pkm_gym.controllers.models.training_env import EVALUATION_SEEDS_FROM, task_seeds  # noqa: E402

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
KWARGS = {"n_joints": 3, "start_within_rad": 1.0}
#: A fit that takes seconds: 3 joints, 60k moves (measured: 7.7 % median error).
TINY = JacobianConfig(
    moves=60_000,
    arms=256,
    hidden=(64, 64),
    epochs=4,
    batch_size=256,
    learning_rate=3e-3,
    check_configurations=200,
)


@pytest.fixture(scope="module")
def taught(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("jacobian")
    record = teach_jacobian(ENV_ID, KWARGS, out, TINY, seed=0, progress=False)
    return out, record


def _vector(n_joints: int = 3) -> gym.vector.VectorEnv:
    return gym.make_vec(
        ENV_ID,
        num_envs=32,
        vectorization_mode="vector_entry_point",
        **{**KWARGS, "n_joints": n_joints, "terminate_on_success": False},
    )


@pytest.mark.parametrize("n_joints", [3, 6])
def test_logged_moves_are_finite_differences_of_the_exact_map(n_joints) -> None:
    """J(q_mid) dq from the simulator's exact Jacobian equals the logged ds to 0.01 px on
    average and 0.1 px at worst (the third-order rest of a 0.05 rad move): the logged
    angles and features belong together, and the jumps of autoresets are dropped (one
    kept would be off by hundreds of px)."""
    vector = _vector(n_joints)
    moves = collect_moves(vector, 32 * 450, training_seeds(7, 3), np.random.default_rng(0))
    assert len(moves.q0) == 32 * 450  # past two resets and a step limit
    env = vector.unwrapped
    full = np.tile(env.task.held_q, (len(moves.q0), 1))
    full[:, :n_joints] = (moves.q0 + moves.q1) / 2
    predicted = np.einsum("mij,mj->mi", exact_jacobians(vector, full), moves.q1 - moves.q0)
    residual = np.abs(predicted - (moves.s1 - moves.s0))[moves.seen]
    assert residual.mean() < 0.01 and residual.max() < 0.1
    assert np.abs(moves.s1 - moves.s0)[moves.seen].mean() > 1.0  # the moves are not tiny
    assert np.abs(moves.q1 - moves.q0).max() <= env.options.max_step + 1e-12


def test_the_learned_jacobian_is_close_to_the_exact_one(taught) -> None:
    """On tasks of single envs the trainer never drew (evaluation seeds), against the
    privileged Jacobian of the env: median relative error under 15 %."""
    out, record = taught
    net = load_jacobian_net(out)
    env = gym.make(ENV_ID, **KWARGS, privileged_info=True)
    errors = []
    for seed in range(EVALUATION_SEEDS_FROM, EVALUATION_SEEDS_FROM + 40):
        _, info = env.reset(seed=seed)
        q = info["privileged_q"][:3]
        errors.append(relative_errors(net(q)[None], info["privileged_jacobian"][None])[0])
    assert np.median(errors) < 0.15
    assert record["final_check"]["check_rel_median"] < 0.15


def test_it_servoes_and_holds_without_privileged_information(taught) -> None:
    """No privileged info in the env (an oracle would raise): most held-out tasks end
    within 5 px after 200 steps of holding, and the error at the end is where it settled."""
    out, _ = taught
    env = gym.make(ENV_ID, **KWARGS, terminate_on_success=False)
    controller = controllers.make(f"jacobian-net:{out}", env)
    assert not controller.privileged
    finals = []
    for seed in range(EVALUATION_SEEDS_FROM, EVALUATION_SEEDS_FROM + 10):
        obs, info = env.reset(seed=seed)
        controller.reset(obs, info)
        errors = []
        for _ in range(200):
            obs, _, terminated, truncated, info = env.step(controller.act(obs, info))
            errors.append(info["rms_px"])
            if terminated or truncated:
                break
        finals.append(errors[-1])
    assert np.mean(np.array(finals) <= 5.0) >= 0.7
    with pytest.raises(ValueError, match="privileged_info"):
        controllers.make("ibvs-exact", env).reset(*env.reset(seed=0))


def test_saved_weights_give_the_same_jacobian(taught) -> None:
    out, _ = taught
    first, second = load_jacobian_net(out), load_jacobian_net(out)
    q = np.random.default_rng(0).uniform(-1, 1, (50, 3))
    np.testing.assert_array_equal(first(q), second(q))
    copy = out.parent / "copy"
    first.save(copy)
    np.testing.assert_array_equal(load_jacobian_net(copy)(q), first(q))
    assert first(q).shape == (50, 8, 3) and first(q[0]).shape == (8, 3)


def test_the_trainer_records_what_it_did(taught) -> None:
    out, record = taught
    assert {p.name for p in out.iterdir()} == {
        DESCRIPTION_FILE,
        WEIGHTS_FILE,
        "training.json",
        "learning_curve.csv",
        "learning_curve.png",
        "checkpoint",  # the run's last checkpoint (test_jacobian_resume.py)
    }
    assert json.loads((out / "training.json").read_text()) == record
    assert record["env_steps"] == TINY.moves
    rows = (out / "learning_curve.csv").read_text().splitlines()
    assert len(rows) == 1 + TINY.epochs
    # A loss that falls: the first epoch's residual is above the last one's.
    assert float(rows[1].split(",")[2]) > float(rows[-1].split(",")[2])


def _doctor(folder: Path, change: str) -> None:
    description = json.loads((folder / DESCRIPTION_FILE).read_text())
    with np.load(folder / WEIGHTS_FILE) as loaded:
        arrays = dict(loaded)
    if change == "format":
        description["format"] = "something else"
    elif change == "huge layer":
        description["hidden"] = [40000, 40000]
    elif change == "float64":
        arrays["w0"] = arrays["w0"].astype(np.float64)
    elif change == "nan":
        arrays["w1"][0, 0] = np.nan
    elif change == "wrong shape":
        arrays["w0"] = arrays["w0"][:, :-1].copy()
    elif change == "extra array":
        arrays["payload"] = np.zeros(3, np.float32)
    elif change == "bounds":
        description["q_low_rad"] = description["q_high_rad"]
    elif change == "object array":
        arrays["w0"] = np.array([object()] * 3, dtype=object)
    if change == "compressed":
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        (folder / WEIGHTS_FILE).write_bytes(buffer.getvalue())
    elif change == "object array":
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)  # pickles the object array
        (folder / WEIGHTS_FILE).write_bytes(buffer.getvalue())
    else:
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        (folder / WEIGHTS_FILE).write_bytes(buffer.getvalue())
    (folder / DESCRIPTION_FILE).write_text(json.dumps(description))


@pytest.mark.parametrize(
    "change",
    [
        "format",
        "huge layer",
        "float64",
        "nan",
        "wrong shape",
        "extra array",
        "bounds",
        "compressed",
        "object array",
    ],
)
def test_doctored_files_are_refused(taught, tmp_path, change) -> None:
    out, _ = taught
    folder = tmp_path / "doctored"
    shutil.copytree(out, folder)
    _doctor(folder, change)
    env = gym.make(ENV_ID, **KWARGS)
    with pytest.raises(ValueError):
        controllers.make(f"jacobian-net:{folder}", env)


def test_it_runs_only_on_the_env_it_was_taught_on(taught, tmp_path) -> None:
    out, _ = taught
    with pytest.raises(ValueError, match="n_joints"):
        controllers.make(f"jacobian-net:{out}", gym.make(ENV_ID, n_joints=6))
    with pytest.raises(ValueError, match="trained on"):
        controllers.make(f"jacobian-net:{out}", gym.make("pkm_gym/Js10EyeToHand-v0", **KWARGS))
    with pytest.raises(ValueError, match="no shipped model"):
        controllers.make("jacobian-net:no_such_model", gym.make(ENV_ID, **KWARGS))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no learned Jacobian"):
        controllers.make(f"jacobian-net:{empty}", gym.make(ENV_ID, **KWARGS))
    with pytest.raises(ValueError, match="unknown parameters"):
        controllers.make(f"jacobian-net:{out}", gym.make(ENV_ID, **KWARGS), law="gradient")


def test_no_training_task_stream_meets_an_evaluation_seed() -> None:
    """Every shipped model's training record names the seeds its tasks came from; none is
    a seed of the held-out suite, nor in the evaluation range."""
    heldout = {seed for suite in get_suite("heldout") for seed in suite.seeds}
    assert heldout and min(heldout) >= EVALUATION_SEEDS_FROM
    models = {**shipped_models("sb3"), **shipped_models("jacobian")}
    assert len(models) >= 9
    for name, folder in models.items():
        record = json.loads((folder / "training.json").read_text())
        seeds = task_seeds(record)
        assert seeds, name
        assert not seeds & heldout, name
        small = {s for s in seeds if s < 2**32}
        assert all(s < EVALUATION_SEEDS_FROM for s in small), name


def test_training_seeds_are_a_stream_of_their_own() -> None:
    seeds = training_seeds(0, 1000)
    assert len(set(seeds)) == 1000 and min(seeds) >= 2**32
    assert training_seeds(0, 10) == seeds[:10] and training_seeds(1, 10) != seeds[:10]


def test_a_zip_bomb_is_not_read(taught, tmp_path) -> None:
    """A weights member that claims more bytes than its shape needs is refused from the
    archive's directory, before anything is decompressed."""
    out, _ = taught
    folder = tmp_path / "bomb"
    shutil.copytree(out, folder)
    with zipfile.ZipFile(folder / WEIGHTS_FILE) as archive:
        names = archive.namelist()
    with np.load(out / WEIGHTS_FILE) as loaded:
        arrays = dict(loaded)
    with zipfile.ZipFile(folder / WEIGHTS_FILE, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in names:
            key = name.removesuffix(".npy")
            data = io.BytesIO()
            np.save(data, arrays[key])
            payload = data.getvalue() + (b"\0" * 50_000_000 if key == "w0" else b"")
            archive.writestr(name, payload)
    with pytest.raises(ValueError, match="uncompressed"):
        load_jacobian_net(folder)


def test_a_second_training_run_into_a_running_ones_folder_is_refused(tmp_path, capsys) -> None:
    """A training run writes its files only at the end, so it holds a lock on its folder
    while it runs: a second run into it is refused in one line, --force or not."""
    from pkm_gym.benchmarks.harness.run_folder import run_lock
    from pkm_gym.cli import main
    from pkm_gym.cli.train.shared import TRAIN_LOCK

    out = tmp_path / "run"
    argv = ["train", "--algo", "jacobian", "--env", ENV_ID, "--env-kwargs", json.dumps(KWARGS)]
    argv += ["--steps", "1000", "--out", str(out), "--quiet"]
    with run_lock(out, TRAIN_LOCK, "pkm-gym train"):  # a run in progress
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2 and "is not empty" in capsys.readouterr().err
        with pytest.raises(SystemExit) as exit_info:
            main([*argv, "--force"])
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and len(err.strip().splitlines()) == 1, err
        assert "is being written by another pkm-gym train (pid" in err
    assert not out.exists()  # the lock's folder, left empty, is removed with the lock
