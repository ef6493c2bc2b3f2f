"""Calibration error and the calibrated baseline: the true camera is off the nominal one
by exactly the stated amounts, in seeded directions; ibvs-calibrated computes its
Jacobian from the nominal camera and the DH model, never from the true camera."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym import controllers
from pkm_gym.benchmarks.figures import vision as vision_figures
from pkm_gym.benchmarks.figures.vision import FIGURES, write_vision_report
from pkm_gym.envs.camera.camera_pose import CameraPose, scaled_fovy, with_error

PUMA = "pkm_gym/Puma560EyeToHand-v0"
ERROR = {"camera_error_m": 0.005, "camera_error_deg": 5.0, "focal_error_pct": 5.0}


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle (deg) between two unit quaternions."""
    return float(np.degrees(2 * np.arccos(min(1.0, abs(float(a @ b))))))


def _focal(fovy_deg: float) -> float:
    return 1.0 / np.tan(np.radians(fovy_deg) / 2)


def test_error_has_exactly_the_stated_size() -> None:
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 0.6, 0.8]), 0.7)
    nominal = CameraPose(np.array([1.0, -2.0, 1.5]), quat, 45.0)
    for seed in range(10):
        true = with_error(nominal, np.random.default_rng(seed), 0.01, 3.0, 4.0)
        assert np.linalg.norm(true.pos - nominal.pos) == pytest.approx(0.01)
        assert _angle_deg(true.quat, nominal.quat) == pytest.approx(3.0)
        ratio = _focal(true.fovy_deg) / _focal(nominal.fovy_deg)
        assert ratio == pytest.approx(1.04) or ratio == pytest.approx(0.96)
    assert scaled_fovy(45.0, 1.0) == pytest.approx(45.0)


def test_one_seed_gives_the_same_directions_at_every_level() -> None:
    nominal = CameraPose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), 45.0)
    small = with_error(nominal, np.random.default_rng(4), 0.001, 1.0, 1.0)
    large = with_error(nominal, np.random.default_rng(4), 0.01, 10.0, 10.0)
    np.testing.assert_allclose(large.pos, 10 * small.pos, atol=1e-15)
    assert (small.fovy_deg < 45.0) == (large.fovy_deg < 45.0)


@pytest.mark.parametrize("env_id", [PUMA, "pkm_gym/Js10EyeInHand-v0"])
def test_env_renders_with_the_true_camera_and_reports_the_nominal(env_id: str) -> None:
    env = gym.make(env_id, n_joints=3, start_within_rad=0.5, privileged_info=True, **ERROR)
    base = env.unwrapped
    initial = CameraPose.from_model(base.model, base.sensor.cam_id)
    _, info = env.reset(seed=1)
    nominal = info["privileged_nominal_camera"]
    true = CameraPose.from_model(base.model, base.sensor.cam_id)
    np.testing.assert_array_equal(nominal.pos, initial.pos)
    assert np.linalg.norm(true.pos - nominal.pos) == pytest.approx(0.005)
    assert _angle_deg(true.quat, nominal.quat) == pytest.approx(5.0)
    assert base.sensor.focal == pytest.approx(240.0 * _focal(true.fovy_deg))
    # The features are the true camera's: its exact Jacobian predicts them.
    q = base.data.qpos.copy()
    jacobian = base.feature_jacobian(q)
    dq = np.zeros(6)
    dq[base.active[0]] = 1e-6
    before, _ = base.sensor.project_data(base.data)
    base._set_q(base.data, q + dq)
    after, _ = base.sensor.project_data(base.data)
    np.testing.assert_allclose((after - before).ravel() / 1e-6, jacobian[:, 0], rtol=1e-3)


