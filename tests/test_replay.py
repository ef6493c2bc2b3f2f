"""Replay: a logged bench episode fed to its controller again gives the same actions bit
for bit, after a trip through ``episodes.jsonl``; another controller does not."""

from __future__ import annotations

import base64
import json
import zlib

import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.benchmarks.harness.episode import make_controller, run_episode
from pkm_gym.benchmarks.harness.replay import replay_record
from pkm_gym.benchmarks.harness.step_log import (
    MAX_PACKED_BYTES,
    logged_measurements,
    pack,
    unpack,
)

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"


def _logged(spec: str, env_kwargs: dict, seed: int) -> dict:
    env = gym.make(ENV_ID, **env_kwargs)
    record = run_episode(env, make_controller(spec, env), seed)
    env.close()
    record |= {
        "env": ENV_ID,
        "env_kwargs": env_kwargs,
        "suite": "t",
        "controller": spec,
        "seed": seed,
    }
    return json.loads(json.dumps(record))  # as episodes.jsonl holds it


@pytest.mark.parametrize(
    ("spec", "env_kwargs"),
    [
        ("pkm", {"n_joints": 6, "start_within_rad": 1.0, "privileged_info": True}),
        ("broyden", {"n_joints": 3, "start_within_rad": 1.0, "pixel_noise": 0.5}),
        ("pkm[law=gradient]", {"n_joints": 3, "start_within_rad": 1.0}),
    ],
)
def test_a_logged_episode_replays_to_the_same_actions(spec, env_kwargs) -> None:
    record = _logged(spec, env_kwargs, seed=4)
    result = replay_record(record)
    assert result.steps == record["iterations"] > 5
    assert result.same and result.first_difference is None and result.largest_difference == 0.0
    _, measurements, actions = logged_measurements(record["steps"])
    assert len(measurements) == len(actions) + 1
    # The log's last measurement is the episode's end: its error is the final error.
    final = measurements[-1]
    rms = np.sqrt(np.mean(np.sum(final.error_px.reshape(-1, 2) ** 2, axis=1)))
    assert rms == pytest.approx(record["final_px"], rel=1e-4)  # the env rounds the goal to float32


def test_another_controller_replayed_on_the_log_differs_and_oracles_are_refused() -> None:
    record = _logged("pkm", {"n_joints": 3, "start_within_rad": 1.0}, seed=2)
    other = replay_record(record, "broyden[damping=1.0]")
    assert not other.same and other.first_difference is not None
    with pytest.raises(ValueError, match="privileged info"):
        replay_record(record, "ibvs-exact")
    with pytest.raises(ValueError, match="no step log"):
        replay_record({**record, "steps": None})
    actions = unpack(record["steps"]["actions"])
    broken = {**record, "steps": {**record["steps"], "actions": pack(actions[:-2], "<f4")}}
    with pytest.raises(ValueError, match="one measurement more than actions"):
        replay_record(broken)
    doctored = {**record, "steps": {**record["steps"], "q": {"dtype": "|O", "shape": [1]}}}
    with pytest.raises(ValueError, match="not a packed array"):
        replay_record(doctored)


def test_packed_arrays_round_trip_exactly() -> None:
    rng = np.random.default_rng(0)
    for array, dtype in [(rng.normal(size=(7, 8)), "<f8"), (rng.random((3, 2)) > 0.5, "|b1")]:
        back = unpack(pack(array, dtype))
        assert back.dtype == np.dtype(dtype) and np.array_equal(back, array)


