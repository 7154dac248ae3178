"""The fact database against a brute-force Python evaluator, and its lifetimes, retraction,
errors and order."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.errors import AtlantisError, QueryError
from atlantis.facts import FactBase, Query, compile

Atom = str | int | float
Binding = dict[str, Atom]

PREDICATES = {"p": 2, "q": 2, "r": 1}
ATOMS: list[Atom] = ["a", "b", "c", 0, 1, 2, 3, 1.5, 2.0]
VARIABLES = ["?x", "?y", "?z"]


@dataclass(frozen=True)
class StoredFact:
    pred: str
    args: tuple[Atom, ...]
    time: float
    lifetime: float | None

    def live(self, now: float) -> bool:
        return self.lifetime is None or now <= self.time + self.lifetime


def same(a: Atom, b: Atom) -> bool:
    """Structural equality as patterns use it: 2 and 2.0 differ."""
    return type(a) is type(b) and a == b


def text(atom: Atom) -> str:
    return repr(atom) if isinstance(atom, float) else str(atom)


def is_var(term: Atom) -> bool:
    return isinstance(term, str) and (term.startswith("?") or term == "_")


# --------------------------------------------------------------------------- the model


class Model:
    """Facts by first insertion; re-asserting refreshes in place."""

    def __init__(self) -> None:
        self.facts: dict[tuple[str, tuple[tuple[str, Atom], ...]], StoredFact] = {}

    def assert_fact(self, f: StoredFact) -> None:
        key = (f.pred, tuple((type(a).__name__, a) for a in f.args))
        self.facts[key] = f

    def live(self, now: float) -> list[StoredFact]:
        return [f for f in self.facts.values() if f.live(now)]


def match(pattern: tuple[str, tuple[Atom, ...]], f: StoredFact, b: Binding) -> Binding | None:
    pred, args = pattern
    if pred != f.pred or len(args) != len(f.args):
        return None
    out = dict(b)
    for term, value in zip(args, f.args, strict=True):
        if term in ("?_", "_"):
            continue
        if is_var(term):
            assert isinstance(term, str)
            name = term[1:]
            if name in out:
                if not same(out[name], value):
                    return None
            else:
                out[name] = value
        elif not same(term, value):
            return None
    return out


@dataclass(frozen=True)
class Comparison:
    op: str
    var: str
    const: int

    def holds(self, b: Binding) -> bool:
        v = b[self.var[1:]]
        if isinstance(v, str):
            return self.op == "/="
        ops = {
            "<": v < self.const,
            "<=": v <= self.const,
            ">": v > self.const,
            ">=": v >= self.const,
            "=": v == self.const,
            "/=": v != self.const,
        }
        return ops[self.op]

    def render(self) -> str:
        return f"({self.op} {self.var} {self.const})"


@dataclass(frozen=True)
class RandomQuery:
    patterns: list[tuple[str, tuple[Atom, ...]]]
    comparison: Comparison | None
    negation: tuple[str, tuple[Atom, ...]] | None

    def render(self) -> str:
        parts = [
            f"({p} {' '.join(text(a) for a in args)})".replace(" )", ")")
            for p, args in self.patterns
        ]
        if self.comparison is not None:
            parts.append(self.comparison.render())
        if self.negation is not None:
            p, args = self.negation
            parts.append(f"(not ({p} {' '.join(text(a) for a in args)}))")
        return "(and " + " ".join(parts) + ")"

    def brute_force(self, facts: list[StoredFact]) -> list[Binding]:
        def go(i: int, b: Binding) -> Iterator[Binding]:
            if i == len(self.patterns):
                yield b
                return
            for f in facts:
                m = match(self.patterns[i], f, b)
                if m is not None:
                    yield from go(i + 1, m)

        out = []
        for b in go(0, {}):
            if self.comparison is not None and not self.comparison.holds(b):
                continue
            if self.negation is not None and any(
                match(self.negation, f, b) is not None for f in facts
            ):
                continue
            out.append(b)
        return out


# --------------------------------------------------------------------------- strategies

atoms = st.sampled_from(ATOMS)
facts_st = st.lists(
    st.builds(
        lambda pred, args, time, lifetime: StoredFact(
            pred, tuple(args[: PREDICATES[pred]]), time, lifetime
        ),
        st.sampled_from(sorted(PREDICATES)),
        st.lists(atoms, min_size=2, max_size=2),
        st.sampled_from([0.0, 1.0, 2.0, 5.0]),
        st.sampled_from([None, None, 0.5, 2.0]),
    ),
    max_size=25,
)


@st.composite
def queries(draw: st.DrawFn) -> RandomQuery:
    patterns = []
    for _ in range(draw(st.integers(1, 3))):
        pred = draw(st.sampled_from(sorted(PREDICATES)))
        terms = st.one_of(atoms, st.sampled_from([*VARIABLES, "?_"]))
        patterns.append((pred, tuple(draw(terms) for _ in range(PREDICATES[pred]))))
    bound = sorted(
        {t for _, args in patterns for t in args if isinstance(t, str) and t in VARIABLES}
    )
    comparison = None
    use_comparison: bool = draw(st.booleans())
    if bound and use_comparison:
        comparison = Comparison(
            draw(st.sampled_from(["<", "<=", ">", ">=", "=", "/="])),
            draw(st.sampled_from(bound)),
            draw(st.integers(0, 3)),
        )
    negation = None
    use_negation: bool = draw(st.booleans())
    if use_negation:
        pred = draw(st.sampled_from(sorted(PREDICATES)))
        terms = st.one_of(atoms, st.sampled_from([*bound, "?_"]))
        negation = (pred, tuple(draw(terms) for _ in range(PREDICATES[pred])))
    return RandomQuery(patterns, comparison, negation)


def typed(rows: Sequence[Mapping[str, object]]) -> list[list[tuple[str, str, object]]]:
    return [
        sorted(((k, type(v).__name__, v) for k, v in row.items()), key=lambda t: t[0])
        for row in rows
    ]


def load(facts: list[StoredFact]) -> tuple[FactBase, Model]:
    db = FactBase()
    model = Model()
    for f in facts:
        db.assert_fact((f.pred, *f.args), time=f.time, lifetime=f.lifetime)
        model.assert_fact(f)
    return db, model


# --------------------------------------------------------------------------- properties


@settings(max_examples=300, deadline=None)
@given(facts_st, queries(), st.sampled_from([0.0, 1.5, 3.0, 10.0]))
def test_queries_agree_with_brute_force(
    facts: list[StoredFact], query: RandomQuery, now: float
) -> None:
    db, model = load(facts)
    expected = query.brute_force(model.live(now))
    got = db.query(query.render(), now=now)
    assert typed(got) == typed(expected), query.render()
    q = compile(query.render())
    assert q.solutions(db, now) == got
    assert q.holds(db, now) == bool(expected)
    assert q.first(db, now) == (got[0] if got else None)


many_facts_st = st.lists(
    st.builds(
        lambda pred, args, time, lifetime: StoredFact(
            pred, tuple(args[: PREDICATES[pred]]), time, lifetime
        ),
        st.sampled_from(sorted(PREDICATES)),
        st.lists(atoms, min_size=2, max_size=2),
        st.sampled_from([0.0, 1.0, 2.0, 5.0]),
        st.sampled_from([None, None, 0.5, 2.0]),
    ),
    min_size=40,
    max_size=160,
)
"""Enough facts that a predicate exceeds the size from which joins are hashed."""


@st.composite
def join_queries(draw: st.DrawFn) -> RandomQuery:
    """Two patterns sharing a variable in a later argument (the join a first-argument index
    cannot serve), then a random query's patterns."""
    first, second = draw(st.sampled_from([("p", "q"), ("q", "p"), ("p", "p"), ("q", "q")]))
    shared = [(first, ("?x", "?y")), (second, ("?z", "?y"))]
    rest: RandomQuery = draw(queries())
    return RandomQuery([*shared, *rest.patterns][:4], rest.comparison, rest.negation)


