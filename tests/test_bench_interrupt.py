"""A real ``pkm-gym bench`` stopped mid-run (Ctrl-C to its process group, SIGTERM,
SIGKILL) and resumed, one whose worker is killed, and two resumes at once: the records
end equal to a clean run's, and no process is left behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from pkm_gym.benchmarks.harness.session import bench
from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
from pkm_gym.benchmarks.records import EPISODES, TIMING_FIELDS, read_records

ENV = "pkm_gym/Puma560EyeToHand-v0"
KWARGS = '{"n_joints": 3, "start_within_rad": 0.3}'
SEEDS = "0-99"  # 200 episodes of ~15 ms: a signal after 15 lands mid-run
CONTROLLERS = "pkm,broyden"
PLANNED = 200


def _untimed(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in records]


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    """The records of an uninterrupted run (two workers), timing left out."""
    folder = tmp_path_factory.mktemp("clean") / "run"
    suite = ad_hoc_suite(ENV, KWARGS, SEEDS, tuple(CONTROLLERS.split(",")))
    bench(folder, [suite], workers=2, progress=False)
    return _untimed(read_records(folder / EPISODES))


def _start(folder: Path, *args: str) -> subprocess.Popen:
    """``pkm-gym bench`` in its own session (process group), as from a terminal."""
    command = [sys.executable, "-m", "pkm_gym.cli", "bench", "--workers", "2", "--quiet"]
    log = open(folder.parent / f"{folder.name}.log", "ab")  # noqa: SIM115  (the child's)
    return subprocess.Popen([*command, *args], stdout=log, stderr=log, start_new_session=True)


def _new_run(folder: Path) -> subprocess.Popen:
    """``pkm-gym bench`` of the test's tasks into the new ``folder``."""
    task = ("--env", ENV, "--env-kwargs", KWARGS, "--seeds", SEEDS, "--controllers", CONTROLLERS)
    return _start(folder, *task, "--out", str(folder))


def _lines(folder: Path) -> int:
    try:
        return (folder / EPISODES).read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def _await_lines(process: subprocess.Popen, folder: Path, count: int) -> None:
    """Wait until ``folder`` holds ``count`` records (the run must still be going)."""
    deadline = time.monotonic() + 300  # a hang guard only
    while _lines(folder) < count:
        assert process.poll() is None, _log(folder)
        assert time.monotonic() < deadline, "no records appeared"
        time.sleep(0.01)


def _log(folder: Path) -> str:
    return (folder.parent / f"{folder.name}.log").read_text(errors="replace")


def _workers(process: subprocess.Popen) -> list[psutil.Process]:
    return psutil.Process(process.pid).children(recursive=True)


def _assert_gone(processes: list[psutil.Process]) -> None:
    _, alive = psutil.wait_procs(processes, timeout=60)
    assert not alive, f"left behind: {[p.cmdline() for p in alive]}"


def _stop(process: subprocess.Popen, folder: Path, after: int, how: signal.Signals) -> int:
    """Send ``how`` once ``after`` records are in; the exit status, every child gone."""
    _await_lines(process, folder, after)
    children = _workers(process)
    assert len(children) >= 2  # the two workers (and multiprocessing's tracker)
    if how == signal.SIGINT:
        os.killpg(process.pid, how)  # Ctrl-C: the whole foreground group gets it
    else:
        process.send_signal(how)
    code = process.wait(timeout=120)
    _assert_gone(children)
    return code


@pytest.mark.slow
def test_interrupted_runs_resume_to_the_clean_records(tmp_path, clean) -> None:
    folder = tmp_path / "run"
    first = _new_run(folder)
    assert _stop(first, folder, 15, signal.SIGINT) == 130, _log(folder)
    assert f"resume with: pkm-gym bench --resume {folder}" in _log(folder)
    finished = read_records(folder / EPISODES)
    assert 15 <= len(finished) < PLANNED
    text = (folder / "summary.md").read_text()  # the summary of what finished
    rows = [line for line in text.splitlines() if line.startswith("|")][2:]  # the table's
    assert sum(int(line.split("|")[3]) for line in rows) == len(finished)

    second = _start(folder, "--resume", str(folder))
    assert _stop(second, folder, len(finished) + 15, signal.SIGTERM) == 128 + signal.SIGTERM
    third = _start(folder, "--resume", str(folder))
    assert _stop(third, folder, _lines(folder) + 15, signal.SIGKILL) == -signal.SIGKILL
    assert _lines(folder) < PLANNED

    last = subprocess.run(
        [sys.executable, "-m", "pkm_gym.cli", "bench", "--resume", str(folder), "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert last.returncode == 0, last.stderr
    assert "recorded before" in last.stdout
    assert _untimed(read_records(folder / EPISODES)) == clean


@pytest.mark.slow
def test_a_killed_worker_costs_nothing(tmp_path, clean) -> None:
    folder = tmp_path / "run"
    run = _new_run(folder)
    _await_lines(run, folder, 15)
    workers = [  # not multiprocessing's tracker, nor the fork server the workers come from
        p
        for p in _workers(run)
        if "resource_tracker" not in " ".join(p.cmdline()) and not p.children()
    ]
    workers[0].kill()
    assert run.wait(timeout=600) == 0, _log(folder)
    assert _untimed(read_records(folder / EPISODES)) == clean  # its episode ran again


@pytest.mark.slow
def test_two_resumes_at_once_record_each_episode_once(tmp_path, clean) -> None:
    """After a kill, two resumes started together: the one that takes the folder's lock
    runs what is missing, the other is refused (or, if it comes after, finds nothing
    left); no episode is recorded twice."""
    folder = tmp_path / "run"
    assert _stop(_new_run(folder), folder, 15, signal.SIGKILL) == -signal.SIGKILL
    command = [sys.executable, "-m", "pkm_gym.cli", "bench", "--resume", str(folder)]
    command += ["--workers", "2", "--quiet"]
    pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True}
    both = [subprocess.Popen(command, **pipes) for _ in range(2)]
    ended = [(*p.communicate(timeout=600), p.returncode) for p in both]
    took = [e for e in ended if "taking over the lock of pid" in e[1]]
    assert len(took) == 1 and took[0][2] == 0, ended
    ((out, err, code),) = [e for e in ended if e is not took[0]]
    refused = code == 2 and "is being written by another pkm-gym bench (pid" in err
    assert refused or (code == 0 and "0 episodes in" in out), ended
    assert _lines(folder) == PLANNED
    assert _untimed(read_records(folder / EPISODES)) == clean
    sessions = json.loads((folder / "run.json").read_text())["sessions"]
    assert sessions[0]["status"] == "killed" and sessions[-1]["status"] == "complete"
