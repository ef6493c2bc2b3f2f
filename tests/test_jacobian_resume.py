"""A learned-Jacobian fit stopped by a signal at an epoch boundary and resumed from its
checkpoint ends where an unbroken fit of the same options ends: the same learning curve
(but its seconds), the same network, Adam state and generators, bit for bit, on moves
collected again that equal the first collection bit for bit. Resuming unpickles nothing;
a complete run, a checkpoint of another trainer and a checkpoint whose moves differ from
those collected again are refused in one line."""

from __future__ import annotations

import csv
import json
import os
import signal
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("torch")

from resume_guards import no_unpickling, sigint_at_call  # noqa: E402

from pkm_gym import cli  # noqa: E402
from pkm_gym.controllers.jacobian_net import WEIGHTS_FILE  # noqa: E402
from pkm_gym.controllers.learning.jacobian import fit as jacobian_fit  # noqa: E402
from pkm_gym.controllers.learning.jacobian import training as jacobian_training  # noqa: E402
from pkm_gym.controllers.learning.jacobian.training import (  # noqa: E402
    JacobianConfig,
    collect_moves,
    resume_jacobian,
    teach_jacobian,
    training_seeds,
)
from pkm_gym.controllers.learning.state.checkpoints import (  # noqa: E402
    read_checkpoint,
    read_record,
    write_checkpoint,
)

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
KWARGS = {"n_joints": 3, "start_within_rad": 1.0}
#: Three epochs of a small fit.
CONFIG = JacobianConfig(
    moves=20_000,
    arms=128,
    hidden=(32, 32),
    epochs=3,
    batch_size=256,
    learning_rate=3e-3,
    check_configurations=100,
)


def _run(folder: Path) -> dict:
    return teach_jacobian(ENV_ID, KWARGS, folder, CONFIG, seed=5, command="test", progress=False)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """An unbroken fit, and one stopped by SIGINT in its first epoch then resumed."""
    folder = tmp_path_factory.mktemp("jacobian")
    _run(folder / "unbroken")
    with pytest.MonkeyPatch.context() as stop:
        # SIGINT at the end of epoch 1, in its check of the learned Jacobian
        sigint_at_call(stop, jacobian_fit, "relative_errors", call=1)
        stopped = _run(folder / "broken")
    assert stopped["stopped_by_signal"] == "SIGINT" and stopped["epochs_done"] == 1
    assert read_record(folder / "broken")["state"]["epochs_done"] == 1
    with pytest.MonkeyPatch.context() as guard:
        no_unpickling(guard)
        resume_jacobian(folder / "broken", command="test", progress=False)
    return {"unbroken": folder / "unbroken", "resumed": folder / "broken"}


def _curve(folder: Path) -> list[dict[str, str]]:
    """The learning curve without its seconds (wall time differs between runs)."""
    with (folder / "learning_curve.csv").open() as file:
        return [{k: v for k, v in row.items() if k != "seconds"} for row in csv.DictReader(file)]


def test_a_resumed_fit_ends_as_an_unbroken_one(runs) -> None:
    unbroken, resumed = runs["unbroken"], runs["resumed"]
    assert _curve(unbroken) == _curve(resumed)
    assert [row["epoch"] for row in _curve(resumed)] == ["1", "2", "3"]
    weights = [np.load(folder / WEIGHTS_FILE, allow_pickle=False) for folder in runs.values()]
    assert sorted(weights[0].files) == sorted(weights[1].files)
    for name in weights[0].files:
        assert np.array_equal(weights[0][name], weights[1][name]), name
    records = [json.loads((folder / "training.json").read_text()) for folder in runs.values()]
    first, second = records
    assert {k: v for k, v in first["final_check"].items() if k != "seconds"} == {
        k: v for k, v in second["final_check"].items() if k != "seconds"
    }
    assert first["task_seeds"] == second["task_seeds"] and second["stopped_by_signal"] is None
    assert [s["epochs_at_end"] for s in second["sessions"]] == [1, 3]


