"""The servo spec and the measurement: validated, decoded from every env's (obs, info)
and encoded back to the same bits, and enough for every controller to act on."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym import controllers
from pkm_gym.envs.observation_codec import measurement_from, observation_from
from pkm_gym.measurement import Measurement, ServoSpec
from pkm_gym.registry import all_env_ids

SPEC = ServoSpec(3, [-1.0, -2.0, -3.0], [1.0, 2.0, 3.0], 0.05, 2, (640, 480))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"n_joints": 0}, "n_joints must be at least 1"),
        ({"n_joints": 2.5}, "n_joints must be an integer"),
        ({"q_low": [0.0, 0.0]}, "q_low must hold 3 values"),
        ({"q_high": [1.0, 2.0, np.nan]}, "q_high must be finite"),
        ({"q_high": [1.0, -2.0, 3.0]}, "q_low < q_high"),
        ({"max_step": 0.0}, "max_step must be a positive"),
        ({"max_step": np.inf}, "max_step must be a positive"),
        ({"image_size": (640,)}, "image_size must be"),
        ({"n_points": True}, "n_points must be an integer"),
    ],
)
def test_a_spec_refuses_what_no_arm_has(change, message) -> None:
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(SPEC, **change)


def test_a_spec_round_trips_through_json_values() -> None:
    assert ServoSpec.from_dict(SPEC.to_dict()) == SPEC
    assert dataclasses.replace(SPEC, max_step=0.1) != SPEC
    with pytest.raises(ValueError, match="missing \\['max_step'\\]"):
        ServoSpec.from_dict({k: v for k, v in SPEC.to_dict().items() if k != "max_step"})


def test_a_measurement_is_read_only_and_checked_against_a_spec() -> None:
    m = Measurement(np.ones(4), np.zeros(4), np.array([True, False]), np.zeros(3))
    assert m.visible_rows.tolist() == [True, True, False, False]
    assert m.error_px.tolist() == [-1.0] * 4
    with pytest.raises(ValueError):
        m.features_px[0] = 2.0
    m.check(SPEC)
    with pytest.raises(ValueError, match="2 joint angles"):
        Measurement(np.ones(4), np.zeros(4), np.ones(2, bool), np.zeros(2)).check(SPEC)
    with pytest.raises(ValueError, match="2 values per point"):
        Measurement(np.ones(3), np.zeros(3), np.ones(2, bool), np.zeros(3))
    with pytest.raises(ValueError, match="visible must be booleans"):
        Measurement(np.ones(4), np.zeros(4), np.ones(2), np.zeros(3))


@pytest.mark.parametrize("env_id", all_env_ids())
def test_decoding_and_encoding_give_the_env_observation_bit_for_bit(env_id) -> None:
    env = gym.make(env_id, start_within_rad=1.0)
    spec = env.unwrapped.servo_spec
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        m = measurement_from(spec, obs, info)
        assert np.array_equal(m.features_px, info["features_px"].ravel())
        assert np.array_equal(m.visible, ~info["hidden"])
        assert np.allclose(m.q, env.unwrapped.data.qpos[env.unwrapped.active], atol=1e-5)
        encoded = observation_from(spec, m)
        for key, value in encoded.items():
            assert value.dtype == obs[key].dtype and np.array_equal(value, obs[key]), key
        obs, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, spec.n_joints))
        if terminated or truncated:
            obs, info = env.reset()
    env.close()


@pytest.mark.parametrize("name", ["pkm", "broyden", "pkm[law=gradient]"])
def test_a_controller_built_from_a_bare_spec_acts_as_one_built_from_the_env(name) -> None:
    env = gym.make("pkm_gym/Puma560EyeToHand-v0", n_joints=6, start_within_rad=1.0)
    base, _, params = name.partition("[")
    kwargs = dict(item.split("=") for item in filter(None, params.rstrip("]").split(",")))
    from_env = controllers.make(base, env, **kwargs)
    from_spec = controllers.make(base, dataclasses.replace(env.unwrapped.servo_spec), **kwargs)
    assert from_spec.env is None
    obs, info = env.reset(seed=5)
    from_env.reset(obs, info)
    from_spec.reset(measurement_from(from_spec.spec, obs, info))
    for _ in range(40):
        action = from_env.act(obs, info)
        np.testing.assert_array_equal(
            from_spec.act(measurement_from(from_spec.spec, obs, info)), action
        )
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()


def test_oracles_read_the_privileged_entries_and_say_when_they_are_missing() -> None:
    env = gym.make("pkm_gym/Puma560EyeToHand-v0", n_joints=3, start_within_rad=1.0)
    spec = env.unwrapped.servo_spec
    obs, info = env.reset(seed=1)
    oracle = controllers.make("ibvs-exact", spec)
    with pytest.raises(ValueError, match="privileged_info=True"):
        oracle.reset(measurement_from(spec, obs, info))
    with pytest.raises(ValueError, match="build it from an env"):
        controllers.make("ibvs-calibrated", spec)
    with pytest.raises(TypeError, match="obs and its info"):
        oracle.act(obs)
    env.close()
