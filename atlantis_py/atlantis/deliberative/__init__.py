"""The deliberative layer: time-consuming computations (planning, vision) run as engines,
started and stopped by the sequencer like any activity, posting results into the fact database
(Gat 1991, 2.3 and 5.3.5). See ``docs/deliberative.md``."""

from atlantis.deliberative.clingo_process import ClingoComputation
from atlantis.deliberative.layer import DeliberativeLayer, ProcessSpec, ProcessStats
from atlantis.deliberative.process import (
    Computation,
    Found,
    GeneratorComputation,
    Post,
    Progress,
    generator_process,
)

__all__ = [
    "ClingoComputation",
    "Computation",
    "DeliberativeLayer",
    "Found",
    "GeneratorComputation",
    "Post",
    "ProcessSpec",
    "ProcessStats",
    "Progress",
    "generator_process",
]
