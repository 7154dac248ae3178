"""Random task-planning instances on the Mars world of Experiment 3, for planner experiments.

The defaults follow the thesis's simulated Robbie in 5.4.3: a world about 50 m by 40 m with the
home base in the upper-left corner, quarries of four colours, a speed of six metres a minute,
and fuel tight enough that some orders take more than one trip. The same arguments give the
same instance, so an instance file can always be made again from its header.
"""

from __future__ import annotations

import math
import random
from dataclasses import replace

from atlantis.deliberative.task_instance import (
    HOME,
    MAX_ROCKS,
    MAX_SECONDS,
    Durations,
    Martian,
    Order,
    Quarry,
    Site,
    TaskInstance,
)

__all__ = ["COLOURS", "generate_small_instance", "generate_task_instance", "midway_situation"]

COLOURS = ("red", "green", "blue", "yellow")
"""The colours of the quarries' rocks, as in the thesis's figure 5.4-4."""

_WIDTH, _HEIGHT = 50.0, 40.0


def _point(rng: random.Random) -> tuple[float, float]:
    return (
        round(rng.uniform(-_WIDTH / 2 + 3, _WIDTH / 2 - 3), 2),
        round(rng.uniform(-_HEIGHT / 2 + 3, _HEIGHT / 2 - 3), 2),
    )


def generate_task_instance(
    orders: int,
    seed: int = 0,
    quarries: int = 5,
    sites: int = 2,
    martians: int = 0,
    storage: int = 4,
    fuel_capacity: int = 2400,
    max_count: int = 5,
    midway: bool = False,
) -> TaskInstance:
    """An instance with ``orders`` orders of 1 to ``max_count`` rocks, to the home base or to a
    site; every colour ordered has a quarry, and the quarries hold enough rocks in all.
    ``midway`` puts it in the middle of things (:func:`midway_situation`)."""
    if orders < 0 or quarries < 1 or sites < 0 or martians < 0 or storage < 1 or max_count < 1:
        raise ValueError(
            "orders, sites and martians must be >= 0; quarries, storage and max_count >= 1"
        )
    # Far beyond any plannable instance, and where the generator itself (quadratic in the
    # quarries) would take minutes: refused rather than run for ever.
    limits = {
        "orders": (orders, 10_000),
        "quarries": (quarries, 1_000),
        "sites": (sites, 100),
        "martians": (martians, 1_000),
        "storage": (storage, MAX_ROCKS),
        "max_count": (max_count, MAX_ROCKS),
        "fuel_capacity": (fuel_capacity, MAX_SECONDS),
    }
    for name, (value, most) in limits.items():
        if value > most:
            raise ValueError(f"{name} must be at most {most}, got {value}")
    rng = random.Random(seed)
    home = (-_WIDTH / 2, _HEIGHT / 2)
    colours = [COLOURS[i % len(COLOURS)] for i in range(quarries)]
    wanted = [
        Order(
            f"o{i + 1}",
            rng.choice(colours),
            rng.randint(1, max_count),
            rng.choice([HOME, HOME, *(f"s{k + 1}" for k in range(sites))]),
        )
        for i in range(orders)
    ]
    need = {c: sum(o.count for o in wanted if o.colour == c) for c in colours}
    per_colour = {c: colours.count(c) for c in colours}
    quarry_list = []
    for i, c in enumerate(colours):
        share = math.ceil(need[c] / per_colour[c])
        quarry_list.append(Quarry(f"q{i + 1}", c, share + rng.randint(0, 3), _point(rng)))
    site_list = [Site(f"s{k + 1}", _point(rng)) for k in range(sites)]
    martian_list = []
    for k in range(martians):
        angle = rng.uniform(0, 2 * math.pi)
        speed = rng.uniform(0.01, 0.05)
        martian_list.append(
            Martian(
                f"m{k + 1}",
                _point(rng),
                (round(speed * math.cos(angle), 4), round(speed * math.sin(angle), 4)),
                rng.choice([120, 300, 600]),
            )
        )
    instance = TaskInstance(
        position=home,
        fuel=fuel_capacity,
        fuel_capacity=fuel_capacity,
        storage=storage,
        home=home,
        quarries=tuple(quarry_list),
        orders=tuple(wanted),
        sites=tuple(site_list),
        martians=tuple(martian_list),
        speed=0.1,
        detour=1.3,
        durations=Durations(),
        name=f"task_{orders}_orders_seed_{seed}",
    )
    return midway_situation(instance, seed) if midway else instance


def midway_situation(instance: TaskInstance, seed: int = 0) -> TaskInstance:
    """The same instance in the middle of things, drawn from ``seed``: the robot away from home
    with a part-filled tank (enough to get home) and some rocks aboard, and, two times in
    three, quarries with fewer rocks than ordered."""
    rng = random.Random(f"midway {seed}")
    aboard: dict[str, int] = {}
    room = instance.storage
    for order in instance.orders:
        n = rng.randint(0, min(order.count, room))
        room -= n
        if n:
            aboard[order.name] = n
    position = _point(rng)
    to_home = instance.seconds_between(position, instance.home)
    low = min(instance.fuel_capacity, max(to_home, instance.fuel_capacity // 6))
    fuel = rng.randint(low, instance.fuel_capacity)
    quarries = instance.quarries
    if rng.random() < 2 / 3:
        quarries = tuple(replace(q, rocks=rng.randint(0, q.rocks)) for q in quarries)
    return replace(
        instance,
        position=position,
        fuel=fuel,
        aboard=aboard,
        quarries=quarries,
        name=f"{instance.name}_midway",
    )


def generate_small_instance(seed: int, max_count: int = 3) -> TaskInstance:
    """A small random instance, all its sizes drawn from ``seed``: 1-6 orders of 1 to
    ``max_count`` rocks, storage 1-4, 1-5 quarries, 0-3 sites, 0-2 martians, fuel for
    15-67 minutes, and three times in four in the middle of things (:func:`midway_situation`).
    These are the instances the exact planner is checked against the reference on."""
    rng = random.Random(f"small {seed}")
    instance = generate_task_instance(
        orders=rng.randint(1, 6),
        seed=seed,
        quarries=rng.randint(1, 5),
        sites=rng.randint(0, 3),
        martians=rng.randint(0, 2),
        storage=rng.randint(1, 4),
        fuel_capacity=rng.randint(900, 4000),
        max_count=max_count,
    )
    return midway_situation(instance, seed) if rng.random() < 0.75 else instance
