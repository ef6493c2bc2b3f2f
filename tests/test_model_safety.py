"""Model files cannot run code: shipped models load from the package in a format that holds
no pickle (and give the actions the original SB3 zips gave), a doctored SB3 zip or
VecNormalize pickle is refused unless trusted and never run by default, a file in the
working directory cannot stand in for a shipped model, and a model runs only on the env
it was trained for."""

from __future__ import annotations

import base64
import json
import pickle
import re
import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from pkm_gym import controllers  # noqa: E402
from pkm_gym.cli import main  # noqa: E402
from pkm_gym.controllers.models.shipped_models import MODELS_DIR, shipped_models  # noqa: E402

REFERENCE = Path(__file__).parent / "data" / "shipped_model_actions.npz"
SAC_3J = "puma560_eye_to_hand_3j_sac"
#: The models converted from SB3 zips, whose reference actions REFERENCE holds.
CONVERTED = (SAC_3J, "puma560_eye_to_hand_3j_ppo", "puma560_eye_to_hand_6j_sac")
#: PPO at 2M env steps on the held-out protocol's envs (docs/learned.md), normalised.
PPO_2M = tuple(f"puma560_eye_to_hand_{n}j_ppo_2m_s{seed}" for n in (3, 6) for seed in (0, 1, 2))
#: sbx's SAC at 2M env steps (benchmarks/learning/rl_budget.py), its actor exported.
SAC_2M = tuple(f"puma560_eye_to_hand_{n}j_sac_2m_s{seed}" for n in (3, 6) for seed in (0, 1, 2))
#: The models written in the safe format by training itself (docs/learned.md).
TRAINED_SAFE = (
    "puma560_eye_to_hand_3j_dagger",
    "puma560_eye_to_hand_6j_dagger",
    "puma560_eye_in_hand_3j_dagger",
    "puma560_eye_to_hand_6j_dagger_10k_s0",
    "puma560_eye_to_hand_6j_dagger_10k_s1",
    "puma560_eye_to_hand_6j_dagger_10k_s2",
    "puma560_eye_to_hand_6j_dagger_exact_10k_s0",
    "puma560_eye_to_hand_6j_dagger_exact_10k_s1",
    "puma560_eye_to_hand_6j_dagger_exact_10k_s2",
    "puma560_eye_to_hand_6j_dagger_exact_20k_s0",
    "puma560_eye_to_hand_6j_dagger_exact_20k_s1",
    "puma560_eye_to_hand_6j_dagger_exact_20k_s2",
    "puma560_eye_to_hand_3j_sac_log",
    "puma560_eye_to_hand_3j_ppo_log",
    *PPO_2M,
    *SAC_2M,
)
OBS_KEYS = ("achieved_goal", "desired_goal", "observation")


class Payload:
    """Unpickling this writes ``path``: what a doctored model file would do instead."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return exec, (f"open({str(self.path)!r}, 'w').write('ran')",)


def doctored_zip(path: Path, marker: Path) -> Path:
    """An SB3 model file whose pickled ``policy_class`` entry runs ``Payload``."""
    serialized = base64.b64encode(pickle.dumps(Payload(marker))).decode()
    data = {"policy_class": {":type:": "<class 'type'>", ":serialized:": serialized}}
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("data", json.dumps(data))
        archive.writestr("_stable_baselines3_version", "2.9.2")
    return path


def doctored_folder(folder: Path, marker: Path) -> Path:
    """A folder laid out as ``pkm-gym train --out`` leaves SB3's files, all doctored."""
    folder.mkdir(parents=True, exist_ok=True)
    doctored_zip(folder / "model.zip", marker)
    (folder / "model_vecnormalize.pkl").write_bytes(pickle.dumps(Payload(marker)))
    return folder


def env_of(name: str, **changes) -> gym.Env:
    record = json.loads((MODELS_DIR / name / "training.json").read_text())
    return gym.make(record["env_id"], **{**record["env_kwargs"], **changes})


@pytest.fixture
def marker(tmp_path) -> Path:
    return tmp_path / "payload-ran"


def test_the_payload_is_real(tmp_path, marker) -> None:
    pickle.loads(pickle.dumps(Payload(marker)))
    assert marker.read_text() == "ran"


