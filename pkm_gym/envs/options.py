"""The env's options, validated in one place: types, finiteness, ranges, cross-checks.

``EnvOptions.from_kwargs(**kwargs)`` refuses bad input with a ValueError (or TypeError
for an unknown option) that names the option, the value and what is allowed; numeric
strings and booleans are never taken as numbers, nor numbers as booleans; numpy scalars
count as the Python value they hold (``np.True_`` as ``True``, ``np.int64(3)`` as 3).
Renamed options keep working for one release with a DeprecationWarning.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Annotated, Any, Literal, get_args

import numpy as np
from pydantic import AfterValidator, BeforeValidator, ConfigDict, Field, ValidationError
from pydantic.dataclasses import dataclass

# Old name -> new name. ``camera_jitter`` was one number meaning m for the position and
# half of it in rad for the orientation.
RENAMED = {"goal_radius": "start_within_rad"}
MIN_IMAGE_SIZE = 32  # px, either side
MIN_IMAGE_FEATURE_SIZE = (200, 150)  # px: smaller frames blur markers into each other


def one_of(*allowed: int) -> AfterValidator:
    """The mark of an option that takes only the ``allowed`` integers:
    ``Annotated[int, one_of(2, 3)]``."""

    def check(value: int) -> int:
        if value not in allowed:
            raise ValueError(f"must be one of {list(allowed)}")
        return value

    return AfterValidator(check)


Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
# The benchmark's local tasks: the start within 1 rad per joint of the goal. With starts
# drawn over the whole joint ranges even the exact-Jacobian oracle solves under half of
# the 6-joint tasks; the report's 2-DOF example ids keep the whole ranges (registry.py).
START_WITHIN_RAD = 1.0


def _whole_ranges(value: Any) -> Any:
    """``start_within_rad=inf`` (how a TOML suite says it; TOML has no null) as None:
    starts anywhere in the joint ranges."""
    if isinstance(value, float) and value == float("inf"):
        return None
    return value


StartWithin = Annotated[Positive | None, BeforeValidator(_whole_ranges)]
RenderMode = Literal["rgb_array"]
RENDER_MODES: tuple[str, ...] = get_args(RenderMode)


class RenderModes(list):
    """``metadata["render_modes"]`` of the env: a list of ``RENDER_MODES`` that refuses,
    where ``gym.make`` asks whether a ``render_mode`` is among them, one that is not a
    string, so that ``render_mode=5`` is a ValueError naming the modes (Gymnasium 1.4
    would call ``5.endswith``); a string it does not hold reaches the options' check."""

    def __contains__(self, mode: object) -> bool:
        if not isinstance(mode, str):
            _refuse("render_mode", mode, f"None or one of {list(self)}")
        return super().__contains__(mode)


