"""Malformed fact queries and facts: each variant is a QueryError with its code, line and column
and the query's own text in the message; mutated valid queries compile and run or are refused,
never another exception."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from malformed_support import MUTATION_SETTINGS, mutated

from atlantis.errors import QueryError
from atlantis.facts import FactBase, compile

# (name, query text, code, line, column)
QUERY_VARIANTS = [
    ("unbound in a comparison", "(and (p ?x) (< ?z 1))", "unbound_variable", 1, 13),
    ("unbound on line 2", "(and (p ?x)\n     (< ?z 1))", "unbound_variable", 2, 6),
    ("unclosed", "(p ?x", "syntax", 1, 1),
    ("stray close", "(p ?x) )", "syntax", 1, 8),
    ("unclosed string", '(p "abc)', "syntax", 1, 4),
    ("hash", "(p #(1))", "syntax", 1, 4),
    ("count without a query", "(count ?n)", "bad_form", 1, 1),
    ("bind to a symbol", "(bind x 1)", "bad_form", 1, 7),
    ("bind without a value", "(and (p ?x) (bind ?x))", "bad_form", 1, 13),
    ("list as predicate", "((p) ?x)", "bad_form", 1, 2),
    ("variable as predicate", "(?p a)", "bad_form", 1, 2),
    ("or binding in one branch", "(or (p ?x) (q ?y))", "unbound_variable", 1, 8),
    ("comparison of one", "(< 1)", "bad_form", 1, 1),
    ("count of a variable", "(count ?n (p ?x) ?y)", "bad_form", 1, 18),
    ("true with an argument", "(true 1)", "bad_form", 1, 1),
    ("empty not", "(not)", "bad_form", 1, 1),
    ("two forms, one unbound", "(at robot ?p) (> ?q 3)", "unbound_variable", 1, 15),
]

# (name, fact text, code, line, column)
FACT_VARIANTS = [
    ("a variable in a fact", "(at robot home)\n(at ?x home)", "not_ground", 2, 5),
    ("a reserved predicate", "(and a b)", "reserved_predicate", 1, 2),
    ("unclosed fact", "(at robot", "syntax", 1, 1),
]


@pytest.mark.parametrize(
    ("name", "text", "code", "line", "column"), QUERY_VARIANTS, ids=[v[0] for v in QUERY_VARIANTS]
)
def test_each_query_variant_names_code_line_column_and_text(
    name: str, text: str, code: str, line: int, column: int
) -> None:
    with pytest.raises(QueryError) as info:
        compile(text)
    err = info.value
    assert (err.code, err.line, err.column) == (code, line, column), str(err)
    assert text.splitlines()[line - 1].strip() in str(err)


@pytest.mark.parametrize(
    ("name", "text", "code", "line", "column"), FACT_VARIANTS, ids=[v[0] for v in FACT_VARIANTS]
)
def test_each_fact_variant_names_code_line_and_column(
    name: str, text: str, code: str, line: int, column: int
) -> None:
    db = FactBase()
    with pytest.raises(QueryError) as info:
        db.assert_fact(text)
    assert (info.value.code, info.value.line, info.value.column) == (code, line, column)
    assert len(db) == 0


VALID = [
    "(and (at ?who ?where) (not (at ?who home-base)))",
    "(and (rock-count ?c ?n) (> ?n 3) (bind ?m (* ?n 2)))",
    "(count ?n (at ?x ?y))",
    "(or (at robot ?p) (and (near robot ?p) (true)))",
    '(and (p ?x ?y) (q ?z ?y) (/= ?x "a"))',
]

FACTS = "(at robot home-base) (at box hall) (rock-count blue 5) (p a k) (q b k) (near robot hall)"


@MUTATION_SETTINGS
@given(st.sampled_from(VALID).flatmap(mutated))
def test_mutated_queries_run_or_are_refused(text: str) -> None:
    db = FactBase()
    db.assert_fact(FACTS)
    try:
        q = compile(text)
    except QueryError as err:
        assert err.line >= 1 and err.column >= 1
        return
    q.solutions(db, 0.0)


@MUTATION_SETTINGS
@given(st.just(FACTS).flatmap(mutated))
def test_mutated_facts_are_asserted_or_refused_whole(text: str) -> None:
    db = FactBase()
    try:
        db.assert_fact(text)
    except QueryError as err:
        assert err.line >= 1 and len(db) == 0
