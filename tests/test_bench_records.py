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
    return {"suite": suite, "controller": controller, "seed": seed, "success": True}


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
