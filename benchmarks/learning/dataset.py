"""A controller's episodes on one suite as a Minari dataset (the Farama standard for
offline RL; the ``offline`` extra), for ``pkm-gym dataset``.

Each seed's episode is run by the bench's own episode runner (``episode.Episode``) on
the suite's env, as ``bench`` runs it, with the env wrapped (``EpisodeRecorder``) so
that everything it gives is kept: the dataset's observations are the env's own Dict
observations, step for step those the bench record of the same seed saw. The storage
is Minari's HDF5 (one file, ``main_data.hdf5``), written in place episode by episode,
so every finished episode is on disk and loadable; a stop (Ctrl-C, SIGTERM) drops only
the episode under way, never one being written, and ``resume`` runs the seeds left.
Datasets live under Minari's local root (``MINARI_DATASETS_PATH``, default
``~/.minari/datasets``); nothing here reaches a network.

Per episode of T steps: ``observations`` (T + 1 of each Dict key), ``actions`` (T, the
controller's, as the action space's float32), ``rewards``, ``terminations`` and
``truncations`` (T), and ``infos`` (T + 1: the reset's, then each step's):
``INFO_KEYS`` as the env gives them (``failure`` as text, "" for none), the joint
angles (rad) and pose error (m, rad) where the env gives privileged info, and
``controller_phase``: the controller's phase when it chose ``actions[t]`` ("" at the
last observation, where none was chosen). The episode's metadata holds its seed and
the bench record's ``success``, ``iterations``, ``final_px`` and ``failure``."""

from __future__ import annotations

import shutil
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import pkm_gym
from pkm_gym.controllers.learning.datasets import SOURCE_KEY, dataset_folder, holds_dataset

from ..harness.episode import Episode, make_controller
from ..harness.harness import STOP_SIGNALS, Stopped, check_controllers
from ..harness.suites import Suite, format_seeds

#: Minari's storage: HDF5 (h5py, a 5 MB wheel) rather than Arrow (pyarrow, 55 MB).
DATA_FORMAT = "hdf5"
#: The env's info entries kept at every step, and those it gives with privileged info.
INFO_KEYS = ("features_px", "goal_px", "hidden", "rms_px", "is_success", "joint_limit", "failure")
PRIVILEGED_INFO_KEYS = ("privileged_q", "privileged_pose_error")


def source(suite: Suite, spec: str) -> dict[str, Any]:
    """What the dataset records of its making (metadata ``SOURCE_KEY``)."""
    return {
        "suite": suite.name,
        "env_id": suite.env_id,
        "env_kwargs": suite.env_kwargs,
        "controller": spec,
        "seeds": format_seeds(suite.seeds),
        "pkm_gym_version": pkm_gym.__version__,
    }


class EpisodeRecorder(gym.Wrapper):
    """Keeps every observation, action (as the action space's dtype), reward,
    termination, truncation and info (``INFO_KEYS``, the privileged ones the env gives)
    of the episode since the last reset, as the env gave them."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.observations: list[dict[str, np.ndarray]] = []
        self.actions: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.terminations: list[bool] = []
        self.truncations: list[bool] = []
        self.infos: list[dict[str, Any]] = []

    def _keep(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        self.observations.append({key: np.array(value) for key, value in obs.items()})
        kept = {key: info[key] for key in INFO_KEYS}
        kept["failure"] = info["failure"] or ""
        kept.update({key: np.array(info[key]) for key in PRIVILEGED_INFO_KEYS if key in info})
        self.infos.append(kept)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        for kept in (self.observations, self.actions, self.rewards, self.infos):
            kept.clear()
        self.terminations.clear()
        self.truncations.clear()
        self._keep(obs, info)
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.actions.append(np.asarray(action, dtype=self.action_space.dtype))
        self.rewards.append(float(reward))
        self.terminations.append(bool(terminated))
        self.truncations.append(bool(truncated))
        self._keep(obs, info)
        return obs, reward, terminated, truncated, info

    def buffer(self, episode_id: int, seed: int, phases: list[str]) -> Any:
        """The episode as Minari's ``EpisodeBuffer``, with ``controller_phase`` from the
        controller's ``phases`` (one per action)."""
        from minari.data_collector.episode_buffer import EpisodeBuffer

        infos = {key: [info[key] for info in self.infos] for key in self.infos[0]}
        infos["controller_phase"] = [*phases, ""]
        keys = self.observations[0]
        return EpisodeBuffer(
            id=episode_id,
            seed=seed,
            observations={key: np.stack([o[key] for o in self.observations]) for key in keys},
            actions=np.stack(self.actions),
            rewards=self.rewards,
            terminations=self.terminations,
            truncations=self.truncations,
            infos={key: _column(value) for key, value in infos.items()},
        )


