"""The missions layer's error: a mission that cannot be loaded, built or run, with where and why.

It derives from the sequencer's :class:`~atlantis.sequencer.errors.MissionError` (so code that
caught that one still catches this), and so from :class:`~atlantis.errors.AtlantisError`.
"""

from __future__ import annotations

from atlantis.sequencer.errors import MissionError

__all__ = ["MissionError", "MissionFileError"]


class MissionFileError(MissionError):
    """A mission file (or a file it names) is malformed: ``filename``, ``line`` (0 when there is
    none), ``table`` and ``key`` locate the mistake; ``message`` says what was expected."""

    def __init__(
        self, filename: str, message: str, *, line: int = 0, table: str = "", key: str = ""
    ) -> None:
        self.filename = filename
        self.line = line
        self.table = table
        self.key = key
        self.message = message
        where = f"{filename}:{line}" if line else filename
        field = " ".join(part for part in (table, key) if part)
        super().__init__(f"{where}: {field}: {message}" if field else f"{where}: {message}")
