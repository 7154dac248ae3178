"""Schema errors at load time, in the schema's own coordinates, with codes from one table.

The table is :class:`atlantis.sequencer.errors.ErrorCode`, documented in docs/sequencer.md; the
tests check that the two agree, that each mistake a file can show is found when it is read
(``parse.parse`` and ``parse.check``), and that what only a run can find names the schema form
once."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from test_sequencer_fake import new_facts

from atlantis.sequencer import (
    ErrorCode,
    SchemaError,
    ScriptedBackend,
    ScriptTable,
    Sequencer,
    parse,
)
from atlantis.sequencer.errors import _MEANINGS

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "sequencer.md"
SOURCES = ROOT / "atlantis_py" / "atlantis" / "sequencer"


def load_error(text: str) -> SchemaError:
    with pytest.raises(SchemaError) as info:
        parse.check(parse.parse(text, "bad.schema"))
    return info.value


def test_every_code_is_documented_once_and_every_documented_code_exists() -> None:
    section = DOC.read_text().split("## Errors and their codes", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    documented = [code for row in rows for code in re.findall(r"`([a-z0-9_]+)`", row.split("|")[1])]
    assert sorted(documented) == sorted(c.value for c in ErrorCode)
    assert len(documented) == len(set(documented))
    assert set(_MEANINGS) == set(ErrorCode)


def test_no_code_is_written_as_a_literal_in_the_sequencer() -> None:
    codes = {c.value for c in ErrorCode}
    for source in SOURCES.glob("*.py"):
        if source.name == "errors.py":
            continue
        text = source.read_text()
        for literal in re.findall(r'(?:fail\([^,]+,|SchemaError\()\s*"([a-z_]+)"', text):
            assert literal not in codes, f"{source.name}: {literal!r} written as a literal"


@pytest.mark.parametrize(
    ("text", "code", "line", "column", "words"),
    [
        (
            "(define-task t (?x)\n  (:method m (:steps (assert (seen ?x ?y)))))",
            ErrorCode.UNBOUND_VARIABLE,
            2,
            22,
            "unbound variable ?y",
        ),
        (
            "(define-primitive p (?d) (:timeout 1.0))\n"
            "(define-task t ()\n  (:method m (:steps (primitive p ?far))))",
            ErrorCode.UNBOUND_VARIABLE,
            3,
            22,
            "?far is not bound here",
        ),
        (
            "(define-primitive p () (:timeout 1.0))\n"
            "(define-task t ()\n  (:method m (:steps (primitive p :go :as a)\n (wait b))))",
            ErrorCode.UNKNOWN_LABEL,
            4,
            2,
            "labelled b (its labels: a)",
        ),
        ("(define-primitive p () (:timeout -2.5))", ErrorCode.NEGATIVE_TIMEOUT, 1, 34, "-2.5"),
        (
            "(define-task t () (:method m (:steps (assert (x 1) :lifetime -1))))",
            ErrorCode.NEGATIVE_LIFETIME,
            1,
            62,
            "zero or more",
        ),
        (
            "(define-task t () (:method m (:steps (assert (x (y 1))))))",
            ErrorCode.BAD_ASSERT,
            1,
            49,
            "not the form (y 1)",
        ),
        (
            "(define-cachable (c ?h) (changed? ?h) (:value ?n (n ?h ?n)))\n"
            "(define-task t () (:method m (:steps (cached ?v c))))",
            ErrorCode.ARITY,
            2,
            38,
            "the cachable c takes 1 arguments, given 0",
        ),
    ],
)
def test_mistakes_are_found_when_the_file_is_read(
    text: str, code: ErrorCode, line: int, column: int, words: str
) -> None:
    err = load_error(text)
    assert (err.code, err.filename, err.line, err.column) == (code, "bad.schema", line, column)
    assert words in err.message
    assert str(err) == f"bad.schema:{line}:{column}: {err.message} [{code.value}]"


def test_what_binds_a_variable_is_in_scope() -> None:
    # parameters, the method's :when, a when step's query, a cached step: all bind.
    lib = parse.parse(
        """
        (define-cachable (c) :true (:value ?n (count ?n (door ?d))))
        (define-primitive p (?a) (:timeout 1.0))
        (define-task t (?x)
          (:method m (:when (near ?x ?y))
            (:steps (cached ?k c) (when (far ?z) (say "~a" ?z))
                    (assert (seen ?x ?y ?k ?z)) (primitive p ?y :go :as mover) (wait mover)
                    (retract (old ?anything)))))
        """,
        "ok.schema",
    )
    parse.check(lib)


class RefusingFacts:
    """A fact base that refuses one fact, as a real one refuses a malformed one."""

    def __init__(self, refused: str) -> None:
        self.db = new_facts()
        self.refused = refused

    def assert_fact(self, fact: str, time: float = 0.0, lifetime: float | None = None) -> Any:
        if fact == self.refused:  # the real base's own refusal, with its own position
            return self.db.assert_fact("()", time=time, lifetime=lifetime)
        return self.db.assert_fact(fact, time=time, lifetime=lifetime)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.db, name)


def test_a_refused_fact_names_the_assert_step_that_built_it() -> None:
    lib = parse.parse(
        "(define-task t (?x)\n  (:method m (:steps\n    (assert (door ?x)))))", "garden.schema"
    )
    parse.check(lib)
    seq = Sequencer(lib, RefusingFacts("(door 7)"), ScriptedBackend(ScriptTable()))
    seq.add_task("t", [7])
    with pytest.raises(SchemaError) as info:
        seq.step(0.0)
    err = info.value
    assert (err.code, err.filename, err.line, err.column) == ("bad_fact", "garden.schema", 3, 5)
    assert "<facts>" not in str(err)


def test_a_refused_query_names_the_schema_position_once() -> None:
    lib = parse.parse(
        '(define-task t (?x)\n  (:method m (:when (count ?n)) (:steps (say "hi"))))',
        "garden.schema",
    )
    parse.check(lib)
    seq = Sequencer(lib, new_facts(), ScriptedBackend(ScriptTable()))
    seq.add_task("t", [1])
    with pytest.raises(SchemaError) as info:
        seq.step(0.0)
    text = str(info.value)
    assert info.value.code == "bad_query"
    assert text.startswith("garden.schema:2:21: the fact base refuses (count ?n): expected")
    assert text.count("garden.schema") == 1


def test_a_primitive_that_does_not_fit_the_program_has_a_code_and_a_column(
    tmp_path: Path,
) -> None:
    """The missions layer's check of primitives against the robot's compiled ALFA program
    reports as schema errors do: file, line, column, and a code of the one table."""
    from atlantis import alfa
    from atlantis.missions.program_check import check_program

    schema = tmp_path / "spin.schema"
    schema.write_text(
        "(define-task spin () (:method m (:steps (primitive spin-around))))\n"
        "  (define-primitive spin-around ()\n"
        "  (:enable spinner)\n"
        "  (:parameters (cruise-sped 0.2))\n"
        "  (:succeed (> heading-eror 1.0))\n"
        "  (:timeout 5.0))\n"
    )
    library = parse.load([schema])
    program = ROOT / "atlantis_py" / "atlantis" / "data" / "robots" / "toto" / "alfa" / "toto.alfa"
    errors = check_program(library, alfa.compile_file(str(program)).report(), ["spin"])
    found = [(e.code, e.line, e.column, e.key) for e in errors]
    assert found == [
        (ErrorCode.UNKNOWN_MODULE, 2, 3, ":enable"),
        (ErrorCode.UNKNOWN_PARAMETER, 4, 29, ":parameters"),
        (ErrorCode.UNKNOWN_CHANNEL, 5, 13, ":succeed"),
    ], found
    assert str(errors[2]).startswith(f"{schema}:5:13: (define-primitive spin-around) :succeed: ")
    assert str(errors[2]).endswith("[unknown_channel]")
    assert "did you mean heading-error?" in str(errors[2])
