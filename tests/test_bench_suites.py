"""Suites as TOML: the shipped files are the suites the harness always ran, a file
round-trips through the writer, and bad files say what is wrong where; preferences
from pkm-gym.toml."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pkm_gym.benchmarks.harness.preferences import load_preferences
from pkm_gym.benchmarks.harness.suite_toml import dumps_suites, loads_suites
from pkm_gym.benchmarks.harness.suites import (
    MAX_SEEDS,
    Suite,
    ad_hoc_suite,
    format_seeds,
    get_suite,
    parse_seeds,
    shipped_suites,
    unique_seeds,
)
from pkm_gym.files.nesting import MAX_NESTING

COMMON = ("pkm", "pkm[law=gradient]", "broyden", "ibvs-exact", "ibvs-goal")
PUMA = "pkm_gym/Puma560EyeToHand-v0"
SUITE = """
[[suite]]
name = "a"
env = "pkm_gym/Puma560EyeToHand-v0"
env_kwargs = { n_joints = 3 }
seeds = "0-2"
controllers = ["pkm"]
"""


def _policies(*names: str) -> tuple[str, ...]:
    return tuple(f"sb3:puma560_eye_to_hand_{name}" for name in names)


def test_shipped_suites_are_the_benchmarks_suites() -> None:
    assert set(shipped_suites()) == {"smoke", "default", "vision", "heldout", "pose"}
    (smoke,) = get_suite("smoke")
    assert (smoke.env_id, smoke.env_kwargs, smoke.seeds) == (
        PUMA,
        {"n_joints": 3, "start_within_rad": 0.3},
        (0, 1, 2, 3),
    )
    assert smoke.specs == (*COMMON, *_policies("3j_sac", "3j_ppo"))
    expected = (
        [
            (f"pkm_gym/{arm}-v0", {"n_joints": n, "start_within_rad": 1.0}, range(100))
            for arm in ("Puma560EyeToHand", "Puma560EyeInHand", "Js10EyeToHand", "Js10EyeInHand")
            for n in (3, 6)
        ]
        + [
            (PUMA, {"n_joints": 6, "features": "image", "start_within_rad": 1.0}, range(20)),
            ("pkm_gym/Puma560TwoDof-v0", {}, range(100)),
            ("pkm_gym/Puma560FarLandmark-v0", {}, range(100)),
        ]
        + [
            (f"pkm_gym/{arm}-v0", {"n_joints": 6, "start_within_rad": 1.0}, range(100))
            for arm in ("UR5eEyeToHand", "UR5eEyeInHand", "PandaEyeToHand", "PandaEyeInHand")
        ]
    )
    default = get_suite("default")
    assert [(s.env_id, s.env_kwargs, s.seeds) for s in default] == [
        (env, kwargs, tuple(seeds)) for env, kwargs, seeds in expected
    ]
    assert all(suite.controllers == COMMON for suite in default)
    assert [s.extra_controllers for s in default[:4]] == [
        _policies("3j_sac", "3j_ppo", "3j_sac_log", "3j_ppo_log", "3j_dagger"),
        _policies("6j_sac", "6j_dagger"),
        ("sb3:puma560_eye_in_hand_3j_dagger",),
        (),
    ]
    assert all(not suite.extra_controllers for suite in default[3:])
    names = [suite.name for suite in default]
    assert names[0] == "Puma560EyeToHand 3j" and names[8] == "Puma560EyeToHand 6j image"
    assert len(set(names + [smoke.name])) == len(default) + 1  # no name shared


def test_suites_round_trip_through_toml() -> None:
    odd = Suite(
        PUMA,
        {
            "n_joints": 3,
            "image_size": [320, 240],
            "noise_px": 1e-05,
            "note": 'say "hi"',
            "privileged_info": False,
        },
        (0, 1, 2, 7, 9, 10),
        ("sb3:some.zip",),
        name="odd one: ü",
        controllers=("pkm[law=gradient,gain=0.5]", "broyden"),
    )
    for suites in (get_suite("default"), get_suite("smoke"), [odd]):
        assert loads_suites(dumps_suites(suites)) == suites


def test_seeds_and_controllers_in_their_forms() -> None:
    text = """
