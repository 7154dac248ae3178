"""The engine protocol the deciding layers share: what a computation advanced by budgets of work
returns (Thesis 5.3.5; Dybvig's engines).

The deliberative layer runs engines and the navigation layer writes some (the navigator, the camera
aimer, the goal selector), but neither may import the other (ARCHITECTURE.md, "Three structural
rules"), so the protocol and its results sit beneath both, beside :mod:`atlantis.vocabulary`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

__all__ = ["Computation", "Post", "Progress", "UpdateComputation"]


@dataclass(frozen=True)
class Post:
    """A result: facts to assert and retract patterns, found after ``work`` units in total."""

    work: int
    asserts: tuple[str, ...] = ()
    retracts: tuple[str, ...] = ()


@dataclass(frozen=True)
class Progress:
    """What one :meth:`Computation.advance` did: the units it used, what it found, whether the
    computation has ended and, if it failed, why."""

    work: int
    posts: tuple[Post, ...]
    done: bool
    failure: str | None = None


@runtime_checkable
class Computation(Protocol):
    """An engine: advanced by budgets of work units, resumable, cancellable.

    ``advance`` must use at most ``budget`` units and exactly ``budget`` unless the computation
    ends first, so that results depend on the total work only. ``cancel`` may be called from any
    thread, also while ``advance`` runs in another one (it makes that call return), and after the
    end (then it does nothing); it releases every thread the computation holds.
    """

    unit: str

    def advance(self, budget: int | None) -> Progress:
        """Do at most ``budget`` units of work (None: until the end), then return."""

    def cancel(self) -> None:
        """Stop for good and release threads and engines."""


class UpdateComputation:
    """An engine whose unit is one *update* of a periodic process (the navigator, the camera
    aimer, the goal choice, the situation): a call granted at least one unit makes one update
    and counts every unit granted, the rest being the robot's computer waiting for the next
    period, so the results depend on the total work only. Subclasses write :meth:`update`."""

    unit = "updates"

    def __init__(self) -> None:
        self.work = 0
        self.cancelled = False

    def advance(self, budget: int | None) -> Progress:
        """One update when at least one unit is granted; the rest of the budget is idle."""
        if self.cancelled:
            return Progress(0, (), True, "cancelled")
        units = 1 if budget is None else budget
        if units <= 0:
            return Progress(0, (), False)
        self.work += units
        posts, done = self.update()
        return Progress(units, posts, done)

    def update(self) -> tuple[tuple[Post, ...], bool]:
        """One update: what it posts (found after :attr:`work` units) and whether it ended."""
        raise NotImplementedError

    def cancel(self) -> None:
        """Stop for good."""
        self.cancelled = True
