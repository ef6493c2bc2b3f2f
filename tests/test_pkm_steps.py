"""The PKM's box step (``step_laws.boxed_step``): the law's step solved within the
action bound instead of scaled down into it."""

from __future__ import annotations

from functools import partial

import numpy as np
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
