"""The sequencer's exceptions and the one table of its error codes.

Every schema error names the file, line and column of the offending form, carries a code from
:class:`ErrorCode` (documented in ``docs/sequencer.md``, "Errors and their codes") and says what
was expected, so that a schema author can go straight to the mistake.
"""

from __future__ import annotations

import enum

from atlantis.errors import AtlantisError


class ErrorCode(enum.StrEnum):
    """The stable snake_case code of every mistake a schema file can hold; one member each.

    A member is a ``str``, so ``err.code == "syntax"`` holds; :attr:`meaning` says in a line
    what was wrong (the documentation's table says the same).
    """

    # reading
    SYNTAX = "syntax"
    MISSING_FILE = "missing_file"
    FILE_TOO_LARGE = "file_too_large"
    NOT_UTF8 = "not_utf8"
    # definitions
    UNKNOWN_DEFINITION = "unknown_definition"
    BAD_DEFINE_TASK = "bad_define_task"
    BAD_DEFINE_PRIMITIVE = "bad_define_primitive"
    BAD_DEFINE_CACHABLE = "bad_define_cachable"
    DUPLICATE_DEFINITION = "duplicate_definition"
    DUPLICATE_METHOD = "duplicate_method"
    DUPLICATE_CLAUSE = "duplicate_clause"
    NO_METHODS = "no_methods"
    MISSING_STEPS = "missing_steps"
    NO_MONITOR = "no_monitor"
    # unknown words
    UNKNOWN_CLAUSE = "unknown_clause"
    UNKNOWN_STEP = "unknown_step"
    UNKNOWN_FLAG = "unknown_flag"
    UNKNOWN_OPERATOR = "unknown_operator"
    # a form of the wrong kind
    EXPECTED_LIST = "expected_list"
    EXPECTED_SYMBOL = "expected_symbol"
    EXPECTED_VARIABLE = "expected_variable"
    EXPECTED_NUMBER = "expected_number"
    EXPECTED_STRING = "expected_string"
    EXPECTED_TERM = "expected_term"
    EXPECTED_QUERY = "expected_query"
    EXPECTED_CONDITION = "expected_condition"
    EXPECTED_STEP = "expected_step"
    EXPECTED_CLAUSE = "expected_clause"
    EXPECTED_FAILURE = "expected_failure"
    EXPECTED_METHOD_NAME = "expected_method_name"
    EXPECTED_PARAMETER = "expected_parameter"
    EXPECTED_VALUE = "expected_value"
    EXPECTED_DEFAULT = "expected_default"
    EXPECTED_RECOMPUTE_TEST = "expected_recompute_test"
    # a form with the wrong number of arguments
    EXPECTED_ONE_ARGUMENT = "expected_one_argument"
    EXPECTED_TWO_ARGUMENTS = "expected_two_arguments"
    MISSING_ARGUMENT = "missing_argument"
    EXTRA_ARGUMENT = "extra_argument"
    SAY_ARITY = "say_arity"
    # values out of range
    NEGATIVE_TIMEOUT = "negative_timeout"
    NEGATIVE_LIFETIME = "negative_lifetime"
    # cross-references (parse.check)
    BAD_ASSERT = "bad_assert"
    UNBOUND_VARIABLE = "unbound_variable"
    UNKNOWN_TASK = "unknown_task"
    UNKNOWN_PRIMITIVE = "unknown_primitive"
    UNKNOWN_CACHABLE = "unknown_cachable"
    UNKNOWN_LABEL = "unknown_label"
    UNKNOWN_FAILURE = "unknown_failure"
    ARITY = "arity"
    # found by the fact database
    BAD_QUERY = "bad_query"
    BAD_FACT = "bad_fact"
    # found when a mission loads, against the robot's compiled ALFA program
    UNKNOWN_MODULE = "unknown_module"
    UNKNOWN_CHANNEL = "unknown_channel"
    UNKNOWN_PARAMETER = "unknown_parameter"

    @property
    def meaning(self) -> str:
        """What was wrong, in a line."""
        return _MEANINGS[self]