controllers = [{ name = "pkm", law = "gradient", gain = 0.5, reexplore = false }, "broyden"]
[[suite]]
name = "listed"
env = "pkm_gym/Puma560EyeToHand-v0"
seeds = [4, 2, 9]
[[suite]]
name = "own"
env = "pkm_gym/Puma560EyeToHand-v0"
seeds = "3"
controllers = ["ibvs-goal"]
extra_controllers = [{ name = "ibvs-exact" }]
"""
    listed, own = loads_suites(text)
    assert listed.seeds == (4, 2, 9) and own.seeds == (3,)
    assert listed.specs == ("pkm[law=gradient,gain=0.5,reexplore=false]", "broyden")
    assert own.specs == ("ibvs-goal", "ibvs-exact")
    assert format_seeds(parse_seeds("0-3,7,9-10")) == "0-3,7,9-10"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (SUITE + SUITE, "unique; repeated: ['a']"),
        (SUITE.replace("seeds", "seed"), "suite 1 ('a'): unknown key 'seed'; valid: name, env"),
        ("colour = 1\n" + SUITE, "unknown key 'colour'; valid: controllers, suite"),
        (SUITE.replace('name = "a"', ""), "suite 1: every suite needs a name"),
        (SUITE.replace("Puma560", "Nope"), "unknown env 'pkm_gym/NopeEyeToHand-v0'"),
        (SUITE.replace('"0-2"', "[1, -2]"), "seeds are a range text"),
        (SUITE.replace('"0-2"', '"0-x"'), "seeds must look like 0-99"),
        (SUITE.replace('controllers = ["pkm"]', ""), "no controllers"),
        ("controllers = []", "no suites"),
        ("[[suite]\n", "not valid TOML"),
    ],
)
def test_bad_suite_files_name_the_problem(text: str, message: str) -> None:
    with pytest.raises(ValueError) as error:
        loads_suites(text, "mine.toml")
    assert message in str(error.value) and str(error.value).startswith("mine.toml")


def test_unknown_suite_names_the_valid_ones(tmp_path) -> None:
    with pytest.raises(
        ValueError, match="valid: default, heldout, pose, smoke, vision or a FILE.toml"
    ):
        get_suite("nightly")
    path = tmp_path / "nightly.toml"
    path.write_text(SUITE)
    assert [suite.name for suite in get_suite(str(path))] == ["a"]


def test_preferences_from_the_working_directory_or_a_file(tmp_path) -> None:
    assert load_preferences(cwd=tmp_path).workers is None  # no file: no preferences
    (tmp_path / "pkm-gym.toml").write_text(
        '[bench]\nworkers = 3\nout = "runs/latest"\nbackend = "ray"\naddress = "auto"\n'
    )
    found = load_preferences(cwd=tmp_path)
    assert (found.workers, found.out, found.backend, found.address) == (
        3,
        tmp_path / "runs/latest",
        "ray",
        "auto",
    )
    other = tmp_path / "elsewhere.toml"
    other.write_text("[bench]\nthreads = 2\n")
    with pytest.raises(ValueError, match=r"\[bench\]: unknown key 'threads'; valid: workers"):
        load_preferences(other)
    other.write_text('[bench]\nworkers = "two"\n')
    with pytest.raises(ValueError, match="workers must be an integer"):
        load_preferences(other)
    with pytest.raises(ValueError, match="no such file"):
        load_preferences(Path(tmp_path / "missing.toml"))


def test_a_seed_given_twice_is_refused_in_text_and_in_a_toml_list() -> None:
    with pytest.raises(ValueError, match="seed 3 is given twice"):
        parse_seeds("0-5,3")
    text = (
        'controllers = ["pkm"]\n[[suite]]\nname = "a"\nenv = "pkm_gym/Puma560EyeToHand-v0"\n'
        "seeds = [1, 2, 1]\n"
    )
    with pytest.raises(ValueError, match="seed 1 is given twice"):
        loads_suites(text)


def test_a_million_seeds_parse_and_more_are_refused_before_any_is_listed() -> None:
    assert parse_seeds(f"0-{MAX_SEEDS - 1}") == tuple(range(MAX_SEEDS))
    assert parse_seeds(",".join(map(str, range(1000)))) == tuple(range(1000))
    for text in ("0-99999999", "0-9999999999", f"0-{MAX_SEEDS - 1},{MAX_SEEDS}"):
        with pytest.raises(ValueError, match=f"at most {MAX_SEEDS}") as error:
            parse_seeds(text)
        assert "\n" not in str(error.value)
    with pytest.raises(ValueError, match=f"at most {MAX_SEEDS}"):
        unique_seeds(list(range(MAX_SEEDS + 1)), "a list")
    huge = SUITE.replace('"0-2"', '"0-99999999"')
    with pytest.raises(ValueError, match=r"mine.toml: suite 1 \('a'\): 100000000 seeds"):
        loads_suites(huge, "mine.toml")


@pytest.mark.parametrize(("text", "wrong"), [("5-3", "5-3"), ("0,9-0", "9-0"), ("2-1,0", "2-1")])
def test_a_reversed_range_is_named_in_text_and_in_a_suite_file(text: str, wrong: str) -> None:
    high, low = wrong.split("-")
    message = f"seed range {wrong} is reversed; did you mean {low}-{high}?"
    with pytest.raises(ValueError, match=re.escape(message)):
        parse_seeds(text)
    with pytest.raises(ValueError, match=re.escape(f"mine.toml: suite 1 ('a'): {message}")):
        loads_suites(SUITE.replace('"0-2"', f'"{text}"'), "mine.toml")


@pytest.mark.parametrize(
    "value",
    ["[" * 100_000 + "]" * 100_000, "{ b = " * 2000 + "1" + " }" * 2000, "[" * 70 + "]" * 70],
    ids=["arrays 100000 deep", "tables 2000 deep", "arrays 70 deep"],
)
def test_a_deeply_nested_suite_file_is_one_error(tmp_path, value: str) -> None:
    text = SUITE.replace("{ n_joints = 3 }", f"{{ n_joints = 3, deep = {value} }}")
    message = f"is nested deeper than {MAX_NESTING} levels"
    with pytest.raises(ValueError, match=f"^mine.toml {message}$"):
        loads_suites(text, "mine.toml")
    path = tmp_path / "deep.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=f"deep.toml {message}$"):
        get_suite(str(path))


def test_the_heldout_suite_scores_holding_on_the_evaluation_stream() -> None:
    """Every held-out suite runs its episodes to the step limit (no end at first contact)
    on seeds of the evaluation stream, which no trainer resets an env with."""
    from pkm_gym.controllers.models.training_env import EVALUATION_SEEDS_FROM

    suites = get_suite("heldout")
    assert {suite.env_kwargs["n_joints"] for suite in suites} == {3, 6}
    for suite in suites:
        assert suite.env_kwargs["terminate_on_success"] is False
        assert len(suite.seeds) == 100 and min(suite.seeds) >= EVALUATION_SEEDS_FROM


def test_deeply_nested_env_kwargs_text_is_one_error() -> None:
    for deep in ("[" * 100_000 + "]" * 100_000, '{"a": ' * 65 + "1" + "}" * 65):
        with pytest.raises(ValueError, match=f"^--env-kwargs is nested deeper than {MAX_NESTING}"):
            ad_hoc_suite(PUMA, deep, "0")


def test_bench_help_names_every_shipped_suite(capsys) -> None:
    from pkm_gym.cli import main

    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in shipped_suites():
        assert name in text.split("a shipped suite (", 1)[1].split(")", 1)[0], name
