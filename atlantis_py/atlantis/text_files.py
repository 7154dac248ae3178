"""Reading a text file the one safe way every layer uses: a bounded number of bytes, strict UTF-8.

Schemas, missions, instances and encodings all come through here, so ``/dev/zero`` given as any of
them is refused after a limit instead of filling memory, and a stray Latin-1 byte is reported at its
line and column. The problem is neutral: each layer wraps it in its own error for its own file kind.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

__all__ = ["TextFileProblem", "read_text_file"]

ProblemCode = Literal["missing_file", "file_too_large", "not_utf8"]


class TextFileProblem(Exception):
    """Why a file could not be read as text: ``code`` (``missing_file``, ``file_too_large`` or
    ``not_utf8``), ``message`` (what was expected), and the 1-based ``line`` and ``column``."""

    def __init__(self, code: ProblemCode, message: str, line: int = 1, column: int = 1) -> None:
        super().__init__(message)
        self.code: ProblemCode = code
        self.message = message
        self.line = line
        self.column = column


def read_text_file(path: str | Path, max_bytes: int, expected: str) -> str:
    """The text of ``path``: at most ``max_bytes`` bytes of strict UTF-8, else a
    :class:`TextFileProblem`; ``expected`` names the file kind in the oversize message
    (``"a schema file"``)."""
    try:
        with Path(path).open("rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as err:
        raise TextFileProblem("missing_file", f"cannot read: {err.strerror or err}") from err
    if len(data) > max_bytes:
        message = f"larger than {max_bytes} bytes; expected {expected}"
        raise TextFileProblem("file_too_large", message)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        before = data[: err.start]
        line = before.count(b"\n") + 1
        column = len(before) - (before.rfind(b"\n") + 1) + 1
        raise TextFileProblem(
            "not_utf8",
            f"byte 0x{data[err.start]:02x} is not UTF-8; expected a UTF-8 text file",
            line,
            column,
        ) from None