def _column(values: list[Any]) -> Any:
    """One info entry over the episode: an array, or a list of text (h5py stores
    Python strings, not numpy's)."""
    return list(values) if isinstance(values[0], str) else np.asarray(values)


@dataclass(frozen=True)
class DatasetResult:
    """What a run did: the dataset's id and folder, episodes planned, recorded before
    (resume), written now, env steps written now, wall time (s), and the signal that
    stopped it, if one did."""

    name: str
    folder: Path
    planned: int
    recovered: int
    written: int
    steps: int
    wall_s: float
    stopped_by: int | None = None

    @property
    def recorded(self) -> int:
        return self.recovered + self.written


class _Writing:
    """SIGINT and SIGTERM raise ``Stopped`` while an episode runs; while one is written
    they wait until it is on disk (a half-written HDF5 file would lose every episode)."""

    def __init__(self) -> None:
        self.busy = False
        self.pending: int | None = None

    def stop(self, signum: int, frame: Any) -> None:
        for number in STOP_SIGNALS:
            signal.signal(number, signal.SIG_IGN)
        if self.busy:
            self.pending = signum
        else:
            raise Stopped(signum)

    @contextmanager
    def critical(self) -> Iterator[None]:
        self.busy = True
        try:
            yield
        finally:
            self.busy = False
        if self.pending is not None:
            raise Stopped(self.pending)

    @contextmanager
    def handling(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        previous = {number: signal.signal(number, self.stop) for number in STOP_SIGNALS}
        try:
            yield
        finally:
            for number, handler in previous.items():
                signal.signal(number, handler)


def _open_storage(folder: Path, suite: Suite, spec: str, name: str, env: gym.Env) -> Any:
    """A new Minari storage in ``folder/data`` with the dataset's metadata."""
    import minari
    from minari.dataset.minari_storage import MinariStorage

    storage = MinariStorage.new(
        folder / "data",
        observation_space=env.observation_space,
        action_space=env.action_space,
        env_spec=env.spec,
        data_format=DATA_FORMAT,
    )
    storage.update_metadata(
        {
            "dataset_id": name,
            "minari_version": minari.__version__,
            "algorithm_name": spec,
            "description": f"{spec} on the pkm-gym suite {suite.name!r} ({suite.env_id} "
            f"{suite.env_kwargs}), seeds {format_seeds(suite.seeds)}: one episode per seed, "
            "run by pkm-gym's bench episode runner",
            "requirements": [f"pkm-gym=={pkm_gym.__version__}"],
            SOURCE_KEY: source(suite, spec),
        }
    )
    return storage


def _resumed_storage(folder: Path, suite: Suite, spec: str) -> tuple[Any, set[int]]:
    """The storage of the dataset in ``folder`` and the seeds it holds; ValueError
    unless it was made with the same suite, env, kwargs, controller and seeds."""
    from minari.dataset.minari_storage import MinariStorage

    storage = MinariStorage.read(folder / "data")
    made = {key: value for key, value in storage.metadata.get(SOURCE_KEY, {}).items()}
    made.pop("pkm_gym_version", None)
    wanted = source(suite, spec)
    wanted.pop("pkm_gym_version")
    differ = sorted(key for key in wanted if made.get(key) != wanted[key])
    if differ:
        was = ", ".join(f"{key} {made.get(key)!r}" for key in differ)
        now = ", ".join(f"{key} {wanted[key]!r}" for key in differ)
        raise ValueError(
            f"the dataset in {folder} was made with {was}, not {now}: resume with the same "
            "suite, seeds and controller, or give a new --out"
        )
    total = storage.total_episodes
    seeds = {int(meta["seed"]) for meta in storage.get_episode_metadata(range(total))}
    return storage, seeds


def claim(folder: Path, force: bool, resume: bool) -> None:
    """The output rule of ``pkm-gym dataset``: ``folder`` is new or empty; or holds a
    dataset and ``resume`` (finish it) or ``force`` (replace it: its ``data/`` is
    removed). ValueError otherwise, before anything is written."""
    if resume and force:
        raise ValueError("--resume keeps the dataset it finishes: leave out --force")
    empty = not folder.exists() or (folder.is_dir() and not any(folder.iterdir()))
    if resume:
        if not holds_dataset(folder):
            raise ValueError(f"--resume: {folder} holds no dataset to finish")
        return
    if empty:
        return
    if not holds_dataset(folder):
        raise ValueError(f"--out {folder} holds files but no Minari dataset: give a new name")
    if not force:
        raise ValueError(
            f"--out {folder} holds a dataset: give a new name, --resume to finish its "
            "episodes, or --force to replace it"
        )
    shutil.rmtree(folder / "data")


def pick_suite(suites: list[Suite], name: str | None, given: str) -> Suite:
    """The one suite of ``suites`` (those of suite file ``given``) named ``name``, or
    the only one; ValueError naming the suites otherwise (a dataset has one env)."""
    names = ", ".join(repr(suite.name) for suite in suites)
    if name is not None:
        suites = [suite for suite in suites if suite.name == name]
        if not suites:
            raise ValueError(f"--suite {given} has no suite {name!r}; its suites: {names}")
    if len(suites) > 1:
        raise ValueError(
            f"--suite {given} holds {len(suites)} suites ({names}); a dataset has one env: "
            "pick one with --suite-name"
        )
    return suites[0]


def write_dataset(
    suite: Suite,
    spec: str,
    name: str,
    force: bool = False,
    resume: bool = False,
    progress: bool = True,
) -> DatasetResult:
    """Run ``spec`` on every seed of ``suite`` and write the episodes as the Minari
    dataset ``name`` (module doc), each as it finishes; with ``resume``, only the seeds
    the existing dataset lacks. ValueError for a bad name, controller or env option, or
    an output ``claim`` refuses, before anything is written."""
    folder = dataset_folder(name)
    check_controllers([replace(suite, controllers=(spec,), extra_controllers=())])
    claim(folder, force, resume)
    start = time.perf_counter()
    env = suite.make_env()
    recorder = EpisodeRecorder(env)
    controller = make_controller(spec, env)
    writing = _Writing()
    written = steps = 0
    stopped_by = None
    try:
        if resume:
            storage, done = _resumed_storage(folder, suite, spec)
        else:
            folder.mkdir(parents=True, exist_ok=True)
            storage, done = _open_storage(folder, suite, spec, name, env), set()
        todo = [seed for seed in suite.seeds if seed not in done]
        bar = tqdm(
            total=len(suite.seeds),
            initial=len(suite.seeds) - len(todo),
            unit="ep",
            disable=not progress,
        )
        with writing.handling():
            try:
                for seed in todo:
                    episode = Episode(recorder, controller, seed, log_steps=False)
                    for _ in episode.steps():
                        pass
                    record = episode.record()
                    with writing.critical():
                        episode_id = storage.total_episodes
                        storage.update_episodes([recorder.buffer(episode_id, seed, episode.phases)])
                        storage.update_episode_metadata(
                            [
                                {
                                    "success": record["success"],
                                    "iterations": record["iterations"],
                                    "final_px": record["final_px"],
                                    "failure": record["failure"] or "",
                                }
                            ],
                            [episode_id],
                        )
                        written += 1
                        steps += record["iterations"]
                    bar.update()
            except Stopped as stop:
                stopped_by = stop.signum
            finally:
                bar.close()
    finally:
        env.close()
    return DatasetResult(
        name,
        folder,
        len(suite.seeds),
        len(suite.seeds) - len(todo),
        written,
        steps,
        time.perf_counter() - start,
        stopped_by,
    )
