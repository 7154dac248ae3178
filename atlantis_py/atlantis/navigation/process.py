"""The navigator as a deliberative process (5.4.3: "the NaT gradient algorithm" and the tactical
planner "run at regular intervals in the deliberative layer").

The process is an engine of :mod:`atlantis.engines`, the protocol beneath both deciding layers
(``unit``, ``advance(budget)``, ``cancel()``, results with ``work``, ``posts``, ``done``,
``failure``), so navigation need not import the deliberative layer. Its unit is an
*update*: each unit of work granted recomputes the gradient once, so with ``seconds_per_unit``
equal to the sequencer's cycle the gradient follows the goal every cycle, as the thesis's
periodic updates did. Work granted beyond one update in a call is idle time (the robot's
computer waits for the next period), so the results depend on the total work only.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from atlantis.engines import Post, UpdateComputation
from atlantis.navigation.beliefs import FactsLike
from atlantis.navigation.navigator import Navigator

__all__ = ["NavigatorComputation", "navigator_factory"]


class NavigatorComputation(UpdateComputation):
    """One start of the navigation process: an update per granted unit, never done (the
    sequencer stops it when the navigation primitive ends)."""

    def __init__(self, navigator: Navigator, facts: FactsLike, clock: Callable[[], float]) -> None:
        self.navigator = navigator
        self.facts = facts
        self.clock = clock
        super().__init__()
        navigator.start(clock())

    def update(self) -> tuple[tuple[Post, ...], bool]:
        """One update (see :class:`~atlantis.engines.UpdateComputation`)."""
        update = self.navigator.update(self.clock(), self.facts)
        posts: tuple[Post, ...] = ()
        if update.asserts or update.retracts:
            posts = (Post(self.work, tuple(update.asserts), tuple(update.retracts)),)
        return posts, False

    def cancel(self) -> None:
        """Stop: the navigator ends its manoeuvre (and notes a collision if the wheels are
        held)."""
        if not self.cancelled:
            self.cancelled = True
            self.navigator.stop()


def navigator_factory(
    navigator: Navigator, clock: Callable[[], float]
) -> Callable[[tuple[Any, ...], FactsLike, float], NavigatorComputation]:
    """A process factory ``fn(args, facts, now)`` over one navigator (kept across starts)."""

    def factory(args: tuple[Any, ...], facts: FactsLike, now: float) -> NavigatorComputation:
        return NavigatorComputation(navigator, facts, clock)

    return factory