_MEANINGS: dict[ErrorCode, str] = {
    ErrorCode.SYNTAX: "the text is not well-formed S-expressions (ALFA's reader's message)",
    ErrorCode.MISSING_FILE: "a schema file that cannot be read",
    ErrorCode.FILE_TOO_LARGE: "a schema file over 16 MiB",
    ErrorCode.NOT_UTF8: "a schema file holding a byte that is not UTF-8 (at its line and column)",
    ErrorCode.UNKNOWN_DEFINITION: "a top-level form other than define-task, define-primitive, "
    "define-cachable",
    ErrorCode.BAD_DEFINE_TASK: "a define-task without its name or parameter list",
    ErrorCode.BAD_DEFINE_PRIMITIVE: "a define-primitive without its name or parameter list",
    ErrorCode.BAD_DEFINE_CACHABLE: "a define-cachable without its head, test or :value",
    ErrorCode.DUPLICATE_DEFINITION: "a name defined twice (the message names the first place)",
    ErrorCode.DUPLICATE_METHOD: "a method name given twice in one task",
    ErrorCode.DUPLICATE_CLAUSE: "a clause given twice in one definition",
    ErrorCode.NO_METHODS: "a task with neither a method nor a :succeed test",
    ErrorCode.MISSING_STEPS: "a method without :steps",
    ErrorCode.NO_MONITOR: "a primitive without :succeed, :fail or :timeout",
    ErrorCode.UNKNOWN_CLAUSE: "a clause the language does not have",
    ErrorCode.UNKNOWN_STEP: "a step the language does not have",
    ErrorCode.UNKNOWN_FLAG: "a flag other than :wait, :go, :as",
    ErrorCode.UNKNOWN_OPERATOR: "a channel operator the language does not have",
    ErrorCode.EXPECTED_LIST: "an atom where a parenthesised form belongs",
    ErrorCode.EXPECTED_SYMBOL: "something else where a name belongs",
    ErrorCode.EXPECTED_VARIABLE: "something else where a ?variable belongs",
    ErrorCode.EXPECTED_NUMBER: "something else where a number belongs",
    ErrorCode.EXPECTED_STRING: "something else where a string belongs",
    ErrorCode.EXPECTED_TERM: "something else where a value or ?variable belongs",
    ErrorCode.EXPECTED_QUERY: "an atom where a query or fact belongs",
    ErrorCode.EXPECTED_CONDITION: "something else where a channel condition belongs",
    ErrorCode.EXPECTED_STEP: "something else where a step belongs",
    ErrorCode.EXPECTED_CLAUSE: "something else where a (:clause ...) belongs",
    ErrorCode.EXPECTED_FAILURE: "something else where (failure-name condition) belongs",
    ErrorCode.EXPECTED_METHOD_NAME: "a (:method) without its name",
    ErrorCode.EXPECTED_PARAMETER: "something else where (channel expression) belongs",
    ErrorCode.EXPECTED_VALUE: "something else where (:value ?var query) belongs",
    ErrorCode.EXPECTED_DEFAULT: "something else where (:default value) belongs",
    ErrorCode.EXPECTED_RECOMPUTE_TEST: "something else where a recompute test belongs",
    ErrorCode.EXPECTED_ONE_ARGUMENT: "a form that takes one argument given another number",
    ErrorCode.EXPECTED_TWO_ARGUMENTS: "a form that takes two arguments given fewer",
    ErrorCode.MISSING_ARGUMENT: "a step without an argument it needs",
    ErrorCode.EXTRA_ARGUMENT: "a step with an argument too many",
    ErrorCode.SAY_ARITY: "a say step whose ~a count differs from its terms",
    ErrorCode.NEGATIVE_TIMEOUT: "a primitive's :timeout below zero",
    ErrorCode.NEGATIVE_LIFETIME: "an assert step's :lifetime below zero",
    ErrorCode.BAD_ASSERT: "an assert step that is not a fact",
    ErrorCode.UNBOUND_VARIABLE: "a ?variable used where nothing binds it (an assert's fact, a "
    "step's argument, a primitive's condition, a cachable's test)",
    ErrorCode.UNKNOWN_TASK: "a subtask step naming a task the library does not define",
    ErrorCode.UNKNOWN_PRIMITIVE: "a primitive step naming a primitive the library does not define",
    ErrorCode.UNKNOWN_CACHABLE: "a cached step naming a cachable the library does not define",
    ErrorCode.UNKNOWN_LABEL: "a wait step on a label no step of its method defines",
    ErrorCode.UNKNOWN_FAILURE: "an :unless-failed name no primitive or fail step gives",
    ErrorCode.ARITY: "a subtask, primitive or cached step with the wrong number of arguments",
    ErrorCode.BAD_QUERY: "the fact database refuses a query once its variables are substituted",
    ErrorCode.BAD_FACT: "the fact database refuses the fact an assert step built",
    ErrorCode.UNKNOWN_MODULE: "a primitive enables or disables a module the program lacks",
    ErrorCode.UNKNOWN_CHANNEL: "a primitive's condition reads a channel the program lacks",
    ErrorCode.UNKNOWN_PARAMETER: "a primitive sets a parameter channel the program lacks",
}


class SchemaError(AtlantisError):
    """A schema file (task, primitive or cachable definitions) is malformed.

    ``code`` is an :class:`ErrorCode` (a ``str``); ``filename``, ``line`` and ``column`` locate
    the form; ``message`` says what was expected.
    """

    def __init__(
        self, code: ErrorCode, message: str, filename: str, line: int, column: int
    ) -> None:
        self.code = code
        self.message = message
        self.filename = filename
        self.line = line
        self.column = column
        super().__init__(f"{filename}:{line}:{column}: {message} [{code}]")


class MissionError(AtlantisError):
    """A mission file cannot be run: a missing key, an unknown task, a bad back end."""


class SequencerError(AtlantisError):
    """The sequencer was used against its contract (an unknown task, a cachable not defined)."""
