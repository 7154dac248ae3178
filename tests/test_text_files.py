"""The one bounded UTF-8 reader beneath the layers: what it returns, and where a bad byte is."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.text_files import TextFileProblem, read_text_file


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=64))
def test_text_is_the_file_decoded_or_the_first_bad_byte_located(
    tmp_path_factory: pytest.TempPathFactory, data: bytes
) -> None:
    path = tmp_path_factory.mktemp("t") / "f.txt"
    path.write_bytes(data)
    try:
        expected = data.decode("utf-8")
    except UnicodeDecodeError as err:
        with pytest.raises(TextFileProblem) as info:
            read_text_file(path, 1024, "a text file")
        good = data[: err.start].decode("utf-8")
        lines = good.split("\n")
        assert info.value.code == "not_utf8"
        assert (info.value.line, info.value.column) == (len(lines), len(lines[-1].encode()) + 1)
    else:
        assert read_text_file(path, 1024, "a text file") == expected


def test_a_file_over_the_limit_is_refused_naming_the_kind(tmp_path: Path) -> None:
    path = tmp_path / "big.schema"
    path.write_bytes(b"x" * 11)
    assert read_text_file(path, 11, "a schema file") == "x" * 11
    with pytest.raises(TextFileProblem) as info:
        read_text_file(path, 10, "a schema file")
    assert (info.value.code, info.value.message) == (
        "file_too_large",
        "larger than 10 bytes; expected a schema file",
    )


def test_a_missing_file_is_a_problem_not_an_os_error(tmp_path: Path) -> None:
    with pytest.raises(TextFileProblem) as info:
        read_text_file(tmp_path / "absent.toml", 10, "a mission file")
    assert info.value.code == "missing_file"
    assert info.value.message.startswith("cannot read: ")
