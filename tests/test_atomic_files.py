"""Files appear only when complete; a failure leaves neither them nor a temporary."""

from __future__ import annotations

import pytest

from pkm_gym.files.atomic_files import atomic_path, write_text_atomic


def test_file_appears_whole_or_not_at_all(tmp_path) -> None:
    target = tmp_path / "summary.csv"
    write_text_atomic(target, "a,b\n")
    assert target.read_text() == "a,b\n"
    with pytest.raises(RuntimeError), atomic_path(target) as temporary:
        assert temporary.suffix == ".csv" and temporary.parent == tmp_path
        temporary.write_text("half")
        raise RuntimeError("writer failed")
    assert target.read_text() == "a,b\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv"]
