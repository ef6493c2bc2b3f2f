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


def _this_process() -> str:
    """How a lock held by this process names its holder, less the start time."""
    import os
    import socket

    return f"pid {os.getpid()} on {socket.gethostname()} since "


def test_a_folder_being_written_is_refused_naming_its_holder(tmp_path, capsys) -> None:
    from pkm_gym.benchmarks.harness.run_folder import LOCK_FILE, run_lock

    folder = tmp_path / "run"
    assert main(["bench", *TINY, "--out", str(folder)]) == 0
    assert not (folder / LOCK_FILE).exists()  # released at the end
    before = (folder / EPISODES).read_bytes()
    busy = f"{folder} is being written by another pkm-gym bench ({_this_process()}"
    with run_lock(folder):
        for argv in (["--resume", str(folder)], [*TINY, "--out", str(folder), "--force"]):
            error = _refused(["bench", *argv, "--quiet"], capsys)
            assert error.startswith(f"pkm-gym bench: error: {busy}"), error
            assert error.strip().endswith("wait for it to end, or give another folder")
            assert len(error.strip().splitlines()) == 1
    assert (folder / EPISODES).read_bytes() == before
    new = tmp_path / "new"
    with run_lock(new):
        assert "is being written by another" in _refused(
            ["bench", *TINY, "--out", str(new)], capsys
        )
    assert not new.exists()  # created for the lock, removed with it


def test_a_stale_lock_is_taken_over_and_one_of_another_host_refused(tmp_path, capsys) -> None:
    import socket
    import subprocess
    import sys

    from pkm_gym.benchmarks.harness.run_folder import LOCK_FILE

    folder = tmp_path / "run"
    assert main(["bench", *TINY, "--out", str(folder)]) == 0
    gone = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        text=True,
        capture_output=True,
        check=True,
    )
    dead = int(gone.stdout)  # a pid that has ended
    stale = {"pid": dead, "host": socket.gethostname(), "started": "2026-01-01 00:00:00"}
    (folder / LOCK_FILE).write_text(json.dumps(stale))
    capsys.readouterr()
    assert main(["bench", "--resume", str(folder), "--quiet"]) == 0
    assert capsys.readouterr().err == (
        f"{folder / LOCK_FILE}: taking over the lock of pid {dead} on {socket.gethostname()} "
        "since 2026-01-01 00:00:00, no longer running\n"
    )
    assert not (folder / LOCK_FILE).exists()
    (folder / LOCK_FILE).write_text(json.dumps(stale | {"host": "elsewhere"}))
    error = _refused(["bench", "--resume", str(folder), "--quiet"], capsys)
    assert f"names a pkm-gym bench on another host (pid {dead} on elsewhere since" in error
    assert error.strip().endswith(f"if it is not running, remove {folder / LOCK_FILE}")


def test_report_and_resume_count_a_repeated_record_once(tmp_path, capsys) -> None:
    folder = tmp_path / "run"
    assert main(["bench", *TINY, "--out", str(folder)]) == 0
    lines = (folder / EPISODES).read_text().splitlines(keepends=True)
    (folder / EPISODES).write_text("".join(lines + lines[:1]))  # seed 0 twice
    capsys.readouterr()
    assert main(["report", str(folder)]) == 0
    captured = capsys.readouterr()
    assert captured.out.endswith(f"2 episodes; wrote the report in {folder}\n")
    assert "1 line repeats an earlier record's suite, controller and seed (first: line 3," in (
        captured.err
    )
    assert main(["bench", "--resume", str(folder), "--quiet"]) == 0
    assert capsys.readouterr().out.endswith(
        "0 episodes in 0 s (2 recorded before); wrote " + f"{folder}\n"
    )


def test_a_doctored_record_stops_report_and_resume_at_its_line(tmp_path, capsys) -> None:
    folder = tmp_path / "run"
    assert main(["bench", *TINY, "--out", str(folder)]) == 0
    lines = (folder / EPISODES).read_text().splitlines(keepends=True)
    doctored = json.loads(lines[1]) | {"seed": "x"}
    (folder / EPISODES).write_text(lines[0] + json.dumps(doctored) + "\n")
    for argv in (["report", str(folder)], ["bench", "--resume", str(folder), "--quiet"]):
        error = _refused(argv, capsys).strip()
        assert error == (
            f"pkm-gym {argv[0]}: error: {folder / EPISODES}, line 2: seed='x': Input should be "
            "a valid integer"
        )


def test_run_json_says_how_each_session_ended(tmp_path, capsys, monkeypatch) -> None:
    import errno

    from pkm_gym.benchmarks.records import RecordWriter

    folder = tmp_path / "run"
    assert main(["bench", *TINY, "--out", str(folder)]) == 0
    run = json.loads((folder / "run.json").read_text())
    assert [s["status"] for s in run["sessions"]] == ["complete"]
    del run["sessions"][0]["status"]  # as a session killed mid-run leaves it
    (folder / "run.json").write_text(json.dumps(run))

    def full(writer: RecordWriter, record: dict) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(RecordWriter, "append", full)
    more = ["bench", *TINY, "--seeds", "0-2", "--out", str(folder), "--resume"]
    with pytest.raises(SystemExit):
        main(more)
    monkeypatch.undo()
    assert main(more) == 0
    sessions = json.loads((folder / "run.json").read_text())["sessions"]
    assert [s["status"] for s in sessions] == [
        "killed",
        "failed: [Errno 28] No space left on device",
        "complete",
    ]
    assert all("finished" in s for s in sessions[1:])


def test_the_stop_message_counts_what_the_file_holds(tmp_path, capsys, monkeypatch) -> None:
    """A record appended just before the signal lands is counted: the file is the count."""
    import signal

    from pkm_gym.benchmarks.harness import session
    from pkm_gym.benchmarks.harness.harness import RunResult
    from pkm_gym.benchmarks.harness.jobs import JobRunner
    from pkm_gym.benchmarks.records import RecordWriter

    def stopped_after_three(plan, *args, **kwargs) -> RunResult:
        runner = JobRunner(plan.suites)
        with RecordWriter(plan.path) as writer:
            for job in plan.todo[:3]:
                writer.append(runner(job))
        runner.close()
        return RunResult(len(plan.jobs), 0, 2, 0.1, signal.SIGINT)  # one counted short

    monkeypatch.setattr(session, "run_plan", stopped_after_three)
    folder = tmp_path / "run"
    assert main(["bench", *TINY, "--seeds", "0-4", "--out", str(folder)]) == 128 + signal.SIGINT
    assert f"stopped by SIGINT: 3 of 5 episodes recorded in {folder}" in capsys.readouterr().err
    assert json.loads((folder / "run.json").read_text())["sessions"][-1]["ran"] == 3