def _bomb(declared: list[int], expands_to: int) -> dict:
    """A packed float64 array declaring ``declared`` whose data inflate to ``expands_to``
    zero bytes (built in pieces, so that the test itself stays small)."""
    deflater, piece = zlib.compressobj(9), bytes(2**20)
    data = b"".join(deflater.compress(piece) for _ in range(expands_to // len(piece)))
    data += deflater.flush()
    return {"shape": declared, "dtype": "<f8", "zlib_b64": base64.b64encode(data).decode()}


def test_a_packed_array_inflates_no_further_than_its_declared_size() -> None:
    with pytest.raises(ValueError, match=r"expand past the 480 bytes of shape \[10, 6\]"):
        unpack(_bomb([10, 6], 2**24))  # 16 MiB of zeros in 16 kB of zlib
    with pytest.raises(
        ValueError, match=f"declares {8 * 10**9 * 6} bytes, over {MAX_PACKED_BYTES}"
    ):
        unpack(_bomb([10**9, 6], 2**20))
    short = pack(np.ones((10, 6)), "<f8")
    with pytest.raises(ValueError, match=r"hold 240 of the 480 bytes of shape \[10, 6\]"):
        unpack({**short, "zlib_b64": pack(np.ones((5, 6)), "<f8")["zlib_b64"]})
    for shape in ([-1], [2.5, 2], [True], "60", None):
        with pytest.raises(ValueError, match="is not a list of sizes"):
            unpack({**short, "shape": shape})
    record = _logged("pkm", {"n_joints": 3, "start_within_rad": 1.0}, seed=2)
    doctored = {**record, "steps": {**record["steps"], "features_px": _bomb([3, 8], 2**24)}}
    with pytest.raises(ValueError, match="not a step log: not a packed array: its data expand"):
        replay_record(doctored)


def test_the_outcome_fields_are_checked_against_the_log() -> None:
    record = _logged("pkm", {"n_joints": 3, "start_within_rad": 1.0}, seed=4)
    assert record["success"] and replay_record(record).outcome == ()
    doctored = [
        ({"iterations": record["iterations"] + 1}, f"iterations={record['iterations'] + 1}, but"),
        ({"final_px": 7.0}, "final_px=7.0, but the log ends at"),
        ({"success": False}, "success=False with failure=None"),
        ({"failure": "timeout"}, "success=True with failure='timeout'"),
        ({"success": False, "failure": "timeout"}, "failure='timeout', but the log ends within"),
        ({"env_kwargs": record["env_kwargs"] | {"success_px": 1e-6}}, "success=True, but the"),
    ]
    for change, words in doctored:
        outcome = replay_record(record | change).outcome
        assert any(words in line for line in outcome), (change, outcome)
    camera = record | {"env": None, "env_kwargs": {"success_px": 1e-6}}  # holds no threshold
    assert replay_record(camera).outcome == ()


def _replayed(tmp_path, capsys, records: list[dict], *flags: str) -> tuple[int, str]:
    from pkm_gym.benchmarks.records import write_records
    from pkm_gym.cli import main

    write_records(tmp_path / "episodes.jsonl", records)
    status = main(["replay", str(tmp_path), *flags])
    return status, capsys.readouterr().out


def test_replay_lists_what_it_cannot_replay_and_fails_on_any_difference(tmp_path, capsys) -> None:
    record = _logged("pkm", {"n_joints": 3, "start_within_rad": 1.0}, seed=4)
    assert _replayed(tmp_path, capsys, [record])[0] == 0
    others = [
        record | {"seed": 5, "steps": None},
        record | {"seed": 6, "env": "pkm_gym/Nope-v0"},
        record | {"seed": 7, "env_kwargs": {"n_joints": 8}},
        record | {"seed": 8, "steps": {**record["steps"], "q": {"dtype": "|O", "shape": [1]}}},
        record | {"seed": 9, "controller": "pkm[gain=abc]"},
    ]
    status, out = _replayed(tmp_path, capsys, [record, *others])
    assert status == 1
    lines = out.splitlines()
    assert lines[-1] == (
        "1 episode replayed, 1 with every action identical, 1 with the outcome its log "
        "gives; 5 skipped"
    )
    for seed, why in [
        (5, "skipped, no step log"),
        (6, "skipped, env pkm_gym/Nope-v0 {'n_joints': 3, 'start_within_rad': 1.0}: unknown env"),
        (7, "skipped, env pkm_gym/Puma560EyeToHand-v0 {'n_joints': 8}: n_joints=8 is not valid"),
        (8, "skipped, not a step log: not a packed array"),
        (9, "skipped, pkm: gain='abc' is not valid"),
    ]:
        assert any(f"seed {seed} / " in line and why in line for line in lines), (seed, why, out)
    assert _replayed(tmp_path, capsys, [record, *others], "--allow-skip")[0] == 0
    contradicted = [record, record | {"seed": 5, "final_px": 7.0}]
    status, out = _replayed(tmp_path, capsys, contradicted, "--allow-skip")
    assert status == 1
    assert "seed 5 / pkm: the record's final_px=7.0, but the log ends at" in out
    assert "2 episodes replayed, 2 with every action identical, 1 with the outcome" in out


def test_replay_refuses_an_empty_file_and_a_bad_limit(tmp_path, capsys) -> None:
    from pkm_gym.cli import main

    (tmp_path / "episodes.jsonl").write_text("")
    for argv, words in [
        (["replay", str(tmp_path)], "holds no records"),
        (["replay", str(tmp_path), "--limit", "0"], "--limit: must be >= 1"),
        (["replay", str(tmp_path), "--controller", "pkm[gain=1"], "is not NAME or NAME["),
    ]:
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and words in err.splitlines()[0], err