def test_calibrated_jacobian_is_the_nominal_cameras() -> None:
    kwargs = {"n_joints": 6, "start_within_rad": 0.5, "privileged_info": True}
    exact_env = gym.make(PUMA, **kwargs)
    off_env = gym.make(PUMA, **kwargs, **ERROR)
    exact_env.reset(seed=2)
    obs, info = off_env.reset(seed=2)
    controller = controllers.make("ibvs-calibrated", off_env)
    controller.reset(obs, info)
    q = controller.measure(obs, info).q
    full = off_env.unwrapped.held_q.copy()
    full[off_env.unwrapped.active] = q
    nominal_jacobian = exact_env.unwrapped.feature_jacobian(full)
    np.testing.assert_allclose(controller.jacobian_estimate, nominal_jacobian, rtol=1e-9)
    true_jacobian = info["privileged_jacobian"]
    difference = np.linalg.norm(controller.jacobian_estimate - true_jacobian)
    assert difference > 0.02 * np.linalg.norm(true_jacobian)  # miscalibrated: it is off


def test_calibrated_is_exact_without_error_and_solves() -> None:
    env = gym.make(PUMA, n_joints=6, start_within_rad=0.5, privileged_info=True)
    obs, info = env.reset(seed=0)
    controller = controllers.make("ibvs-calibrated", env)
    controller.reset(obs, info)
    np.testing.assert_allclose(
        controller.jacobian_estimate, info["privileged_jacobian"], rtol=1e-5, atol=1e-3
    )
    for _ in range(100):
        obs, _, terminated, truncated, info = env.step(controller.act(obs, info))
        if terminated or truncated:
            break
    assert info["is_success"]


def test_calibrated_needs_privileged_info() -> None:
    env = gym.make(PUMA, n_joints=3, start_within_rad=0.5)
    obs, info = env.reset(seed=0)
    with pytest.raises(ValueError, match="privileged_info"):
        controllers.make("ibvs-calibrated", env).reset(obs, info)


def _record(suite: str, controller: str, seed: int, success: bool, error_m: float) -> dict:
    return {
        "suite": suite,
        "controller": controller,
        "seed": seed,
        "env": PUMA,
        "env_kwargs": {"camera_error_m": error_m},
        "success": success,
        "iterations": 10,
        "final_px": 0.5 if success else 9.0,
        "joint_path_rad": 1.0,
        "failure": None if success else "timeout",
        "wall_ms_per_step": 1.0,
        "errors_px": [9.0, 0.5],
        "phases": ["servo"],
        "jacobian_cosines": None,
        "events": [],
    }


def test_calibration_table_reads_each_level_from_the_records(tmp_path) -> None:
    records = [
        _record(f"calibration {level} mm/deg/%", name, seed, ok, level / 1000)
        for level, name, outcomes in (
            (0, "pkm", (True, True)),
            (5, "pkm", (True, False)),
            (0, "ibvs-calibrated", (True, True)),
            (5, "ibvs-calibrated", (False, False)),
        )
        for seed, ok in enumerate(outcomes)
    ]
    write_vision_report(records, tmp_path)
    table = (tmp_path / "tables.md").read_text()
    # Each cell with its Wilson interval: 2 of 2 [34-100], 1 of 2 [9-91], 0 of 2 [0-66].
    assert "| pkm | 100 [34-100] | 50 [9-91] |" in table
    assert "| ibvs-calibrated | 100 [34-100] | 0 [0-66] |" in table
    assert (tmp_path / FIGURES[1]).stat().st_size > 0
    # The same tables again from the folder's summary.csv and suites.toml alone.
    (tmp_path / "suites.toml").write_text(
        "".join(
            f'[[suite]]\nname = "calibration {level} mm/deg/%"\n'
            f'env = "pkm_gym/Puma560EyeToHand-v0"\n'
            f'env_kwargs = {{ camera_error_m = {level / 1000} }}\nseeds = "0-1"\n'
            'controllers = ["pkm", "ibvs-calibrated"]\n\n'
            for level in (0, 5)
        )
    )
    vision_figures.main(["--from-summary", str(tmp_path), str(tmp_path / "again")])
    assert (tmp_path / "again" / "tables.md").read_text() == table