@dataclass(frozen=True, config=ConfigDict(strict=True, allow_inf_nan=False))
class EnvOptions:
    """Every ``gym.make`` option of a pkm-gym env, with its unit (README, "Env options");
    ``PKMEnv.__init__`` and ``PKMVectorEnv.__init__`` spell them out, in this order."""

    robot: str = "puma560"
    camera: Literal["eye_to_hand", "eye_in_hand"] = "eye_to_hand"
    n_joints: Annotated[int, one_of(2, 3, 6, 7)] = 6  # 7 needs a 7-joint arm (the Panda)
    features: Literal["model", "image"] = "model"
    n_markers: Annotated[int, one_of(1, 3, 4)] | None = None
    landmarks: Literal["board", "far"] = "board"
    control: Literal["kinematic", "position"] = "kinematic"
    image_size: Annotated[tuple[int, int], Field(strict=False)] = (640, 480)
    max_step: Annotated[float, Field(gt=0, le=3.15)] = 0.05  # rad per step, at most pi
    success_px: Positive = 1.0
    pixel_noise: Annotated[float, Field(ge=0, le=20)] = 0.0  # px, standard deviation
    # Fixed camera pose noise, standard deviations: at most 0.1 m and 0.35 rad (20 deg),
    # beyond which the camera is no longer aimed at the arm's working volume.
    camera_jitter_m: Annotated[float, Field(ge=0, le=0.1)] = 0.0
    camera_jitter_rad: Annotated[float, Field(ge=0, le=0.35)] = 0.0
    random_camera: bool = False  # fixed camera drawn at each reset (envs.random_camera)
    # The pose-observable family: the variant model (a wider marker frame, the fixed
    # camera nearer) and tasks near the camera, where 1 px fixes the hand's pose
    # (mjcf_builder.POSE_MARKERS_IN_HAND, tasks.POSE_DEPTH_FACTOR; docs/environments.md).
    pose_observable: bool = False
    camera_error_m: Annotated[float, Field(ge=0, le=0.5)] = 0.0  # true camera off nominal
    camera_error_deg: Annotated[float, Field(ge=0, le=45)] = 0.0  # true camera turned
    focal_error_pct: Annotated[float, Field(ge=0, le=50)] = 0.0  # true focal length off, %
    # An undetected image feature: "continue" keeps its last value, for up to lost_steps
    # steps (README: 70 % -> 97 % of 30 image tasks of the 6-joint PUMA for pkm).
    on_lost: Literal["end", "continue"] = "continue"
    lost_steps: Annotated[int, Field(ge=1, le=1000)] = 30
    # "log": -log(1 + RMS px) / log(101), which weights the last pixels (reward.py).
    reward: Literal["dense", "sparse", "log"] = "dense"
    # Added to the reward of a step that ends its episode in a failure (features behind
    # the camera, out of the image, lost): None gives 200 steps (the registered step
    # limit) at the reward of a one-diagonal error, so that within 200 steps ending an
    # episode early never pays (reward.py); 0 adds nothing (the reward of 0.1.0).
    failure_reward: Annotated[float, Field(le=0, allow_inf_nan=False)] | None = None
    # Adds obs["error"] = asinh(goal - features, px) per coordinate; for learners without
    # hindsight relabelling (HER changes desired_goal, not this), e.g. controllers.imitation.
    error_obs: bool = False
    terminate_on_success: bool = True
    margin_px: NonNegative = 30.0
    # Per-joint half-width of the start box around the goal, rad; None (or inf): the
    # whole joint ranges.
    start_within_rad: StartWithin = START_WITHIN_RAD
    image_obs: bool = False
    render_mode: RenderMode | None = None
    render_camera: Literal["task", "scene"] = "task"
    render_overlay: bool = True
    privileged_info: bool = False

    def __post_init__(self) -> None:
        if self.margin_px < 3 * self.pixel_noise:
            _refuse(
                "margin_px",
                self.margin_px,
                f"at least 3 x pixel_noise={self.pixel_noise:g} px, so that noisy features "
                "of a sampled task stay inside the image",
            )
        width, height = self.image_size
        if min(width, height) < MIN_IMAGE_SIZE:
            _refuse("image_size", self.image_size, f"at least {MIN_IMAGE_SIZE} px a side")
        if self.margin_px * 4 > min(width, height):
            _refuse(
                "margin_px",
                self.margin_px,
                f"at most a quarter of the smaller image side ({min(width, height) / 4:g} px "
                f"for image_size={self.image_size})",
            )
        if self.features == "image" and (
            width < MIN_IMAGE_FEATURE_SIZE[0] or height < MIN_IMAGE_FEATURE_SIZE[1]
        ):
            _refuse(
                "image_size",
                self.image_size,
                f'at least {MIN_IMAGE_FEATURE_SIZE} with features="image"',
            )
        if self.random_camera and self.camera != "eye_to_hand":
            raise ValueError("random_camera=True draws the fixed camera: use camera='eye_to_hand'")
        if self.pose_observable:
            self._check_pose_observable()
        if self.points == 1 and self.camera == "eye_to_hand" and self.features == "image":
            raise ValueError(
                "n_markers=1: the single point (origin of frame 6) has no visible marker; "
                'use features="model", or n_markers=3 or 4'
            )

    def _check_pose_observable(self) -> None:
        """ValueError for what ``pose_observable=True`` cannot be combined with."""
        if self.camera != "eye_to_hand":
            raise ValueError(
                "pose_observable=True is a marker frame seen by the fixed camera: use "
                "camera='eye_to_hand'"
            )
        if self.random_camera:
            raise ValueError(
                "pose_observable=True places the fixed camera near the arm and "
                "random_camera=True draws it elsewhere: use one of them"
            )
        if self.points != 4:
            raise ValueError(
                f"pose_observable=True tracks the frame's four markers; n_markers="
                f"{self.n_markers} is not valid with it: leave it out or use 4"
            )

    @property
    def points(self) -> int:
        """Tracked points k: ``n_markers``, by default 1 with the far landmark, else 4."""
        if self.n_markers is not None:
            return self.n_markers
        return 1 if self.landmarks == "far" else 4

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EnvOptions:
        """Validated options from ``gym.make`` kwargs (renamed ones translated)."""
        kwargs = _translate_renamed({name: _plain(value) for name, value in kwargs.items()})
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(kwargs) - known)
        if unknown:
            raise TypeError(f"unknown env option(s) {unknown}; valid: {', '.join(sorted(known))}")
        try:
            return cls(**kwargs)
        except ValidationError as error:
            first = error.errors()[0]
            if not first["loc"]:  # a cross-check of __post_init__: its own message
                raise ValueError(str(first["ctx"]["error"])) from None
            name = str(first["loc"][0])
            reason = first["msg"].removeprefix("Value error, ")
            raise ValueError(f"{name}={kwargs[name]!r} is not valid: {reason}") from None


