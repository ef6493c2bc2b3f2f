"""A live episode driven by hand: one env and one controller, stepped an env step at a
time, started again on the same task, on a new one, with another controller, seed, env or
goal; and what the viewer shows after each step (``ViewState``). The episode is the
bench's (``benchmarks.episode.Episode``), so its record is a bench record that ``pkm-gym
report`` and ``pkm-gym replay`` read."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from pkm_gym.benchmarks.harness.episode import Episode, make_controller
from pkm_gym.benchmarks.harness.jobs import header
from pkm_gym.benchmarks.harness.suites import Suite, check_env_id
from pkm_gym.benchmarks.records import (
    EPISODES,
    read_records,
    record_key,
    write_records,
)
from pkm_gym.viewer.image import TaskImage
from pkm_gym.viewer.state import ViewState, cosine

DEFAULT_ENV = "pkm_gym/Puma560EyeToHand-v0"
#: The suite name of an episode whose goal was set by hand is its env's label and this.
GOAL_BY_HAND = "goal set by hand"


@dataclass(frozen=True)
class Choice:
    """What a session runs: ``env_id`` with ``env_kwargs``, controller spec
    (``controllers.make``), task seed and, where set by hand, the start and goal joint
    angles (rad, the controlled joints; None: the seed's)."""

    env_id: str = DEFAULT_ENV
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    controller: str = "pkm"
    seed: int = 0
    q_init: tuple[float, ...] | None = None
    q_goal: tuple[float, ...] | None = None

    @property
    def suite(self) -> Suite:
        """The one-seed suite of this choice, named as its records are."""
        suite = Suite(self.env_id, dict(self.env_kwargs), (self.seed,))
        if self.q_goal is None:
            return suite
        return replace(suite, name=f"{suite.label} {GOAL_BY_HAND}")

    @property
    def reset_options(self) -> dict[str, list[float]] | None:
        """The env's reset options of this choice (None: the seeded task)."""
        given = {"q_init": self.q_init, "q_goal": self.q_goal}
        options = {key: list(value) for key, value in given.items() if value is not None}
        return options or None


class _GivenTask(gym.Wrapper):
    """``env`` whose resets take ``options`` (a goal and start set by hand)."""

    def __init__(self, env: gym.Env, options: dict[str, Any] | None) -> None:
        super().__init__(env)
        self.options = options

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        return self.env.reset(seed=seed, options=self.options)


class EpisodeSession:
    """One live episode of ``choice`` (``Choice``), at its start once made. ``step``
    takes one env step; ``state`` is what the viewer shows (with the task camera's image
    when ``image``); the ``set_*``, ``reset`` and ``new_task`` methods start the episode
    again. A change that cannot be made (an unknown env or option, a bad controller
    spec, an unreachable goal) is a ValueError that leaves the session as it was."""

    def __init__(self, choice: Choice | None = None, image: bool = True) -> None:
        self.image = image
        self.env: gym.Env | None = None
        self._images: TaskImage | None = None
        self._open(choice or Choice())

    # ----- starting ---------------------------------------------------------------------
    def _open(self, choice: Choice) -> None:
        """Make the env (where it changes) and the controller of ``choice`` and start its
        episode; on failure close what was made and keep the session as it was."""
        same_env = self.env is not None and (choice.env_id, dict(choice.env_kwargs)) == (
            self.choice.env_id,
            dict(self.choice.env_kwargs),
        )
        env = self.env if same_env else _make_env(choice)
        try:
            controller = make_controller(choice.controller, env)
            episode = Episode(_GivenTask(env, choice.reset_options), controller, choice.seed, True)
            steps = episode.steps()
            next(steps)  # the reset
        except (TypeError, ValueError) as error:
            if not same_env:
                env.close()
            raise ValueError(str(error)) from None
        if not same_env:
            self.close()
            self.env = env
        self.choice, self.controller, self.episode, self._steps = choice, controller, episode, steps

    def reset(self) -> None:
        """The same task from its start again."""
        self._open(self.choice)

    def new_task(self) -> None:
        """The next seed's task (seeded start and goal)."""
        self._open(replace(self.choice, seed=self.choice.seed + 1, q_init=None, q_goal=None))

    def set_seed(self, seed: int) -> None:
        """Seed ``seed``'s task; ValueError for a negative seed."""
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"a seed is an integer >= 0, got {seed!r}")
        self._open(replace(self.choice, seed=int(seed), q_init=None, q_goal=None))

    def set_controller(self, spec: str) -> None:
        """The same task with controller ``spec``."""
        self._open(replace(self.choice, controller=spec.strip()))

    def set_env(self, env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> None:
        """Env ``env_id`` with ``env_kwargs``, the same seed and controller."""
        choice = Choice(env_id, dict(env_kwargs or {}), self.choice.controller, self.choice.seed)
        self._open(choice)

    def set_goal(self, q_goal: np.ndarray | list[float] | None) -> None:
        """The episode's start with the goal at joint angles ``q_goal`` (rad, the
        controlled joints); None: the seed's own goal again."""
        if q_goal is None:
            self._open(replace(self.choice, q_init=None, q_goal=None))
            return
        start = self.episode.log.q[0] if self.episode.log else self.state().q
        goal = tuple(float(v) for v in np.asarray(q_goal, dtype=float).reshape(-1))
        self._open(replace(self.choice, q_init=tuple(float(v) for v in start), q_goal=goal))

    def goal_from_current(self) -> None:
        """The arm's present pose as the goal, from the episode's start."""
        self.set_goal(self.episode.info["privileged_q"])

    # ----- stepping ---------------------------------------------------------------------
    @property
    def done(self) -> bool:
        """Whether the env has ended the episode (success, failure or the step budget)."""
        return self.episode.done

    def step(self) -> bool:
        """One env step of the controller; False, with nothing done, once it is over."""
        if self.episode.done:
            return False
        next(self._steps)
        return True

    def state(self) -> ViewState:
        """What the viewer shows now (``ViewState``)."""
        episode, info = self.episode, self.episode.info
        estimated = exact = None
        if episode.tangents["estimated"]:
            estimated = np.array(episode.tangents["estimated"][-1])
            exact = np.array(episode.tangents["exact"][-1])
        image = None
        if self.image:
            image = self._image_panel().frame(
                self.data, self.goal_data, info["features_px"], info["goal_px"]
            )
        failure = info["failure"] or (None if info["is_success"] else "timeout")
        return ViewState(
            iteration=episode.iterations,
            rms_px=float(info["rms_px"]),
            phase=episode.phases[-1] if episode.phases else self.controller.phase,
            errors_px=tuple(episode.errors),
            phases=tuple(episode.phases),
            features_px=info["features_px"],
            goal_px=info["goal_px"],
            hidden=info["hidden"],
            q=np.array(info["privileged_q"]),
            estimated=estimated,
            exact=exact,
            cosine=None if estimated is None else cosine(estimated, exact),
            done=episode.done,
            success=bool(episode.done and info["is_success"]),
            failure=failure if episode.done else None,
            image=image,
        )

    def _image_panel(self) -> TaskImage:
        if self._images is None:
            base = self.env.unwrapped
            self._images = TaskImage(
                base.model, base.image_size, base.camera_name, tuple(base.hidden_groups)
            )
        return self._images

    # ----- the scene, for the 3D view ---------------------------------------------------
    @property
    def model(self) -> mujoco.MjModel:
        return self.env.unwrapped.model

    @property
    def data(self) -> mujoco.MjData:
        """The arm now."""
        return self.env.unwrapped.data

    @property
    def goal_data(self) -> mujoco.MjData:
        """The arm at the goal."""
        return self.env.unwrapped._goal_data

    @property
    def camera_id(self) -> int:
        """The task camera's id in ``model``."""
        return self.env.unwrapped.sensor.cam_id

    # ----- the record -------------------------------------------------------------------
    def record(self) -> dict[str, Any]:
        """The finished episode's bench record (``benchmarks.episode``; a goal set by hand
        adds ``reset_options``); ValueError while it runs."""
        if not self.episode.done:
            raise ValueError("the episode is not over: play it to its end, then save it")
        choice = self.choice
        record = header(choice.suite, choice.controller, choice.seed) | self.episode.record()
        if choice.reset_options is not None:
            record["reset_options"] = choice.reset_options
        return record

    def save(self, folder: Path) -> Path:
        """Write the finished episode's record to ``folder/episodes.jsonl`` (made where
        missing), replacing a record of the same suite, controller and seed; its path."""
        record = self.record()
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / EPISODES
        kept = [other for other in read_records(path) if record_key(other) != record_key(record)]
        write_records(path, [*kept, record])
        return path

    def close(self) -> None:
        """Close the env and the image renderer."""
        if self._images is not None:
            self._images.close()
            self._images = None
        if self.env is not None:
            self.env.close()
            self.env = None


def _make_env(choice: Choice) -> gym.Env:
    """The env of ``choice`` with privileged info (the exact Jacobian the Jacobian panel
    compares with, the joint angles of the 3D view); ValueError for an unknown id or a
    bad option."""
    check_env_id(choice.env_id)
    try:
        return choice.suite.make_env()
    except TypeError as error:  # unknown options
        raise ValueError(str(error)) from None


def states(session: EpisodeSession) -> Iterator[ViewState]:
    """The session's state now and after each step until the episode ends."""
    yield session.state()
    while session.step():
        yield session.state()
