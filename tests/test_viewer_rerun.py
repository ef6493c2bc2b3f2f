"""A Rerun recording of an episode (the rerun extra) read back with Rerun's own reader:
the entity paths logged, one row per step on the ``iteration`` timeline, and the RMS
errors as the session gave them."""

from __future__ import annotations

import pytest

chunk = pytest.importorskip("rerun.chunk")

from pkm_gym.viewer import rerun_log  # noqa: E402
from pkm_gym.viewer.rerun_log import RerunLog  # noqa: E402
from pkm_gym.viewer.session import Choice, EpisodeSession, states  # noqa: E402


def test_an_episode_recording_reads_back(tmp_path) -> None:
    path = tmp_path / "episode.rrd"
    session = EpisodeSession(Choice(env_kwargs={"n_joints": 3}, seed=4))
    log = RerunLog(path)
    shown = []
    for state in states(session):
        log.log(state, "seed 4")
        shown.append(state)
    log.close()
    session.close()
    steps = len(shown)
    with_estimate = sum(state.estimated is not None for state in shown)
    assert steps == shown[-1].iteration + 1 > 5 and 0 < with_estimate < steps

    iterations: dict[str, list[int]] = {}
    rms: list[tuple[int, float]] = []
    reader = chunk.RrdReader(str(path))
    for part in reader.stream():
        if part.is_static:
            continue
        batch = part.to_record_batch()
        path_name = str(part.entity_path)
        iterations.setdefault(path_name, []).extend(batch.column("iteration").to_pylist())
        if path_name == f"/{rerun_log.RMS}":
            column = next(name for name in batch.schema.names if name.endswith("scalars"))
            rows = batch.column(column).to_pylist()
            rms += zip(batch.column("iteration").to_pylist(), [row[0] for row in rows], strict=True)
    every_step = [rerun_log.IMAGE, rerun_log.FEATURES, rerun_log.GOAL, rerun_log.RMS]
    every_step += [rerun_log.JOINTS, rerun_log.PHASE]
    estimates = [rerun_log.ESTIMATED, rerun_log.EXACT, rerun_log.COSINE]
    assert set(iterations) == {f"/{name}" for name in every_step + estimates}
    for name in every_step:
        assert sorted(iterations[f"/{name}"]) == list(range(steps))
    for name in estimates:
        assert len(iterations[f"/{name}"]) == with_estimate
    assert [value for _, value in sorted(rms)] == [state.rms_px for state in shown]


def test_bench_records_make_one_recording_episode_after_episode(tmp_path) -> None:
    from pkm_gym.benchmarks.harness.session import bench
    from pkm_gym.benchmarks.harness.suites import Suite
    from pkm_gym.benchmarks.records import read_records
    from pkm_gym.viewer.recording import record_episodes

    suite = Suite(
        "pkm_gym/Puma560EyeToHand-v0", {"n_joints": 3}, seeds=(0, 1), controllers=("pkm",)
    )
    bench(tmp_path / "run", [suite], workers=1, progress=False)
    records = read_records(tmp_path / "run" / "episodes.jsonl")
    bare = records[0] | {"steps": None}
    logged = record_episodes([*records, bare], tmp_path / "b.rrd", frames=False)
    assert logged == 2  # the copy without a step log is left out

    updates: list[int] = []
    iterations: list[int] = []
    paths = set()
    for part in chunk.RrdReader(str(tmp_path / "b.rrd")).stream():
        paths.add(str(part.entity_path))
        if not part.is_static and str(part.entity_path) == f"/{rerun_log.RMS}":
            batch = part.to_record_batch()
            updates += batch.column("update").to_pylist()
            iterations += batch.column("iteration").to_pylist()
    lengths = [len(record["errors_px"]) for record in records]
    assert sorted(updates) == list(range(sum(lengths)))  # one state a step, all episodes
    by_update = [iteration for _, iteration in sorted(zip(updates, iterations, strict=True))]
    assert by_update == [*range(lengths[0]), *range(lengths[1])]
    assert f"/{rerun_log.IMAGE}" not in paths and f"/{rerun_log.FEATURES}" in paths
