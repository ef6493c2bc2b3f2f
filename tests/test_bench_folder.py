"""``pkm-gym bench --out``: a new or empty folder, or a previous run resumed or
replaced, never a user's folder or a file; ``pkm-gym report`` from episodes.jsonl;
defaults from pkm-gym.toml."""

from __future__ import annotations

import json

import pytest
from pkm_gym.benchmarks.records import EPISODES, read_records

from pkm_gym.cli import main

TINY = [
    "--env",
    "pkm_gym/Puma560EyeToHand-v0",
    "--env-kwargs",
    '{"n_joints": 3, "start_within_rad": 0.3}',
    "--seeds",
    "0-1",
    "--controllers",
    "ibvs-goal",
    "--workers",
    "1",
    "--quiet",
]


def _refused(argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    return capsys.readouterr().err


def test_a_file_or_a_users_folder_is_refused_untouched(tmp_path, capsys) -> None:
    path = tmp_path / "notes.txt"
    path.write_text("mine")
    assert "is a file" in _refused(["bench", *TINY, "--out", str(path)], capsys)
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "summary.md").write_text("my own summary")
    for flag in ([], ["--force"]):
        error = _refused(["bench", *TINY, "--out", str(folder), *flag], capsys)
        assert "holds no pkm-gym bench run" in error
    assert "no pkm-gym bench run to resume" in _refused(["bench", "--resume", str(folder)], capsys)
    assert [p.name for p in folder.iterdir()] == ["summary.md"]
    assert (folder / "summary.md").read_text() == "my own summary"


def test_a_previous_run_is_resumed_or_replaced_never_overwritten(tmp_path, capsys) -> None:
    folder = tmp_path / "run"
    assert main(["bench", *TINY, "--out", str(folder)]) == 0
    first = read_records(folder / EPISODES)
    error = _refused(["bench", *TINY, "--out", str(folder)], capsys)
    assert f"--resume {folder}" in error and "--force" in error

    assert main(["bench", "--resume", str(folder), "--quiet"]) == 0  # complete: runs nothing
    assert capsys.readouterr().out.endswith(
        f"0 episodes in 0 s (2 recorded before); wrote {folder}\n"
    )
    more = ["--seeds", "0-3"]
    assert main(["bench", *TINY, *more, "--out", str(folder), "--resume"]) == 0
    records = read_records(folder / EPISODES)
    assert [r["seed"] for r in records] == [0, 1, 2, 3] and records[:2] == first

    stale = folder / "jacobian_tracking.png"  # no controller here keeps tangents
    stale.write_bytes(b"an older run's plot")
    (folder / "notes.txt").write_text("kept")
    assert main(["bench", *TINY, "--out", str(folder), "--force"]) == 0
    assert not stale.exists() and (folder / "notes.txt").read_text() == "kept"
    assert len(read_records(folder / EPISODES)) == 2


def test_resuming_other_tasks_under_a_recorded_name_is_refused(tmp_path, capsys) -> None:
    folder = tmp_path / "run"
    suite = tmp_path / "mine.toml"
    text = """
[[suite]]
name = "mine"
env = "pkm_gym/Puma560EyeToHand-v0"
env_kwargs = { n_joints = 3, start_within_rad = 0.3 }
seeds = "0-1"
controllers = ["ibvs-goal"]
"""
    suite.write_text(text)
    argv = ["bench", "--suite", str(suite), "--workers", "1", "--quiet"]
    assert main([*argv, "--out", str(folder)]) == 0
    suite.write_text(text.replace("0.3", "0.5"))
    before = (folder / EPISODES).read_bytes()
    error = _refused([*argv, "--resume", str(folder)], capsys)
    assert "holds suite 'mine' as pkm_gym/Puma560EyeToHand-v0" in error
    assert (folder / EPISODES).read_bytes() == before


def test_report_regenerates_the_summary_from_the_records(tmp_path, capsys) -> None:
    folder = tmp_path / "run"
    assert main(["bench", *TINY, "--out", str(folder)]) == 0
    table = (folder / "summary.md").read_text()
    (folder / "summary.md").unlink()
    capsys.readouterr()
    assert main(["report", str(folder)]) == 0
    assert (folder / "summary.md").read_text() == table
    assert "2 episodes; wrote the report" in capsys.readouterr().out
    assert "holds no episodes.jsonl" in _refused(["report", str(tmp_path)], capsys)


def test_defaults_come_from_pkm_gym_toml(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "pkm-gym.toml").write_text('[bench]\nout = "runs/latest"\nworkers = 1\n')
    argv = [a for a in TINY if a not in ("--workers", "1")]
    assert main(["bench", *argv]) == 0
    run = json.loads((tmp_path / "runs/latest/run.json").read_text())
    assert run["sessions"][-1]["workers"] == 1
    (tmp_path / "other.toml").write_text("[bench]\nbackend = 'slurm'\n")
    error = _refused(["bench", *argv, "--config", "other.toml", "--out", "x"], capsys)
    assert "unknown backend 'slurm'" in error
    assert not (tmp_path / "x").exists()


def test_ray_backend_without_ray_says_how_to_install(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setitem(__import__("sys").modules, "ray", None)
    out = tmp_path / "run"
    error = _refused(["bench", *TINY, "--backend", "ray", "--out", str(out)], capsys)
    assert "pip install 'pkm-gym[ray]'" in error and not out.exists()


def test_bench_help_names_the_preferences_file(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    assert "pkm-gym.toml" in capsys.readouterr().out


def test_a_full_disk_keeps_the_records_and_says_how_to_resume(
    tmp_path, capsys, monkeypatch
) -> None:
    import errno

    from pkm_gym.benchmarks.records import RecordWriter

    append = RecordWriter.append

    def append_until_full(writer: RecordWriter, record: dict) -> None:
        if record["seed"] == 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        append(writer, record)

    monkeypatch.setattr(RecordWriter, "append", append_until_full)
    folder = tmp_path / "run"
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", *TINY, "--out", str(folder)])
    assert exit_info.value.code == 1
    error = capsys.readouterr().err
    assert "No space left on device); episodes recorded so far: 1" in error
    assert f"resume with pkm-gym bench --resume {folder}" in error
    monkeypatch.undo()
    assert main(["bench", "--resume", str(folder), "--quiet"]) == 0
    assert [r["seed"] for r in read_records(folder / EPISODES)] == [0, 1]
