"""The JAX implementations of SAC, TQC and CrossQ (``sbx``, the ``sbx`` extra) on pkm-gym
envs, as ``pkm-gym train --algo sbx-sac|sbx-tqc|sbx-crossq``: what ``training.train``
needs to run them (the model, the effective hyperparameters, the record's additions) and
the export of the trained actor.

A run is trained, checkpointed and resumed as an SB3 one (``training``; the JAX state in
``sbx_state``) and writes the same files: the policy in the safe format that
``sb3:FOLDER`` loads (the trained actor as a stable-baselines3 SAC policy, see
``export_policy``), sbx's own ``model.zip`` and ``model_vecnormalize.pkl`` (pickles: they
load only with trust, with ``sbx.SAC.load`` and so on), the learning curve and
``training.json``. Hyperparameters come from the ``[sbx-*]`` tables of
``rl_hyperparams.toml``; ``gradient_steps = -1`` there means one gradient step per env
step (an update-to-data ratio of 1) whatever the number of arms, which the record states
as ``update_to_data``. sbx takes the goal-conditioned Dict observation as it is
(``MultiInputPolicy`` concatenates its keys in the space's order) and samples SB3's
``HerReplayBuffer``; no flattening wrapper is needed.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from ..models.policy_files import save_policy
from .hyperparameters import REPLAY_BUFFERS, SBX_ALGORITHMS, hyperparameters

if TYPE_CHECKING:
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

INSTALL_HINT = "the sbx algorithms need the sbx extra: pip install 'pkm-gym[rl,sbx]'"


def sbx_class(algo: str) -> type[OffPolicyAlgorithm]:
    """The sbx algorithm class of ``algo`` (a key of ``SBX_ALGORITHMS``); ValueError for
    another name or when sbx is not installed."""
    if algo not in SBX_ALGORITHMS:
        raise ValueError(f"unknown sbx algo {algo!r}; valid: {sorted(SBX_ALGORITHMS)}")
    try:
        import sbx
    except ImportError as error:
        raise ValueError(f"{INSTALL_HINT} ({error})") from error
    return getattr(sbx, SBX_ALGORITHMS[algo])


def sbx_hyperparameters(algo: str) -> dict[str, Any]:
    """The ``[algo]`` table of ``rl_hyperparams.toml`` (``algo`` e.g. ``"sbx-sac"``)."""
    if algo not in SBX_ALGORITHMS:
        raise ValueError(f"unknown sbx algo {algo!r}; valid: {sorted(SBX_ALGORITHMS)}")
    return hyperparameters(algo)


def gradient_steps(hp: dict[str, Any], num_envs: int) -> int:
    """Gradient steps per training call: the table's ``gradient_steps``, with SB3's -1
    read as one per env step of the call (``train_freq`` steps of ``num_envs`` arms)."""
    steps = int(hp.get("gradient_steps", 1))
    return steps if steps >= 0 else int(hp.get("train_freq", 1)) * num_envs


def update_to_data(hp: dict[str, Any], num_envs: int) -> float:
    """Gradient steps per env step (transition stored) of ``hp`` on ``num_envs`` arms."""
    return gradient_steps(hp, num_envs) / (int(hp.get("train_freq", 1)) * num_envs)


def effective_hyperparameters(
    hp: dict[str, Any], env_id: str, env_kwargs: dict[str, Any], num_envs: int
) -> dict[str, Any]:
    """``hp`` with ``learning_starts`` raised to one episode of every arm where hindsight
    replay needs it (it samples only finished episodes, and the arms start together)."""
    if hp.get("replay_buffer_class") != "HerReplayBuffer":
        return hp
    episode = int(env_kwargs.get("max_episode_steps", gym.spec(env_id).max_episode_steps))
    starts = max(int(hp.get("learning_starts", 100)), episode * num_envs)
    return {**hp, "learning_starts": starts}


def build_sbx_model(algo: str, hp: dict[str, Any], venv: VecEnv, seed: int) -> OffPolicyAlgorithm:
    """The sbx model of ``algo`` with the hyperparameters ``hp`` on ``venv``."""
    kwargs = {k: copy.deepcopy(v) for k, v in hp.items() if k not in ("policy", "normalize")}
    if "replay_buffer_class" in kwargs:
        name = kwargs["replay_buffer_class"]
        if name not in REPLAY_BUFFERS:
            raise ValueError(f"unknown replay_buffer_class {name!r}; valid: {list(REPLAY_BUFFERS)}")
        kwargs["replay_buffer_class"] = REPLAY_BUFFERS[name]
    return sbx_class(algo)(hp["policy"], venv, seed=seed, device="cpu", verbose=0, **kwargs)


def _affine_of_batch_renorm(params: dict, stats: dict) -> tuple[np.ndarray, np.ndarray]:
    """A BatchRenorm layer at evaluation (running statistics) as x * a + b: ``(a, b)``."""
    scale = np.asarray(params["scale"], dtype=np.float64)
    a = scale / np.sqrt(np.asarray(stats["var"], dtype=np.float64) + 1e-3)  # sbx's epsilon
    b = np.asarray(params["bias"], dtype=np.float64) - np.asarray(stats["mean"]) * a
    return a, b


def actor_layers(model: OffPolicyAlgorithm) -> list[tuple[np.ndarray, np.ndarray]]:
    """The actor's dense layers as (kernel (in, out), bias) in float64: the hidden layers
    (each followed by the activation), then the mean and the log-std heads. CrossQ's
    BatchRenorm layers, affine at evaluation, are folded into the layer each feeds."""
    state = model.policy.actor_state
    # SAC and TQC keep flax's {"params": ...}; CrossQ the inner dict (its statistics apart).
    params = state.params.get("params", state.params)
    count = sum(1 for name in params if name.startswith("Dense_"))
    layers = [
        (
            np.asarray(params[f"Dense_{i}"]["kernel"], dtype=np.float64),
            np.asarray(params[f"Dense_{i}"]["bias"], dtype=np.float64),
        )
        for i in range(count)
    ]
    if not hasattr(state, "batch_stats"):
        return layers
    if not getattr(model.policy.actor, "use_batch_norm", True):
        raise ValueError("only a CrossQ actor with batch renormalisation is exported")
    stats = state.batch_stats
    hidden = count - 2
    # BatchRenorm_i feeds Dense_i (i < hidden) or, the last one, both heads.
    folded = []
    for i, (kernel, bias) in enumerate(layers):
        a, b = _affine_of_batch_renorm(
            params[f"BatchRenorm_{min(i, hidden)}"], stats[f"BatchRenorm_{min(i, hidden)}"]
        )
        folded.append((a[:, None] * kernel, bias + b @ kernel))
    return folded


def export_policy(model: OffPolicyAlgorithm, normalizer: VecNormalize | None, folder: Path) -> None:
    """Write the sbx ``model``'s actor into ``folder`` in the safe format, as the actor of
    a stable-baselines3 SAC ``MultiInputPolicy`` (same ReLU layers, the Dict keys
    concatenated in the same order, deterministic action tanh(mean)), so that
    ``sb3:FOLDER`` runs it. Its one critic is zeros: the critics stay in ``model.zip``."""
    layers = actor_layers(model)
    arch = [kernel.shape[1] for kernel, _ in layers[:-2]]
    shell = SAC(
        "MultiInputPolicy",
        model.get_env(),
        buffer_size=1,
        policy_kwargs={"net_arch": arch, "n_critics": 1},
        device="cpu",
    )
    weights = {key: torch.zeros_like(value) for key, value in shell.policy.state_dict().items()}
    names = [f"actor.latent_pi.{2 * i}" for i in range(len(arch))] + ["actor.mu", "actor.log_std"]
    for name, (kernel, bias) in zip(names, layers, strict=True):
        weights[f"{name}.weight"] = torch.from_numpy(kernel.T.astype(np.float32))
        weights[f"{name}.bias"] = torch.from_numpy(bias.astype(np.float32))
    shell.policy.load_state_dict(weights, strict=True)
    save_policy(shell, normalizer, folder)


def sbx_record(record: dict[str, Any], model: OffPolicyAlgorithm, hp: dict[str, Any]) -> dict:
    """``training.json``'s ``record`` of a finished session of an sbx run with what it
    adds: gradient steps done, the update-to-data ratio, the effective
    ``learning_starts`` (``hp``: the hyperparameters the model was built with), the
    sbx and JAX versions and JAX's devices."""
    import jax
    import sbx

    return {
        **record,
        "gradient_steps_done": int(model._n_updates),
        "update_to_data": update_to_data(hp, int(record["num_envs"])),
        "learning_starts": int(hp["learning_starts"]),
        "versions": {**record["versions"], "sbx": sbx.__version__, "jax": jax.__version__},
        "machine": {**record["machine"], "jax_devices": [str(d) for d in jax.devices()]},
    }
