"""The examples in the modules' docstrings run and print what they say."""

import doctest
import types

import pytest

import atlantis.alfa
import atlantis.deliberative.clingo_process
import atlantis.deliberative.corridor_planner
import atlantis.deliberative.process
import atlantis.deliberative.task_planner
import atlantis.resources
import atlantis.sequencer
import atlantis.sexp
import atlantis.sim
import atlantis.testing.schedules

MODULES = [
    atlantis.alfa,
    atlantis.deliberative.clingo_process,
    atlantis.deliberative.corridor_planner,
    atlantis.deliberative.process,
    atlantis.deliberative.task_planner,
    atlantis.resources,
    atlantis.sequencer,
    atlantis.sexp,
    atlantis.sim,
    atlantis.testing.schedules,
]


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_docstring_examples(module: types.ModuleType) -> None:
    result = doctest.testmod(module)
    assert result.attempted > 0
    assert result.failed == 0
