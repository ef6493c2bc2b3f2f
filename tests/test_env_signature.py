"""The envs' signatures spell out ``EnvOptions``: ``PKMEnv.__init__`` and the env options
of ``PKMVectorEnv.__init__`` are its fields by name, order, default and annotation,
keyword only, with a trailing ``**deprecated``; and the env takes its options through
them as it took them through ``**kwargs``: unknown names refused with its own message,
renamed ones with their DeprecationWarning, explicit defaults validated as given."""

from __future__ import annotations

import dataclasses
import inspect
import pydoc
import warnings

import pytest

from pkm_gym.envs.options import EnvOptions
from pkm_gym.envs.pkm_env import PKMEnv
from pkm_gym.envs.vector.vector_env import PKMVectorEnv

#: The vector env's own arguments, before the options.
VECTOR_OWN = ("num_envs", "max_episode_steps", "autoreset_mode", "compiled")


def _options(function) -> list[inspect.Parameter]:
    """The keyword-only parameters of ``function`` (the options), after checking that a
    ``**deprecated`` ends the signature."""
    parameters = list(inspect.signature(function).parameters.values())
    assert parameters[-1].name == "deprecated"
    assert parameters[-1].kind is inspect.Parameter.VAR_KEYWORD
    return [p for p in parameters if p.kind is inspect.Parameter.KEYWORD_ONLY]


@pytest.mark.parametrize("function", [PKMEnv.__init__, PKMVectorEnv.__init__])
def test_the_signature_is_the_options_fields(function) -> None:
    fields = dataclasses.fields(EnvOptions)
    parameters = _options(function)
    assert [p.name for p in parameters] == [f.name for f in fields]
    for parameter, field in zip(parameters, fields, strict=True):
        assert parameter.default == field.default, field.name
        assert type(parameter.default) is type(field.default), field.name
        assert parameter.annotation == field.type, field.name  # as written (postponed)


@pytest.mark.parametrize("function", [PKMEnv.__init__, PKMVectorEnv.__init__])
def test_the_annotations_resolve(function) -> None:
    resolved = inspect.signature(function, eval_str=True).parameters
    assert resolved["robot"].annotation is str


def test_the_vector_env_takes_its_own_arguments_first() -> None:
    parameters = inspect.signature(PKMVectorEnv.__init__).parameters.values()
    own = [p.name for p in parameters if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD]
    assert own == ["self", *VECTOR_OWN]


def test_help_shows_the_options() -> None:
    text = pydoc.plain(pydoc.render_doc(PKMEnv))
    assert "PKMEnv(*, robot: 'str' = 'puma560', camera: " in text
    assert "privileged_info: 'bool' = False, **deprecated: 'Any')" in text


@pytest.mark.parametrize("make", [PKMEnv, PKMVectorEnv])
def test_an_unknown_option_is_refused_with_the_envs_message(make) -> None:
    with pytest.raises(TypeError, match=r"^unknown env option\(s\) \['n_joint'\]; valid: "):
        make(n_joint=3)


@pytest.mark.parametrize("make", [PKMEnv, PKMVectorEnv])
def test_an_explicit_default_of_another_type_is_validated(make) -> None:
    with pytest.raises(ValueError, match=r"^random_camera=0 is not valid"):
        make(random_camera=0)  # 0 == False, but no bool


def test_renamed_options_warn_at_the_callers_line() -> None:
    with pytest.warns(DeprecationWarning, match="start_within_rad") as caught:
        env = PKMEnv(goal_radius=0.4)
    assert env.options.start_within_rad == 0.4
    assert caught[0].filename == __file__
    with pytest.warns(DeprecationWarning, match="camera_jitter_m"):
        env = PKMEnv(camera_jitter=0.02, camera_jitter_rad=0.03)
    assert (env.options.camera_jitter_m, env.options.camera_jitter_rad) == (0.02, 0.03)


@pytest.mark.parametrize("make", [PKMEnv, PKMVectorEnv])
def test_a_renamed_option_beside_its_new_name_is_refused(make) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        with pytest.raises(ValueError, match="give 'start_within_rad' only"):
            make(goal_radius=0.4, start_within_rad=1.0)  # even at its default
