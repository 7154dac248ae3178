"""The schema language reader: ``*.schema`` text to a typed :class:`~.model.Library`.

The text is read by :func:`atlantis.sexp.read` (ALFA's reader), so positions and lexical rules
are ALFA's; this module checks the forms and raises :class:`~.errors.SchemaError` naming file,
line, column and what was expected. The syntax is documented in ``docs/sequencer.md``.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from atlantis import sexp
from atlantis.errors import AlfaSyntaxError
from atlantis.sequencer.errors import ErrorCode, SchemaError
from atlantis.sequencer.model import (
    AssertStep,
    Cachable,
    CachedStep,
    ChannelExpr,
    ChannelFn,
    FailStep,
    Library,
    Method,
    PrimitiveDef,
    PrimitiveStep,
    RecomputeTest,
    RetractStep,
    SayStep,
    SetStep,
    StartProcessStep,
    Step,
    StopProcessStep,
    StopStep,
    SubtaskStep,
    TaskSchema,
    Template,
    Term,
    Value,
    Var,
    WaitStep,
    WhenStep,
    Where,
)
from atlantis.text_files import TextFileProblem, read_text_file

Node = sexp.Node


def where(node: Node) -> Where:
    """The position of a node."""
    return Where(node.filename, node.line, node.column)


def fail(node: Node, code: ErrorCode, message: str) -> SchemaError:
    """A SchemaError at a node."""
    return SchemaError(code, message, node.filename, node.line, node.column)


def _items(node: Node) -> list[Node]:
    if node.kind != "list":
        raise fail(
            node, ErrorCode.EXPECTED_LIST, f"expected a parenthesised form, found {node.text!r}"
        )
    items: list[Node] = node.value
    return items


def _symbol(node: Node, what: str) -> str:
    if node.kind != "symbol" or str(node.value).startswith("?"):
        raise fail(
            node, ErrorCode.EXPECTED_SYMBOL, f"expected {what} (a name), found {node.text!r}"
        )
    return str(node.value)


def _variable(node: Node, what: str) -> str:
    if node.kind != "symbol" or not str(node.value).startswith("?") or len(node.value) < 2:
        raise fail(
            node, ErrorCode.EXPECTED_VARIABLE, f"expected {what} (?name), found {node.text!r}"
        )
    return str(node.value)[1:]


def _number(node: Node, what: str) -> float:
    if node.kind not in ("int", "float"):
        raise fail(
            node, ErrorCode.EXPECTED_NUMBER, f"expected {what} (a number), found {node.text!r}"
        )
    return float(node.value)


def term(node: Node) -> Term:
    """A step argument: a literal (number, string, symbol, :true/:false) or a ?variable."""
    if node.kind == "symbol":
        text = str(node.value)
        return Var(text[1:]) if text.startswith("?") else text
    if node.kind == "int":
        return int(node.value)
    if node.kind == "float":
        return float(node.value)
    if node.kind == "string":
        return str(node.value)
    if node.kind == "bool":  # the reader reads :true and :false as booleans
        return bool(node.value)
    raise fail(
        node, ErrorCode.EXPECTED_TERM, f"expected a value or a ?variable, found {node.text!r}"
    )


def template(node: Node) -> Template:
    """A query or fact as a template: the text with its variables as holes."""
    parts: list[str | Var] = []

    def walk(n: Node) -> None:
        if n.kind == "list":
            parts.append("(")
            for i, child in enumerate(n.value):
                if i:
                    parts.append(" ")
                walk(child)
            parts.append(")")
        elif n.kind == "symbol" and str(n.value).startswith("?") and len(n.value) > 1:
            parts.append(Var(str(n.value)[1:]))
        elif n.kind == "keyword":
            parts.append(":" + str(n.value))
        elif n.kind == "string":
            parts.append(n.text)
        else:
            parts.append(str(n.value) if n.kind == "symbol" else n.text)

    if node.kind != "list":
        raise fail(
            node,
            ErrorCode.EXPECTED_QUERY,
            f"expected a query or fact (a list), found {node.text!r}",
        )
    walk(node)
    merged: list[str | Var] = []
    for p in parts:
        if isinstance(p, str) and merged and isinstance(merged[-1], str):
            merged[-1] = merged[-1] + p
        else:
            merged.append(p)
    return Template(tuple(merged), where(node))


def _clauses(items: Iterable[Node], allowed: Mapping[str, bool]) -> dict[str, Node]:
    """Keyword clauses ``(:name ...)``; ``allowed`` maps a name to whether it may repeat (then
    the value is the last; repeats are collected by the callers that allow them)."""
    found: dict[str, Node] = {}
    for item in items:
        sub = _items(item)
        if not sub or sub[0].kind != "keyword":
            raise fail(item, ErrorCode.EXPECTED_CLAUSE, "expected a clause (:keyword ...)")
        key = str(sub[0].value)
        if key not in allowed:
            names = ", ".join(":" + k for k in allowed)
            raise fail(
                sub[0], ErrorCode.UNKNOWN_CLAUSE, f"unknown clause :{key}; expected one of {names}"
            )
        if key in found and not allowed[key]:
            raise fail(sub[0], ErrorCode.DUPLICATE_CLAUSE, f"clause :{key} given twice")
        found[key] = item
    return found


def _params(node: Node) -> tuple[str, ...]:
    return tuple(_variable(n, "a parameter") for n in _items(node))


# ---------------------------------------------------------------------------------------------
# Steps


def _label_and_flags(rest: list[Node]) -> tuple[list[Node], bool, str | None]:
    args: list[Node] = []
    wait = True
    label: str | None = None
    i = 0
    while i < len(rest):
        n = rest[i]
        if n.kind == "keyword" and n.value in ("wait", "go"):
            wait = n.value == "wait"
        elif n.kind == "keyword" and n.value == "as":
            if i + 1 >= len(rest):
                raise fail(n, ErrorCode.EXPECTED_SYMBOL, "expected a label after :as")
            label = _symbol(rest[i + 1], "a label")
            i += 1
        elif n.kind == "keyword" and n.value not in ("true", "false"):
            raise fail(
                n, ErrorCode.UNKNOWN_FLAG, f"unknown flag :{n.value}; expected :wait, :go or :as"
            )
        else:
            args.append(n)
        i += 1
    return args, wait, label


def step(node: Node) -> Step:
    """One step of a method or clean-up."""
    items = _items(node)
    if not items or items[0].kind != "symbol":
        raise fail(
            node, ErrorCode.EXPECTED_STEP, "expected a step: (primitive ...), (subtask ...), ..."
        )
    head = str(items[0].value)
    rest = items[1:]
    w = where(node)

    def need(n: int, shape: str) -> None:
        if len(rest) < n:
            raise fail(node, ErrorCode.MISSING_ARGUMENT, f"expected ({head} {shape})")

    if head == "primitive":
        need(1, "name args... [:wait|:go] [:as label]")
        name = _symbol(rest[0], "a primitive name")
        args, wait, label = _label_and_flags(rest[1:])
        return PrimitiveStep(name, tuple(term(a) for a in args), wait, label or name, w)
    if head in ("stop", "wait", "stop-process"):
        need(1, "label")
        label = _symbol(rest[0], "an activity label")
        if len(rest) > 1:
            raise fail(rest[1], ErrorCode.EXTRA_ARGUMENT, f"({head} label) takes one label")
        if head == "stop":
            return StopStep(label, w)
        if head == "wait":
            return WaitStep(label, w)
        return StopProcessStep(label, w)
    if head == "set":
        need(3, "label channel value")
        if len(rest) > 3:
            raise fail(rest[3], ErrorCode.EXTRA_ARGUMENT, "(set label channel value) takes three")
        label = _symbol(rest[0], "an activity label")
        channel = _symbol(rest[1], "a parameter channel")
        return SetStep(label, channel, term(rest[2]), w)
    if head == "subtask":
        need(1, "name args... [:wait|:go] [:as label]")
        name = _symbol(rest[0], "a task name")
        args, wait, label = _label_and_flags(rest[1:])
        return SubtaskStep(name, tuple(term(a) for a in args), w, wait, label or name)
    if head == "start-process":
        need(1, "name args... [:as label]")
        name = _symbol(rest[0], "a process name")
        args, _wait, label = _label_and_flags(rest[1:])
        return StartProcessStep(name, tuple(term(a) for a in args), label or name, w)
    if head == "assert":
        need(1, "fact [:lifetime seconds]")
        lifetime: float | None = None
        if len(rest) == 3 and rest[1].kind == "keyword" and rest[1].value == "lifetime":
            lifetime = _number(rest[2], "a lifetime in seconds")
            if lifetime < 0.0:
                raise fail(
                    rest[2],
                    ErrorCode.NEGATIVE_LIFETIME,
                    f"a lifetime of {rest[2].text} seconds; expected zero or more",
                )
        elif len(rest) != 1:
            raise fail(
                node, ErrorCode.BAD_ASSERT, "expected (assert fact) or (assert fact :lifetime s)"
            )
        fact = template(rest[0])
        if not _items(rest[0]):
            raise fail(rest[0], ErrorCode.BAD_ASSERT, "an empty fact; expected (name value...)")
        for part in _items(rest[0]):
            if part.kind == "list":  # the fact base holds flat facts only
                raise fail(
                    part,
                    ErrorCode.BAD_ASSERT,
                    f"a fact holds names, numbers and strings, not the form {part.text}",
                )
        return AssertStep(fact, lifetime, w)
    if head == "retract":
        need(1, "pattern")
        if len(rest) != 1:
            raise fail(rest[1], ErrorCode.EXTRA_ARGUMENT, "(retract pattern) takes one pattern")
        return RetractStep(template(rest[0]), w)
    if head == "when":
        need(1, "query step... [:else step...]")
        then: list[Step] = []
        otherwise: list[Step] = []
        target = then
        for n in rest[1:]:
            if n.kind == "keyword" and n.value == "else":
                target = otherwise
            else:
                target.append(step(n))
        return WhenStep(template(rest[0]), tuple(then), tuple(otherwise), w)
    if head == "cached":
        need(2, "?var name args...")
        return CachedStep(
            _variable(rest[0], "the variable to bind"),
            _symbol(rest[1], "a cachable name"),
            tuple(term(a) for a in rest[2:]),
            w,
        )
    if head == "say":
        if not rest or rest[0].kind != "string":
            raise fail(node, ErrorCode.EXPECTED_STRING, 'expected (say "text with ~a" term...)')
        text = str(rest[0].value)
        say_args = tuple(term(a) for a in rest[1:])
        if text.count("~a") != len(say_args):
            raise fail(
                node,
                ErrorCode.SAY_ARITY,
                f"{text.count('~a')} ~a in the text, {len(say_args)} terms",
            )
        return SayStep(text, say_args, w)
    if head == "fail":
        need(1, "reason")
        return FailStep(" ".join(n.text for n in rest), w)
    raise fail(
        items[0],
        ErrorCode.UNKNOWN_STEP,
        f"unknown step {head!r}; expected primitive, stop, wait, subtask, start-process, "
        "stop-process, assert, retract, when, cached, say or fail",
    )


# ---------------------------------------------------------------------------------------------
# Tasks

_METHOD_CLAUSES = {
    "when": False,
    "unless-failed": False,
    "priority": False,
    "resources": False,
    "steps": False,
    "cleanup": False,
}
_TASK_CLAUSES = {"succeed": False, "constraints": False, "priority": False, "method": True}


def _one_arg(clause: Node) -> Node:
    items = _items(clause)
    if len(items) != 2:
        raise fail(
            clause, ErrorCode.EXPECTED_ONE_ARGUMENT, f"expected (:{items[0].value} one-form)"
        )
    return items[1]


def method(node: Node) -> Method:
    """``(:method name clause...)``."""
    items = _items(node)
    if len(items) < 2:
        raise fail(node, ErrorCode.EXPECTED_METHOD_NAME, "expected (:method name clause...)")
    name = _symbol(items[1], "a method name")
    clauses = _clauses(items[2:], _METHOD_CLAUSES)
    when = template(_one_arg(clauses["when"])) if "when" in clauses else None
    priority = (
        _number(_one_arg(clauses["priority"]), "a priority") if "priority" in clauses else 0.0
    )
    resources: tuple[str, ...] = ()
    if "resources" in clauses:
        resources = tuple(_symbol(n, "a resource") for n in _items(clauses["resources"])[1:])
    if "steps" not in clauses:
        raise fail(node, ErrorCode.MISSING_STEPS, f"method {name} has no (:steps step...)")
    steps = tuple(step(n) for n in _items(clauses["steps"])[1:])
    cleanup = tuple(step(n) for n in _items(clauses["cleanup"])[1:]) if "cleanup" in clauses else ()
    unless_failed: tuple[str, ...] = ()
    if "unless-failed" in clauses:
        names = _items(clauses["unless-failed"])[1:]
        if not names:
            raise fail(
                clauses["unless-failed"],
                ErrorCode.MISSING_ARGUMENT,
                "expected (:unless-failed failure-name...): at least one name",
            )
        unless_failed = tuple(_symbol(n, "a failure name") for n in names)
    return Method(name, when, priority, resources, steps, cleanup, where(node), unless_failed)


def task(node: Node) -> TaskSchema:
    """``(define-task name (?param...) clause...)``."""
    items = _items(node)
    if len(items) < 3:
        raise fail(
            node, ErrorCode.BAD_DEFINE_TASK, "expected (define-task name (?param...) clause...)"
        )
    name = _symbol(items[1], "a task name")
    params = _params(items[2])
    methods: list[Method] = []
    seen: dict[str, Node] = {}
    for item in items[3:]:
        sub = _items(item)
        if not sub or sub[0].kind != "keyword":
            raise fail(
                item, ErrorCode.EXPECTED_CLAUSE, "expected a clause (:succeed ...), (:method ...)"
            )
        key = str(sub[0].value)
        if key not in _TASK_CLAUSES:
            raise fail(
                sub[0],
                ErrorCode.UNKNOWN_CLAUSE,
                f"unknown clause :{key}; expected :succeed, :constraints, :priority, :method",
            )
        if key == "method":
            m = method(item)
            if any(x.name == m.name for x in methods):
                raise fail(
                    item, ErrorCode.DUPLICATE_METHOD, f"method {m.name} defined twice in {name}"
                )
            methods.append(m)
        elif key in seen:
            raise fail(sub[0], ErrorCode.DUPLICATE_CLAUSE, f"clause :{key} given twice")
        else:
            seen[key] = item
    succeed = template(_one_arg(seen["succeed"])) if "succeed" in seen else None
    constraints = template(_one_arg(seen["constraints"])) if "constraints" in seen else None
    priority = _number(_one_arg(seen["priority"]), "a priority") if "priority" in seen else None
    if not methods and succeed is None:
        raise fail(
            node, ErrorCode.NO_METHODS, f"task {name} has neither a method nor a succeed test"
        )
    return TaskSchema(name, params, succeed, constraints, priority, tuple(methods), where(node))


# ---------------------------------------------------------------------------------------------
# Channel conditions (primitives)

_COMPARE: dict[str, Callable[[Any, Any], bool]] = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "=": operator.eq,
    "/=": operator.ne,
}
_ARITH: dict[str, Callable[[Any, Any], Any]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "/": operator.truediv,
    "min": min,
    "max": max,
}


def channel_expr(node: Node, params: Iterable[str]) -> ChannelExpr:
    """Compile a channel condition: numbers, :true/:false, ?arguments, channel names, ``(start
    channel)`` (its value when the primitive was initiated), comparisons, + - * / min max abs,
    and/or/not."""
    known = set(params)
    channels: set[str] = set()

    def comp(n: Node) -> ChannelFn:
        if n.kind in ("int", "float"):
            v = float(n.value)
            return lambda read, args, start: v
        if n.kind == "bool":
            flag = bool(n.value)
            return lambda read, args, start: flag
        if n.kind == "symbol":
            s = str(n.value)
            if s.startswith("?"):
                if s[1:] not in known:
                    raise fail(
                        n, ErrorCode.UNBOUND_VARIABLE, f"{s} is not a parameter of the primitive"
                    )
                key = s[1:]
                return lambda read, args, start: args[key]
            channels.add(s)
            return lambda read, args, start: read(s)
        if n.kind != "list" or not n.value or n.value[0].kind != "symbol":
            raise fail(
                n, ErrorCode.EXPECTED_CONDITION, f"expected a channel condition, found {n.text!r}"
            )
        head = str(n.value[0].value)
        subs = n.value[1:]
        if head == "start":
            if len(subs) != 1:
                raise fail(n, ErrorCode.EXPECTED_ONE_ARGUMENT, "expected (start channel)")
            ch = _symbol(subs[0], "a channel")
            channels.add(ch)
            return lambda read, args, start: start[ch]
        fs = [comp(s) for s in subs]
        if head in _COMPARE:
            if len(fs) != 2:
                raise fail(n, ErrorCode.EXPECTED_TWO_ARGUMENTS, f"expected ({head} a b)")
            op, a, b = _COMPARE[head], fs[0], fs[1]
            return lambda read, args, start: op(a(read, args, start), b(read, args, start))
        if head in _ARITH:
            if len(fs) < 2:
                raise fail(n, ErrorCode.EXPECTED_TWO_ARGUMENTS, f"expected ({head} a b ...)")
            op2 = _ARITH[head]

            def arith(
                read: Callable[[str], Value], args: Mapping[str, Value], start: Mapping[str, Value]
            ) -> Value:
                acc = fs[0](read, args, start)
                for f in fs[1:]:
                    acc = op2(acc, f(read, args, start))
                result: Value = acc
                return result

            return arith
        if head == "abs":
            if len(fs) != 1:
                raise fail(n, ErrorCode.EXPECTED_ONE_ARGUMENT, "expected (abs x)")
            f0 = fs[0]
            return lambda read, args, start: abs(float(f0(read, args, start)))
        if head == "and":
            return lambda read, args, start: all(f(read, args, start) for f in fs)
        if head == "or":
            return lambda read, args, start: any(f(read, args, start) for f in fs)
        if head == "not":
            if len(fs) != 1:
                raise fail(n, ErrorCode.EXPECTED_ONE_ARGUMENT, "expected (not condition)")
            f1 = fs[0]
            return lambda read, args, start: not f1(read, args, start)
        raise fail(
            n.value[0],
            ErrorCode.UNKNOWN_OPERATOR,
            f"unknown operator {head!r}; expected a comparison, + - * / min max abs, "
            "and, or, not or start",
        )

    fn = comp(node)
    return ChannelExpr(fn, frozenset(channels), node.text, where(node))


_PRIM_CLAUSES = {
    "enable": False,
    "parameters": False,
    "succeed": False,
    "fail": False,
    "timeout": False,
    "disable": False,
    "resources": False,
}


def primitive(node: Node) -> PrimitiveDef:
    """``(define-primitive name (?arg...) clause...)``."""
    items = _items(node)
    if len(items) < 3:
        raise fail(
            node,
            ErrorCode.BAD_DEFINE_PRIMITIVE,
            "expected (define-primitive name (?arg...) clause...)",
        )
    name = _symbol(items[1], "a primitive name")
    params = _params(items[2])
    clauses = _clauses(items[3:], _PRIM_CLAUSES)

    def names(key: str, what: str) -> tuple[str, ...]:
        if key not in clauses:
            return ()
        return tuple(_symbol(n, what) for n in _items(clauses[key])[1:])

    enable = names("enable", "a module")
    parameters: list[tuple[str, ChannelExpr]] = []
    if "parameters" in clauses:
        for p in _items(clauses["parameters"])[1:]:
            pair = _items(p)
            if len(pair) != 2:
                raise fail(p, ErrorCode.EXPECTED_PARAMETER, "expected (channel expression)")
            parameters.append(
                (_symbol(pair[0], "a parameter channel"), channel_expr(pair[1], params))
            )
    succeed = channel_expr(_one_arg(clauses["succeed"]), params) if "succeed" in clauses else None
    failures: list[tuple[str, ChannelExpr]] = []
    if "fail" in clauses:
        for f in _items(clauses["fail"])[1:]:
            pair = _items(f)
            if len(pair) != 2:
                raise fail(f, ErrorCode.EXPECTED_FAILURE, "expected (failure-name condition)")
            failures.append((_symbol(pair[0], "a failure name"), channel_expr(pair[1], params)))
    timeout: float | None = None
    if "timeout" in clauses:
        timeout_node = _one_arg(clauses["timeout"])
        timeout = _number(timeout_node, "a timeout in seconds")
        if timeout < 0.0:
            raise fail(
                timeout_node,
                ErrorCode.NEGATIVE_TIMEOUT,
                f"a timeout of {timeout_node.text} seconds; expected zero or more",
            )
    disable = names("disable", "a module") if "disable" in clauses else enable
    resources = names("resources", "a resource")
    if succeed is None and timeout is None and not failures:
        raise fail(
            node,
            ErrorCode.NO_MONITOR,
            f"primitive {name} has no monitor: give :succeed, :fail or :timeout",
        )
    return PrimitiveDef(
        name,
        params,
        enable,
        tuple(parameters),
        succeed,
        tuple(failures),
        timeout,
        disable,
        resources,
        where(node),
    )


# ---------------------------------------------------------------------------------------------
# Cachables


def recompute_test(node: Node, params: set[str]) -> RecomputeTest:
    """The recompute test of a cachable (2.2.7)."""
    if node.kind == "symbol" and not str(node.value).startswith("?"):
        return RecomputeTest("external", name=str(node.value))
    if node.kind == "bool":
        return RecomputeTest("const", const=bool(node.value))
    items = _items(node)
    if not items or items[0].kind != "symbol":
        raise fail(node, ErrorCode.EXPECTED_RECOMPUTE_TEST, "expected a recompute test")
    head = str(items[0].value)
    if head in ("and", "or", "not"):
        kids = tuple(recompute_test(n, params) for n in items[1:])
        if head == "not" and len(kids) != 1:
            raise fail(node, ErrorCode.EXPECTED_ONE_ARGUMENT, "expected (not test)")
        return RecomputeTest(head, kids)
    if head == "changed?":
        if len(items) != 2:
            raise fail(node, ErrorCode.EXPECTED_ONE_ARGUMENT, "expected (changed? expression)")
        if items[1].kind == "list":  # a fact query: its solutions are what is compared
            return RecomputeTest("changed", query=template(items[1]))
        t = term(items[1])
        if isinstance(t, Var) and t.name not in params:
            raise fail(items[1], ErrorCode.UNBOUND_VARIABLE, f"?{t.name} is not a parameter")
        return RecomputeTest("changed", term=t)
    if head in _COMPARE and len(items) == 3:
        a, b = items[1], items[2]
        if a.kind == "list" and a.head == "elapsed-time":
            return RecomputeTest("elapsed", compare=head, number=_number(b, "seconds"))
        if b.kind == "list" and b.head == "elapsed-time":
            flipped = {"<": ">", ">": "<", "<=": ">=", ">=": "<="}.get(head, head)
            return RecomputeTest("elapsed", compare=flipped, number=_number(a, "seconds"))
    if head == "holds":
        if len(items) != 2:
            raise fail(node, ErrorCode.EXPECTED_ONE_ARGUMENT, "expected (holds query)")
        return RecomputeTest("holds", query=template(items[1]))
    raise fail(
        items[0],
        ErrorCode.EXPECTED_RECOMPUTE_TEST,
        "expected and, or, not, (changed? x), (> (elapsed-time) s), (holds query) or an "
        "external predicate name",
    )


def cachable(node: Node) -> Cachable:
    """``(define-cachable (name ?arg...) recompute-test (:value ?var query) [(:default v)])``."""
    items = _items(node)
    if len(items) < 4:
        raise fail(
            node,
            ErrorCode.BAD_DEFINE_CACHABLE,
            "expected (define-cachable (name ?arg...) recompute-test (:value ?var query))",
        )
    head = _items(items[1])
    if not head:
        raise fail(items[1], ErrorCode.EXPECTED_SYMBOL, "expected (name ?arg...)")
    name = _symbol(head[0], "a cachable name")
    params = tuple(_variable(n, "a parameter") for n in head[1:])
    test = recompute_test(items[2], set(params))
    value = _items(items[3])
    if len(value) != 3 or value[0].kind != "keyword" or value[0].value != "value":
        raise fail(items[3], ErrorCode.EXPECTED_VALUE, "expected (:value ?var query)")
    result = _variable(value[1], "the result variable")
    default: Value | None = None
    for extra in items[4:]:
        sub = _items(extra)
        if len(sub) != 2 or sub[0].kind != "keyword" or sub[0].value != "default":
            raise fail(extra, ErrorCode.EXPECTED_DEFAULT, "expected (:default value)")
        d = term(sub[1])
        if isinstance(d, Var):
            raise fail(sub[1], ErrorCode.EXPECTED_TERM, "a default is a value, not a variable")
        default = d
    return Cachable(name, params, test, result, template(value[2]), default, where(node))


# ---------------------------------------------------------------------------------------------
# Files


def parse(text: str, filename: str = "<string>") -> Library:
    """Every definition in one schema text; a second definition of a name already defined in
    the text is a ``duplicate_definition`` error (it would silently replace the first)."""
    try:
        forms = sexp.read(text, filename)
    except AlfaSyntaxError as err:
        raise SchemaError(
            ErrorCode.SYNTAX, str(getattr(err, "message", err)), err.filename, err.line, err.column
        ) from err
    lib = Library()
    for form in forms:
        head = form.head if form.kind == "list" else None
        if head == "define-task":
            t = task(form)
            _refuse_duplicate(lib.tasks, t.name, "task", t.where, form)
            lib.tasks[t.name] = t
        elif head == "define-primitive":
            p = primitive(form)
            _refuse_duplicate(lib.primitives, p.name, "primitive", p.where, form)
            lib.primitives[p.name] = p
        elif head == "define-cachable":
            c = cachable(form)
            _refuse_duplicate(lib.cachables, c.name, "cachable", c.where, form)
            lib.cachables[c.name] = c
        else:
            raise fail(
                form,
                ErrorCode.UNKNOWN_DEFINITION,
                "expected define-task, define-primitive or define-cachable",
            )
    return lib


def _refuse_duplicate(
    known: Mapping[str, Any], name: str, kind: str, here: Where, node: Node | None = None
) -> None:
    first = known.get(name)
    if first is None:
        return
    w: Where = first.where
    message = (
        f"the {kind} {name} is defined twice: first at {w.filename}:{w.line}:{w.column}; "
        "give one of them another name"
    )
    if node is not None:
        raise fail(node, ErrorCode.DUPLICATE_DEFINITION, message)
    raise SchemaError(
        ErrorCode.DUPLICATE_DEFINITION, message, here.filename, here.line, here.column
    )


MAX_SCHEMA_BYTES = 16 * 1024 * 1024
"""The largest schema file read, in bytes: ``/dev/zero`` given as a schema is refused after
this many instead of filling memory."""


def read_schema_file(path: Path) -> str:
    """A schema file's text: at most :data:`MAX_SCHEMA_BYTES` bytes of strict UTF-8, else a
    SchemaError (``missing_file``, ``file_too_large``, ``not_utf8`` at the byte's line and
    column)."""
    try:
        return read_text_file(path, MAX_SCHEMA_BYTES, "a schema file")
    except TextFileProblem as problem:
        raise SchemaError(
            ErrorCode(problem.code), problem.message, str(path), problem.line, problem.column
        ) from problem


def load(paths: Iterable[str | Path]) -> Library:
    """A library from schema files and folders (every ``*.schema`` in a folder, sorted). A name
    defined in two files is a ``duplicate_definition`` error at the second."""
    lib = Library()
    for p in paths:
        path = Path(p)
        files = sorted(path.glob("*.schema")) if path.is_dir() else [path]
        for f in files:
            part = parse(read_schema_file(f), str(f))
            for kind, mine, theirs in (
                ("task", lib.tasks, part.tasks),
                ("primitive", lib.primitives, part.primitives),
                ("cachable", lib.cachables, part.cachables),
            ):
                for name, definition in theirs.items():
                    _refuse_duplicate(mine, name, kind, definition.where)
            lib.merge(part)
    return lib


def check(lib: Library) -> None:
    """Cross-references and scopes, so that a run never finds what the files already say: every
    subtask, primitive and cached step names a definition and gives it its number of arguments;
    every ``?variable`` a step uses (an assert's fact, a step's argument) is bound by something
    in its method (the task's parameters, the method's ``:when``, a ``when`` step's query, a
    ``cached`` step); every ``wait`` names a label a step of its method defines. Raises
    SchemaError at the first step that does not. A ``retract`` pattern may hold unbound
    variables: they match anything. Every ``:unless-failed`` name is a failure the library
    can give: a primitive's named failure, ``timeout``, or a ``(fail reason)`` step's reason."""
    failures = _failure_names(lib)
    for t in lib.tasks.values():
        for m in t.methods:
            for name in m.unless_failed:
                if name not in failures:
                    raise SchemaError(
                        ErrorCode.UNKNOWN_FAILURE,
                        f"(:unless-failed {name}): no primitive of the library fails with "
                        f"{name}, and no (fail ...) step (expected timeout or one of: "
                        f"{', '.join(sorted(failures - {'timeout'})) or 'none'})",
                        *_pos(m.where),
                    )
            both = m.steps + m.cleanup
            scope = set(t.params) | (m.when.variables() if m.when is not None else set())
            scope |= _binders(both)
            labels = _labels(both)
            _check_steps(lib, both, scope, labels)


def _failure_names(lib: Library) -> set[str]:
    """The reasons a method of ``lib`` can fail with at the root: its primitives' named
    failures, ``timeout``, and its ``(fail reason)`` steps' reasons."""
    out = {"timeout"}
    for p in lib.primitives.values():
        out |= {name for name, _ in p.failures}
    for t in lib.tasks.values():
        for m in t.methods:
            out |= _fail_reasons(m.steps + m.cleanup)
    return out


