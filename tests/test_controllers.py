"""Controllers: step laws, Kalman filter and Broyden algebra against independent
computations; exploration and tracking against the env's exact Jacobian; and each
controller solving seeded tasks in every env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from pkm_gym import controllers
from pkm_gym.controllers.base import fit_to_step
from pkm_gym.controllers.broyden import broyden_update
from pkm_gym.controllers.exploration import Exploration
from pkm_gym.controllers.joint_limits import step_within_limits
from pkm_gym.controllers.kalman import (
    DecoupledFeatureJacobianFilter,
    FeatureJacobianFilter,
    transition_matrix,
)
from pkm_gym.controllers.registry import parse_controller
from pkm_gym.controllers.step_laws import (
    centring_operator,
    gauss_newton_step,
    gradient_step,
    parallelness,
    split_step,
)

PUMA_E2H = "pkm_gym/Puma560EyeToHand-v0"
ENV_IDS = [
    "pkm_gym/Puma560EyeToHand-v0",
    "pkm_gym/Puma560EyeInHand-v0",
    "pkm_gym/Js10EyeToHand-v0",
    "pkm_gym/Js10EyeInHand-v0",
    "pkm_gym/UR5eEyeToHand-v0",
    "pkm_gym/UR5eEyeInHand-v0",
    "pkm_gym/PandaEyeToHand-v0",
    "pkm_gym/PandaEyeInHand-v0",
]


def make_env(env_id: str, **kwargs) -> gym.Env:
    """The env with privileged info (exact Jacobian) for the checks and the oracles."""
    return gym.make(env_id, privileged_info=True, **kwargs)


def run_episode(env: gym.Env, controller, seed: int = 0, options=None, on_step=None) -> dict:
    """Run to termination or truncation; return the last info."""
    obs, info = env.reset(seed=seed, options=options)
    controller.reset(obs, info)
    while True:
        action = controller.act(obs, info)
        if on_step is not None:
            on_step(controller, action, info)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info


# ----- algebra ------------------------------------------------------------------------
def test_gauss_newton_solves_a_square_linear_model() -> None:
    rng = np.random.default_rng(0)
    jacobian, dq = rng.normal(size=(4, 4)), rng.normal(size=4)
    np.testing.assert_allclose(gauss_newton_step(jacobian, jacobian @ dq, damping=0.0), dq)
    damped = gauss_newton_step(jacobian, jacobian @ dq, damping=2.0)
    expected = np.linalg.solve(jacobian.T @ jacobian + 4.0 * np.eye(4), jacobian.T @ jacobian @ dq)
    np.testing.assert_allclose(damped, expected)


def test_gradient_step_is_the_line_minimum_along_the_gradient() -> None:
    rng = np.random.default_rng(1)
    jacobian, error = rng.normal(size=(6, 3)), rng.normal(size=6)
    step = gradient_step(jacobian, error)
    direction = jacobian.T @ error
    np.testing.assert_allclose(np.cross(step, direction), 0.0, atol=1e-12)
    cost = [np.sum((error - jacobian @ (step * t)) ** 2) for t in (0.9, 1.0, 1.1)]
    assert cost[1] < cost[0] and cost[1] < cost[2]


def test_parallelness_ignores_translation_and_sees_rotation() -> None:
    goal = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 10.0])
    assert parallelness(goal + np.tile([5.0, -3.0], 3), goal) == pytest.approx(0.0, abs=1e-12)
    turned = (goal.reshape(3, 2) @ np.array([[0.0, 1.0], [-1.0, 0.0]])).ravel()
    assert parallelness(turned, goal) > 5.0
    np.testing.assert_allclose(centring_operator(3) @ np.tile([2.0, 7.0], 3), 0.0, atol=1e-12)


def test_split_step_is_arm_then_wrist_on_the_predicted_shape() -> None:
    rng = np.random.default_rng(2)
    jacobian, error = rng.normal(size=(8, 6)), rng.normal(size=8)
    dq = split_step(jacobian, error, gauss_newton_step)
    arm, *_ = np.linalg.lstsq(jacobian[:, :3], error, rcond=None)
    np.testing.assert_allclose(dq[:3], arm)
    centre = centring_operator(4)
    shape_residual = centre @ (error - jacobian[:, :3] @ arm - jacobian[:, 3:] @ dq[3:])
    # least squares on the wrist: the residual shape is orthogonal to what it can change
    np.testing.assert_allclose((centre @ jacobian[:, 3:]).T @ shape_residual, 0.0, atol=1e-9)


def test_broyden_update_satisfies_the_secant_equation() -> None:
    rng = np.random.default_rng(3)
    jacobian, w, ds = rng.normal(size=(6, 3)), rng.normal(size=3), rng.normal(size=6)
    updated = broyden_update(jacobian, w, ds)
    np.testing.assert_allclose(updated @ w, ds)
    orthogonal = np.cross(w, rng.normal(size=3))
    np.testing.assert_allclose(updated @ orthogonal, jacobian @ orthogonal)


def test_fit_to_step_keeps_direction() -> None:
    dq = np.array([0.2, -0.1, 0.05])
    fitted = fit_to_step(dq, 0.05)
    assert np.max(np.abs(fitted)) == pytest.approx(0.05)
    np.testing.assert_allclose(fitted / np.linalg.norm(fitted), dq / np.linalg.norm(dq))
    np.testing.assert_array_equal(fit_to_step(np.array([np.nan, 1.0]), 0.05), 0.0)


def test_blocked_joint_is_solved_out() -> None:
    jacobian = np.eye(3)
    error = np.array([1.0, 1.0, -1.0])
    q = np.array([0.0, 1.0, 0.0])
    step = step_within_limits(gauss_newton_step, jacobian, error, q, -np.ones(3), np.ones(3))
    np.testing.assert_allclose(step, [1.0, 0.0, -1.0])


def test_kalman_filter_matches_a_plain_filterpy_filter() -> None:
    """The feature/Jacobian filter equals filterpy run on the report's matrices built by
    hand (block W from w, C = [I 0], Q = beta I when beta_s = beta)."""
    m, n, alpha, beta = 4, 2, 0.3, 0.7
    rng = np.random.default_rng(4)
    ours = FeatureJacobianFilter(m, n, alpha, beta, beta_s=beta)
    s0, j0 = rng.normal(size=m), rng.normal(size=(m, n))
    ours.start(s0, j0, 2.0)
    plain = KalmanFilter(dim_x=m + m * n, dim_z=m)
    plain.x = np.concatenate([s0, j0.ravel()])[:, None]
    plain.P = np.diag([alpha] * m + [2.0] * (m * n))
    plain.H = np.hstack([np.eye(m), np.zeros((m, m * n))])
    plain.R, plain.Q = alpha * np.eye(m), beta * np.eye(m + m * n)
    for _ in range(5):
        w, y = rng.normal(size=n), rng.normal(size=m)
        big_w = np.zeros((m, m * n))
        for row in range(m):
            big_w[row, row * n : (row + 1) * n] = w
        transition = np.block([[np.eye(m), big_w], [np.zeros((m * n, m)), np.eye(m * n)]])
        np.testing.assert_array_equal(transition_matrix(w, m), transition)
        plain.predict(F=transition)
        plain.update(y[:, None])
        ours.update(w, y)
    np.testing.assert_allclose(ours.features, plain.x[:m, 0], rtol=1e-12)
    np.testing.assert_allclose(ours.jacobian, plain.x[m:, 0].reshape(m, n), rtol=1e-12)


def test_decoupled_filter_matches_the_full_filterpy_filter() -> None:
    m, n = 8, 6
    rng = np.random.default_rng(5)
    full = FeatureJacobianFilter(m, n, 0.01, 1000.0, beta_s=0.0)
    fast = DecoupledFeatureJacobianFilter(m, n, 0.01, 1000.0, beta_s=0.0)
    s0, j0 = rng.normal(size=m) * 100, rng.normal(size=(m, n)) * 300
    full.start(s0, j0, 1000.0)
    fast.start(s0, j0, 1000.0)
    for _ in range(100):
        w, y = rng.normal(size=n) * 0.05, rng.normal(size=m) * 100
        full.update(w, y)
        fast.update(w, y)
        np.testing.assert_allclose(fast.jacobian, full.jacobian, rtol=1e-12, atol=1e-12 * 300)
        np.testing.assert_allclose(fast.features, full.features, rtol=1e-12, atol=1e-12 * 100)


def test_pkm_acts_the_same_with_either_filter() -> None:
    env = make_env(PUMA_E2H, start_within_rad=1.0)
    actions: dict[str, list[np.ndarray]] = {"decoupled": [], "filterpy": []}
    for kalman, taken in actions.items():
        pkm = controllers.make("pkm", env, kalman=kalman)
        run_episode(env, pkm, 2, on_step=lambda controller, action, info, t=taken: t.append(action))
    assert len(actions["decoupled"]) == len(actions["filterpy"]) > 6
    np.testing.assert_allclose(actions["decoupled"], actions["filterpy"], atol=1e-6)


# ----- registry -----------------------------------------------------------------------
def test_make_rejects_unknown_names_and_parameters() -> None:
    env = make_env(PUMA_E2H)
    valid = "valid: broyden, ibvs-calibrated, ibvs-exact, ibvs-goal, pkm"
    with pytest.raises(ValueError, match=valid):
        controllers.make("pid", env)
    with pytest.raises(ValueError, match="unknown parameters \\['gamma'\\]"):
        controllers.make("pkm", env, gamma=2.0)
    with pytest.raises(ValueError, match="law must be one of"):
        controllers.make("pkm", env, law="newton")
    with pytest.raises(ValueError, match="needs 6 joints"):
        controllers.make("pkm", make_env(PUMA_E2H, n_joints=3), split=True)
    with pytest.raises(ValueError, match="not a pkm-gym env"):
        controllers.make("pkm", gym.make("CartPole-v1"))


def test_controller_specs_parse() -> None:
    assert parse_controller("pkm") == ("pkm", {})
    assert parse_controller("pkm[law=gradient,gain=0.5,reexplore=false]") == (
        "pkm",
        {"law": "gradient", "gain": 0.5, "reexplore": False},
    )
    assert parse_controller("jacobian-net:a/b[gain=0.5]") == ("jacobian-net:a/b", {"gain": 0.5})
    with pytest.raises(ValueError, match="not key=value"):
        parse_controller("pkm[gradient]")


def test_make_takes_the_command_lines_spelling_and_keywords() -> None:
    env = make_env(PUMA_E2H)
    assert controllers.make("pkm[law=gradient]", env).law == "gradient"
    both = controllers.make("pkm[law=gradient]", env, gain=0.5)
    assert (both.law, both.nominal_gain) == ("gradient", 0.5)
    assert controllers.make("pkm", env, law="gradient").law == "gradient"
    with pytest.raises(ValueError, match="'law' given both in 'pkm\\[law=gradient\\]'"):
        controllers.make("pkm[law=gradient]", env, law="gauss-newton")
    with pytest.raises(ValueError, match="unknown parameters \\['bogus'\\]"):
        controllers.make("pkm[bogus=1]", env)
    with pytest.raises(ValueError, match="unknown parameters \\['bogus'\\] for jacobian-net"):
        controllers.make("jacobian-net:nowhere[bogus=1]", env)


def test_oracles_need_privileged_info() -> None:
    env = gym.make(PUMA_E2H)  # privileged_info is off by default
    obs, info = env.reset(seed=0)
    with pytest.raises(ValueError, match="privileged_info=True"):
        controllers.make("ibvs-exact", env).reset(obs, info)


# ----- against the env ----------------------------------------------------------------
def exploration_error(explore_step: float, **params) -> float:
    """Relative error of the exploration's Jacobian against the exact one where the
    estimate is first used (the configuration at which exploration ends)."""
    env = make_env(PUMA_E2H, start_within_rad=1.0)
    params = {"explore_return": True, "explore_progress": False, **params}
    pkm = controllers.make("pkm", env, explore_step=explore_step, **params)
    obs, info = env.reset(seed=5)
    pkm.reset(obs, info)
    while True:
        action = pkm.act(obs, info)
        if pkm.phase != "explore":
            break
        obs, _, _, _, info = env.step(action)
    exact = info["privileged_jacobian"]
    return float(np.linalg.norm(pkm.jacobian_estimate - exact) / np.linalg.norm(exact))


def test_exploration_estimate_has_finite_difference_accuracy() -> None:
    """Each column is a forward difference (the return move measures the same secant):
    the error against the exact Jacobian is first order in the step, a few per cent at the
    default 0.05 rad and ten times less at 0.005 rad."""
    coarse, fine = exploration_error(0.05), exploration_error(0.005)
    assert coarse < 0.05
    assert coarse / 14 < fine < coarse / 7
    # Heading for the goal while exploring (the default) fits columns measured at points
    # further apart: 0.20 here against 0.03, which the Kalman filter then corrects.
    assert exploration_error(0.05, explore_return=False, explore_progress=True) < 0.3


def test_kalman_estimate_tracks_the_exact_jacobian_along_the_path() -> None:
    env = make_env(PUMA_E2H, start_within_rad=1.0)
    pkm = controllers.make("pkm", env)
    cosines: list[float] = []

    def record(controller, action, info) -> None:
        if controller.phase == "servo" and np.any(action):
            u = action / np.linalg.norm(action)
            estimated, exact = controller.jacobian_estimate @ u, info["privileged_jacobian"] @ u
            cosines.append(estimated @ exact / np.linalg.norm(estimated) / np.linalg.norm(exact))

    for seed in range(4):
        run_episode(env, pkm, seed, on_step=record)
    assert len(cosines) > 40
    assert np.median(cosines) >= 0.9


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("name", sorted(controllers.CONTROLLERS))
def test_controller_solves_easy_tasks(env_id: str, name: str) -> None:
    env = make_env(env_id, n_joints=3, start_within_rad=0.3)
    controller = controllers.make(name, env)
    for seed in range(3):
        info = run_episode(env, controller, seed)
        assert info["is_success"], (seed, info["rms_px"], info["failure"], controller.events)


def _det_sign(env: gym.Env, q2: np.ndarray) -> float:
    base = env.unwrapped
    q = base.held_q.copy()
    q[:2] = q2
    return float(np.sign(np.linalg.det(base.feature_jacobian(q))))


# The report's 2-DOF fixed-camera example (Table 2.1, the hand origin as the one point).
# From this start the goal's image point is ~32 px outside everything the start's side of
# the crease can reach (measured on a 160 x 160 grid of the joint ranges), so the arm
# must cross the crease. From the second start the report's exploration leaves the arm
# where descent ends against the J2 limit short of the goal: a local minimum of the
# image error. (The default exploration, heading for the goal, solves both.)
CREASE_GOAL = np.array([-0.509, 0.193])
CREASE_START = np.array([-1.612, 0.75])
LIMIT_TRAP_START = np.array([0.158, 0.37])


def test_crossing_the_crease_triggers_reexploration_and_succeeds() -> None:
    """With the report's exploration (pure perturbations) the crossing shows as a sign
    change of det J and is followed by a new exploration; the default exploration, which
    also heads for the goal, crosses too."""
    env = make_env(PUMA_E2H, n_joints=2, n_markers=1)
    options = {"q_init": CREASE_START, "q_goal": CREASE_GOAL}
    pkm = controllers.make("pkm", env, explore_progress=False)
    info = run_episode(env, pkm, options=options)
    assert _det_sign(env, CREASE_START) != _det_sign(env, CREASE_GOAL)
    assert info["is_success"]
    assert "singularity: re-explore" in [event for _, event in pkm.events]
    assert _det_sign(env, info["privileged_q"]) == _det_sign(env, CREASE_GOAL)
    info = run_episode(env, controllers.make("pkm", env), options=options)
    assert info["is_success"]
    assert _det_sign(env, info["privileged_q"]) == _det_sign(env, CREASE_GOAL)


def test_overdetermined_reexploration_is_opt_in() -> None:
    """With 8 features and 6 joints the default never re-explores; the opt-in test (sign
    flip of det(J_prev^T J) across a step that failed) does, on seed 9 of these tasks."""
    env = make_env(PUMA_E2H, start_within_rad=1.0)
    for flag, expected in ((False, False), (True, True)):
        pkm = controllers.make("pkm", env, reexplore_overdetermined=flag)
        run_episode(env, pkm, 9)
        assert ("singularity: re-explore" in [e for _, e in pkm.events]) == expected


def test_local_minimum_triggers_the_gain_boost() -> None:
    env = make_env(PUMA_E2H, n_joints=2, n_markers=1)
    pkm = controllers.make("pkm", env, explore_progress=False, escape="boost")
    phases: list[tuple[str, float]] = []
    run_episode(
        env,
        pkm,
        options={"q_init": LIMIT_TRAP_START, "q_goal": CREASE_GOAL},
        on_step=lambda controller, action, info: phases.append((controller.phase, controller.gain)),
    )
    assert "local minimum: gain boost" in [event for _, event in pkm.events]
    boosted = [gain for phase, gain in phases if phase == "boost"]
    assert boosted and min(boosted) > pkm.nominal_gain
    assert all(gain == pkm.nominal_gain for phase, gain in phases if phase == "servo")


def test_pkm_converges_on_noisy_image_features() -> None:
    noise = 0.3
    env = make_env(
        PUMA_E2H,
        n_joints=3,
        features="image",
        pixel_noise=noise,
        start_within_rad=0.3,
        success_px=4 * noise,
    )
    pkm = controllers.make("pkm", env, alpha=noise**2)
    for seed in range(2):
        info = run_episode(env, pkm, seed)
        assert info["is_success"], (seed, info["rms_px"], pkm.events)


def test_exploration_shortens_and_undoes_moves_near_the_border() -> None:
    """A feature 30 px from the right border, joints that shift it 400 px/rad: after the
    first move the next is shortened to keep it in view, and a move that ends within the
    border band is undone before the next joint is tried."""
    jacobian = np.array([[400.0, 400.0, 0.0], [0.0, 0.0, 100.0]])
    exploration = Exploration(
        -np.ones(3), np.ones(3), 0.05, return_to_start=False, image_size=(640, 480)
    )
    s, q = np.array([610.0, 240.0]), np.zeros(3)
    exploration.start(s, q)
    moves = []
    while not exploration.done:
        move = exploration.next_move()
        moves.append(move)
        q, s = q + move, s + jacobian @ move
        assert 0 < s[0] < 640
        exploration.observe(s, q)
    # +0.05 rad on J1 takes x to 630 px, inside the 20 px band: undone
    np.testing.assert_allclose(moves[0], [0.05, 0, 0])
    np.testing.assert_allclose(moves[1], [-0.05, 0, 0])
    # J2 would shift x by the measured 20 px, more than half the 30 px of room: 15 px
    np.testing.assert_allclose(moves[2], [0, 0.0375, 0])
    np.testing.assert_allclose(exploration.jacobian(), jacobian, atol=1e-9)
