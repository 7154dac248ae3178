"""The vision process's poster, :class:`ChangePoster`, which sorts the boulders it was given
again (the very objects, with the same margins) from the rest at C speed, against the poster
by its definition, one boulder at a time: the same asserts and the same retractions in the
same order, post after post (the transcript prints them)."""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.deliberative.corridors import Boulder
from atlantis.deliberative.vision import (
    BOULDER_PATTERN,
    MARGIN_PATTERN,
    ChangePoster,
    boulder_facts,
    boulder_retracts,
)


class PlainPoster:
    """Each boulder in turn: kept when it is the very boulder posted with its margin, or
    within the tolerance, or of the same text; else posted (its old facts retracted first);
    the boulders kept as posted in their order, then those posted now; the boulders no
    longer reported retracted in the order of the last post."""

    def __init__(self, tolerance: float) -> None:
        self.tolerance = tolerance
        self.posted: dict[str, tuple[Any, ...]] | None = None

    def __call__(
        self, boulders: list[Boulder], margins: dict[str, float]
    ) -> tuple[tuple[str, ...], tuple[str, ...]]:
        first, old, tol = self.posted is None, self.posted or {}, self.tolerance
        posted: dict[str, tuple[Any, ...]] = {}
        changed: list[Boulder] = []
        retracts: list[str] = []
        for b in boulders:
            margin = margins.get(b.name)
            was = old.get(b.name)
            if was is not None and not first:
                x, y, r, m, texts, same = was
                if same is b and m == margin:
                    posted[b.name] = was
                    continue
                close = (m is None) == (margin is None) and (
                    m is None or margin is None or abs(m - margin) <= tol
                )
                near = abs(x - b.x) <= tol and abs(y - b.y) <= tol and abs(r - b.radius) <= tol
                if (near and close) or tuple(boulder_facts([b], margins=margins)) == texts:
                    posted[b.name] = was
                    continue
                retracts += boulder_retracts(b.name)
            changed.append(b)
        if first:
            retracts = [BOULDER_PATTERN, MARGIN_PATTERN]
        else:
            retracts += [
                p for n in old if n not in {b.name for b in boulders} for p in boulder_retracts(n)
            ]
        facts = tuple(boulder_facts(changed, margins=margins))
        for b in changed:
            texts = tuple(f for f in facts if f.split(maxsplit=2)[1] == b.name)
            posted[b.name] = (b.x, b.y, b.radius, margins.get(b.name), texts, b)
        self.posted = posted
        return facts, tuple(retracts)


# Names from a few, places on a coarse lattice (so that a moved boulder may print the same).
_name = st.sampled_from([f"b{k}" for k in range(12)])
_value = st.tuples(
    st.sampled_from([0.0, 0.0004, 0.25, 1.0]),
    st.sampled_from([0.0, 0.0004, 0.5]),
    st.sampled_from([0.3, 0.3004, 0.8]),
    st.one_of(st.none(), st.sampled_from([0.5, 0.5004, 1.5])),
)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.data(), st.sampled_from([0.0, 0.001, 0.3]))
def test_the_poster_posts_as_its_definition_does(data: st.DataObject, tolerance: float) -> None:
    fast, plain = ChangePoster(tolerance), PlainPoster(tolerance)
    kept: dict[str, tuple[Boulder, float | None]] = {}
    for _ in range(data.draw(st.integers(1, 8))):
        now: dict[str, tuple[Boulder, float | None]] = {}
        for name in data.draw(st.lists(_name, unique=True, max_size=10)):
            fate = data.draw(st.sampled_from(["same", "same", "new margin", "anew"]))
            if name in kept and fate != "anew":
                b, m = kept[name]
                if fate == "new margin":
                    m = data.draw(_value)[3]
                now[name] = (b, m)
            else:
                x, y, r, m = data.draw(_value)
                now[name] = (Boulder(name, x, y, r), m)
        # The mapper's order: by name's number, or shuffled (a poster must not assume it).
        names = data.draw(st.permutations(sorted(now)))
        boulders = [now[n][0] for n in names]
        margins = {n: m for n, (_, m) in now.items() if m is not None}
        assert fast(boulders, margins) == plain(boulders, margins)
        kept = now
