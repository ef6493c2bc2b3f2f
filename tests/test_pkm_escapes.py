"""PKM escapes that respect the joint limits (``controllers.escapes.LimitSweep``): the
sweep never commands a joint past a limit, it leaves a minimum that a limit holds on a
crafted two-basin map, and in the PKM it solves a 2-DOF task that the boost does not."""

from __future__ import annotations

from functools import partial

import gymnasium as gym
import numpy as np
import pytest

from pkm_gym import controllers
from pkm_gym.controllers.escapes import LimitSweep
from pkm_gym.controllers.joint_limits import pushing_out, step_within_limits
from pkm_gym.controllers.step_laws import gauss_newton_step

LAW = partial(gauss_newton_step, damping=0.1)
LOW, HIGH = np.array([-1.0, -1.0]), np.array([1.0, 1.0])


def test_sweep_candidates_drive_a_blocked_joint_away_first() -> None:
    sweep = LimitSweep(LOW, HIGH, 0.05)
    q = np.array([1.0, 0.2])  # joint 0 at its upper limit
    descent = np.array([0.3, -0.1])  # pushes joint 0 further up
    assert pushing_out(descent, q, LOW, HIGH, 1e-3).tolist() == [True, False]
    # joint 0 away from the limit; then joint 1, first toward its larger room (down)
    assert sweep.candidates(q, descent) == [(0, -1.0), (1, -1.0), (1, 1.0)]
    assert sweep.start(q, descent, 10.0) and sweep.active == (0, -1.0)
    assert (0, -1.0) not in sweep.candidates(q, descent)  # each tried once


def test_sweep_never_commands_a_joint_past_a_limit() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        sweep = LimitSweep(LOW, HIGH, 0.05, min_steps=1, max_steps=80)
        q = rng.uniform(LOW, HIGH)
        q[rng.integers(2)] = rng.choice([LOW[0], HIGH[0]])
        jacobian = rng.normal(scale=100.0, size=(2, 2))
        goal = rng.normal(scale=300.0, size=2)
        descent = LAW(jacobian, goal - jacobian @ q)
        if not sweep.start(q, descent, float(np.linalg.norm(goal - jacobian @ q))):
            continue
        while (step := sweep.step(q, jacobian, goal - jacobian @ q, LAW)) is not None:
            assert np.max(np.abs(step)) <= 0.05 + 1e-12
            assert np.all(q + step >= LOW - 1e-12) and np.all(q + step <= HIGH + 1e-12)
            q = q + step


def _two_basins(q: np.ndarray) -> np.ndarray:
    """A 2-joint map to 2 features whose error to the goal (0, 0) has a minimum beyond
    the upper limit of joint 0 (at q0 = 1.3) and the goal at q0 = -0.6, with a ridge
    between them at q0 = 0.35."""
    return np.array([100.0 * (q[0] - 1.3) * (q[0] + 0.6), 100.0 * q[1]])


def _two_basins_jacobian(q: np.ndarray) -> np.ndarray:
    return np.array([[100.0 * (2.0 * q[0] - 0.7), 0.0], [0.0, 100.0]])


def _descend(q: np.ndarray, steps: int) -> np.ndarray:
    for _ in range(steps):
        error = -_two_basins(q)
        step = step_within_limits(LAW, _two_basins_jacobian(q), error, q, LOW, HIGH)
        q = np.clip(q + step * min(1.0, 0.05 / max(np.max(np.abs(step)), 1e-12)), LOW, HIGH)
    return q


def test_sweep_leaves_a_minimum_held_by_a_limit() -> None:
    """Descent from q0 = 0.6 ends against the limit q0 = 1 (the error's minimum lies at
    1.3, beyond it); the sweep drives joint 0 back over the ridge and descent then
    reaches the goal."""
    q = _descend(np.array([0.6, 0.5]), 60)
    assert q[0] == pytest.approx(1.0) and np.linalg.norm(_two_basins(q)) > 10.0
    sweep = LimitSweep(LOW, HIGH, 0.05)
    error = -_two_basins(q)
    assert sweep.start(q, LAW(_two_basins_jacobian(q), error), float(np.linalg.norm(error)))
    assert sweep.active == (0, -1.0)
    steps = 0
    while (step := sweep.step(q, _two_basins_jacobian(q), -_two_basins(q), LAW)) is not None:
        q, steps = q + step, steps + 1
    assert 0 < steps < 40 and q[0] < 0.35  # over the ridge
    q = _descend(q, 60)
    assert np.linalg.norm(_two_basins(q)) < 1e-3 and q[0] == pytest.approx(-0.6, abs=1e-4)


