"""The safe files of a trained stable-baselines3 policy, read without unpickling anything:
``policy.json`` (algorithm, policy class by name, its keyword arguments, and the sha256
of the other two), the policy's weights as ``policy.safetensors`` and, when observations
were normalised, ``vecnormalize.json`` (VecNormalize's observation statistics). Every
size is capped and checked before anything is allocated."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from safetensors.torch import load_file, save
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import VecNormalize

from pkm_gym.files.atomic_files import write_bytes_atomic, write_text_atomic
from pkm_gym.files.nesting import loads_json

DESCRIPTION_FILE = "policy.json"
WEIGHTS_FILE = "policy.safetensors"
NORMALIZER_FILE = "vecnormalize.json"
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"sac": SAC, "ppo": PPO, "td3": TD3}
#: safetensors' names of the dtypes a policy's tensors have.
SAFETENSORS_DTYPES = {
    torch.float32: "F32",
    torch.float64: "F64",
    torch.float16: "F16",
    torch.bfloat16: "BF16",
    torch.int64: "I64",
    torch.int32: "I32",
    torch.bool: "BOOL",
}
#: The largest networks a policy.json may describe, checked before any is built: units
#: of one layer, layers of one network, critics (SAC, TD3) and parameters in all (every
#: network, target networks included; 10,000,000 float32 are 40 MB). The shipped models
#: hold at most 256 units a layer, 2 layers and 90,000 parameters.
MAX_LAYER_WIDTH = 4096
MAX_LAYERS = 16
MAX_CRITICS = 10
MAX_PARAMETERS = 10_000_000
#: The largest policy.json or vecnormalize.json read, and the largest safetensors header
#: (the shipped models' are under 3 kB), bytes.
MAX_JSON_BYTES = 1_000_000
#: The largest weights file: MAX_PARAMETERS as float64 and the largest header, bytes.
MAX_WEIGHTS_BYTES = 8 + MAX_JSON_BYTES + 8 * MAX_PARAMETERS
#: How a file that policy.json's hashes do not vouch for may still be loaded.
TRUST_HINT = "load it only if you trust it, with --trust-model (python: trust=True)"


@dataclass(frozen=True)
class ObservationNormalizer:
    """VecNormalize's observation scaling from its saved statistics, per Dict key."""

    means: dict[str, np.ndarray]
    variances: dict[str, np.ndarray]
    clip_obs: float
    epsilon: float

    def normalize_obs(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``obs`` with each saved key scaled as ``VecNormalize.normalize_obs`` does."""
        normalized = dict(obs)
        for key, mean in self.means.items():
            scaled = (obs[key] - mean) / np.sqrt(self.variances[key] + self.epsilon)
            normalized[key] = np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)
        return normalized


def _algorithm_name(model: BaseAlgorithm) -> str:
    for name, algorithm in ALGORITHMS.items():
        if isinstance(model, algorithm):
            return name
    raise ValueError(f"cannot save a {type(model).__name__}; supported: {sorted(ALGORITHMS)}")


def _policy_alias(model: BaseAlgorithm) -> str:
    for alias, policy_class in model.policy_aliases.items():
        if type(model.policy) is policy_class:
            return alias
    raise ValueError(f"{type(model.policy).__name__} is not a policy that SB3 names")


def _normalizer_record(normalizer: VecNormalize) -> dict[str, Any]:
    if not isinstance(normalizer.obs_rms, dict):
        raise ValueError("only the statistics of Dict observations are saved")
    return {
        "clip_obs": float(normalizer.clip_obs),
        "epsilon": float(normalizer.epsilon),
        "obs_rms": {
            key: {
                "mean": normalizer.obs_rms[key].mean.tolist(),
                "var": normalizer.obs_rms[key].var.tolist(),
            }
            for key in normalizer.norm_obs_keys
        },
    }


def save_policy(model: BaseAlgorithm, normalizer: VecNormalize | None, folder: Path) -> None:
    """Write ``model``'s policy (and ``normalizer``'s observation statistics when it
    normalises observations) into ``folder`` as the safe files."""
    description = {
        "algo": _algorithm_name(model),
        "policy": _policy_alias(model),
        "policy_kwargs": model.policy_kwargs,
    }
    try:
        json.dumps(description)
    except TypeError as error:
        raise ValueError(f"policy_kwargs must be plain JSON values: {error}") from error
    # Copies: safetensors refuses tensors that share memory (a shared features extractor).
    weights = {key: value.detach().clone() for key, value in model.policy.state_dict().items()}
    write_bytes_atomic(folder / WEIGHTS_FILE, save(weights))
    (folder / NORMALIZER_FILE).unlink(missing_ok=True)
    if normalizer is not None and normalizer.norm_obs:
        record = _normalizer_record(normalizer)
        write_text_atomic(folder / NORMALIZER_FILE, json.dumps(record, indent=2) + "\n")
    description["sha256"] = file_hashes(folder)
    write_text_atomic(folder / DESCRIPTION_FILE, json.dumps(description, indent=2) + "\n")


def file_sha256(path: Path) -> str:
    """The sha256 of ``path``'s bytes, hex, read 1 MiB at a time."""
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(2**20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_hashes(folder: Path) -> dict[str, str]:
    """File name -> sha256 of the weights and normaliser files in ``folder``: what
    policy.json records as ``sha256``."""
    names = (WEIGHTS_FILE, NORMALIZER_FILE)
    return {name: file_sha256(folder / name) for name in names if (folder / name).is_file()}


def _check_hash(folder: Path, description: dict[str, Any], name: str, trust: bool) -> None:
    """ValueError unless the file ``name`` in ``folder`` is the one the description's
    ``sha256`` records (a description without one predates them: not checked), or
    ``trust``; one it records must exist, and one beside it must be recorded."""
    recorded = description.get("sha256")
    if recorded is None or trust:
        return
    path, where = folder / name, folder / DESCRIPTION_FILE
    if not isinstance(recorded, dict) or not all(isinstance(v, str) for v in recorded.values()):
        raise ValueError(f"{where}: sha256 must map file names to hex digests")
    if name not in recorded:
        if path.is_file():
            raise ValueError(f"{path} is not among the files {where} records: {TRUST_HINT}")
        return
    if not path.is_file():
        raise ValueError(f"{where} records {name}, which is missing")
    actual = file_sha256(path)
    if actual != recorded[name]:
        raise ValueError(
            f"{path} is not the file {where} records (sha256 {actual[:12]}..., not "
            f"{recorded[name][:12]}...): it was changed after training; {TRUST_HINT}"
        )


def _read_json(path: Path) -> Any:
    """The JSON value in ``path`` (at most ``MAX_JSON_BYTES``); ValueError otherwise."""
    try:
        if path.stat().st_size > MAX_JSON_BYTES:
            raise ValueError(f"{path} is over MAX_JSON_BYTES ({MAX_JSON_BYTES})")
        return loads_json(path.read_text(), str(path))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"cannot read {path}: {error}") from error


