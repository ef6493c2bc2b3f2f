"""The PKM's box step (``step_laws.boxed_step``): the law's step solved within the
action bound instead of scaled down into it."""

from __future__ import annotations

from functools import partial

import gymnasium as gym
import numpy as np

from pkm_gym import controllers
from pkm_gym.controllers.base import fit_to_step
from pkm_gym.controllers.step_laws import boxed_step, gauss_newton_step

LAW = partial(gauss_newton_step, damping=0.0)


def test_a_step_inside_the_box_is_the_law_step() -> None:
    rng = np.random.default_rng(1)
    jacobian = rng.normal(scale=100.0, size=(8, 6))
    error = rng.normal(scale=0.5, size=8)
    step = boxed_step(LAW, jacobian, error, 0.05)
    np.testing.assert_allclose(step, LAW(jacobian, error))
    assert np.max(np.abs(step)) < 0.05


def test_decoupled_joints_are_clipped_one_by_one() -> None:
    """With a diagonal J each joint's best step within the box is its own clipped step;
    scaling would shrink them all by the largest."""
    jacobian = np.diag([100.0, 10.0, 50.0])
    error = np.array([20.0, 0.2, -1.0])  # unconstrained: 0.2, 0.02, -0.02 rad
    np.testing.assert_allclose(boxed_step(LAW, jacobian, error, 0.05), [0.05, 0.02, -0.02])
    np.testing.assert_allclose(fit_to_step(LAW(jacobian, error), 0.05), [0.05, 0.005, -0.005])


def test_the_box_step_leaves_no_more_error_than_the_scaled_step() -> None:
    rng = np.random.default_rng(2)
    for _ in range(500):
        m = int(rng.choice([6, 8]))
        jacobian = rng.normal(size=(m, 6)) * rng.uniform(1.0, 300.0, size=6)
        error = rng.normal(scale=50.0, size=m)
        step = boxed_step(LAW, jacobian, error, 0.05)
        scaled = fit_to_step(LAW(jacobian, error), 0.05)
        assert np.max(np.abs(step)) <= 0.05 * (1 + 1e-9)
        residual = np.linalg.norm(error - jacobian @ step)
        assert residual <= np.linalg.norm(error - jacobian @ scaled) + 1e-9


def test_pkm_takes_the_scaled_step_where_the_box_step_nears_the_border() -> None:
    env = gym.make("pkm_gym/Puma560TwoDof-v0")
    pkm = controllers.make("pkm", env)
    pkm.jacobian_estimate = np.diag([400.0, 100.0])
    q = (pkm._q_low + pkm._q_high) / 2
    error = np.array([-200.0, 30.0])  # unconstrained: both joints past the bound
    law = partial(gauss_newton_step, damping=pkm.damping)
    box = boxed_step(law, pkm.jacobian_estimate, error, pkm.max_step)
    scaled = law(pkm.jacobian_estimate, error)
    np.testing.assert_allclose(box, [-0.05, 0.05])
    assert not np.allclose(fit_to_step(scaled, pkm.max_step), box)
    # far from the border: the box step
    np.testing.assert_allclose(pkm._servo_step(np.array([320.0, 240.0]), error, q, None), box)
    # 40 px from the left border, the box step shifting the point ~21 px toward it
    near = pkm._servo_step(np.array([40.0, 240.0]), error, q, None)
    np.testing.assert_allclose(near, scaled)


def test_the_boxed_gauss_newton_step_equals_the_generic_box_step_to_rounding() -> None:
    from functools import partial

    from pkm_gym.controllers.step_laws import boxed_gauss_newton_step, boxed_step, gauss_newton_step

    rng = np.random.default_rng(7)
    for _ in range(300):
        m, n = rng.choice([(2, 2), (8, 3), (8, 6), (4, 6)])
        jacobian = rng.normal(0, 300, (m, n))
        error = rng.normal(0, 50, m)
        bound, damping, gain = 0.05, rng.choice([1.0, 5.0, 10.0]), rng.choice([0.5, 1.0])
        law = partial(gauss_newton_step, gain=gain, damping=damping)
        expected = boxed_step(law, jacobian, error, bound)
        fast = boxed_gauss_newton_step(jacobian, error, bound, gain, damping)
        np.testing.assert_allclose(fast, expected, rtol=0, atol=1e-6)  # rad, of a 0.05 bound
        assert np.max(np.abs(fast)) <= bound * (1 + 1e-9)
