"""Which contacts count as detected (atlantis.missions.metrics.detected_contacts): a failure
reported soon after the touch began, or the touch before it still going on."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from atlantis.missions.metrics import (
    CONTINUED_METRES,
    CONTINUED_SECONDS,
    DETECTION_WINDOW,
    collisions_of,
    continued_contacts,
    detected_contacts,
)


def test_a_touch_made_again_where_it_was_is_the_reported_collision_going_on() -> None:
    # Rocks seed 19 at 10,759.7 s: reported at 10,760.5, made again 1.7 s after it began and
    # 3 cm away while the robot stopped against the boulder.
    contacts = [(10759.67, -9.744, -6.138), (10761.38, -9.714, -6.124)]
    assert detected_contacts(contacts, [10760.5]) == [True, True]
    # Nothing reported: neither is detected, the second no more than the first.
    assert detected_contacts(contacts, []) == [False, False]


def test_a_touch_remade_where_it_broke_is_the_collision_going_on_however_long_it_lasted() -> None:
    # Rocks seed 15 with away_once: reported at 10,421 s, held 47.5 s, broken 0.2 s, and made
    # again 4 mm from where it broke; the bumper read it on throughout.
    contacts = [(10420.75, -13.870, 9.289), (10468.417, -13.863, 9.296)]
    breaks = [(10468.217, -13.860, 9.295), (10470.85, -13.876, 9.267)]
    assert detected_contacts(contacts, [10421.0], breaks) == [True, True]
    # Without the breaks, the second began 47.7 s after the first: a collision of its own.
    assert detected_contacts(contacts, [10421.0]) == [True, False]
    # Broken longer, or remade elsewhere, it is a new collision.
    later = [(10468.217 - CONTINUED_SECONDS - 0.1, -13.860, 9.295)]
    assert detected_contacts(contacts, [10421.0], later) == [True, False]
    away = [(10468.217, -13.860 + CONTINUED_METRES + 0.01, 9.295)]
    assert detected_contacts(contacts, [10421.0], away) == [True, False]


def test_touches_made_again_are_one_collision_detected_as_its_first_touch_was() -> None:
    # Rocks seed 5 with away_once: pressed against a boulder, the touch broke for 0.13 s and
    # was made again 4 mm away, and again; one collision of three touches, reported.
    contacts = [(8564.783, -9.733, -6.135), (8591.283, -9.724, -6.132), (8591.867, -9.724, -6.132)]
    breaks = [(8591.150, -9.725, -6.136), (8591.733, -9.725, -6.136)]
    (one,) = collisions_of(contacts, [8565.5], breaks)
    assert (one.time, one.touches, one.detected) == (8564.783, 3, True)
    # Not reported when it began, it is undetected, however its later touches fare.
    (late,) = collisions_of(contacts, [8591.5], breaks)
    assert (late.touches, late.detected) == (3, False)
    # A touch after a longer break is a collision of its own.
    apart = [(8591.283 - CONTINUED_SECONDS - 0.1, -9.725, -6.136), breaks[1]]
    first, second = collisions_of(contacts, [8565.5], apart)
    assert (first.touches, second.touches, second.time) == (1, 2, 8591.283)


def test_a_touch_elsewhere_or_later_is_a_collision_of_its_own() -> None:
    first = (100.0, 0.0, 0.0)
    elsewhere = (101.0, CONTINUED_METRES + 0.05, 0.0)
    later = (100.0 + CONTINUED_SECONDS + 0.5, 0.0, 0.0)
    assert detected_contacts([first, elsewhere], [100.5]) == [True, False]
    assert detected_contacts([first, later], [100.5]) == [True, False]


contact = st.tuples(st.floats(0.0, 100.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
#: How long after it began a touch broke, and how far from where it began.
lasting = st.tuples(st.floats(0.0, 5.0), st.floats(-0.1, 0.1), st.floats(-0.1, 0.1))


@given(
    st.lists(st.tuples(contact, lasting), max_size=12),
    st.lists(st.floats(0.0, 110.0), max_size=6),
    st.booleans(),
)
def test_a_contact_with_a_report_after_it_is_detected_and_the_rule_only_adds(
    raw: list[tuple[tuple[float, float, float], tuple[float, float, float]]],
    failures: list[float],
    with_breaks: bool,
) -> None:
    raw = sorted(raw)
    contacts = [c for c, _ in raw]
    ends = [(t + d, x + dx, y + dy) for (t, x, y), (d, dx, dy) in raw]
    breaks = ends if with_breaks else None
    found = detected_contacts(contacts, failures, breaks)
    assert len(found) == len(contacts)
    for (t, _, _), d in zip(contacts, found, strict=True):
        if any(t <= f <= t + DETECTION_WINDOW for f in failures):
            assert d
    # Without any report, nothing is detected, however the contacts chain.
    assert not any(detected_contacts(contacts, [], breaks))
    # A contact detected without a report of its own continues one just before it: it began
    # soon after that one broke (where it began, without the breaks), and near there.
    before = ends if with_breaks else contacts
    for i, ((t, x, y), d) in enumerate(zip(contacts, found, strict=True)):
        if d and not any(t - 1e-9 <= f <= t + DETECTION_WINDOW for f in failures):
            assert i > 0 and found[i - 1]
            bt, bx, by = before[i - 1]
            assert t - bt <= CONTINUED_SECONDS
            assert ((x - bx) ** 2 + (y - by) ** 2) ** 0.5 <= CONTINUED_METRES + 1e-12
    # The collisions: one for each contact that does not continue the one before, made of
    # every contact, each detected as its first contact was.
    collisions = collisions_of(contacts, failures, breaks)
    firsts = [i for i, c in enumerate(continued_contacts(contacts, breaks)) if not c]
    assert [c.time for c in collisions] == [contacts[i][0] for i in firsts]
    assert sum(c.touches for c in collisions) == len(contacts)
    assert [c.detected for c in collisions] == [found[i] for i in firsts]
