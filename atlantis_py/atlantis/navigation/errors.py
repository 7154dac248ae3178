"""The navigation layer's error: ``NavigationError`` (an ``AtlantisError``), raised by the Rust
kernels with a stable ``code`` and by the Python side for inputs it refuses."""

import math
from dataclasses import fields
from typing import Any

from atlantis._core import NavigationError

__all__ = ["NavigationError", "finite_numbers", "refusal", "refuse_bad_settings", "shown"]


def refusal(message: str, code: str) -> NavigationError:
    """A :class:`NavigationError` with its stable ``code``, as the kernels raise them."""
    err = NavigationError(message)
    err.code = code
    return err


def finite_numbers(values: Any, count: int) -> bool:
    """Whether ``values`` (a setting given as a list of numbers: bounds, limits) is a list of
    exactly ``count`` numbers, every one finite (a lone number or a string is not)."""
    return (
        isinstance(values, (list, tuple))
        and len(values) == count
        and all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)
    )


def shown(value: Any) -> Any:
    """A setting as a refusal shows it: a sequence as the list a mission file gives, anything
    else as it is."""
    return list(value) if isinstance(value, (list, tuple)) else value


def refuse_bad_settings(settings: Any, owner: str, positive: frozenset[str]) -> None:
    """Refuse what no robot could be set to, in a frozen dataclass of settings (a mission's
    options come there unchecked): a switch that is not true or false, a number that is not
    finite or is negative, and one of ``positive`` (sizes, speeds, steps) that is 0. The
    fields' annotations say which is which (``bool``, ``float``, ``int``)."""
    for f in fields(settings):
        value = getattr(settings, f.name)
        # A string under ``from __future__ import annotations``, else the class itself.
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        if kind == "bool" and not isinstance(value, bool):
            raise refusal(
                f"the {owner}'s {f.name} must be true or false, got {value!r}", "not_boolean"
            )
        if kind not in ("float", "int"):
            continue
        whole = kind == "int"
        if isinstance(value, bool) or not isinstance(value, int if whole else (int, float)):
            expected = "a whole number" if whole else "a number"
            raise refusal(f"the {owner}'s {f.name} must be {expected}, got {value!r}", "not_number")
        if not math.isfinite(value):
            raise refusal(f"the {owner}'s {f.name} must be a finite number", "non_finite")
        if f.name in positive and value <= 0.0:
            raise refusal(f"the {owner}'s {f.name} must be positive, got {value}", "not_positive")
        if value < 0.0:
            raise refusal(f"the {owner}'s {f.name} must be 0 or more, got {value}", "negative")