@settings(max_examples=200, deadline=None)
@given(many_facts_st, st.one_of(join_queries(), queries()), st.sampled_from([0.0, 1.5, 10.0]))
def test_hash_joins_agree_with_brute_force_in_order(
    facts: list[StoredFact], query: RandomQuery, now: float
) -> None:
    db, model = load(facts)
    expected = query.brute_force(model.live(now))
    got = db.query(query.render(), now=now)
    assert typed(got) == typed(expected), query.render()


def test_a_join_of_two_large_predicates_reads_each_once() -> None:
    # 100,000 facts each, joined on their second argument: the product would be 10^10 steps.
    db = FactBase()
    db.assert_fact(" ".join(f"(p a{i} k{i})" for i in range(100_000)))
    db.assert_fact(" ".join(f"(q b{i} k{i})" for i in range(100_000)))
    rows = db.query("(and (p ?x ?k) (q ?y ?k))")
    assert len(rows) == 100_000
    assert rows[:2] == [{"x": "a0", "k": "k0", "y": "b0"}, {"x": "a1", "k": "k1", "y": "b1"}]
    assert not db.holds("(and (p ?x ?k) (not (q ?y ?k)))")


def test_query_errors_quote_the_query_and_its_column() -> None:
    with pytest.raises(QueryError) as info:
        FactBase().query("(and (p ?x) (< ?z 1))")
    assert info.value.column == 13
    assert "(and (p ?x) (< ?z 1))" in str(info.value)