def test_the_final_checkpoints_hold_the_same_fit(runs) -> None:
    """Network, Adam's moments and settings, schedule and generators: bit for bit."""
    first, second = (read_checkpoint(folder) for folder in runs.values())
    assert first.arrays.keys() == second.arrays.keys()
    assert any(key.startswith("adam/") for key in first.arrays)
    for key, value in first.arrays.items():
        assert np.array_equal(second.arrays[key], value), key
    states = [{k: v for k, v in c.record["state"].items() if k != "fit_s"} for c in (first, second)]
    for state in states:
        state["rows"] = [row[:1] + row[2:] for row in state["rows"]]
    assert states[0] == states[1]


def test_moves_collected_again_equal_the_first_collection() -> None:
    """What resuming relies on instead of storing the moves: the same seeds and action
    generator give the same moves bit for bit, from a fresh env."""
    moves = []
    for _ in range(2):
        vector = gym.make_vec(
            ENV_ID,
            num_envs=16,
            vectorization_mode="vector_entry_point",
            **{**KWARGS, "terminate_on_success": False},
        )
        rng = np.random.default_rng(np.random.SeedSequence([jacobian_training.TRAINING_KEY, 5, 1]))
        moves.append(collect_moves(vector, 16 * 250, training_seeds(5, 2), rng))
        vector.close()
    for name in ("q0", "q1", "s0", "s1", "seen"):
        assert np.array_equal(getattr(moves[0], name), getattr(moves[1], name)), name


def test_resume_refuses_what_it_cannot_continue(runs, tmp_path) -> None:
    with pytest.raises(ValueError, match="is complete: 3 epochs of 3"):
        resume_jacobian(runs["unbroken"], progress=False)
    with pytest.raises(ValueError, match="holds no checkpoint"):
        resume_jacobian(tmp_path, progress=False)
    checkpoint = read_checkpoint(runs["unbroken"])
    record = {key: v for key, v in checkpoint.record.items() if key not in ("format", "files")}
    state = {**record["state"], "epochs_done": 1, "rows": record["state"]["rows"][:1]}
    write_checkpoint(tmp_path / "dagger", {**record, "trainer": "imitation"}, {}, 1)
    with pytest.raises(ValueError, match="of 'imitation', not of a Jacobian run"):
        resume_jacobian(tmp_path / "dagger", progress=False)
    other = {**state, "data_sha256": "0" * 64}
    write_checkpoint(tmp_path / "other", {**record, "state": other}, checkpoint.arrays, 1)
    with pytest.raises(ValueError, match="moves collected again differ"):
        resume_jacobian(tmp_path / "other", progress=False)


def test_sigterm_stops_the_cli_at_an_epoch_and_resume_finishes(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    argv = ["train", "--algo", "jacobian", "--env", ENV_ID, "--env-kwargs", json.dumps(KWARGS)]
    argv += ["--steps", "5000", "--num-envs", "64", "--out", str(out), "--quiet"]
    errors, calls = jacobian_fit.relative_errors, []

    def terminated(*args, **kwargs):  # SIGTERM in the second epoch
        calls.append(None)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        return errors(*args, **kwargs)

    with monkeypatch.context() as stop:
        stop.setattr(jacobian_fit, "relative_errors", terminated)
        assert cli.main(argv) == 128 + signal.SIGTERM
    captured = capsys.readouterr()
    resume = f"resume with: pkm-gym train --resume {out}"
    assert f"stopped by SIGTERM after 2 epochs, checkpointed; {resume}" in captured.err
    assert json.loads(captured.out)["epochs_done"] == 2 == read_record(out)["state"]["epochs_done"]
    with pytest.raises(SystemExit) as refused:
        cli.main(["train", "--resume", str(out), "--steps", "6000"])
    assert refused.value.code == 2 and "fitted to its 5000 moves" in capsys.readouterr().err
    assert cli.main(["train", "--resume", str(out), "--quiet"]) == 0
    epochs = JacobianConfig.epochs
    assert json.loads(capsys.readouterr().out)["epochs_done"] == epochs
    record = json.loads((out / "training.json").read_text())
    assert [s["epochs_at_end"] for s in record["sessions"]] == [2, epochs]
    assert record["stopped_by_signal"] is None