def test_shipped_models_hold_no_pickle_and_load_without_unpickling(monkeypatch) -> None:
    assert set(shipped_models()) == {*CONVERTED, *TRAINED_SAFE}
    files = {path.suffix for path in MODELS_DIR.rglob("*") if path.is_file()}
    assert files == {".json", ".safetensors", ".csv", ".png"}

    def refuse(*args, **kwargs):
        raise AssertionError("a shipped model was unpickled")

    envs = {name: env_of(name) for name in shipped_models()}
    for name, env in envs.items():  # first with no patch: torch imports some modules lazily
        controllers.make(f"sb3:{name}", env)
    for target in ("pickle.load", "pickle.loads", "torch.load", "cloudpickle.loads"):
        monkeypatch.setattr(target, refuse)
    for name, env in envs.items():
        assert controllers.make(f"sb3:{name}", env).policy is not None


#: How far (absolute, in action units of [-1, 1]) a network's float32 action may differ
#: from one recorded on another machine: torch picks its matrix kernels by CPU (AVX2,
#: AVX-512) and thread count, and their sums round differently (1.2e-7 to 6e-7 seen
#: between two x86-64 CPUs), so bit-for-bit equality holds only on the recording CPU.
#: A converted model with a wrong weight, or a wrong normaliser, is off by far more.
KERNEL_TOLERANCE = 1e-5


@pytest.mark.parametrize("name", CONVERTED)
def test_shipped_models_act_as_the_original_zips(name) -> None:
    """Reference actions of the SB3 zips the models were trained to, recorded on these
    observations before the zips were converted and removed; equal within float32
    kernel rounding (``KERNEL_TOLERANCE``)."""
    reference = np.load(REFERENCE)
    controller = controllers.make(f"sb3:{name}", env_of(name))
    expected = reference[f"{name}/actions"]
    assert len(expected) >= 10
    for index, action in enumerate(expected):
        obs = {key: reference[f"{name}/{key}"][index] for key in OBS_KEYS}
        np.testing.assert_allclose(controller.act_batch(obs), action, rtol=0, atol=KERNEL_TOLERANCE)


def test_the_kernel_tolerance_catches_a_changed_weight() -> None:
    """The tolerance is far below what a wrong model gives: the first layer of the
    3-joint SAC actor scaled by 1 % moves some reference action by ten times it."""
    import torch

    reference = np.load(REFERENCE)
    controller = controllers.make(f"sb3:{SAC_3J}", env_of(SAC_3J))
    with torch.no_grad():
        weight = next(controller.policy.actor.parameters())
        weight *= 1.01
    moved = 0.0
    for index, action in enumerate(reference[f"{SAC_3J}/actions"]):
        obs = {key: reference[f"{SAC_3J}/{key}"][index] for key in OBS_KEYS}
        moved = max(moved, float(np.abs(controller.act_batch(obs) - action).max()))
    assert moved > 10 * KERNEL_TOLERANCE


def test_doctored_zip_is_refused_unless_trusted_and_never_run(tmp_path, marker) -> None:
    env = env_of(SAC_3J)
    model = doctored_zip(tmp_path / "model.zip", marker)
    folder = doctored_folder(tmp_path / "run", marker)
    for spec in (f"sb3:{model}", f"sb3:{folder}", f"sb3:{folder}/model.zip"):
        with pytest.raises(ValueError, match="pickle file.*--trust-model"):
            controllers.make(spec, env)
    assert not marker.exists()
    with pytest.raises(ValueError):  # trust: the file is unpickled, and so runs
        controllers.make(f"sb3:{model}", env, trust=True)
    assert marker.read_text() == "ran"


def test_doctored_pickles_beside_safe_files_are_never_read(tmp_path, marker) -> None:
    folder = tmp_path / "mine"
    shutil.copytree(MODELS_DIR / SAC_3J, folder)
    doctored_folder(folder, marker)
    controller = controllers.make(f"sb3:{folder}", env_of(SAC_3J))
    obs, info = controller.env.reset(seed=0)
    controller.reset(obs, info)
    assert controller.env.action_space.contains(controller.act(obs, info))
    assert not marker.exists()


