"""``pkm-gym train --hp JSON --utd RATIO``: hyperparameters replacing the table's for one
run, refused by name when the algorithm has no such argument, and the update-to-data
ratio turned into whole gradient steps (a run's record states the ratio it trained at
and the gradient steps it took)."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("stable_baselines3")

from pkm_gym import cli  # noqa: E402
from pkm_gym.controllers.learning.training import train, utd_overrides  # noqa: E402

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
ENV_KWARGS = {"n_joints": 3, "max_episode_steps": 50}


def test_a_ratio_becomes_whole_gradient_steps_per_update() -> None:
    assert utd_overrides("sac", 1.0, 1, {}) == {"gradient_steps": 1}
    assert utd_overrides("sac", 0.25, 32, {}) == {"gradient_steps": 8}
    assert utd_overrides("sac", 2.0, 4, {"train_freq": 3}) == {"gradient_steps": 24}
    with pytest.raises(ValueError, match="must be a whole number"):
        utd_overrides("sac", 0.3, 4, {})
    with pytest.raises(ValueError, match="must be a whole number"):
        utd_overrides("sac", 0.5, 1, {})  # half a gradient step per update
    with pytest.raises(ValueError, match="not 'ppo'"):
        utd_overrides("ppo", 1.0, 1, {})


def test_an_unknown_hyperparameter_is_refused_by_name(tmp_path) -> None:
    with pytest.raises(ValueError, match="unknown hyperparameter 'learnin_rate' for sac"):
        train("sac", ENV_ID, ENV_KWARGS, 10, tmp_path, overrides={"learnin_rate": 1e-3})
    assert not any(tmp_path.iterdir())  # refused before anything is built or written


def _cli_error(argv, capsys) -> str:
    with pytest.raises(SystemExit) as stopped:
        cli.main(argv)
    assert stopped.value.code == 2
    return capsys.readouterr().err


def test_the_cli_refuses_bad_hyperparameters_in_one_line(tmp_path, capsys) -> None:
    base = ["train", "--env", ENV_ID, "--steps", "10", "--out", str(tmp_path / "run")]
    cases = [
        (["--algo", "sac", "--hp", "[1]"], "must be a JSON object"),
        (["--algo", "sac", "--hp", '{"batch_siz": 8}'], "unknown hyperparameter 'batch_siz'"),
        (["--algo", "sac", "--utd", "0"], "must be a finite number > 0"),
        (["--algo", "ppo", "--utd", "1"], "not 'ppo'"),
        (["--algo", "dagger", "--utd", "1"], "not --algo dagger"),
        (["--algo", "jacobian", "--hp", "{}"], "(--hp also dagger, bc)"),
        (
            ["--algo", "dagger", "--hp", '{"goal_wieght": 0.1}'],
            "not DAgger settings: ['goal_wieght']",
        ),
        (
            ["--algo", "dagger", "--hp", '{"iterations": 3}'],
            "--hp iterations: with --algo dagger --steps",
        ),
        (["--algo", "bc", "--hp", '{"goal_weight": 0}'], "DAgger's goal_weight must be > 0"),
        (["--algo", "dagger", "--hp", '{"batch_size": 2.5}'], "batch_size must be a whole number"),
        (
            ["--algo", "bc", "--hp", '{"beta_decay": 0.5}'],
            "--algo bc keeps the expert's share at 1",
        ),
        (["--algo", "dagger", "--hp", '{"horizon": "80"}'], "horizon must be a whole number"),
        (["--algo", "sac", "--expert", "ibvs-exact"], "not --algo sac"),
        (["--algo", "dagger", "--expert", "ibvs-exactt"], "unknown controller 'ibvs-exactt'"),
        (["--algo", "sac", "--num-envs", "4", "--utd", "0.1"], "must be a whole number"),
    ]
    for extra, words in cases:
        first = _cli_error([*base, *extra, "--quiet"], capsys).splitlines()[0]
        assert first.startswith("pkm-gym train: error: ") and words in first, first


@pytest.mark.slow
def test_a_run_trains_at_the_ratio_it_was_given(tmp_path, capsys) -> None:
    pytest.importorskip("sbx")
    out = tmp_path / "run"
    argv = ["train", "--algo", "sbx-sac", "--env", ENV_ID, "--env-kwargs", json.dumps(ENV_KWARGS)]
    argv += ["--steps", "400", "--num-envs", "4", "--utd", "0.25", "--out", str(out)]
    argv += ["--hp", '{"learning_starts": 200, "policy_kwargs": {"net_arch": [32, 32]}}']
    assert cli.main([*argv, "--quiet"]) == 0
    record = json.loads((out / "training.json").read_text())
    assert record["update_to_data"] == 0.25
    assert record["hyperparameters"]["gradient_steps"] == 1
    assert record["hyperparameters"]["policy_kwargs"]["net_arch"] == [32, 32]
    assert record["hyperparameters"]["batch_size"] == 256  # the table's, kept
    # 200 env steps of 4 arms after learning starts: 50 updates of one gradient step.
    assert record["gradient_steps_done"] == (400 - 200) // 4


def test_a_run_leaves_no_logger_folder_in_the_temporary_directory(tmp_path, monkeypatch):
    import tempfile

    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    overrides = {"n_steps": 64, "batch_size": 64}
    train("ppo", ENV_ID, ENV_KWARGS, 64, tmp_path / "run", progress=False, overrides=overrides)
    assert (tmp_path / "run" / "training.json").is_file()
    # SB3's default logger leaves an SB3-<date> folder (torch may leave its own caches).
    assert [path.name for path in scratch.iterdir() if path.name.startswith("SB3-")] == []


def test_dagger_settings_from_hp_reach_the_run(tmp_path, monkeypatch) -> None:
    from pkm_gym.controllers.learning import imitation

    given = {}

    def capture(env_id, env_kwargs, out, config, **kwargs):
        given["config"] = config
        raise SystemExit(0)

    monkeypatch.setattr(imitation, "imitate", capture)
    hp = '{"horizon": 40, "beta_decay": 0.8, "goal_weight": 0.2, "net_arch": [64, 64]}'
    argv = ["train", "--algo", "dagger", "--env", ENV_ID, "--steps", "10000", "--num-envs", "16"]
    with pytest.raises(SystemExit):
        cli.main([*argv, "--hp", hp, "--expert", "ibvs-exact", "--out", str(tmp_path / "r")])
    config = given["config"]
    # 10,000 env steps of 16 arms x 40 steps: 15 iterations
    assert (config.iterations, config.arms, config.horizon) == (15, 16, 40)
    assert (config.beta_decay, config.goal_weight, config.net_arch) == (0.8, 0.2, (64, 64))
    assert config.expert == "ibvs-exact"
