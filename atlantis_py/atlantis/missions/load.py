"""Loading a mission file: a bounded read, TOML, then validation into :class:`MissionFile`.

Each failure becomes a :class:`MissionFileError` naming the file and line: a file that cannot be
read, is not UTF-8 (the line of the first bad byte), is larger than :data:`MAX_BYTES` (so
``/dev/zero`` is refused, not read until memory runs out), is not TOML, or does not fit the
format (the table, key and line, found in the text, and what was expected).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from atlantis.missions.errors import MissionFileError
from atlantis.missions.spec import MissionFile, ScriptFile
from atlantis.text_files import TextFileProblem, read_text_file

__all__ = ["MAX_BYTES", "KeyLines", "load_mission_file", "load_script_file", "read_toml"]

#: The largest mission or script file read (bytes); the shipped ones are a few kilobytes.
MAX_BYTES = 1 << 20

_Model = TypeVar("_Model", bound=BaseModel)

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*(\]\]?)")
_KEY = re.compile(r"^\s*([A-Za-z0-9_-]+|\"[^\"]*\"|'[^']*')\s*(?:\.\s*[A-Za-z0-9_-]+\s*)*=")


def read_text(path: Path) -> str:
    """The file's text: at most :data:`MAX_BYTES`, UTF-8, or a :class:`MissionFileError`."""
    try:
        return read_text_file(path, MAX_BYTES, "a mission file")
    except TextFileProblem as problem:
        line = problem.line if problem.code == "not_utf8" else 0
        raise MissionFileError(str(path), problem.message, line=line) from None


def read_toml(path: Path) -> tuple[str, dict[str, Any]]:
    """The file's text and its TOML table, or a :class:`MissionFileError` with the line."""
    text = read_text(path)
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        found = re.search(r"\(at line (\d+), column \d+\)", str(err))
        line = int(found.group(1)) if found else 0
        message = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(err))
        raise MissionFileError(str(path), f"not valid TOML: {message}", line=line) from None
    except RecursionError:
        raise MissionFileError(str(path), "not valid TOML: nested too deeply") from None


@dataclass(frozen=True)
class KeyLines:
    """Where each table and key of a TOML text is written: ``tables[path]`` is the line of a
    header (an array of tables counts its entries: ``("task", 0)``), ``keys[(path, key)]``
    the line of a key. Found by scanning the lines, which is enough for messages."""

    tables: Mapping[tuple[str | int, ...], int]
    keys: Mapping[tuple[tuple[str | int, ...], str], int]

    @staticmethod
    def scan(text: str) -> KeyLines:
        """The lines of the headers and keys of ``text``."""
        tables: dict[tuple[str | int, ...], int] = {}
        keys: dict[tuple[tuple[str | int, ...], str], int] = {}
        counts: dict[tuple[str, ...], int] = {}
        current: tuple[str | int, ...] = ()
        for number, line in enumerate(text.splitlines(), start=1):
            header = _HEADER.match(line)
            if header and header.group(1) == header.group(3)[::-1].replace("]", "["):
                names = tuple(part.strip().strip("\"'") for part in header.group(2).split("."))
                if header.group(1) == "[[":
                    index = counts.get(names, 0)
                    counts[names] = index + 1
                    tables.setdefault(names, number)
                    current = (*_with_indices(names[:-1], counts), names[-1], index)
                else:
                    current = _with_indices(names, counts)
                tables.setdefault(current, number)
                continue
            key = _KEY.match(line)
            if key:
                keys.setdefault((current, key.group(1).strip("\"'")), number)
        return KeyLines(tables, keys)

    def line(self, loc: Sequence[str | int]) -> int:
        """The line that best shows the value at ``loc`` (a pydantic location): its key's line,
        else the line of the nearest table that holds it; 0 when there is none."""
        for cut in range(len(loc) - 1, -1, -1):
            head = tuple(loc[:cut])
            step = loc[cut]
            if isinstance(step, str) and (head, step) in self.keys:
                return self.keys[(head, step)]
        for cut in range(len(loc), 0, -1):
            if tuple(loc[:cut]) in self.tables:
                return self.tables[tuple(loc[:cut])]
        return 0


def _with_indices(
    names: tuple[str, ...], counts: Mapping[tuple[str, ...], int]
) -> tuple[str | int, ...]:
    """A dotted header's path, with the current entry of each array of tables it passes."""
    path: list[str | int] = []
    for i, name in enumerate(names):
        path.append(name)
        seen = counts.get(names[: i + 1])
        if seen:
            path.append(seen - 1)
    return tuple(path)


