"""Malformed schema files: each variant is a SchemaError with its code, file and line; a name
defined twice, in one file or two, is refused at the second; files that are not UTF-8 or too
large are refused; mutated shipped schemas give a SchemaError or a library, never another
exception; a task that subtasks itself without end fails within the nesting bound."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from malformed_support import MUTATION_SETTINGS, ROBOTS, Variant, mutated, names_line, write

from atlantis.sequencer import ScriptedBackend, ScriptTable, Sequencer, parse
from atlantis.sequencer.errors import SchemaError
from atlantis.sequencer.taskbin import MAX_TASK_DEPTH

BASE = """\
(define-primitive drive (?d)
  (:enable cruise)
  (:succeed (> odo-x ?d))
  (:timeout 10.0)
  (:resources wheels))
(define-task go (?d)
  (:method direct
    (:when (at robot ?p))
    (:steps (primitive drive ?d) (say "at ~a" ?p))))
(define-task patrol ()
  (:method round (:steps (subtask go 1.0))))
"""

VARIANTS = [
    Variant("unbalanced", "(:resources wheels))", "(:resources wheels)", 1, "syntax"),
    Variant(
        "unknown definition",
        "(define-task patrol ()",
        "(define-tsk patrol ()",
        10,
        "unknown_definition",
    ),
    Variant("unknown step", "(primitive drive ?d)", "(primtive drive ?d)", 9, "unknown_step"),
    Variant("unknown clause", "(:timeout 10.0)", "(:timeut 10.0)", 4, "unknown_clause"),
    Variant("timeout not a number", "(:timeout 10.0)", "(:timeout soon)", 4, "expected_number"),
    Variant(
        "parameter not a variable",
        "(define-task go (?d)",
        "(define-task go (d)",
        6,
        "expected_variable",
    ),
    Variant("no methods", "  (:method round (:steps (subtask go 1.0))))", "  )", 10, "no_methods"),
    Variant(
        "method without steps",
        "(:method round (:steps (subtask go 1.0)))",
        "(:method round)",
        11,
        "missing_steps",
    ),
    Variant(
        "duplicate method",
        "(:method round (:steps (subtask go 1.0)))",
        "(:method round (:steps (subtask go 1.0))) (:method round (:steps (subtask go 2.0)))",
        11,
        "duplicate_method",
    ),
    Variant(
        "duplicate task", "(define-task patrol ()", "(define-task go ()", 10, "duplicate_definition"
    ),
    Variant(
        "duplicate primitive",
        "(define-task patrol ()\n  (:method round (:steps (subtask go 1.0))))",
        "(define-primitive drive () (:timeout 1.0))",
        10,
        "duplicate_definition",
    ),
    Variant(
        "two conditions",
        "(:when (at robot ?p))",
        "(:when (at robot ?p) ())",
        8,
        "expected_one_argument",
    ),
    Variant("say not a string", '(say "at ~a" ?p)', "(say at ?p)", 9, "expected_string"),
    Variant("number as a name", "(define-task patrol ()", "(define-task 12 ()", 10, "expected"),
    Variant(
        "primitive with no monitor",
        "  (:succeed (> odo-x ?d))\n  (:timeout 10.0)\n",
        "",
        1,
        "no_monitor",
    ),
    Variant("bare atom", "", "patrol", 1, "unknown_definition"),
]


def test_the_base_schema_parses_and_checks() -> None:
    lib = parse.parse(BASE, "b.schema")
    parse.check(lib)
    assert set(lib.tasks) == {"go", "patrol"}


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.name)
def test_each_variant_is_refused_with_code_and_line(variant: Variant) -> None:
    with pytest.raises(SchemaError) as info:
        lib = parse.parse(variant.apply(BASE), "b.schema")
        parse.check(lib)
    err = info.value
    assert err.filename == "b.schema"
    names_line(err, variant.line)
    assert variant.needle in err.code or variant.needle in str(err), str(err)


def test_a_name_defined_in_two_files_is_refused_at_the_second(tmp_path: Path) -> None:
    write(tmp_path, "a.schema", BASE)
    write(tmp_path, "b.schema", '\n\n(define-task go (?x) (:method m (:steps (say "hi"))))\n')
    with pytest.raises(SchemaError) as info:
        parse.load([tmp_path])
    err = info.value
    assert (err.code, err.filename, err.line) == (
        "duplicate_definition",
        str(tmp_path / "b.schema"),
        3,
    )
    assert f"{tmp_path / 'a.schema'}:6" in str(err)


@pytest.mark.parametrize(
    ("data", "code", "line"),
    [
        (BASE.encode().replace(b'"at ~a"', b'"\xe0 ~a"'), "not_utf8", 9),
        (b"\xff\xfe(define-task)", "not_utf8", 1),
    ],
)
def test_bytes_that_are_not_utf8_name_their_line(
    tmp_path: Path, data: bytes, code: str, line: int
) -> None:
    path = write(tmp_path, "x.schema", data)
    with pytest.raises(SchemaError) as info:
        parse.load([path])
    assert (info.value.code, info.value.line) == (code, line)


@pytest.mark.parametrize(
    ("path", "code"), [("/dev/zero", "file_too_large"), ("/no/such.schema", "missing_file")]
)
def test_unreadable_files_are_schema_errors(path: str, code: str) -> None:
    with pytest.raises(SchemaError) as info:
        parse.load([path])
    assert (info.value.code, info.value.filename) == (code, path)


def test_a_task_that_subtasks_itself_fails_at_the_nesting_bound() -> None:
    lib = parse.parse("(define-task loop () (:method again (:steps (subtask loop))))", "l.schema")
    parse.check(lib)
    seq = Sequencer(
        lib, _facts(), ScriptedBackend(ScriptTable.from_mapping({}, "primitive", "<s>"))
    )
    seq.add_task("loop", (), 1.0)
    now = 0.0
    while not seq.idle and now < 10_000.0:
        seq.step(now)
        now += 0.5
    assert seq.idle, "the runaway task must end"
    failures = [e for e in seq.events if e.kind == "top-level-failure"]
    assert len(failures) == 1
    assert f"nest tasks {MAX_TASK_DEPTH} deep" in failures[0].data["chain"][-1]


def _facts() -> object:
    from atlantis.facts import FactBase

    return FactBase()


SHIPPED = sorted(ROBOTS.glob("*/schemas/*.schema"))


@MUTATION_SETTINGS
@given(st.sampled_from([BASE, *(p.read_text(encoding="utf-8") for p in SHIPPED)]).flatmap(mutated))
def test_mutated_schemas_parse_or_are_refused(text: str) -> None:
    try:
        parse.check(parse.parse(text, "mutant.schema"))
    except SchemaError as err:
        assert err.filename == "mutant.schema" and err.line >= 1
