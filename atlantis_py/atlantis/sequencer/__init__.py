"""The sequencing layer: declarative task schemas run by a task bin over a fact database.

A RAP-style interpreter extended for overlapping activities (Gat 1991, 2.2 and 4.5.2): task
schemas with methods, priorities, resources and clean-ups; primitives bound to ALFA modules and
channels (or to a script); resource semaphores with clean-up on preemption (the Wesson Oil
problem); cachable computations; a transcript as the thesis prints it and as JSON lines.

>>> from atlantis.sequencer import parse
>>> lib = parse.parse('''
... (define-primitive beep () (:timeout 1.0))
... (define-task hello () (:method only (:steps (primitive beep))))''', "hello.schema")
>>> sorted(lib.tasks), sorted(lib.primitives)
(['hello'], ['beep'])

The schema language and the back ends are described in ``docs/sequencer.md``; missions (which
build a sequencer over a robot and run it) are the missions layer's, :mod:`atlantis.missions`.
"""

from atlantis.sequencer import parse, transcript
from atlantis.sequencer.backends import (
    AlfaBackend,
    Outcome,
    RoutedProcesses,
    ScriptedBackend,
    ScriptedProcesses,
    ScriptTable,
)
from atlantis.sequencer.errors import ErrorCode, MissionError, SchemaError, SequencerError
from atlantis.sequencer.model import Library, PrimitiveStatus, TaskStatus
from atlantis.sequencer.taskbin import Event, Failure, Sequencer, Task

__all__ = [
    "AlfaBackend",
    "ErrorCode",
    "Event",
    "Failure",
    "Library",
    "MissionError",
    "Outcome",
    "PrimitiveStatus",
    "RoutedProcesses",
    "SchemaError",
    "ScriptTable",
    "ScriptedBackend",
    "ScriptedProcesses",
    "Sequencer",
    "SequencerError",
    "Task",
    "TaskStatus",
    "parse",
    "transcript",
]
