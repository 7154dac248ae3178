"""Reading the planners' input files safely: a bounded number of bytes, strict UTF-8, and TOML
errors turned into a file, a line and a column.

Every instance and encoding goes through here, so ``/dev/zero`` given as an instance is refused
after :data:`MAX_FILE_BYTES` instead of filling memory, and a stray Latin-1 byte is reported
where it is instead of reaching clingo (whose logger cannot decode it).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from atlantis.text_files import TextFileProblem, read_text_file

__all__ = [
    "MAX_FILE_BYTES",
    "is_table",
    "key_line",
    "read_source",
    "reject_unknown",
    "toml_table",
]

MAX_FILE_BYTES = 16 * 1024 * 1024
"""The largest instance or encoding file read, in bytes; no real one comes near it."""

Failure = Callable[[str, int, int, str], Exception]
"""Makes the error to raise from (code, line, column, message)."""


def read_source(path: str | Path, fail: Failure) -> str:
    """The text of a file, read as at most :data:`MAX_FILE_BYTES` bytes of strict UTF-8;
    ``fail`` makes the error for a missing file, an oversized one or a bad byte."""
    try:
        return read_text_file(path, MAX_FILE_BYTES, "a text file")
    except TextFileProblem as problem:
        raise fail(problem.code, problem.line, problem.column, problem.message) from problem


def toml_table(text: str, fail: Failure) -> dict[str, Any]:
    """The TOML document of ``text``; a syntax error becomes ``fail`` at its line and column,
    and so does a NaN or infinite number anywhere (no planner can use one)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        line = getattr(err, "lineno", None)
        col = getattr(err, "colno", None)
        if line is None:  # Python before 3.14 has no lineno: read the position from the text
            found = re.search(r"line (\d+), column (\d+)", str(err))
            line, col = (int(found[1]), int(found[2])) if found else (1, 1)
        message = getattr(err, "msg", str(err))
        raise fail("toml_syntax", int(line), int(col or 1), f"not TOML: {message}") from None
    bad = _non_finite(data)
    if bad is not None:
        fallback = key_line(text, bad[-1]) if isinstance(bad[-1], str) else 1
        line = _non_finite_line(text) or fallback
        raise fail(
            "not_finite",
            line,
            1,
            f"{'.'.join(map(str, bad))} is not a finite number; expected a finite number",
        )
    return data


def _non_finite(value: Any, path: tuple[str | int, ...] = ()) -> tuple[str | int, ...] | None:
    if isinstance(value, float) and not math.isfinite(value):
        return path or ("value",)
    if isinstance(value, dict):
        for k, v in value.items():
            found = _non_finite(v, (*path, k))
            if found is not None:
                return found
    if isinstance(value, list):
        for v in value:
            found = _non_finite(v, path)
            if found is not None:
                return found
    return None


_NON_FINITE = re.compile(r"=[^#\n]*?(?<![\w.])[+-]?(nan|inf)\b")


def _non_finite_line(text: str) -> int | None:
    """The line of the first ``nan`` or ``inf`` written as a value."""
    for n, line in enumerate(text.splitlines(), 1):
        if _NON_FINITE.search(line.split("#", 1)[0] if '"' not in line else line):
            return n
    return None


def key_line(text: str, key: str, start: int = 1) -> int:
    """The line of the first ``key =`` at or after line ``start`` (``start`` when none)."""
    pattern = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
    for n, line in enumerate(text.splitlines()[start - 1 :], start):
        if pattern.match(line):
            return n
    return start


def reject_unknown(
    table: dict[str, Any],
    known: frozenset[str] | set[str],
    where: str,
    line_of: Callable[[str], int],
    fail: Failure,
) -> None:
    """Refuse a key of ``table`` that is not in ``known`` (a typo would otherwise be dropped
    silently), at the key's line, naming what was expected."""
    for key, value in table.items():
        if key not in known:
            kind = "table" if is_table(value) else "key"
            raise fail(
                "unknown_key",
                line_of(key),
                1,
                f"{where}: unknown {kind} {key!r}; expected one of {', '.join(sorted(known))}",
            )


def is_table(value: Any) -> bool:
    """A ``[table]`` or ``[[table]]`` (a dict, or a list of dicts), as opposed to a key."""
    if isinstance(value, dict):
        return True
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)
