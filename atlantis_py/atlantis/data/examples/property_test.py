"""A hypothesis property test of one's own ALFA program: a cruise module with a guard that must
stop the robot whenever an obstacle is near, whatever the sensor does. Hypothesis draws range
traces (noise, drop-outs to zero, jumps) and checks, cycle by cycle, the law the program must
keep; a counterexample would be shrunk to the shortest trace that breaks it.

    python examples/property_test.py        (or run it under pytest)
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis import alfa

PROGRAM = alfa.compile(
    """
(define-constant near 0.5)               ; m: closer than this, GUARD stops the robot
(define-channel range :sensor :analog "_range")
(define-channel speed :priority 0.0 cruise guard :actuator "_speed")
(define-module cruise (drive speed (min 0.4 (* 0.2 range))))
(define-module guard (if (< range near) (drive speed 0.0)))
""",
    "guarded_cruise.alfa",
)
checked: list[int] = []


@settings(max_examples=200, deadline=None, database=None)
@given(st.lists(st.floats(0.0, 20.0, allow_nan=False), min_size=1, max_size=50))
def test_the_guard_always_wins(ranges: list[float]) -> None:
    """Each cycle: near an obstacle the speed is 0; else it is between 0 and 0.4 m/s."""
    rt = PROGRAM.instantiate()
    for cycle, r in enumerate(ranges):
        rt.set_sensor("range", r)
        rt.step(0.1 * cycle)
        speed = float(rt.read("speed"))
        assert speed == 0.0 if r < 0.5 else 0.0 <= speed <= 0.4, (cycle, r, speed)
    checked.append(len(ranges))


if __name__ == "__main__":
    test_the_guard_always_wins()
    assert len(checked) >= 100
    print("the guard held on every trace")
