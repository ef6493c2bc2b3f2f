"""The state of a stable-baselines3 run between two rollouts, as JSON values and numpy
arrays (no pickle), and back into a freshly built model and env of the same run.

Taken at the start of a rollout (the policy updated, no step of the rollout taken; for
SAC every env step is one), it holds all that the rest of the run depends on: the
networks and their optimisers' moments (for sbx's JAX algorithms: ``sbx_state``), SAC's
entropy coefficient, the step and update
counters, the last observation (normalised and, for SAC, original) and episode starts,
the ``VecNormalize`` statistics and its running returns, the filled rows of the replay
buffer (HER's episode bookkeeping included), the Python, numpy and torch generators and
the action space's, and the env's state (``env_state``). Not kept: SB3's logging
buffers (``ep_info_buffer``, ``ep_success_buffer``) and HER's per-transition info dicts
but their ``failure`` (with ``copy_info_dict``), the one entry the envs'
``compute_reward`` reads: a resumed buffer holds ``{"failure": ...}`` for each row.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.utils import get_device
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

from pkm_gym.envs.generators import generator_from_state, generator_state
from pkm_gym.envs.vector.sb3_vector import SB3VectorEnv

from .checkpoints import global_rng_state, set_global_rng_state

#: The replay buffer's arrays with a row per stored step (Dict observations: a dict of
#: them), and HER's episode bookkeeping.
BUFFER_ROWS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
HER_ROWS = ("ep_start", "ep_length")
LAST = ("_last_obs", "_last_original_obs", "_last_episode_starts")


class EpisodeLog(gym.Wrapper):
    """Records how the current episode began (the reset's seed, or the env generator's
    state before an unseeded reset) and the actions since, so that a fresh env of the
    same options replays to the same state (``replay``): the single env's checkpoint.
    It changes nothing the env does."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.start: dict[str, Any] = {}
        self.actions: list[np.ndarray] = []

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        rng = None if seed is not None else generator_state(self.env.unwrapped.np_random)
        self.start = {"seed": seed, "options": options or None, "rng": rng}
        self.actions = []
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        self.actions.append(np.array(action, copy=True))
        return self.env.step(action)

    def replay(self, start: dict[str, Any], actions: np.ndarray) -> None:
        """Begin the episode as ``start`` says and take ``actions`` (steps, n)."""
        if start["rng"] is not None:
            self.env.unwrapped.np_random = generator_from_state(start["rng"])
        self.reset(seed=start["seed"], options=start["options"])
        for action in actions:
            self.step(action)


def _vec_chain(venv: VecEnv) -> list[VecEnv]:
    chain = [venv]
    while hasattr(chain[-1], "venv"):
        chain.append(chain[-1].venv)
    return chain


def _of_type(venv: VecEnv, kind: type) -> Any:
    return next((env for env in _vec_chain(venv) if isinstance(env, kind)), None)


def _put(arrays: dict[str, np.ndarray], prefix: str, value: Any) -> None:
    """``value`` (an array, a tensor, or a dict of them) under ``prefix``."""
    if isinstance(value, dict):
        for key, item in value.items():
            _put(arrays, f"{prefix}/{key}", item)
    elif isinstance(value, torch.Tensor):
        arrays[prefix] = value.detach().cpu().numpy().copy()
    else:
        arrays[prefix] = np.array(value, copy=True)


