"""Malformed answer-set encodings (.lp): each variant is a PlannerError naming the encoding's
file and line, never a clingo abort (a byte that is not UTF-8 used to make clingo's logger raise
and the process die); an unsatisfiable encoding is reported as unsatisfiable, not as a lack of
fuel; mutated shipped encodings load or are refused."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from malformed_support import ENCODINGS, MUTATION_SETTINGS, Variant, mutated, names_line, write

from atlantis.cli import main
from atlantis.deliberative.asp import PLANNER_ERROR_CODES, PlannerError, load_control
from atlantis.deliberative.task_generator import generate_task_instance
from atlantis.deliberative.task_planner import plan_tasks

BASE = """\
% a small encoding
a(1). a(2).
b(X) :- a(X).
#show b/1.
"""

VARIANTS = [
    Variant("unclosed", "a(1). a(2).", "a(1. a(2).", 2, "syntax"),
    Variant("unsafe variable", "b(X) :- a(X).", "b(X) :- c.", 3, "unsafe"),
    Variant("unknown directive", "#show b/1.", "#shw b/1.", 4, "error"),
    Variant("bad show", "#show b/1.", "#show b/1 :- .", 4, "error"),
    Variant("lexer", "b(X) :- a(X).", "b(X) :- a(X) & .", 3, "error"),
    Variant("unterminated string", "a(1). a(2).", 'a("x). a(2).', 2, "error"),
    Variant("empty comparison", "b(X) :- a(X).", "b(X) :- a(X), X < .", 3, "error"),
    Variant("bad const", "% a small encoding", "#const n.", 1, "error"),
    Variant("bad aggregate", "b(X) :- a(X).", "b(X) :- a(X), #count{ : } = .", 3, "error"),
    Variant("bad minimize", "#show b/1.", "#minimize{ : a(X) }.", 4, "error"),
    Variant(
        "missing include", "% a small encoding", '#include "no_such_file.lp".', 1, "no_such_file"
    ),
    Variant("dangling rule", "#show b/1.", "#show b/1.\nc :-", 6, "EOF"),
    Variant("stray dot", "a(1). a(2).", "a(1). . a(2).", 2, "error"),
    Variant("bad term", "b(X) :- a(X).", "b(X) :- a(X,).", 3, "error"),
    Variant("unsafe head", "b(X) :- a(X).", "b(Y) :- a(X).", 3, "unsafe"),
]


def test_the_base_encoding_loads(tmp_path: Path) -> None:
    load_control([write(tmp_path, "enc.lp", BASE)])


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.name)
def test_each_variant_names_the_encoding_and_its_line(variant: Variant, tmp_path: Path) -> None:
    path = write(tmp_path, "enc.lp", variant.apply(BASE))
    with pytest.raises(PlannerError) as info:
        load_control([path])
    err = info.value
    assert err.code == "encoding_error"
    assert err.file == str(path)
    assert err.line == variant.line, str(err)
    assert variant.needle in str(err)


@pytest.mark.parametrize(
    ("data", "line", "column"),
    [
        (b"a(1).\n% caf\xe9\n", 2, 6),
        (b"a(1). % \xff\xfe\n", 1, 9),
        (BASE.encode().replace(b"b(X)", b"b(\xc3X)"), 3, 3),
    ],
)
def test_a_byte_that_is_not_utf8_is_refused_not_an_abort(
    tmp_path: Path, data: bytes, line: int, column: int
) -> None:
    path = write(tmp_path, "enc.lp", data)
    with pytest.raises(PlannerError) as info:
        load_control([path])
    assert (info.value.code, info.value.file) == ("not_utf8", str(path))
    names_line(info.value, line)
    assert info.value.column == column


@pytest.mark.parametrize(
    ("text", "line", "column"),
    [
        ('a("café").\n', 1, 7),
        ("a(1).\nb(X) :- a(X), é.\n", 2, 15),
        ('a(1).\n%* ü\n *% b("' + "é" * 80 + '").\n', 3, 8),
    ],
)
def test_characters_beyond_ascii_outside_comments_are_refused_not_an_abort(
    tmp_path: Path, text: str, line: int, column: int
) -> None:
    # clingo quotes such characters byte by byte, or cuts them in half in a long term: its
    # logger could not decode the message and the process would abort.
    path = write(tmp_path, "enc.lp", text)
    with pytest.raises(PlannerError) as info:
        load_control([path])
    assert (info.value.code, info.value.file) == ("encoding_error", str(path))
    assert (info.value.line, info.value.column) == (line, column), str(info.value)


def test_characters_beyond_ascii_in_comments_are_fine_and_errors_keep_the_file(
    tmp_path: Path,
) -> None:
    path = write(tmp_path, "enc.lp", "% café\n%* ñ\n ü *%\na(1).\n")
    load_control([path])
    broken = write(tmp_path, "broken.lp", "% café\nb(X) :- c.\n")
    with pytest.raises(PlannerError) as info:
        load_control([broken])
    assert (info.value.file, info.value.line) == (str(broken), 2)
    assert "atlantis-lp-" not in str(info.value)


@pytest.mark.parametrize(
    ("path", "code"), [("/dev/zero", "file_too_large"), ("/no/enc.lp", "missing_file")]
)
def test_unreadable_encodings_are_planner_errors(path: str, code: str) -> None:
    with pytest.raises(PlannerError) as info:
        load_control([path])
    assert (info.value.code, info.value.file) == (code, path)


def test_an_error_in_enc_lp_names_enc_lp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    write(tmp_path, "enc.lp", "#show first/1.\nfirst(X) :- .\n")
    instance = ENCODINGS / "instances" / "task_5_orders.toml"
    status = main(["plan", "task", str(instance), "--encoding", "enc.lp", "-q"])
    err = capsys.readouterr().err
    assert status == 1
    assert "enc.lp:2:" in err and "Traceback" not in err
    assert main(["plan", "task", str(instance), "--encoding", "missing.lp", "-q"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("atlantis: error: ") and "missing.lp" in err


def test_an_unsatisfiable_encoding_is_not_blamed_on_fuel(tmp_path: Path) -> None:
    task = (ENCODINGS / "task.lp").read_text(encoding="utf-8")
    path = write(tmp_path, "never.lp", task + "\n:- first(T).\n")
    with pytest.raises(PlannerError) as info:
        plan_tasks(generate_task_instance(orders=2, seed=1), encoding=path)
    assert info.value.code == "unsatisfiable"
    assert "fuel" not in str(info.value) and "unsatisfiable" in str(info.value)


SHIPPED = sorted(ENCODINGS.glob("*.lp"))


@MUTATION_SETTINGS
@given(
    st.sampled_from([BASE, *(p.read_text(encoding="utf-8") for p in SHIPPED)]).flatmap(mutated),
    st.booleans(),
)
def test_mutated_encodings_load_or_are_refused(text: str, as_latin1: bool) -> None:
    import tempfile

    data = text.encode("latin-1", "replace") if as_latin1 else text.encode("utf-8")
    path = write(Path(tempfile.mkdtemp()), "mutant.lp", data)
    try:
        load_control([path])
    except PlannerError as err:
        assert err.code in PLANNER_ERROR_CODES


def test_facts_beyond_ascii_are_refused_before_clingo_sees_them() -> None:
    with pytest.raises(PlannerError) as info:
        load_control([ENCODINGS / "task.lp"], 'order(o1,"rouge é",1,home).', "<task facts>")
    assert (info.value.code, info.value.file) == ("encoding_error", "<task facts>")
