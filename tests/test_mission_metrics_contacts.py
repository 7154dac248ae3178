"""Which contacts count as detected (atlantis.missions.metrics.detected_contacts): a failure
reported soon after the touch began, or the touch before it still going on."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from atlantis.missions.metrics import (
    CONTINUED_METRES,
    CONTINUED_SECONDS,
    DETECTION_WINDOW,
    detected_contacts,
)


def test_a_touch_made_again_where_it_was_is_the_reported_collision_going_on() -> None:
    # Rocks seed 19 at 10,759.7 s: reported at 10,760.5, made again 1.7 s after it began and
    # 3 cm away while the robot stopped against the boulder.
    contacts = [(10759.67, -9.744, -6.138), (10761.38, -9.714, -6.124)]
    assert detected_contacts(contacts, [10760.5]) == [True, True]
    # Nothing reported: neither is detected, the second no more than the first.
    assert detected_contacts(contacts, []) == [False, False]


def test_a_touch_elsewhere_or_later_is_a_collision_of_its_own() -> None:
    first = (100.0, 0.0, 0.0)
    elsewhere = (101.0, CONTINUED_METRES + 0.05, 0.0)
    later = (100.0 + CONTINUED_SECONDS + 0.5, 0.0, 0.0)
    assert detected_contacts([first, elsewhere], [100.5]) == [True, False]
    assert detected_contacts([first, later], [100.5]) == [True, False]


contact = st.tuples(st.floats(0.0, 100.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))


@given(st.lists(contact, max_size=12), st.lists(st.floats(0.0, 110.0), max_size=6))
def test_a_contact_with_a_report_after_it_is_detected_and_the_rule_only_adds(
    raw: list[tuple[float, float, float]], failures: list[float]
) -> None:
    contacts = sorted(raw)
    found = detected_contacts(contacts, failures)
    assert len(found) == len(contacts)
    for (t, _, _), d in zip(contacts, found, strict=True):
        if any(t <= f <= t + DETECTION_WINDOW for f in failures):
            assert d
    # Without any report, nothing is detected, however the contacts chain.
    assert not any(detected_contacts(contacts, []))
    # A contact detected without a report of its own continues one just before it.
    for i, ((t, x, y), d) in enumerate(zip(contacts, found, strict=True)):
        if d and not any(t - 1e-9 <= f <= t + DETECTION_WINDOW for f in failures):
            assert i > 0 and found[i - 1]
            pt, px, py = contacts[i - 1]
            assert t - pt <= CONTINUED_SECONDS
            assert ((x - px) ** 2 + (y - py) ** 2) ** 0.5 <= CONTINUED_METRES + 1e-12
