"""What a bench run imports: a run without learned policies or Ray imports no torch,
stable-baselines3 or Ray, and matplotlib only for its report (after the episodes); the
local pool's fork server imports the episode code and nothing heavier, the module that
starts it none of it. And the overhead measurement on a short run. Correctness checks
only: no timing is asserted."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from pkm_gym.benchmarks.checks.bench_overhead import BENCH_ARGS, measure

#: Imported only by runs that need them: learned policies (sb3:) or --backend ray.
LEARNING_AND_RAY = ("torch", "stable_baselines3", "ray")

#: ``pkm-gym bench`` in this process; prints which of the modules in argv[1] (JSON) were
#: imported when the first record was written and when the run ended.
RUN = """
import json, sys
from pkm_gym.benchmarks import records
from pkm_gym.cli import main

names, seen = json.loads(sys.argv[1]), {}
append = records.RecordWriter.append

def append_noting(self, record):
    seen.setdefault("first_record", [n for n in names if n in sys.modules])
    append(self, record)

records.RecordWriter.append = append_noting
assert main(sys.argv[2:]) == 0
seen["end"] = [n for n in names if n in sys.modules]
print(json.dumps(seen))
"""

#: Prints which of the modules in argv[1] (JSON) importing the local pool imports, and
#: which importing what its fork server preloads does.
POOL = """
import importlib, json, sys
names = json.loads(sys.argv[1])
from pkm_gym.benchmarks.harness.local_pool import PRELOAD
seen = {"local_pool": [n for n in names if n in sys.modules]}
for module in PRELOAD:
    importlib.import_module(module)
seen["preload"] = [n for n in names if n in sys.modules]
print(json.dumps(seen))
"""


def _python(code: str, *args: str) -> dict:
    """The JSON object that ``code`` prints last, run in a fresh interpreter."""
    result = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def test_a_run_without_learned_policies_imports_no_torch_sb3_or_ray(tmp_path: Path) -> None:
    names = [*LEARNING_AND_RAY, "matplotlib"]
    argv = ["bench", *BENCH_ARGS, "--seeds", "0-1", "--workers", "1", "--out", str(tmp_path)]
    seen = _python(RUN, json.dumps(names), *argv)
    assert seen["first_record"] == []  # matplotlib too: it comes with the report
    assert seen["end"] == ["matplotlib"]


def test_the_fork_server_preloads_the_episode_code_and_nothing_heavier() -> None:
    names = [
        *LEARNING_AND_RAY,
        "matplotlib",
        "pkm_gym.benchmarks.harness.jobs",
        "pkm_gym.controllers",
    ]
    seen = _python(POOL, json.dumps(names))
    assert seen["local_pool"] == []  # the CLI starts the server before its own imports
    assert seen["preload"] == ["pkm_gym.benchmarks.harness.jobs", "pkm_gym.controllers"]


def test_the_overhead_measurement_times_a_run_with_two_workers() -> None:
    run = measure(2, seeds="0-1")
    assert min(run.start_s, run.episodes_s, run.end_s) >= 0
    assert run.start_s + run.episodes_s + run.end_s <= run.wall_s