def test_working_directory_cannot_shadow_a_shipped_model(tmp_path, marker, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    doctored_zip(tmp_path / SAC_3J, marker)
    doctored_folder(tmp_path / "puma560_eye_to_hand_3j_ppo", marker)
    for name in (SAC_3J, "puma560_eye_to_hand_3j_ppo"):
        controller = controllers.make(f"sb3:{name}", env_of(name), trust=True)
        assert controller.path == MODELS_DIR / name
    with pytest.raises(ValueError, match=r"no shipped model 'mine'.*\./mine"):
        controllers.make("sb3:mine", env_of(SAC_3J))
    assert not marker.exists()


def test_a_model_runs_only_on_the_env_it_was_trained_for() -> None:
    with pytest.raises(ValueError, match="n_joints=3; this env has n_joints=6"):
        controllers.make(f"sb3:{SAC_3J}", env_of(SAC_3J, n_joints=6))
    with pytest.raises(ValueError, match="max_step=0.05; this env has max_step=0.1"):
        controllers.make(f"sb3:{SAC_3J}", env_of(SAC_3J, max_step=0.1))
    js10 = gym.make("pkm_gym/Js10EyeToHand-v0", n_joints=3)
    with pytest.raises(
        ValueError, match="trained on pkm_gym/Puma560EyeToHand-v0, not pkm_gym/Js10"
    ):
        controllers.make(f"sb3:{SAC_3J}", js10)
    # The task distribution, scoring and noise may differ.
    changes = {"start_within_rad": 0.3, "pixel_noise": 0.5, "privileged_info": True}
    env = gym.make("pkm_gym/Puma560EyeToHand-v0", n_joints=3, **changes)
    assert controllers.make(f"sb3:{SAC_3J}", env).policy is not None


@pytest.mark.parametrize("command", ["bench", "video"])
def test_commands_refuse_a_doctored_model_unless_trusted(tmp_path, marker, capsys, command):
    model = doctored_zip(tmp_path / "model.zip", marker)
    env = ["--env", "pkm_gym/Puma560EyeToHand-v0", "--env-kwargs", '{"n_joints": 3}']
    if command == "bench":
        argv = ["bench", *env, "--seeds", "0", "--controllers", f"sb3:{model}", "--quiet"]
        argv += ["--out", str(tmp_path / "run")]
    else:
        argv = ["video", *env, "--controller", f"sb3:{model}", "--out", str(tmp_path / "v.mp4")]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    line = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2 and "\n" not in line
    assert "--trust-model" in line and "Traceback" not in line
    assert not marker.exists()
    with pytest.raises(SystemExit):  # trusted: unpickled (it then is no model)
        main([*argv, "--trust-model"])
    assert marker.read_text() == "ran"


def _copy_with(tmp_path: Path, name: str, **kwargs) -> Path:
    """A copy of the shipped model ``name`` whose policy.json has ``kwargs`` as policy_kwargs."""
    folder = tmp_path / name
    shutil.copytree(MODELS_DIR / name, folder)
    description = json.loads((folder / "policy.json").read_text())
    (folder / "policy.json").write_text(json.dumps({**description, "policy_kwargs": kwargs}))
    return folder


@pytest.mark.parametrize(
    ("name", "kwargs", "message"),
    [
        (SAC_3J, {"net_arch": [40000, 40000]}, "a layer of 40000 units, over MAX_LAYER_WIDTH"),
        (
            "puma560_eye_to_hand_3j_ppo",
            {"net_arch": {"pi": [64], "vf": [64, 40000]}},
            "a layer of 40000 units, over MAX_LAYER_WIDTH (4096)",
        ),
        (SAC_3J, {"net_arch": [8] * 17}, "a network of 17 layers, over MAX_LAYERS (16)"),
        (SAC_3J, {"net_arch": [64, 64], "n_critics": 1000}, "over MAX_CRITICS (10)"),
        (SAC_3J, {"net_arch": [4096] * 16}, "1259343882 parameters, over MAX_PARAMETERS"),
    ],
)
def test_a_policy_too_large_is_refused_before_it_is_built(tmp_path, name, kwargs, message):
    folder = _copy_with(tmp_path, name, **kwargs)
    with pytest.raises(ValueError, match=re.escape(message)) as error:
        controllers.make(f"sb3:{folder}", env_of(name))
    assert str(error.value).startswith(f"{folder / 'policy.json'}: ")


@pytest.mark.parametrize("file", ["policy.json", "vecnormalize.json"])
def test_a_deeply_nested_model_file_is_one_error(tmp_path, file) -> None:
    from pkm_gym.controllers.models.policy_files import load_normalizer

    folder = tmp_path / SAC_3J
    shutil.copytree(MODELS_DIR / SAC_3J, folder)
    record = json.loads((folder / file).read_text())
    for deep in ("[" * 100_000 + "]" * 100_000, '{"a": ' * 65 + "1" + "}" * 65):
        (folder / file).write_text(json.dumps(record)[:-1] + f', "deep": {deep}}}')
        with pytest.raises(ValueError, match=f"^{re.escape(str(folder / file))} is nested deeper"):
            if file == "policy.json":
                controllers.make(f"sb3:{folder}", env_of(SAC_3J))
            else:  # trusted: read past its hash, which no longer matches
                load_normalizer(folder, env_of(SAC_3J), trust=True)


def test_shipped_models_record_the_sha256_of_their_files() -> None:
    from pkm_gym.controllers.models.policy_files import file_sha256

    for name in (*CONVERTED, *TRAINED_SAFE):
        folder = MODELS_DIR / name
        recorded = json.loads((folder / "policy.json").read_text())["sha256"]
        files = {"policy.safetensors", *(["vecnormalize.json"] if name in NORMALISED else [])}
        assert set(recorded) == files, name
        assert all(recorded[file] == file_sha256(folder / file) for file in files), name


NORMALISED = (SAC_3J, "puma560_eye_to_hand_3j_ppo", "puma560_eye_to_hand_6j_sac")
NORMALISED += ("puma560_eye_to_hand_3j_sac_log", "puma560_eye_to_hand_3j_ppo_log")
NORMALISED += PPO_2M + SAC_2M


def _doctored_weights(tmp_path: Path, change, hashes: bool = True) -> Path:
    """A copy of the 3-joint SAC model whose weights ``change`` (a function of the
    tensors) rewrote; ``hashes=False``: policy.json without its sha256, as written before
    hashes were recorded."""
    from safetensors.torch import load_file, save_file

    folder = tmp_path / "doctored"
    shutil.copytree(MODELS_DIR / SAC_3J, folder)
    weights = load_file(folder / "policy.safetensors")
    save_file(change(weights), folder / "policy.safetensors")
    if not hashes:
        description = json.loads((folder / "policy.json").read_text())
        del description["sha256"]
        (folder / "policy.json").write_text(json.dumps(description))
    return folder


SQUARE = "actor.latent_pi.2.weight"  # 64 x 64: transposed, its shape is unchanged


def _transposed(weights: dict) -> dict:
    assert weights[SQUARE].shape == (64, 64)
    return weights | {SQUARE: weights[SQUARE].T.contiguous()}


def _as_int32(weights: dict) -> dict:
    return weights | {SQUARE: weights[SQUARE].to(dtype=__import__("torch").int32)}


def _changed_byte(weights: dict) -> dict:
    changed = weights[SQUARE].clone()
    changed[0, 0] += 1e-3
    return weights | {SQUARE: changed}


@pytest.mark.parametrize("change", [_transposed, _as_int32, _changed_byte])
def test_a_doctored_weight_file_is_refused_unless_trusted(tmp_path, change) -> None:
    from pkm_gym.controllers.models.policy_files import load_policy

    folder = _doctored_weights(tmp_path, change)
    env = env_of(SAC_3J)
    with pytest.raises(ValueError, match="is not the file .*policy.json records .*--trust-model"):
        controllers.make(f"sb3:{folder}", env)
    trusted = load_policy(folder, env, trust=True)  # trust: loaded as it is
    assert trusted is not None
    if change is not _as_int32:  # a trusted model of the right dtype runs as a controller
        assert controllers.make(f"sb3:{folder}[trust=true]", env).policy is not None


def test_without_hashes_dtypes_names_and_shapes_are_still_checked(tmp_path) -> None:
    import torch

    from pkm_gym.controllers.models.policy_files import load_policy

    env = env_of(SAC_3J)
    folder = _doctored_weights(tmp_path / "int", _as_int32, hashes=False)
    with pytest.raises(ValueError, match=f"{SQUARE} has dtype I32, not the F32 the policy builds"):
        load_policy(folder, env)
    assert load_policy(folder, env, trust=True) is not None  # trust: cast as torch casts
    wider = _doctored_weights(tmp_path / "wide", lambda w: w | {SQUARE: torch.zeros(64, 65)}, False)
    with pytest.raises(
        ValueError, match=re.escape(f"{SQUARE} has shape [64, 65], not the [64, 64]")
    ):
        load_policy(wider, env, trust=True)
    fewer = _doctored_weights(
        tmp_path / "less", lambda w: {k: v for k, v in w.items() if k != SQUARE}, False
    )
    with pytest.raises(ValueError, match=re.escape(f"missing ['{SQUARE}'], unknown []")):
        load_policy(fewer, env, trust=True)
    # A transposed square matrix fits by shape and dtype: only the hash catches it.
    assert load_policy(_doctored_weights(tmp_path / "t", _transposed, False), env) is not None


def _with_statistics(tmp_path: Path, change) -> Path:
    folder = tmp_path / "normaliser"
    shutil.copytree(MODELS_DIR / SAC_3J, folder)
    record = json.loads((folder / "vecnormalize.json").read_text())
    change(record)
    (folder / "vecnormalize.json").write_text(json.dumps(record))
    return folder


def _set(path: str, value):
    """A change of a vecnormalize.json record: ``value`` at the dotted ``path``."""

    def change(record: dict) -> None:
        *parents, last = path.split(".")
        for key in parents:
            record = record[key]
        record[int(last) if last.isdigit() else last] = value

    return change


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_set("clip_obs", -1.0), "clip_obs: Input should be greater than 0"),
        (_set("clip_obs", 0.0), "clip_obs: Input should be greater than 0"),
        (_set("epsilon", 0.0), "epsilon: Input should be greater than 0"),
        (_set("obs_rms", {}), "obs_rms: Dictionary should have at least 1 item"),
        (
            _set("obs_rms.observation.mean.0", float("nan")),
            "observation.mean.0: Input should be a finite",
        ),
        (
            _set("obs_rms.observation.var.1", float("inf")),
            "observation.var.1: Input should be a finite",
        ),
        (
            _set("obs_rms.observation.var.2", -0.5),
            "observation.var.2: Input should be greater than or equal to 0",
        ),
        (
            _set("obs_rms.observation.mean.0", "0.1"),
            "observation.mean.0: Input should be a valid number",
        ),
        (_set("clip_obs", True), "clip_obs: Input should be a valid number"),
        (_set("extra", 1), "extra: Extra inputs are not permitted"),
    ],
    ids=lambda case: case if isinstance(case, str) else None,
)
def test_bad_normaliser_statistics_are_refused_even_when_trusted(tmp_path, change, message) -> None:
    from pkm_gym.controllers.models.policy_files import load_normalizer

    folder = _with_statistics(tmp_path, change)
    with pytest.raises(ValueError, match="is not the file .*policy.json records"):
        controllers.make(f"sb3:{folder}", env_of(SAC_3J))
    with pytest.raises(ValueError, match=re.escape(message)) as error:
        load_normalizer(folder, env_of(SAC_3J), trust=True)
    assert str(error.value).startswith(f"{folder / 'vecnormalize.json'} does not hold VecNormalize")


def test_a_recorded_normaliser_must_be_there_and_one_beside_must_be_recorded(tmp_path) -> None:
    from pkm_gym.controllers.models.policy_files import load_normalizer

    folder = tmp_path / "m"
    shutil.copytree(MODELS_DIR / SAC_3J, folder)
    (folder / "vecnormalize.json").unlink()
    with pytest.raises(ValueError, match="policy.json records vecnormalize.json, which is missing"):
        controllers.make(f"sb3:{folder}", env_of(SAC_3J))
    other = tmp_path / "o"
    shutil.copytree(MODELS_DIR / "puma560_eye_to_hand_3j_dagger", other)
    shutil.copy(MODELS_DIR / SAC_3J / "vecnormalize.json", other)
    with pytest.raises(ValueError, match="vecnormalize.json is not among the files .* records"):
        load_normalizer(other, env_of("puma560_eye_to_hand_3j_dagger"))