def _description(folder: Path) -> dict[str, Any]:
    """``folder``'s policy.json; ValueError unless it is a JSON object."""
    description = _read_json(folder / DESCRIPTION_FILE)
    if not isinstance(description, dict):
        raise ValueError(f"{folder / DESCRIPTION_FILE} is not a JSON object")
    return description


def _constant_rate(_progress: float) -> float:
    return 0.0  # the optimiser that SB3 policies build is never stepped here


@contextmanager
def _cannot_load(folder: Path) -> Iterator[None]:
    """Any error of the block (bad kwargs, a missing or bad file, misfitting weights) as
    one ValueError naming ``folder``."""
    try:
        yield
    except Exception as error:
        raise ValueError(f"cannot load the policy in {folder}: {error}") from error


def _check_sizes(kwargs: dict[str, Any], path: Path) -> None:
    """ValueError naming the limit that ``kwargs``' ``net_arch`` (a list of widths, or a
    dict of them per network) or ``n_critics`` exceeds; read before anything is built."""
    arch = kwargs.get("net_arch", [])
    for net in arch.values() if isinstance(arch, dict) else [arch]:
        if not isinstance(net, list):
            continue
        if len(net) > MAX_LAYERS:
            raise ValueError(
                f"{path}: net_arch has a network of {len(net)} layers, over MAX_LAYERS "
                f"({MAX_LAYERS})"
            )
        for width in net:
            if isinstance(width, int) and width > MAX_LAYER_WIDTH:
                raise ValueError(
                    f"{path}: net_arch has a layer of {width} units, over MAX_LAYER_WIDTH "
                    f"({MAX_LAYER_WIDTH})"
                )
    critics = kwargs.get("n_critics", 2)
    if isinstance(critics, int) and critics > MAX_CRITICS:
        raise ValueError(f"{path}: n_critics={critics} is over MAX_CRITICS ({MAX_CRITICS})")


