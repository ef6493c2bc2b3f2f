"""The Ray backend on a local Ray started here gives the local pool's records, through
the same writer (so a resumed Ray run finishes what a local one began)."""

from __future__ import annotations

import pytest

from pkm_gym.benchmarks.harness.session import bench
from pkm_gym.benchmarks.harness.suites import Suite
from pkm_gym.benchmarks.records import EPISODES, TIMING_FIELDS, read_records

ray = pytest.importorskip("ray", reason="the ray extra is not installed: pip install -e '.[ray]'")

SUITES = [
    Suite(
        "pkm_gym/Puma560EyeToHand-v0",
        {"n_joints": 3, "start_within_rad": 0.3},
        tuple(range(6)),
        name="fixed camera",
        controllers=("pkm", "broyden", "ibvs-goal"),
    ),
    Suite(
        "pkm_gym/Js10EyeInHand-v0",
        {"n_joints": 3, "start_within_rad": 0.5},
        tuple(range(4)),
        name="wrist camera",
        controllers=("pkm",),
    ),
]


def _untimed(folder) -> list[dict]:
    records = read_records(folder / EPISODES)
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in records]


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR")
    yield
    ray.shutdown()


def test_ray_records_equal_the_local_pools(tmp_path, local_ray) -> None:
    bench(tmp_path / "local", SUITES, workers=2, progress=False)
    bench(tmp_path / "ray", SUITES, backend="ray", progress=False)
    assert _untimed(tmp_path / "ray") == _untimed(tmp_path / "local")
    assert len(_untimed(tmp_path / "ray")) == 22


def test_ray_resumes_a_local_run(tmp_path, local_ray) -> None:
    bench(tmp_path / "local", SUITES[:1], workers=1, progress=False)
    bench(tmp_path / "local", SUITES, resume=True, backend="ray", progress=False)
    bench(tmp_path / "whole", SUITES, workers=1, progress=False)
    assert _untimed(tmp_path / "local") == _untimed(tmp_path / "whole")
