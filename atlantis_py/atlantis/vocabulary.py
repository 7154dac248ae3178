"""The vocabulary the deciding layers share: ground values, activity outcomes and their text.

The sequencer and the deliberative layer both speak it (a process's arguments are values, its
results are outcomes whose facts are written with :func:`render_value`), so it sits beneath both
and neither imports the other (ARCHITECTURE.md, "Three structural rules").
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Outcome", "Value", "render_value"]

#: A ground value: what a variable binds to and what a primitive or process takes as an argument.
Value = int | float | str | bool


def render_value(value: Value) -> str:
    """A value as the schema and query languages write it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if value and all(c.isalnum() or c in "-_+*/<>=!.?" for c in value) and not value[0].isdigit():
        return value
    return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'


@dataclass(frozen=True)
class Outcome:
    """How an activity ended: success, or a named failure; facts it posts to the database.

    A result that is not ``final`` (an anytime process's better plan so far) posts its facts and
    leaves the activity running; ``succeeded`` and ``reason`` mean nothing then. ``time`` is when
    the result came to be in simulated time, if the back end knows it (a deliberative result's
    time follows from its work), for the transcript; facts are asserted at the poll's time.
    ``posted``: the back end has put the facts into the database itself (a deliberative process
    posts its own results); the sequencer only reports them.
    """

    succeeded: bool
    reason: str = ""
    asserts: tuple[str, ...] = ()
    retracts: tuple[str, ...] = ()
    final: bool = True
    time: float | None = None
    posted: bool = False
