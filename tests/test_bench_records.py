"""episodes.jsonl: each record on disk as soon as it is appended, a torn last line
dropped (and said so once), any other bad line an error, records put in job order."""

from __future__ import annotations

import json

import pytest

from pkm_gym.benchmarks.records import (
    RecordWriter,
    ordered,
    read_records,
    record_key,
    write_records,
)


def _record(seed: int, suite: str = "s", controller: str = "pkm") -> dict:
    """A record with the fields every record holds (``EpisodeRecord``)."""
    return {
        "env": "pkm_gym/Puma560EyeToHand-v0",
        "env_kwargs": {"n_joints": 3},
        "suite": suite,
        "controller": controller,
        "seed": seed,
        "success": True,
        "iterations": 4,
        "final_px": 0.5,
        "failure": None,
        "errors_px": [9.0, 3.0, 1.5, 0.5],
        "jacobian_cosines": None,
    }


def test_each_record_is_readable_once_appended(tmp_path) -> None:
    path = tmp_path / "episodes.jsonl"
    with RecordWriter(path) as writer:
        writer.append(_record(0))
        assert read_records(path) == [_record(0)]  # before any close or sync
        writer.append(_record(1))
        assert read_records(path) == [_record(0), _record(1)]


def test_a_torn_last_line_is_dropped_said_once_and_cut_before_appending(tmp_path, capsys) -> None:
    path = tmp_path / "episodes.jsonl"
    whole = json.dumps(_record(0)) + "\n"
    path.write_text(whole + json.dumps(_record(1))[:17])  # killed mid-write
    assert read_records(path) == [_record(0)]
    assert capsys.readouterr().err.count("torn last line") == 1
    with RecordWriter(path) as writer:
        writer.append(_record(2))
    assert read_records(path) == [_record(0), _record(2)]
    assert "torn" not in capsys.readouterr().err


def test_a_bad_line_before_the_last_is_an_error(tmp_path) -> None:
    path = tmp_path / "episodes.jsonl"
    path.write_text(json.dumps(_record(0)) + "\nnot json\n" + json.dumps(_record(1)) + "\n")
    with pytest.raises(ValueError, match="line 2"):
        read_records(path)


def test_missing_file_has_no_records(tmp_path) -> None:
    assert read_records(tmp_path / "episodes.jsonl") == []


def test_records_go_in_job_order_with_unknown_ones_last(tmp_path) -> None:
    records = [_record(2), _record(0, "t"), _record(9, "x"), _record(0), _record(1)]
    keys = [("s", "pkm", 0), ("s", "pkm", 1), ("s", "pkm", 2), ("t", "pkm", 0)]
    result = ordered(records, keys)
    assert [record_key(r) for r in result] == [*keys, ("x", "pkm", 9)]
    path = tmp_path / "episodes.jsonl"
    write_records(path, result)
    assert read_records(path) == result


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('{"a": 1}', "line 2: the record has no 'env'"),
        ("[1, 2]", "line 2: not a JSON record"),
        ("", "line 2: not a JSON record"),
        (b"\xff\xfe{}", "line 2: not a JSON record"),
        (_record(1) | {"seed": "x"}, "line 2: seed='x': Input should be a valid integer"),
        (_record(1) | {"seed": -1}, "line 2: seed=-1: Input should be greater than or equal to 0"),
        (_record(1) | {"seed": True}, "line 2: seed=True: Input should be a valid integer"),
        (_record(1) | {"success": "yes"}, "line 2: success='yes': Input should be a valid boolean"),
        (_record(1) | {"suite": ""}, "line 2: suite='': String should have at least 1 character"),
        (
            _record(1) | {"iterations": 2.5},
            "line 2: iterations=2.5: Input should be a valid int",
        ),
        (
            _record(1) | {"errors_px": [1.0, "x"]},
            "line 2: errors_px.1='x': Input should be",
        ),
        (_record(1) | {"env_kwargs": []}, "line 2: env_kwargs=[]: Input should be a valid dict"),
        ("[" * 100_000 + "]" * 100_000, "line 2 is nested deeper than 64 levels"),
    ],
    ids=lambda case: str(case)[:40],
)
def test_a_bad_record_is_one_error_naming_its_line_and_what_is_wrong(tmp_path, line, message):
    path = tmp_path / "episodes.jsonl"
    text = line if isinstance(line, str | bytes) else json.dumps(line)
    data = text.encode() if isinstance(text, str) else text
    path.write_bytes(json.dumps(_record(0)).encode() + b"\n" + data + b"\n")
    with pytest.raises(ValueError) as error:
        read_records(path)
    assert str(error.value).startswith(f"{path}, {message}"), str(error.value)
    assert "\n" not in str(error.value)


def test_a_repeated_record_is_said_once_and_counted_once(tmp_path, capsys) -> None:
    path = tmp_path / "episodes.jsonl"
    other = _record(0) | {"success": False}  # the same key, another outcome: the first kept
    write_records(path, [_record(0), _record(1), other, _record(1), _record(2)])
    assert read_records(path) == [_record(0), _record(1), _record(2)]
    err = capsys.readouterr().err
    assert err == (
        f"{path}: 2 lines repeat an earlier record's suite, controller and seed (first: line "
        "3, s / pkm / seed 0); each episode is counted once\n"
    )
