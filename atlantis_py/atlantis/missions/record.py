"""Streaming a run's transcript and events to where they go, as they happen.

Each sink is given the events of every cycle as soon as the cycle ends, and writes (and
flushes) them at once, so a run that is interrupted or crashes leaves everything up to that
point: ``transcript.txt`` in the thesis's words, ``events.jsonl`` one JSON object a line. A
run's last line in ``events.jsonl`` is its ``mission-end`` record: how it stopped.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol, TextIO

from atlantis.missions.errors import MissionError
from atlantis.sequencer import transcript
from atlantis.sequencer.taskbin import Event

__all__ = ["EventSink", "JsonLines", "Transcript", "end_line", "open_for_writing"]


#: One encoder for every line: ``json.dumps`` with an option builds a new one each call.
_SORTED_KEYS = json.JSONEncoder(sort_keys=True)


class EventSink(Protocol):
    """Where a run's events go, a cycle at a time."""

    def write(self, events: Sequence[Event]) -> None:
        """Take the events of one cycle (or the setup's, before the first)."""

    def finish(self, end: dict[str, Any]) -> None:
        """The run has stopped (``end`` says how); write what is left and close."""


def open_for_writing(path: Path) -> TextIO:
    """``path`` opened for writing (its folder made), or a MissionError saying why not."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return path.open("w", encoding="utf-8")
    except OSError as err:
        raise MissionError(f"cannot write {path}: {err.strerror or err}") from None


def end_line(end: dict[str, Any]) -> str | None:
    """The transcript's closing line for a run that did not end by itself (None otherwise)."""
    why = end["stopped_by"]
    at = f"at t = {end['time']:.2f} s after {end['cycles']} cycles"
    if why == "until":
        return f"*** Mission {end['mission']} stopped by its time limit {at}."
    if why == "cycle-cap":
        return f"*** Mission {end['mission']} stopped at its cycle cap (max_cycles) {at}."
    if why == "interrupted":
        return f"*** Mission {end['mission']} interrupted {at}."
    if why == "crashed":
        return f"*** Mission {end['mission']} crashed {at}: {end.get('error', '')}"
    return None


class Transcript:
    """The thesis-style transcript to a text stream (a file; None: whatever ``sys.stdout`` is
    at each write, so that a progress bar that redirects it keeps its place)."""

    def __init__(self, stream: TextIO | None, cycles: bool = True, close: bool = True) -> None:
        self._stream = stream
        self.cycles = cycles
        self.close = close and stream is not None

    @property
    def stream(self) -> TextIO:
        """The stream written to."""
        return self._stream if self._stream is not None else sys.stdout

    def write(self, events: Sequence[Event]) -> None:
        """Write the cycle's lines, and flush."""
        lines = transcript.lines(events, self.cycles)
        if lines:
            self.stream.write("".join(line + "\n" for line in lines))
            self.stream.flush()

    def finish(self, end: dict[str, Any]) -> None:
        """Say how the run stopped, unless it ended by itself; close the file."""
        line = end_line(end)
        if line is not None:
            self.stream.write(line + "\n")
        self.stream.flush()
        if self.close:
            self.stream.close()


class JsonLines:
    """The events as JSON lines (keys sorted, so equal runs give equal bytes)."""

    def __init__(self, stream: TextIO, close: bool = True) -> None:
        self.stream = stream
        self.close = close

    def write(self, events: Sequence[Event]) -> None:
        """Write the cycle's events, and flush."""
        if events:
            encode = _SORTED_KEYS.encode
            self.stream.write("".join(encode(e.as_json()) + "\n" for e in events))
            self.stream.flush()

    def finish(self, end: dict[str, Any]) -> None:
        """Write the ``mission-end`` record and close the file."""
        self.stream.write(json.dumps(end, sort_keys=True) + "\n")
        self.stream.flush()
        if self.close:
            self.stream.close()
