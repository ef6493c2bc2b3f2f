"""Learned policies scored batched in one native vector env give the records of the
per-episode path: the same outcomes, iterations and failures, and continuous figures
equal to float32 rounding (the network's matrix products round differently on a batch
than on one observation); only the wall time per step differs by design."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

from pkm_gym.benchmarks.harness.batched import batchable, run_batched  # noqa: E402
from pkm_gym.benchmarks.harness.jobs import JobRunner  # noqa: E402
from pkm_gym.benchmarks.harness.suites import Suite  # noqa: E402
from pkm_gym.benchmarks.records import TIMING_FIELDS  # noqa: E402

SPEC = "sb3:puma560_eye_to_hand_3j_sac"
SUITE = Suite(
    "pkm_gym/Puma560EyeToHand-v0",
    {"n_joints": 3, "start_within_rad": 1.0},
    tuple(range(6)),
    name="batched",
    controllers=(SPEC,),
)
TIMING = set(TIMING_FIELDS) | {"steps"}  # batched records log no steps
CONTINUOUS = {
    "errors_px",
    "final_px",
    "joint_path_rad",
    "final_position_error_mm",
    "final_orientation_error_deg",
}


def test_batched_records_equal_the_per_episode_records() -> None:
    runner = JobRunner([SUITE])
    one_by_one = [runner((SUITE.name, SPEC, seed)) for seed in SUITE.seeds]
    runner.close()
    batched = run_batched(SUITE, SPEC, list(SUITE.seeds))
    assert len(batched) == len(one_by_one)
    for single, batch in zip(one_by_one, batched, strict=True):
        exact = set(single) - TIMING - CONTINUOUS
        assert {k: batch[k] for k in exact} == {k: single[k] for k in exact}
        for key in CONTINUOUS:
            assert batch[key] == pytest.approx(single[key], rel=1e-4, abs=1e-4)
    assert any(record["iterations"] < 200 for record in batched) or all(
        record["failure"] == "timeout" for record in batched
    )


def test_only_learned_policies_on_batchable_options_run_batched() -> None:
    assert batchable(SUITE, SPEC)
    assert not batchable(SUITE, "pkm")
    image = Suite(SUITE.env_id, {"features": "image"}, (0,), name="image")
    assert not batchable(image, SPEC)