def _where(loc: Sequence[str | int]) -> tuple[str, str]:
    """``("[[task]] #2", "args[1]")``: the table as the file writes it, and the key within."""
    table: list[str] = []
    index: int | None = None
    rest: list[str | int] = []
    for i, step in enumerate(loc):
        if isinstance(step, int) and not rest:
            index = step
            continue
        if isinstance(step, str) and step in _TABLES and not rest and index is None:
            table.append(step)
            continue
        rest = list(loc[i:])
        break
    name = ".".join(table)
    if not name:
        shown = ""
    elif index is not None:
        shown = f"[[{name}]] #{index + 1}"
    elif name in _ARRAYS:
        shown = f"[[{name}]]"
    else:
        shown = f"[{name}]"
    key = ""
    for step in rest:
        key += f"[{step}]" if isinstance(step, int) else (f".{step}" if key else step)
    return shown, key


#: The arrays of tables of the format.
_ARRAYS = frozenset({"task", "primitive", "process", "deliberative.process", "order"})
#: The names of the tables of the format (the rest of a location is a key).
_TABLES = frozenset({"mission", "task", "deliberative", "process", "primitive", "default", "order"})


def _expected(error: Mapping[str, Any]) -> str:
    """What a pydantic error expected, in the words of the format."""
    kind = str(error["type"])
    message = str(error["msg"])
    if kind == "extra_forbidden":
        return "unknown key (a typo?)"
    if kind == "missing":
        return "required, but missing"
    message = message.replace("Input should be", "expected").replace("Value error, ", "")
    message = message.replace("a valid string", "a string").replace("a valid number", "a number")
    message = message.replace("a valid integer", "an integer").replace("a valid list", "an array")
    message = message.replace("a valid dictionary or instance of", "a table for")
    message = message.replace("List should have", "expected an array with")
    given = error.get("input")
    if kind not in ("value_error",) and not isinstance(given, (dict, list)):
        shown = repr(given)
        message += f", got {shown if len(shown) <= 60 else shown[:57] + '...'}"
    return message


def validate(model: type[_Model], path: Path, text: str, table: Mapping[str, Any]) -> _Model:
    """``table`` validated into ``model``; the first error as a :class:`MissionFileError`."""
    try:
        return model.model_validate(table)
    except ValidationError as err:
        lines = KeyLines.scan(text)
        errors = err.errors(include_url=False)
        first = errors[0]
        loc = tuple(first["loc"])
        shown, key = _where(loc)
        message = _expected(first)
        if first["type"] == "extra_forbidden" and loc and isinstance(loc[-1], str):
            # The unknown name is the key; the table is what holds it.
            shown, _ = _where(loc[:-1])
            key = str(loc[-1])
            kind = "table" if isinstance(first.get("input"), (dict, list)) else "key"
            if not shown:
                shown, key = f"[{key}]", ""
            message = f"unknown {kind} (a typo?); expected one of "
            message += ", ".join(_known(model, loc[:-1]))
        shown += _entry_name(table, loc)
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise MissionFileError(
            str(path), message + more, line=lines.line(loc), table=shown, key=key
        ) from None


def _entry_name(data: Mapping[str, Any], loc: Sequence[str | int]) -> str:
    """`` (name)`` of the array entry a location is in, when it has a string ``name``."""
    current: Any = data
    named = ""
    for step in loc:
        try:
            current = current[step]
        except (KeyError, IndexError, TypeError):
            break
        if isinstance(step, int) and isinstance(current, Mapping):
            name = current.get("name")
            named = f" ({name})" if isinstance(name, str) and len(name) <= 60 else ""
            break
    return named


def _known(model: type[BaseModel], loc: Sequence[str | int]) -> list[str]:
    """The keys the table at ``loc`` may hold."""
    current: Any = model
    for step in loc:
        if isinstance(step, int):
            continue
        field = current.model_fields.get(step)
        if field is None:
            return []
        current = _model_of(field.annotation)
        if current is None:
            return []
    return sorted(f.alias or name for name, f in current.model_fields.items())


def _model_of(annotation: Any) -> type[BaseModel] | None:
    """The model a field holds, directly, in a list or as an optional."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _model_of(arg)
        if found is not None:
            return found
    return None


def load_mission_file(path: Path) -> tuple[MissionFile, str]:
    """The validated mission file and its text."""
    text, table = read_toml(path)
    return validate(MissionFile, path, text, table), text


def load_script_file(path: Path) -> ScriptFile:
    """A separate script file, validated."""
    text, table = read_toml(path)
    return validate(ScriptFile, path, text, table)