@settings(max_examples=150, deadline=None)
@given(facts_st, st.sampled_from(sorted(PREDICATES)), st.data())
def test_retract_by_pattern_removes_exactly_the_matches(
    facts: list[StoredFact], pred: str, data: st.DataObject
) -> None:
    db, model = load(facts)
    terms = st.one_of(atoms, st.sampled_from(["?x", "?y", "?_"]))
    args = tuple(data.draw(terms) for _ in range(PREDICATES[pred]))
    pattern = (pred, args)
    matching = [f for f in model.facts.values() if match(pattern, f, {}) is not None]
    rendered = f"({pred} {' '.join(text(a) for a in args)})"
    assert db.retract(rendered) == len(matching)
    kept = [f for f in model.facts.values() if match(pattern, f, {}) is None]
    assert len(db) == len(kept)
    assert db.facts() == [f"({f.pred} {' '.join(text(a) for a in f.args)})" for f in kept]


# --------------------------------------------------------------------------- examples


def world() -> FactBase:
    db = FactBase()
    db.assert_fact(
        "(at robot home) (at box hall) (at ball home)\n"
        "(rock-count blue 5) (rock-count red 2) (rock-count green 7)\n"
        '(door hall home) (door home kitchen) (name robot "Toto") (temp 21.5)'
    )
    return db


def test_connectives_builtins_and_values() -> None:
    db = world()
    assert db.query("(at ?x home)") == [{"x": "robot"}, {"x": "ball"}]
    assert db.query("(or (at ?x hall) (rock-count ?x 2))") == [{"x": "box"}, {"x": "red"}]
    assert db.query("(count ?n (at ?_ home))") == [{"n": 2}]
    assert db.query("(and (temp ?t) (bind ?f (+ (* ?t 1.8) 32)))") == [{"t": 21.5, "f": 70.7}]
    assert db.query("(and (rock-count ?c ?n) (< (+ ?n 1) 4))") == [{"c": "red", "n": 2}]
    assert db.query("(name robot ?n)") == [{"n": "Toto"}]
    assert db.holds("(true)") and not db.holds("(false)")
    assert db.query("(at robot home)") == [{}]
    assert compile("(and (< ?n 3) (rock-count ?c ?n))").variables == ["n", "c"]


