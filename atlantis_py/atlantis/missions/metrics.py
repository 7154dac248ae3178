"""What a run did, measured: the figures of ``metrics.json``.

From the sequencer's events: tasks done and failed, every failure with the layer that detected
it, planner calls with their latency (simulated, and wall seconds spent in their calls). From
the world face (ground truth, which only this layer reads): the distance driven, collisions
(a touch broken and made again at once is the same collision) and whether a failure was
reported soon after each began, fuel outages, photographs. And the speed against real time.
Every figure but the wall-clock ones is the same for the same seed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from atlantis.missions.seen import SEEN_FIT, seen_gaps
from atlantis.missions.timing import layer_of_process

if TYPE_CHECKING:
    from atlantis.missions.run import MissionRun

__all__ = [
    "DETECTION_WINDOW",
    "Collision",
    "FailureRecord",
    "Metrics",
    "PlannerCall",
    "collisions_of",
    "continued_contacts",
    "detected_contacts",
    "martians_pictured",
    "measure",
]

#: A collision counts as detected when some layer reports a failure within this many simulated
#: seconds after the contact began (the thesis's claim is that every failure is noticed).
DETECTION_WINDOW = 5.0

#: A contact that begins within this many seconds and metres of where and when the last one broke
#: is that collision still going on: a robot stopping against a boulder creeps on and rocks back,
#: and rapier's resting gap makes and breaks the touch (rocks seed 19: made again 1.7 s after it
#: began, 3 cm from the first point, while the robot's bumper never read it as open; with the
#: away_once rule, seeds 14 and 15 held a touch for 54 and 48 s, broke it for 0.1 and 0.2 s and
#: made it again 3 and 4 mm away, and seed 5 pressed for 1,900 s, breaking every 0.13 s: breaks
#: the bumpers, read twice a second, cannot see).
CONTINUED_SECONDS = 2.0
CONTINUED_METRES = 0.1


@dataclass(frozen=True)
class FailureRecord:
    """One failure: when, what failed (a primitive, process or task), why, and which layer
    detected it (``control`` a monitor on ALFA channels, ``sequencer`` a timeout, a busy
    resource or no method left, ``deliberative`` a process)."""

    time: float
    what: str
    reason: str
    layer: str


@dataclass(frozen=True)
class Collision:
    """A collision between the robot and an obstacle (ground truth): where and when it began,
    whether it was detected, and how many touches the world made of it (a body pressed against
    another breaks and remakes the touch: see :data:`CONTINUED_SECONDS`); and how far outside
    the nearest boulder vision had reported it began, in the world's frame and in the robot's
    own (``atlantis.missions.seen``; None where nothing had been reported)."""

    time: float
    x: float
    y: float
    detected: bool
    touches: int = 1
    outside_seen: float | None = None
    outside_believed: float | None = None


@dataclass(frozen=True)
class PlannerCall:
    """One run of a deliberative process: simulated latency and wall seconds in its calls."""

    process: str
    layer: str
    started: float
    latency: float
    outcome: str
    wall_seconds: float | None = None


@dataclass(frozen=True)
class Metrics:
    """The figures of a run (see the module's docstring); :meth:`as_json` is ``metrics.json``."""

    mission: str
    seed: int
    stopped_by: str
    succeeded: bool
    simulated_seconds: float
    cycles: int
    distance_m: float | None
    tasks_done: int
    tasks_failed: int
    failures: list[FailureRecord] = field(default_factory=list)
    collisions: list[Collision] = field(default_factory=list)
    fuel_outages: list[float] = field(default_factory=list)
    photographs: int = 0
    planner_calls: list[PlannerCall] = field(default_factory=list)
    wall_seconds: float = 0.0
    speed: float | None = None
    layer_seconds: dict[str, Any] = field(default_factory=dict)

    @property
    def undetected_collisions(self) -> int:
        """Collisions no layer reported a failure for within :data:`DETECTION_WINDOW`."""
        return sum(not c.detected for c in self.collisions)

    @property
    def seen_collisions(self) -> int:
        """Collisions that began within :data:`~atlantis.missions.seen.SEEN_FIT` of a boulder
        vision had reported (or inside one), in the world's frame."""
        return sum(
            c.outside_seen is not None and c.outside_seen <= SEEN_FIT for c in self.collisions
        )

    @property
    def believed_collisions(self) -> int:
        """The same in the robot's own frame: collisions with what it believed was there."""
        return sum(
            c.outside_believed is not None and c.outside_believed <= SEEN_FIT
            for c in self.collisions
        )

    def as_json(self) -> dict[str, Any]:
        """The metrics as a JSON-ready mapping."""
        data = asdict(self)
        data["undetected_collisions"] = self.undetected_collisions
        data["seen_collisions"] = self.seen_collisions
        data["believed_collisions"] = self.believed_collisions
        return data


def _mm(metres: float | None) -> float | None:
    """To the millimetre, so equal runs give equal metrics files."""
    return None if metres is None else round(metres, 3)


def _layer(event: dict[str, Any]) -> str:
    """Which layer detected a failure, from its event."""
    if event["event"] == "process-end":
        return layer_of_process(str(event["process"]))
    reason = str(event.get("reason", ""))
    if event["event"] == "primitive-end":
        return "sequencer" if reason in ("timeout", "resource-busy", "busy") else "control"
    return "sequencer"


def measure(run: MissionRun) -> Metrics:
    """The metrics of ``run`` (finished or not)."""
    events = [e.as_json() for e in run.sequencer.events]
    failures: list[FailureRecord] = []
    done = failed = 0
    starts: dict[int, dict[str, Any]] = {}
    calls: list[PlannerCall] = []
    photographs = 0
    for e in events:
        kind = e["event"]
        if kind == "task-end" and e["depth"] == 0:
            done += e["outcome"] == "completed"
            failed += e["outcome"] == "failed"
        if kind in ("primitive-end", "process-end") and e.get("outcome") == "failed":
            what = f"{kind.split('-')[0]} {e.get('primitive') or e.get('process')}"
            failures.append(FailureRecord(e["time"], what, str(e.get("reason", "")), _layer(e)))
        if kind == "primitive-end" and e.get("outcome") == "completed":
            photographs += "photograph" in str(e.get("primitive", ""))
        if kind == "process-start":
            starts[e["id"]] = e
        if kind == "process-end":
            begun = starts.pop(e["id"], None)
            if begun is not None:
                calls.append(
                    PlannerCall(
                        str(e["process"]),
                        layer_of_process(str(e["process"])),
                        begun["time"],
                        round(e["time"] - begun["time"], 9),
                        str(e["outcome"]),
                    )
                )
    walls = _wall_seconds(run)
    calls = [
        PlannerCall(c.process, c.layer, c.started, c.latency, c.outcome, walls.get(i))
        for i, c in enumerate(calls)
    ]
    simulated = float(run.sequencer.now)
    distance, collisions, outages, shots = _ground_truth(run, failures, events)
    wall = run.wall_seconds
    return Metrics(
        mission=run.name,
        seed=run.mission.spec.mission.seed,
        stopped_by=run.stopped_by or "running",
        succeeded=run.succeeded,
        simulated_seconds=simulated,
        cycles=run.cycles,
        distance_m=distance,
        tasks_done=done,
        tasks_failed=failed,
        failures=failures,
        collisions=collisions,
        fuel_outages=outages,
        # On the simulator the world names the martians pictured; a scripted run has only its
        # photograph primitives (counting both would count a simulated photograph twice).
        photographs=shots if run.assembly.simulation is not None else photographs,
        planner_calls=calls,
        wall_seconds=round(wall, 6),
        speed=round(simulated / wall, 3) if wall > 0 else None,
        layer_seconds=run.times.as_json(),
    )


def _wall_seconds(run: MissionRun) -> dict[int, float]:
    """Wall seconds of each ended process, in the order they ended (as the calls are)."""
    finished = getattr(run.assembly.processes, "finished", [])
    return {i: round(s, 6) for i, (_, s) in enumerate(finished)}


def detected_contacts(
    contacts: list[tuple[float, float, float]],
    failure_times: list[float],
    breaks: list[tuple[float, float, float]] | None = None,
) -> list[bool]:
    """For each contact (time, x, y) in time order, whether it was detected: a failure was
    reported within DETECTION_WINDOW after it began, or it continues the contact before it,
    which was detected (see :func:`continued_contacts`)."""
    return _detected(contacts, failure_times, continued_contacts(contacts, breaks))


def _detected(
    contacts: list[tuple[float, float, float]], failure_times: list[float], continues: list[bool]
) -> list[bool]:
    """:func:`detected_contacts`, given which contacts continue the one before."""
    found: list[bool] = []
    for (t, _, _), continued in zip(contacts, continues, strict=True):
        reported = any(t - 1e-9 <= ft <= t + DETECTION_WINDOW for ft in failure_times)
        found.append(reported or (continued and found[-1]))
    return found


def continued_contacts(
    contacts: list[tuple[float, float, float]],
    breaks: list[tuple[float, float, float]] | None = None,
) -> list[bool]:
    """For each contact (time, x, y) in time order, whether it is the one before made again:
    it began within CONTINUED_SECONDS and CONTINUED_METRES of where and when that one broke.
    ``breaks`` holds each contact's break (time, x, y), in the same order (the last may be
    missing: still touching); without them each is taken to break where and when it began."""
    ends = contacts if breaks is None else breaks
    out: list[bool] = []
    for i, (t, x, y) in enumerate(contacts):
        continues = False
        if 0 < i <= len(ends):
            bt, bx, by = ends[i - 1]
            continues = (
                t - bt <= CONTINUED_SECONDS and math.hypot(x - bx, y - by) <= CONTINUED_METRES
            )
        out.append(continues)
    return out


def collisions_of(
    contacts: list[tuple[float, float, float]],
    failure_times: list[float],
    breaks: list[tuple[float, float, float]] | None = None,
) -> list[Collision]:
    """The collisions the contacts make: each begins with a contact that does not continue
    the one before, is detected as that contact is, and counts the touches it is made of."""
    continued = continued_contacts(contacts, breaks)
    out: list[Collision] = []
    for (t, x, y), continues, detected in zip(
        contacts, continued, _detected(contacts, failure_times, continued), strict=True
    ):
        if continues and out:
            last = out[-1]
            out[-1] = Collision(last.time, last.x, last.y, last.detected, last.touches + 1)
        else:
            out.append(Collision(t, x, y, detected))
    return out


def _ground_truth(
    run: MissionRun, failures: list[FailureRecord], posted: list[dict[str, Any]]
) -> tuple[float | None, list[Collision], list[float], int]:
    """Distance, collisions, fuel outages and photographs from the world face; each
    collision's gaps to the boulders reported in ``posted`` (the sequencer's events)."""
    simulation = run.assembly.simulation
    if simulation is None:
        return None, [], [], 0
    world = simulation.world
    poses = np.asarray(world.poses(), dtype=float)
    distance = 0.0
    if len(poses) > 1:
        distance = float(np.sum(np.hypot(np.diff(poses[:, 1]), np.diff(poses[:, 2]))))
    contacts = [(float(t), float(x), float(y)) for t, x, y in world.contacts()]
    events = world.events()
    breaks = [
        (float(e["time"]), float(e["position"][0]), float(e["position"][1]))
        for e in events
        if e["kind"] == "contact_end"
    ]
    collisions = collisions_of(contacts, [f.time for f in failures], breaks)
    if collisions:
        # How near each lay to what vision had reported (the true poses read once, above).
        contacts_at = [(c.time, c.x, c.y) for c in collisions]
        gaps = seen_gaps(contacts_at, posted, poses, run.believed)
        collisions = [
            replace(c, outside_seen=_mm(seen), outside_believed=_mm(own))
            for c, (seen, own) in zip(collisions, gaps, strict=True)
        ]
    outages = [float(e["time"]) for e in events if e["kind"] == "fuel_out"]
    return round(distance, 6), collisions, outages, martians_pictured(events)


def martians_pictured(events: list[dict[str, Any]]) -> int:
    """How many martians the world's ``photograph`` events show, each once however often it
    was pictured: while the head is aimed at a martian the feed puts in reach, every cycle's
    shot pictures whichever others are in view (rocks and martians seed 7 pictured one it
    already had 33 times in 16 s)."""
    return len({str(e["detail"]) for e in events if e["kind"] == "photograph"})