def _take(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The arrays under ``prefix/``, by the rest of their name."""
    start = prefix + "/"
    return {key[len(start) :]: value for key, value in arrays.items() if key.startswith(start)}


# ----- networks and optimisers ----------------------------------------------------------
def _parameters_state(model: BaseAlgorithm, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Store every module's and optimiser's tensors; return the optimisers' settings."""
    groups: dict[str, Any] = {}
    for name, state in model.get_parameters().items():
        if "param_groups" in state:  # an optimiser
            for index, moments in state["state"].items():
                for key, tensor in moments.items():
                    if not isinstance(tensor, torch.Tensor):
                        raise TypeError(f"{name}: cannot checkpoint a {type(tensor)} {key}")
                    _put(arrays, f"optimizer/{name}/{index}/{key}", tensor)
            groups[name] = state["param_groups"]
        else:
            _put(arrays, f"module/{name}", state)
    for name in model._get_torch_save_params()[1]:
        _put(arrays, f"variable/{name}", _attribute(model, name))
    return groups


def _attribute(model: BaseAlgorithm, dotted: str) -> Any:
    value: Any = model
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def _set_parameters(
    model: BaseAlgorithm, groups: dict[str, Any], arrays: dict[str, np.ndarray]
) -> None:
    params: dict[str, Any] = {}
    for name in model._get_torch_save_params()[0]:
        if name in groups:
            moments: dict[int, dict[str, torch.Tensor]] = {}
            for key, value in _take(arrays, f"optimizer/{name}").items():
                index, entry = key.split("/", 1)
                moments.setdefault(int(index), {})[entry] = torch.from_numpy(value.copy())
            params[name] = {"state": moments, "param_groups": [_group(g) for g in groups[name]]}
        else:
            tensors = _take(arrays, f"module/{name}")
            params[name] = {key: torch.from_numpy(value.copy()) for key, value in tensors.items()}
    model.set_parameters(params, exact_match=True, device=get_device("cpu"))
    for name in model._get_torch_save_params()[1]:
        _attribute(model, name).data.copy_(torch.from_numpy(arrays[f"variable/{name}"].copy()))


def _group(group: dict[str, Any]) -> dict[str, Any]:
    """An optimiser's param group from JSON: its pairs (Adam's betas) as tuples again."""
    return {k: tuple(v) if isinstance(v, list) and k != "params" else v for k, v in group.items()}


# ----- replay buffer ---------------------------------------------------------------------
def _buffer_state(buffer: ReplayBuffer, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    rows = buffer.buffer_size if buffer.full else buffer.pos
    record: dict[str, Any] = {"pos": int(buffer.pos), "full": bool(buffer.full), "rows": rows}
    if getattr(buffer, "copy_info_dict", False):
        failures = [[info.get("failure") for info in row] for row in buffer.infos[:rows]]
        names = sorted({name for row in failures for name in row if name is not None})
        codes = np.zeros((rows, buffer.n_envs), dtype=np.int8)
        for row, row_failures in enumerate(failures):
            codes[row] = [0 if name is None else names.index(name) + 1 for name in row_failures]
        arrays["replay_info_failure"] = codes
        record["info_failures"] = names
    for name in BUFFER_ROWS + HER_ROWS:
        value = getattr(buffer, name, None)
        if isinstance(value, dict):
            _put(arrays, f"replay/{name}", {key: item[:rows] for key, item in value.items()})
        elif value is not None:
            _put(arrays, f"replay/{name}", value[:rows])
    if hasattr(buffer, "_current_ep_start"):
        _put(arrays, "replay_current_ep_start", buffer._current_ep_start)
    return record


def _set_buffer(buffer: ReplayBuffer, record: dict[str, Any], arrays: dict[str, np.ndarray]):
    rows = int(record["rows"])
    for name in BUFFER_ROWS + HER_ROWS:
        value = getattr(buffer, name, None)
        targets = value if isinstance(value, dict) else {"": value}
        if value is None:
            continue
        for key, target in targets.items():
            source = arrays[f"replay/{name}/{key}" if key else f"replay/{name}"]
            if source.shape != (rows, *target.shape[1:]):
                raise ValueError(f"the checkpoint's replay {name} has shape {source.shape}")
            target[:rows] = source
    if hasattr(buffer, "_current_ep_start"):
        buffer._current_ep_start[:] = arrays["replay_current_ep_start"]
    if getattr(buffer, "copy_info_dict", False):
        _set_failures(buffer, record, arrays, rows)
    buffer.pos, buffer.full = int(record["pos"]), bool(record["full"])


def _set_failures(
    buffer: ReplayBuffer, record: dict[str, Any], arrays: dict[str, np.ndarray], rows: int
) -> None:
    """HER's info dicts of the first ``rows`` rows, each ``{"failure": name or None}``
    (ValueError if the checkpoint has none, or codes of another shape or range)."""
    names = [None, *record.get("info_failures", ())]
    codes = arrays.get("replay_info_failure")
    if codes is None or codes.shape != (rows, buffer.n_envs):
        raise ValueError("the checkpoint keeps no HER failures for this buffer")
    if codes.min(initial=0) < 0 or codes.max(initial=0) >= len(names):
        raise ValueError("the checkpoint's HER failure codes name no failure it lists")
    for row, row_codes in enumerate(codes):
        buffer.infos[row] = [{"failure": names[code]} for code in row_codes]


# ----- normaliser and env ----------------------------------------------------------------
def _statistics(normalizer: VecNormalize) -> dict[str, Any]:
    """VecNormalize's running statistics by name: ``obs/KEY`` per observation key (or
    ``obs/`` for a Box), ``ret`` for the returns."""
    obs = normalizer.obs_rms if isinstance(normalizer.obs_rms, dict) else {"": normalizer.obs_rms}
    return {**{f"obs/{key}": rms for key, rms in obs.items()}, "ret": normalizer.ret_rms}


def _normalizer_state(normalizer: VecNormalize, arrays: dict[str, np.ndarray]) -> None:
    for key, rms in _statistics(normalizer).items():
        _put(arrays, f"normalizer/{key}", {"mean": rms.mean, "var": rms.var, "count": rms.count})
    _put(arrays, "normalizer_returns", normalizer.returns)


def _set_normalizer(normalizer: VecNormalize, arrays: dict[str, np.ndarray]) -> None:
    for key, rms in _statistics(normalizer).items():
        saved = _take(arrays, f"normalizer/{key}")
        if saved["mean"].shape != np.shape(rms.mean):
            raise ValueError(f"the checkpoint's {key} statistics have another shape")
        rms.mean, rms.var = saved["mean"].copy(), saved["var"].copy()
        rms.count = float(saved["count"])
    normalizer.returns = arrays["normalizer_returns"].copy()


def env_state(venv: VecEnv, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The env's state: the native vector env's arrays and generators and VecMonitor's
    running episodes, or each single env's episode log (``EpisodeLog``), whose Monitor's
    running episode the replay rebuilds."""
    vector = _of_type(venv, SB3VectorEnv)
    if vector is not None:
        record, vector_arrays = vector.state()
        _put(arrays, "env", vector_arrays)
        monitor = _of_type(venv, VecMonitor)
        _put(arrays, "monitor/returns", monitor.episode_returns)
        _put(arrays, "monitor/lengths", monitor.episode_lengths)
        return {"vector": record, "episode_count": int(monitor.episode_count)}
    dummy = _of_type(venv, DummyVecEnv)
    episodes = []
    for index, env in enumerate(dummy.envs):
        if not isinstance(env, EpisodeLog):
            raise ValueError("a single env is checkpointed through its EpisodeLog wrapper")
        n = env.action_space.shape[0]
        _put(arrays, f"episode/{index}", np.array(env.actions, dtype=float).reshape(-1, n))
        episodes.append(env.start)
    return {"episodes": episodes}


def _set_env(venv: VecEnv, record: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    if "vector" in record:
        vector = _of_type(venv, SB3VectorEnv)
        if vector is None:
            raise ValueError("the checkpoint is of a native vector env run; this run has none")
        vector.set_state(record["vector"], _take(arrays, "env"))
        monitor = _of_type(venv, VecMonitor)
        monitor.episode_returns = arrays["monitor/returns"].copy()
        monitor.episode_lengths = arrays["monitor/lengths"].copy()
        monitor.episode_count = int(record["episode_count"])
        return
    dummy = _of_type(venv, DummyVecEnv)
    if dummy is None or len(dummy.envs) != len(record["episodes"]):
        raise ValueError("the checkpoint's envs are not this run's")
    for index, (env, start) in enumerate(zip(dummy.envs, record["episodes"], strict=True)):
        env.replay(start, arrays[f"episode/{index}"])


# ----- the whole ----------------------------------------------------------------------------
def run_state(model: BaseAlgorithm) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The state of ``model`` and its env (module doc) as JSON values and arrays."""
    arrays: dict[str, np.ndarray] = {}
    record: dict[str, Any] = {
        "num_timesteps": int(model.num_timesteps),
        "n_updates": int(model._n_updates),
        "episode_num": int(model._episode_num),
        "optimizers": _parameters_state(model, arrays),
    }
    for name in LAST:
        value = getattr(model, name, None)
        if value is not None:
            _put(arrays, f"last/{name}", value)
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        _normalizer_state(normalizer, arrays)
    buffer = getattr(model, "replay_buffer", None)
    if buffer is not None:
        record["replay"] = _buffer_state(buffer, arrays)
    record["env"] = env_state(model.get_env(), arrays)
    record["rng"], rng_arrays = global_rng_state()
    arrays.update(rng_arrays)
    record["action_space_rng"] = generator_state(model.action_space.np_random)
    if _is_sbx(model):
        from .sbx_state import jax_state

        record["jax"] = jax_state(model, arrays)
    return record, arrays


def set_run_state(model: BaseAlgorithm, record: dict[str, Any], arrays: dict[str, np.ndarray]):
    """Put ``run_state``'s record and arrays into ``model`` (built as the run built it,
    with its env): the env first (a replay draws from the env's generator only), the
    global generators last."""
    _set_env(model.get_env(), record["env"], arrays)
    _set_parameters(model, record["optimizers"], arrays)
    model.num_timesteps = int(record["num_timesteps"])
    model._n_updates = int(record["n_updates"])
    model._episode_num = int(record["episode_num"])
    for name in LAST:
        saved = _take(arrays, f"last/{name}")
        if saved:  # a Dict observation, in the order of its space
            keys = model.observation_space.spaces
            setattr(model, name, {key: saved[key].copy() for key in keys})
        elif f"last/{name}" in arrays:
            setattr(model, name, arrays[f"last/{name}"].copy())
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        _set_normalizer(normalizer, arrays)
    buffer = getattr(model, "replay_buffer", None)
    if (buffer is None) != ("replay" not in record):
        raise ValueError("the checkpoint's replay buffer does not fit this run")
    if buffer is not None:
        _set_buffer(buffer, record["replay"], arrays)
    set_global_rng_state(record["rng"], arrays)
    rng = generator_from_state(record["action_space_rng"])
    model.action_space.np_random.bit_generator.state = rng.bit_generator.state
    if _is_sbx(model) != ("jax" in record):
        raise ValueError("the checkpoint's networks are not of this run's library")
    if "jax" in record:
        from .sbx_state import set_jax_state

        set_jax_state(model, record["jax"], arrays)


def _is_sbx(model: BaseAlgorithm) -> bool:
    """Whether ``model`` is one of sbx's JAX algorithms (its networks in flax states,
    ``sbx_state``), without importing JAX for a stable-baselines3 one."""
    return type(model).__module__.split(".")[0] == "sbx"