def test_sweep_stops_before_features_leave_the_image() -> None:
    sweep = LimitSweep(LOW, HIGH, 0.05, image_size=(640, 480), border_px=20.0)
    q, jacobian = np.array([1.0, 0.0]), np.array([[100.0, 0.0], [0.0, 100.0]])
    features = np.array([22.0, 200.0])  # 22 px from the left border; the step takes 5
    assert sweep.start(q, np.array([1.0, 0.0]), 50.0)
    assert sweep.step(q, jacobian, np.array([100.0, 0.0]), LAW, features) is None
    assert sweep.active is None


# A task of the suite "Puma560TwoDof 2j" (the report's 2-DOF example, start and goal
# anywhere in the joint ranges): descent ends with J1 against its upper limit, the error
# still ~100 px; the boost cannot leave, the sweep drives J1 back over the ridge.
TWO_DOF_TRAP_SEED = 42


def _run(env: gym.Env, controller, seed: int) -> tuple[dict, list[tuple[str, np.ndarray]]]:
    """Run to the end; the last info and, per step, the phase and the joint target the
    action commands (rad)."""
    obs, info = env.reset(seed=seed)
    controller.reset(obs, info)
    targets = []
    while True:
        action = controller.act(obs, info)
        target = controller.measure(obs, info).q + env.unwrapped.action_to_radians(action)
        targets.append((controller.phase, target))
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info, targets


def test_pkm_sweeps_out_of_the_limit_trap() -> None:
    env = gym.make("pkm_gym/Puma560TwoDof-v0", privileged_info=True)
    pkm = controllers.make("pkm", env)
    info, targets = _run(env, pkm, TWO_DOF_TRAP_SEED)
    assert info["is_success"]
    assert any(event.startswith("local minimum: sweep") for _, event in pkm.events)
    during = [target for phase, target in targets if phase == "sweep"]
    low, high = pkm._q_low - 1e-9, pkm._q_high + 1e-9
    assert during and all(np.all(t >= low) and np.all(t <= high) for t in during)
    boosting = controllers.make("pkm", env, escape="boost")
    info, _ = _run(env, boosting, TWO_DOF_TRAP_SEED)
    assert not info["is_success"]
    assert any(event == "local minimum: gain boost" for _, event in boosting.events)


def test_escape_is_checked() -> None:
    env = gym.make("pkm_gym/Puma560EyeToHand-v0", n_joints=2, n_markers=1)
    with pytest.raises(ValueError, match="escape"):
        controllers.make("pkm", env, escape="jump")


def test_the_automatic_escape_sweeps_the_gauss_newton_law_and_the_gradient_law_from_limits():
    env = gym.make("pkm_gym/Puma560EyeToHand-v0", n_joints=3)
    assert controllers.make("pkm", env).escape == "sweep"
    assert controllers.make("pkm", env, law="gradient").escape == "limits"
    assert controllers.make("pkm", env, law="gradient", escape="sweep").escape == "sweep"
    with pytest.raises(ValueError, match="escape must be one of"):
        controllers.make("pkm", env, escape="jump")


def test_pkm_holds_a_reached_goal_instead_of_escaping_from_it() -> None:
    env = gym.make("pkm_gym/Puma560EyeToHand-v0", start_within_rad=1.0, terminate_on_success=False)
    controller = controllers.make("pkm", env)
    obs, info = env.reset(seed=1)
    controller.reset(obs, info)
    errors = []
    for _ in range(150):
        obs, _, _, truncated, info = env.step(controller.act(obs, info))
        errors.append(info["rms_px"])
    assert min(errors[:60]) < 0.1  # reached
    assert max(errors[60:]) < 1.0 and not controller.events  # and held, no sweep or boost
    with pytest.raises(ValueError, match="settle_px"):
        controllers.make("pkm", env, settle_px=-1.0)
