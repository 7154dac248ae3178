"""The control layer: compile ALFA programs and run them cycle by cycle or in batches.

>>> from atlantis import alfa
>>> program = alfa.compile('''
... (define-channel range :sensor :analog "_range")
... (define-channel speed :average :actuator "_speed")
... (define-module approach
...   (drive speed (if (> range 0.1) (* 10.0 (- range 0.1)) 0.0)))''')
>>> rt = program.instantiate()
>>> rt.set_sensor("range", 0.5)
>>> rt.step(0.0)
>>> round(rt.read("speed"), 6)
4.0

The language is described in ``docs/alfa.md``; the semantics of a cycle are those of Gat's
thesis (chapter 3): modules read the previous cycle's channel outputs, every channel updates at
the end of the cycle, and the result never depends on the order of the modules.
"""

from atlantis._core import PRELUDE, CProgram, Program, Runtime, compile, compile_file, format
from atlantis.errors import (
    AlfaError,
    AlfaNameError,
    AlfaSemanticError,
    AlfaSyntaxError,
    AlfaTypeError,
)

__all__ = [
    "PRELUDE",
    "AlfaError",
    "AlfaNameError",
    "AlfaSemanticError",
    "AlfaSyntaxError",
    "AlfaTypeError",
    "CProgram",
    "Program",
    "Runtime",
    "compile",
    "compile_file",
    "format",
]