#: The options' names, in ``EnvOptions``' field order (the envs' signatures' order).
FIELDS: tuple[str, ...] = tuple(EnvOptions.__dataclass_fields__)


def given_options(
    values: Mapping[str, Any], defaults: Mapping[str, Any], deprecated: Mapping[str, Any]
) -> dict[str, Any]:
    """What an ``__init__`` that spells every option out passes to ``from_kwargs``, as
    if its caller's kwargs had gone there unchanged: of its ``values`` (``locals()``)
    the options other than their default's own object (``defaults``: its
    ``__kwdefaults__``), then its ``**deprecated`` (renamed options, and unknown ones
    for ``from_kwargs`` to refuse). A caller's value is never the default's own object
    but where it is that value anyway (``None``, a bool, a small int); so a renamed
    option meets its new name only where the caller gave that (``goal_radius`` with
    ``start_within_rad`` is refused; ``camera_jitter`` fills in the jitter left out)."""
    given = {name: values[name] for name in FIELDS if values[name] is not defaults[name]}
    return {**given, **deprecated}


def reset_options(options: Any, known: tuple[str, ...]) -> dict[str, Any]:
    """A copy of ``reset(options=...)``: a dict (mapping) of ``known`` names, or None
    for none; TypeError naming ``options`` for anything else (0 and [] too, which
    Gymnasium's ``options or {}`` would take as none), ValueError naming unknown keys."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(
            f"options={options!r} is not valid: must be a dict of reset options "
            f"({', '.join(known)}) or None"
        )
    unknown = sorted(map(repr, set(options) - set(known)))
    if unknown:
        raise ValueError(f"unknown reset options [{', '.join(unknown)}]; known: {', '.join(known)}")
    return dict(options)


def _plain(value: Any) -> Any:
    """A numpy scalar (or 0-d array) as the Python value it holds, also as the item of a
    tuple or list (``image_size``), so that ``np.True_`` is refused where ``True`` is and
    ``np.int64(3)`` taken where 3 is; anything else as it is."""
    if isinstance(value, tuple | list):
        return type(value)(map(_scalar, value)) if type(value) in (tuple, list) else value
    return _scalar(value)


def _scalar(value: Any) -> Any:
    if isinstance(value, np.generic) or (isinstance(value, np.ndarray) and value.ndim == 0):
        return value.item()
    return value


def _refuse(name: str, value: Any, allowed: str) -> None:
    raise ValueError(f"{name}={value!r} is not valid: must be {allowed}")


def _translate_renamed(kwargs: dict[str, Any]) -> dict[str, Any]:
    kwargs = dict(kwargs)
    for old, new in RENAMED.items():
        if old in kwargs:
            warnings.warn(f"env option {old!r} is now {new!r}", DeprecationWarning, stacklevel=4)
            if new in kwargs:
                raise ValueError(f"give {new!r} only, not also its old name {old!r}")
            kwargs[new] = kwargs.pop(old)
    if "camera_jitter" in kwargs:
        warnings.warn(
            "env option 'camera_jitter' (m, and rad/2) is now camera_jitter_m and "
            "camera_jitter_rad",
            DeprecationWarning,
            stacklevel=4,
        )
        jitter = kwargs.pop("camera_jitter")
        kwargs.setdefault("camera_jitter_m", jitter)
        if isinstance(jitter, float | int) and not isinstance(jitter, bool):
            kwargs.setdefault("camera_jitter_rad", jitter / 2.0)
    return kwargs
