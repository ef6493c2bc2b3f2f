"""A DAgger run stopped by a signal at an iteration boundary and resumed from its
checkpoint ends where an unbroken run of the same options ends: the same learning curve
(evaluations included), the same labelled data and the same student weights, bit for
bit. Resuming unpickles nothing; a complete run, a checkpoint of another trainer and
data that do not fit the run are refused in one line."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from resume_guards import no_unpickling, sigint_at_call  # noqa: E402
from safetensors.numpy import load_file  # noqa: E402

from pkm_gym import cli  # noqa: E402
from pkm_gym.controllers.learning import imitation  # noqa: E402
from pkm_gym.controllers.learning.imitation import DaggerConfig, imitate, resume_imitation  # noqa: E402
from pkm_gym.controllers.learning.state.checkpoints import (  # noqa: E402
    CHECKPOINT_DIR,
    read_checkpoint,
    read_record,
    write_checkpoint,
)
from pkm_gym.controllers.models.policy_files import WEIGHTS_FILE  # noqa: E402

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
KWARGS = {"n_joints": 3, "start_within_rad": 1.0, "error_obs": True}
#: Three iterations of a small run; the student is refitted and scored after each.
CONFIG = DaggerConfig(
    iterations=3, arms=4, horizon=25, gradient_steps=20, batch_size=32, net_arch=(32, 32)
)


def _shrink_evaluation(monkeypatch) -> None:
    """Each iteration's evaluation on 6 tasks of 40 steps instead of 100 of 200."""
    monkeypatch.setattr(imitation, "EVAL_TASKS", 6)
    monkeypatch.setattr(imitation, "MAX_EPISODE_STEPS", 40)


@pytest.fixture(autouse=True)
def _small_evaluation(monkeypatch) -> None:
    _shrink_evaluation(monkeypatch)


def _run(folder: Path, **kwargs) -> dict:
    return imitate(ENV_ID, KWARGS, folder, CONFIG, seed=2, command="test", **kwargs)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """An unbroken run, and one stopped by SIGINT in its second refit then resumed."""
    with pytest.MonkeyPatch.context() as patch:
        _shrink_evaluation(patch)
        folder = tmp_path_factory.mktemp("dagger")
        _run(folder / "unbroken")
        with pytest.MonkeyPatch.context() as stop:
            sigint_at_call(stop, imitation, "fit", call=2)
            stopped = _run(folder / "broken")
        assert stopped["stopped_by_signal"] == "SIGINT"
        assert stopped["iterations_done"] == 2  # the iteration under way was finished
        assert read_record(folder / "broken")["state"]["iterations_done"] == 2
        with pytest.MonkeyPatch.context() as guard:
            no_unpickling(guard)
            resume_imitation(folder / "broken", command="test")
    return {"unbroken": folder / "unbroken", "resumed": folder / "broken"}


def test_a_resumed_run_ends_as_an_unbroken_one(runs) -> None:
    unbroken, resumed = runs["unbroken"], runs["resumed"]
    curve = [(folder / "learning_curve.csv").read_text() for folder in (unbroken, resumed)]
    assert curve[0] == curve[1] and len(curve[0].splitlines()) == 1 + CONFIG.iterations
    weights, again = (load_file(folder / WEIGHTS_FILE) for folder in (unbroken, resumed))
    assert weights.keys() == again.keys()
    for key, value in weights.items():
        assert np.array_equal(again[key], value), key
    records = [json.loads((folder / "training.json").read_text()) for folder in runs.values()]
    for key in ("env_steps", "labelled_states", "iterations_done", "final_eval", "config"):
        assert records[0][key] == records[1][key], key
    assert records[1]["stopped_by_signal"] is None
    assert [s["iterations_at_end"] for s in records[1]["sessions"]] == [2, 3]
    assert [s["iterations_at_end"] for s in records[0]["sessions"]] == [3]


def test_the_final_checkpoints_hold_the_same_data_and_generators(runs) -> None:
    """Everything the run would go on from: labelled data, student, generators."""
    first, second = (read_checkpoint(folder) for folder in runs.values())
    assert first.arrays.keys() == second.arrays.keys()
    assert {"labels", "data/observation", "data/error", "rng/refit"} <= first.arrays.keys()
    for key, value in first.arrays.items():
        assert np.array_equal(second.arrays[key], value), key
    assert len(first.arrays["labels"]) == first.record["state"]["labelled_rows"] > 0
    state = {key: v for key, v in first.record["state"].items()}
    assert state == second.record["state"]


def test_resume_refuses_what_it_cannot_continue(runs, tmp_path) -> None:
    with pytest.raises(ValueError, match="has done 3 iterations of 3"):
        resume_imitation(runs["unbroken"])
    with pytest.raises(ValueError, match="holds no checkpoint"):
        resume_imitation(tmp_path)
    checkpoint = read_checkpoint(runs["unbroken"])
    record = {key: v for key, v in checkpoint.record.items() if key not in ("format", "files")}
    write_checkpoint(tmp_path / "sb3", {**record, "trainer": "sb3"}, checkpoint.arrays, 1)
    with pytest.raises(ValueError, match="of 'sb3', not of a DAgger run"):
        resume_imitation(tmp_path / "sb3")
    short = {**checkpoint.arrays, "labels": checkpoint.arrays["labels"][:-1]}
    write_checkpoint(tmp_path / "short", record, short, 1)
    with pytest.raises(ValueError, match="do not have its .* labelled rows"):
        resume_imitation(tmp_path / "short", iterations=4)
    assert (tmp_path / "short" / CHECKPOINT_DIR).is_dir()


def test_the_cli_resumes_to_a_new_budget_and_refuses_contradictions(runs, tmp_path, capsys):
    """``--steps`` on resume: iterations of ``arms * horizon`` env steps (100 here)."""
    folder = tmp_path / "run"
    shutil.copytree(runs["unbroken"], folder)
    for extra, words in [
        (["--steps", "300"], "has done 3 iterations of 3"),
        (["--algo", "bc"], "--algo bc: the run in"),
        (["--seed", "3"], "--seed 3: the run in"),
    ]:
        with pytest.raises(SystemExit) as stopped:
            cli.main(["train", "--resume", str(folder), "--quiet", *extra])
        assert stopped.value.code == 2 and words in capsys.readouterr().err
    assert cli.main(["train", "--resume", str(folder), "--steps", "400", "--quiet"]) == 0
    out = capsys.readouterr().out  # a line per iteration, then the summary
    printed = json.loads(out[out.index("{\n") :])
    assert printed["iterations_done"] == 4 and printed["out"] == str(folder)
    record = json.loads((folder / "training.json").read_text())
    assert record["iterations_done"] == 4 and record["config"]["iterations"] == 4
    assert [s["iterations_at_end"] for s in record["sessions"]] == [3, 4]
    curve = (folder / "learning_curve.csv").read_text().splitlines()
    assert curve[:4] == (runs["unbroken"] / "learning_curve.csv").read_text().splitlines()
    assert len(curve) == 5 and curve[4].split(",")[2] == "0.125"  # beta 0.5 ** 3