def _on_meta(
    policy_class: type[BasePolicy], env: gym.Env, kwargs: dict[str, Any]
) -> dict[str, torch.Tensor]:
    """The state dict that ``policy_class(**kwargs)`` builds for ``env`` (every network,
    target networks included), built on torch's meta device: shapes and dtypes, no
    memory for the numbers."""

    class OnMeta(policy_class):  # SB3 moves each sub-network to the policy's device
        @property
        def device(self) -> torch.device:
            return torch.device("meta")

    with torch.device("meta"):
        policy = OnMeta(env.observation_space, env.action_space, _constant_rate, **kwargs)
    return policy.state_dict()


def _check_weights(path: Path, expected: dict[str, torch.Tensor], trust: bool) -> None:
    """ValueError unless the safetensors file ``path`` declares, in its header alone,
    the tensors of ``expected`` by name and shape, and (unless ``trust``) dtype."""
    if path.stat().st_size > MAX_WEIGHTS_BYTES:
        raise ValueError(f"{path} is over MAX_WEIGHTS_BYTES ({MAX_WEIGHTS_BYTES})")
    with open(path, "rb") as file:
        size = int.from_bytes(file.read(8), "little")
        if not 0 < size <= MAX_JSON_BYTES:
            raise ValueError(
                f"{path} is not a safetensors file of at most {MAX_JSON_BYTES} header bytes"
            )
        try:
            header = loads_json(file.read(size), str(path))
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise ValueError(f"{path} is not a safetensors file (its header is no JSON)") from None
    if not isinstance(header, dict):
        raise ValueError(f"{path} is not a safetensors file (its header is no JSON object)")
    header.pop("__metadata__", None)
    missing, unknown = sorted(set(expected) - set(header)), sorted(set(header) - set(expected))
    if missing or unknown:
        raise ValueError(
            f"{path} does not hold the policy's tensors: missing {missing}, unknown {unknown}"
        )
    for name, tensor in expected.items():
        declared = header[name] if isinstance(header[name], dict) else {}
        if declared.get("shape") != list(tensor.shape):
            raise ValueError(
                f"{path}: {name} has shape {declared.get('shape')}, not the "
                f"{list(tensor.shape)} the policy builds"
            )
        wanted = SAFETENSORS_DTYPES.get(tensor.dtype, str(tensor.dtype))
        if declared.get("dtype") != wanted and not trust:
            raise ValueError(
                f"{path}: {name} has dtype {declared.get('dtype')}, not the {wanted} the "
                f"policy builds; {TRUST_HINT}"
            )