def _fail_reasons(steps: Iterable[Step]) -> set[str]:
    """The reasons of the steps' ``(fail reason)`` steps."""
    out: set[str] = set()
    for s in steps:
        if isinstance(s, FailStep):
            out.add(s.reason)
        elif isinstance(s, WhenStep):
            out |= _fail_reasons(s.then) | _fail_reasons(s.otherwise)
    return out


def _binders(steps: Iterable[Step]) -> set[str]:
    """The variables the steps may bind (a when step's query, a cached step's variable)."""
    out: set[str] = set()
    for s in steps:
        if isinstance(s, WhenStep):
            out |= s.query.variables() | _binders(s.then) | _binders(s.otherwise)
        elif isinstance(s, CachedStep):
            out.add(s.var)
    return out


def _labels(steps: Iterable[Step]) -> set[str]:
    """The labels of the activities and ``:go`` subtasks the steps start."""
    out: set[str] = set()
    for s in steps:
        if isinstance(s, (PrimitiveStep, StartProcessStep, SubtaskStep)):
            out.add(s.label)
        elif isinstance(s, WhenStep):
            out |= _labels(s.then) | _labels(s.otherwise)
    return out


def _check_steps(lib: Library, steps: Iterable[Step], scope: set[str], labels: set[str]) -> None:
    for s in steps:
        for arg in _step_terms(s):
            if isinstance(arg, Var) and arg.name not in scope:
                raise SchemaError(
                    ErrorCode.UNBOUND_VARIABLE,
                    f"?{arg.name} is not bound here: not a parameter of the task, nor bound by "
                    "its method's :when, a when step or a cached step",
                    *_pos(s.where),
                )
        if isinstance(s, AssertStep):
            unbound = sorted(s.fact.variables() - scope)
            if unbound:
                raise SchemaError(
                    ErrorCode.UNBOUND_VARIABLE,
                    f"cannot assert a fact with the unbound variable ?{unbound[0]}: nothing in "
                    "the method binds it (a fact is ground)",
                    *_pos(s.where),
                )
        if isinstance(s, SubtaskStep):
            _arity(s, lib.tasks, "task", ErrorCode.UNKNOWN_TASK)
        elif isinstance(s, PrimitiveStep):
            _arity(s, lib.primitives, "primitive", ErrorCode.UNKNOWN_PRIMITIVE)
        elif isinstance(s, CachedStep):
            _arity(s, lib.cachables, "cachable", ErrorCode.UNKNOWN_CACHABLE)
        elif isinstance(s, WaitStep) and s.label not in labels:
            known = ", ".join(sorted(labels)) or "none"
            raise SchemaError(
                ErrorCode.UNKNOWN_LABEL,
                f"(wait {s.label}): no step of this method starts an activity or subtask "
                f"labelled {s.label} (its labels: {known})",
                *_pos(s.where),
            )
        elif isinstance(s, WhenStep):
            _check_steps(lib, s.then, scope, labels)
            _check_steps(lib, s.otherwise, scope, labels)


def _step_terms(s: Step) -> tuple[Term, ...]:
    if isinstance(s, (PrimitiveStep, SubtaskStep, StartProcessStep, CachedStep, SayStep)):
        return s.args
    if isinstance(s, SetStep):
        return (s.value,)
    return ()


def _arity(
    s: SubtaskStep | PrimitiveStep | CachedStep,
    known: Mapping[str, TaskSchema | PrimitiveDef | Cachable],
    kind: str,
    unknown: ErrorCode,
) -> None:
    d = known.get(s.name)
    if d is None:
        raise SchemaError(unknown, f"no {kind} named {s.name}", *_pos(s.where))
    if len(d.params) != len(s.args):
        raise SchemaError(
            ErrorCode.ARITY,
            f"the {kind} {s.name} takes {len(d.params)} arguments, given {len(s.args)}",
            *_pos(s.where),
        )


def _pos(w: Where) -> tuple[str, int, int]:
    return (w.filename, w.line, w.column)


__all__ = [
    "MAX_SCHEMA_BYTES",
    "channel_expr",
    "check",
    "load",
    "parse",
    "read_schema_file",
    "step",
    "template",
    "term",
]
