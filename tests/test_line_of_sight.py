"""The batched line of sight against MuJoCo's ray casts (mj_ray, one ray at a time):
its certain verdicts, and the unsure rays it hands back to mj_ray."""

from __future__ import annotations

import numpy as np
import pytest

from pkm_gym.assets import load_model
from pkm_gym.benchmarks.checks.line_of_sight import (
    CLEARANCE,
    POINT_SETS,
    compare_with_mujoco,
    sight_case,
)
from pkm_gym.robots import ROBOTS
from pkm_gym.tasks import line_of_sight, pose, sight_rays, unoccluded, unoccluded_batch
from pkm_gym.tasks.line_of_sight import SightLines, cast_geoms


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("point_set", POINT_SETS, ids=lambda s: f"{s[0]}-{s[2]}")
def test_certain_verdicts_equal_mj_ray(robot, point_set) -> None:
    row = compare_with_mujoco(robot, *point_set, count=400, seed=7)
    assert row["disagreements"] == 0
    assert 0 < row["blocked"] < row["rays"]  # both outcomes occur among the rays


@pytest.mark.parametrize("camera", ["eye_to_hand", "eye_in_hand"])
def test_unsure_rays_are_decided_by_mj_ray(camera, monkeypatch) -> None:
    # A margin of 5 cm leaves many rays unsure: unoccluded_batch must still give
    # mj_ray's verdict on every configuration.
    robot, model, sensor, data = sight_case("puma560", camera, 4, "board")
    sight = SightLines(robot, model, sensor.points.hidden_groups)
    q = np.random.default_rng(3).uniform(robot.q_min, robot.q_max, (300, robot.n_joints))
    monkeypatch.setattr(line_of_sight, "GRAZING", 0.05)
    frames = sight.frames(q)
    verdict = sight.check(frames, *sight_rays(sensor, data, frames), CLEARANCE)
    assert verdict.unsure.sum() > 50
    batched = unoccluded_batch(sight, sensor, data, q, CLEARANCE)
    hidden = sensor.points.hidden_groups
    expected = []
    for row in q:
        pose(model, data, row)
        origin, points = data.cam_xpos[sensor.cam_id], data.site_xpos[sensor.site_ids]
        expected.append(np.all(unoccluded(model, data, origin, points, CLEARANCE, hidden)))
    np.testing.assert_array_equal(batched, expected)
    assert 0 < batched.sum() < len(q)


def test_cast_geoms_leave_out_hidden_groups_and_transparent_geoms() -> None:
    model = load_model("puma560")
    shown = cast_geoms(model, (3, 4))
    assert set(model.geom_group[shown]) == {0, 1}
    model.geom_rgba[shown[0], 3] = 0.0
    model.geom_matid[shown[0]] = -1
    assert shown[0] not in cast_geoms(model, (3, 4))


DEFAULT_GRAZING = line_of_sight.GRAZING


@pytest.mark.parametrize("grazing", [DEFAULT_GRAZING, 0.002, 0.05])
@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
@pytest.mark.parametrize("point_set", POINT_SETS, ids=lambda s: f"{s[0]}-{s[2]}")
def test_the_compiled_check_gives_the_numpy_verdicts(
    robot_name, point_set, grazing, monkeypatch
) -> None:
    """The same blocked and unsure rays, also with margins wide enough that many rays
    are unsure (every test's unsure branch taken)."""
    pytest.importorskip("numba")
    robot, model, sensor, data = sight_case(robot_name, *point_set)
    monkeypatch.setattr(line_of_sight, "GRAZING", grazing)
    compiled = SightLines(robot, model, sensor.points.hidden_groups, compiled=True)
    reference = SightLines(robot, model, sensor.points.hidden_groups, compiled=False)
    q = np.random.default_rng(5).uniform(robot.q_min, robot.q_max, (2000, robot.n_joints))
    frames = compiled.frames(q)
    rays = (frames, *sight_rays(sensor, data, frames), CLEARANCE)
    got, expected = compiled.check(*rays), reference.check(*rays)
    np.testing.assert_array_equal(got.blocked, expected.blocked)
    np.testing.assert_array_equal(got.unsure, expected.unsure)
    if grazing == DEFAULT_GRAZING:  # both outcomes occur among the rays
        assert 0 < expected.blocked.sum() < expected.blocked.size
    if grazing == 0.05:  # a margin this wide leaves many rays unsure
        assert expected.unsure.sum() > 20


def test_the_compiled_check_shares_the_numpy_constants() -> None:
    from pkm_gym.compiled import line_of_sight as compiled

    assert (compiled.MINVAL, compiled.SLANT) == (line_of_sight.MINVAL, line_of_sight.SLANT)
    kinds = (line_of_sight.PLANE, line_of_sight.CAPSULE, line_of_sight.CYLINDER, line_of_sight.BOX)
    assert kinds == (compiled.PLANE, compiled.CAPSULE, compiled.CYLINDER, compiled.BOX)
