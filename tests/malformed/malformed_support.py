"""What every malformed-input test of this folder shares: the shipped files the variants start
from, text mutations for hypothesis, and the checks an error must pass (its class, its file and
its line)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from atlantis.resources import data_root

DATA = data_root()
WORLDS = DATA / "sim" / "worlds"
ROBOTS = DATA / "robots"
INSTANCES = DATA / "planners" / "asp" / "instances"
ENCODINGS = DATA / "planners" / "asp"

MUTATION_SETTINGS = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
"""A fixed number of examples, drawn the same way every run, so the suite is deterministic."""


@dataclass(frozen=True)
class Variant:
    """One malformed input: a name, how to make it from a valid text (``old`` replaced by
    ``new``, or the whole text when ``old`` is empty), the line the error must name (None
    where the format has none to give) and a word the message must contain."""

    name: str
    old: str
    new: str
    line: int | None
    needle: str

    def apply(self, text: str) -> str:
        """The malformed text."""
        if not self.old:
            return self.new
        assert self.old in text, f"{self.name}: {self.old!r} is not in the base text"
        return text.replace(self.old, self.new, 1)


def line_of(text: str, fragment: str) -> int:
    """The 1-based line where ``fragment`` first occurs in ``text``."""
    at = text.index(fragment)
    return text.count("\n", 0, at) + 1


SPECIAL_NUMBERS = ["nan", "inf", "-inf", "-1", "0", "0.0", "1e308", "1e-12", "-1e9", "99999999999"]

_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e-?\d+)?")


@st.composite
def mutated(draw: st.DrawFn, text: str) -> str:
    """A text changed in one to three places the way a hurried user would: a number replaced by
    a special one, a line deleted or duplicated, a character dropped or doubled, a name typo."""
    for _ in range(draw(st.integers(1, 3))):
        lines = text.split("\n")
        kind = draw(st.sampled_from(["number", "delete", "duplicate", "char", "typo", "bytes"]))
        if kind == "number":
            spans = [m.span() for m in _NUMBER.finditer(text)]
            if spans:
                a, b = draw(st.sampled_from(spans))
                text = text[:a] + draw(st.sampled_from(SPECIAL_NUMBERS)) + text[b:]
        elif kind in ("delete", "duplicate") and lines:
            i = draw(st.integers(0, len(lines) - 1))
            lines[i : i + 1] = [] if kind == "delete" else [lines[i], lines[i]]
            text = "\n".join(lines)
        elif kind == "char" and text:
            i = draw(st.integers(0, len(text) - 1))
            text = (
                text[:i]
                + draw(st.sampled_from(["", text[i] * 2, "(", ")", "[", "]", '"']))
                + text[i + 1 :]
            )
        elif kind == "typo":
            words = sorted(set(re.findall(r"[a-z_]{3,}", text)))
            if words:
                w = draw(st.sampled_from(words))
                text = text.replace(w, w + "x", 1)
        else:
            i = draw(st.integers(0, len(text)))
            text = text[:i] + draw(st.sampled_from(["\t", "=", "#", "\\", "é", "\x00"])) + text[i:]
    return text


def write(tmp: Path, name: str, data: str | bytes) -> Path:
    """A file of the test's own, with this text or these bytes."""
    path = tmp / name
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8")
    return path


def names_line(err: BaseException, line: int | None) -> None:
    """The error's text names that line (as ``file:line:``), and its ``line`` attribute agrees."""
    if line is None:
        return
    assert getattr(err, "line", None) == line, f"line {getattr(err, 'line', None)}: {err}"
    assert re.search(rf":{line}(:\d+)?: ", str(err)), str(err)