def test_lifetimes_and_refresh() -> None:
    db = FactBase()
    db.assert_fact("(seen door-1)", time=1.0, lifetime=2.0)
    db.assert_fact("(seen door-2)", time=1.0)
    q = db.compile("(seen ?d)")
    assert q.solutions(db, now=3.0) == [{"d": "door-1"}, {"d": "door-2"}]
    assert q.solutions(db, now=3.5) == [{"d": "door-2"}]
    db.assert_fact("(seen door-1)", time=3.0, lifetime=2.0)  # refresh: live again, same place
    assert q.solutions(db, now=4.0) == [{"d": "door-1"}, {"d": "door-2"}]
    assert db.facts(now=6.0) == ["(seen door-2)"]
    assert len(db) == 2
    assert db.expire(6.0) == 1
    assert len(db) == 1 and db.facts() == ["(seen door-2)"]
    db.clear()
    assert len(db) == 0


def test_tuples_and_their_errors() -> None:
    db = FactBase()
    assert db.assert_fact(("At", "robot", "home-base")) == 1
    assert db.assert_fact([("rock-count", "blue", 5), ("temp", 2.5)]) == 2
    assert db.query("(at robot ?p)") == [{"p": "home-base"}]
    assert db.facts() == ["(at robot home-base)", "(rock-count blue 5)", "(temp 2.5)"]
    with pytest.raises(TypeError):
        db.assert_fact(("flag", True))
    with pytest.raises(ValueError):
        db.assert_fact(("at", "?x"))
    with pytest.raises(ValueError):
        db.assert_fact(("and", "a"))
    with pytest.raises(ValueError):
        db.assert_fact([("fine", 1), ("not", "a")])
    assert len(db) == 3, "a list with a bad fact asserts nothing"
    with pytest.raises(TypeError):
        db.assert_fact(42)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("text", "line", "column", "code", "words"),
    [
        ("(and (at ?x ?p)\n     (< ?y 3))", 2, 6, "unbound_variable", "?y"),
        ("(and (at ?x ?p) (< ?x foo))", 1, 23, "bad_form", "expected a number"),
        ("(and (at ?x", 1, 6, "syntax", ""),
        ("(and (not (at ?x home))\n (at ?x ?p))", 1, 15, "unbound_variable", "?x"),
        ("(or (at ?x home) (at ?y home))", 1, 9, "unbound_variable", "?x"),
        ("(at (robot) ?x)", 1, 5, "bad_form", "expected a symbol, number, string or variable"),
        ("(< 1 2 3)", 1, 1, "bad_form", "two arguments"),
    ],
)
def test_errors_name_line_and_column(
    text: str, line: int, column: int, code: str, words: str
) -> None:
    with pytest.raises(QueryError) as info:
        compile(text, filename="cond.schema")
    e = info.value
    assert isinstance(e, AtlantisError)
    assert (e.filename, e.line, e.column, e.code) == ("cond.schema", line, column, code)
    assert words in e.message
    assert str(e).startswith(f"cond.schema:{line}:{column}:")


def test_bad_facts_raise_query_error_with_position() -> None:
    db = FactBase()
    with pytest.raises(QueryError) as info:
        db.assert_fact("(at robot home)\n(at ?x home)")
    assert (info.value.line, info.value.column, info.value.code) == (2, 5, "not_ground")
    assert len(db) == 0, "a text with a bad fact asserts nothing"
    with pytest.raises(QueryError):
        db.retract("(and (at ?x ?y))")


@given(st.permutations(list(range(12))))
def test_order_is_insertion_order(order: list[int]) -> None:
    db = FactBase()
    for i in order:
        db.assert_fact(("n", i))
    assert [row["i"] for row in db.query("(n ?i)")] == order
    assert [row["i"] for row in db.query("(and (n ?i) (>= ?i 6))")] == [i for i in order if i >= 6]


def test_query_objects_work_across_databases() -> None:
    q = compile("(at ?who home)")
    assert isinstance(q, Query)
    a, b = FactBase(), FactBase()
    a.assert_fact("(at robot home)")
    b.assert_fact("(at dog home)")
    assert q.first(a) == {"who": "robot"}
    assert q.first(b) == {"who": "dog"}
    assert q.first(FactBase()) is None


def test_module_docstring_examples() -> None:
    import doctest

    import atlantis.facts

    result = doctest.testmod(atlantis.facts)
    assert result.attempted > 0
    assert result.failed == 0