def load_policy(folder: Path, env: gym.Env, trust: bool = False) -> BasePolicy:
    """The policy saved in ``folder``, built for ``env``'s spaces on the CPU; ValueError
    when a file is missing or malformed, the networks are over the size limits, or the
    weights do not fit those spaces: each tensor's name and shape, and, unless
    ``trust``, its dtype and the weights file's sha256 against policy.json's. Sizes,
    names and shapes are checked before anything is allocated."""
    path = folder / DESCRIPTION_FILE
    description = _description(folder)
    algo, alias = description.get("algo"), description.get("policy")
    if algo not in ALGORITHMS:
        raise ValueError(f"{path}: algo {algo!r} is not one of {sorted(ALGORITHMS)}")
    aliases = ALGORITHMS[algo].policy_aliases
    if alias not in aliases:
        raise ValueError(f"{path}: policy {alias!r} is not one of {sorted(aliases)}")
    kwargs = description.get("policy_kwargs", {})
    if not isinstance(kwargs, dict):
        raise ValueError(f"{path}: policy_kwargs must be a JSON object")
    _check_sizes(kwargs, path)
    policy_class = aliases[alias]
    with _cannot_load(folder):
        expected = _on_meta(policy_class, env, kwargs)
    count = sum(tensor.numel() for tensor in expected.values())
    if count > MAX_PARAMETERS:
        raise ValueError(
            f"{path}: the policy would hold {count} parameters, over MAX_PARAMETERS "
            f"({MAX_PARAMETERS})"
        )
    weights = folder / WEIGHTS_FILE
    if not weights.is_file():
        raise ValueError(f"cannot load the policy in {folder}: no {WEIGHTS_FILE}")
    _check_hash(folder, description, WEIGHTS_FILE, trust)
    _check_weights(weights, expected, trust)
    with _cannot_load(folder):
        policy = policy_class(env.observation_space, env.action_space, _constant_rate, **kwargs)
        policy.load_state_dict(load_file(weights, device="cpu"), strict=True)
    policy.set_training_mode(False)
    return policy


Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Statistics(BaseModel):
    """One observation key's running mean and variance (VecNormalize's ``obs_rms``)."""

    model_config = ConfigDict(strict=True, extra="forbid")

    mean: list[Finite]
    var: list[Annotated[Finite, Field(ge=0)]]


class NormalizerFile(BaseModel):
    """vecnormalize.json: what ``ObservationNormalizer`` scales with: finite statistics,
    non-negative variances, ``clip_obs`` > 0 and ``epsilon`` > 0 (both in the
    normalised units), at least one key."""

    model_config = ConfigDict(strict=True, extra="forbid")

    clip_obs: Annotated[Finite, Field(gt=0)]
    epsilon: Annotated[Finite, Field(gt=0)]
    obs_rms: Annotated[dict[str, _Statistics], Field(min_length=1)]


def load_normalizer(
    folder: Path, env: gym.Env, trust: bool = False
) -> ObservationNormalizer | None:
    """The observation statistics saved in ``folder``, or None when it has none (and
    policy.json records none); ValueError when they are malformed (``NormalizerFile``),
    do not fit ``env``'s observation space or, unless ``trust``, are not the file whose
    sha256 policy.json records."""
    path = folder / NORMALIZER_FILE
    _check_hash(folder, _description(folder), NORMALIZER_FILE, trust)
    if not path.is_file():
        return None
    try:
        record = NormalizerFile.model_validate(_read_json(path))
    except ValidationError as error:
        first = error.errors()[0]
        name = ".".join(map(str, first["loc"])) or "the file"
        raise ValueError(
            f"{path} does not hold VecNormalize statistics: {name}: {first['msg']}"
        ) from None
    means = {key: np.asarray(rms.mean, dtype=float) for key, rms in record.obs_rms.items()}
    variances = {key: np.asarray(rms.var, dtype=float) for key, rms in record.obs_rms.items()}
    space = env.observation_space
    for key, mean in means.items():
        known = isinstance(space, spaces.Dict) and key in space.spaces
        wanted = space[key].shape if known else None
        if wanted is None or mean.shape != wanted or variances[key].shape != wanted:
            raise ValueError(f"{path}: statistics of {key!r} do not fit the observation {space}")
    return ObservationNormalizer(means, variances, record.clip_obs, record.epsilon)
