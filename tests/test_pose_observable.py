"""The default tasks as they are: a default env's observations for a seed, pinned."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401

# Pinned from the default envs before the pose-observable family was added: seed 0's
# reset observation and goal (rad), and the observation after one step of 0.5 on every
# joint. Within a float32 step (obs) and 1e-11 rad (q), so that any change shows.
PINNED = {
    "pkm_gym/Puma560EyeToHand-v0": (
        [-0.5578449964523315, 0.011987229809165001, -0.47009938955307007, 0.01876448653638363,
         -0.5112990140914917, -0.10395586490631104, -0.5763716697692871, 0.0006117543089203537,
         0.35029563307762146, -0.2656238377094269, -0.7247298955917358, -0.5864073038101196,
         0.8257206082344055, 0.6111811995506287, 1.0, 1.0, 1.0, 1.0],
        [0.7649383657108322, -2.6556508799921805, -0.5923149807129962, -1.8390929130818832,
         1.0935194245109925, 3.8324981172759847],
        [-0.5674498677253723, -0.004221788141876459, -0.4765606224536896, 0.002615817589685321,
         -0.5160608291625977, -0.12083102762699127, -0.5836215615272522, -0.020344991236925125,
         0.3592481017112732, -0.25501352548599243, -0.7141196131706238, -0.5761759281158447,
         0.8400445580482483, 0.6165661215782166, 1.0, 1.0, 1.0, 1.0],
    ),
    "pkm_gym/Js10EyeInHand-v0": (
        [-0.899467945098877, -0.6724667549133301, -0.8350529670715332, -0.48930492997169495,
         -0.7485536932945251, -0.6618093252182007, -0.8757043480873108, -0.6433135271072388,
         0.8089616298675537, 0.1931672841310501, -0.5746042728424072, 0.01200202014297247,
         -0.9695244431495667, 0.2725273370742798, 1.0, 1.0, 1.0, 1.0],
        [1.6154630625057194, -1.022331931506367, 0.2386682581829912, 0.5442581439769976,
         -2.4692483221167953, 2.676556904863949],
        [-0.813323974609375, -0.5683848857879639, -0.7613399028778076, -0.3964608609676361,
         -0.6723530888557434, -0.5563730001449585, -0.7921359539031982, -0.5421417355537415,
         0.8179141283035278, 0.20486029982566833, -0.5641868710517883, 0.017307184636592865,
         -0.9596458673477173, 0.2765062153339386, 1.0, 1.0, 1.0, 1.0],
    ),
}  # fmt: skip


@pytest.mark.parametrize("env_id", sorted(PINNED))
def test_default_env_observations_are_pinned(env_id: str) -> None:
    first, q_goal, after_step = PINNED[env_id]
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs["observation"], first, rtol=0.0, atol=1.2e-7)
    np.testing.assert_allclose(env.unwrapped.q_goal, q_goal, rtol=0.0, atol=1e-11)
    obs, *_ = env.step(np.full(6, 0.5, dtype=np.float32))
    np.testing.assert_allclose(obs["observation"], after_step, rtol=0.0, atol=1.2e-7)
    env.close()
