"""Malformed task and corridor planner instances: each variant is an InstanceError or a
CorridorInstanceError (PlannerErrors) with its code, the file and the line; sizes that would
overflow clingo's 32-bit integers, hang the candidate trips or fill memory are refused; mutated
shipped instances give a PlannerError or an instance the planner handles."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from malformed_support import INSTANCES, MUTATION_SETTINGS, Variant, mutated, names_line, write

from atlantis.deliberative.asp import PLANNER_ERROR_CODES, PlannerError
from atlantis.deliberative.corridor_planner import corridor_facts
from atlantis.deliberative.corridors import CorridorInstanceError, load_corridor_instance
from atlantis.deliberative.task_instance import InstanceError, load_task_instance
from atlantis.deliberative.task_planner import plan_tasks, task_facts

TASK = """\
home = [0.0, 0.0]

[robot]
position = [0.0, 0.0]
fuel = 2400
fuel_capacity = 2400
storage = 4
speed = 0.1
detour = 1.3

[durations]
collect = 30

[[quarry]]
name = "q1"
colour = "red"
rocks = 5
position = [10.0, 5.0]

[[site]]
name = "s1"
position = [-5.0, 8.0]

[[order]]
name = "o1"
colour = "red"
count = 2
destination = "s1"
"""

TASK_VARIANTS = [
    Variant("no storage", "storage = 4", "storage = 0", 7, "at least 1"),
    Variant("negative storage", "storage = 4", "storage = -4", 7, "storage"),
    Variant("a trillion rocks", "count = 2", "count = 1000000000000", 27, "count"),
    Variant("typo in a table", "[[quarry]]", "[[quarryx]]", 14, "quarryx"),
    Variant("typo in a key", 'colour = "red"\nrocks', 'color = "red"\nrocks', 16, "color"),
    Variant("nan speed", "speed = 0.1", "speed = nan", 8, "finite"),
    Variant("infinite position", "position = [10.0, 5.0]", "position = [inf, 5.0]", 18, "finite"),
    Variant("far away", "position = [10.0, 5.0]", "position = [10000000.0, 5.0]", 18, "within"),
    Variant("zero speed", "speed = 0.1", "speed = 0.0", 8, "speed"),
    Variant("fuel above capacity", "fuel = 2400", "fuel = 9999", 5, "fuel_capacity"),
    Variant("string fuel", "fuel = 2400", 'fuel = "full"', 5, "fuel"),
    Variant("unknown destination", 'destination = "s1"', 'destination = "s9"', 28, "destination"),
    Variant("name taken", 'name = "s1"', 'name = "q1"', 21, "taken"),
    Variant("not toml", "[durations]", "[durations", 11, "not TOML"),
    Variant(
        "fuel for years",
        "fuel = 2400\nfuel_capacity = 2400",
        "fuel = 2400\nfuel_capacity = 99999999999",
        6,
        "fuel_capacity",
    ),
    Variant("durations a list", "[durations]\ncollect = 30", "durations = [30]", 11, "durations"),
    Variant("unknown top key", "home = [0.0, 0.0]", 'home = [0.0, 0.0]\nmode = "fast"', 2, "mode"),
]

CORRIDOR = """\
start = [0.0, 0.0]
goal = [10.0, 0.0]
unknown_penalty = 1.5

[[boulder]]
name = "b1"
at = [5.0, 1.0]
radius = 0.5

[[boulder]]
name = "b2"
at = [5.0, -1.0]
radius = 0.5

[[corridor]]
name = "c1"
left = "b1"
right = "b2"
entry = [4.5, 0.0]
exit = [5.5, 0.0]
"""

CORRIDOR_VARIANTS = [
    Variant("start far away", "start = [0.0, 0.0]", "start = [10000000.0, 0.0]", 1, "within"),
    Variant("nan goal", "goal = [10.0, 0.0]", "goal = [nan, 0.0]", 2, "finite"),
    Variant("penalty below one", "unknown_penalty = 1.5", "unknown_penalty = 0.5", 3, "from 1"),
    Variant("huge penalty", "unknown_penalty = 1.5", "unknown_penalty = 1e9", 3, "unknown_penalty"),
    Variant("typo in a table", "[[corridor]]", "[[corridorx]]", 15, "corridorx"),
    Variant(
        "typo in a key",
        "radius = 0.5\n\n[[boulder]]",
        "radius = 0.5\nradios = 1\n\n[[boulder]]",
        9,
        "radios",
    ),
    Variant(
        "negative radius",
        "radius = 0.5\n\n[[corridor]]",
        "radius = -0.5\n\n[[corridor]]",
        13,
        "positive",
    ),
    Variant("unknown boulder", 'left = "b1"', 'left = "b7"', 17, "known boulder"),
    Variant("one point", "exit = [5.5, 0.0]", "exit = [4.5, 0.0]", 15, "one point"),
    Variant("wrong side", 'left = "b1"\nright = "b2"', 'left = "b2"\nright = "b1"', 17, "lies"),
    Variant("defined twice", 'name = "b2"', 'name = "b1"', 11, "twice"),
    Variant("not toml", "[[corridor]]", "[[corridor]", 15, "not TOML"),
    Variant(
        "string radius",
        "radius = 0.5\n\n[[corridor]]",
        'radius = "wide"\n\n[[corridor]]',
        13,
        "number",
    ),
    Variant("missing goal", "goal = [10.0, 0.0]\n", "", 1, "goal"),
    Variant("point of three", "start = [0.0, 0.0]", "start = [0.0, 0.0, 0.0]", 1, "point"),
]


def test_the_base_instances_load() -> None:
    assert load_text(TASK, "task").storage == 4
    assert len(load_text(CORRIDOR, "corridor").map.corridors) == 1


def load_text(text: str, kind: str, tmp: Path | None = None) -> object:
    import tempfile

    folder = Path(tmp or tempfile.mkdtemp())
    path = write(folder, "i.toml", text)
    return load_task_instance(path) if kind == "task" else load_corridor_instance(path)


@pytest.mark.parametrize("variant", TASK_VARIANTS, ids=lambda v: v.name)
def test_each_task_variant_is_refused_with_its_line(variant: Variant, tmp_path: Path) -> None:
    with pytest.raises(InstanceError) as info:
        load_text(variant.apply(TASK), "task", tmp_path)
    err = info.value
    assert err.file == str(tmp_path / "i.toml")
    assert err.code in PLANNER_ERROR_CODES
    names_line(err, variant.line)
    assert variant.needle in str(err)


@pytest.mark.parametrize("variant", CORRIDOR_VARIANTS, ids=lambda v: v.name)
def test_each_corridor_variant_is_refused_with_its_line(variant: Variant, tmp_path: Path) -> None:
    with pytest.raises(CorridorInstanceError) as info:
        load_text(variant.apply(CORRIDOR), "corridor", tmp_path)
    err = info.value
    assert err.file == str(tmp_path / "i.toml")
    assert err.code in PLANNER_ERROR_CODES
    names_line(err, variant.line)
    assert variant.needle in str(err)


@pytest.mark.parametrize("load", [load_task_instance, load_corridor_instance])
@pytest.mark.parametrize(
    ("path", "code"),
    [
        ("/dev/zero", "file_too_large"),
        ("/no/such/instance.toml", "missing_file"),
        ("/", "missing_file"),
    ],
)
def test_unreadable_instances_are_planner_errors(load: object, path: str, code: str) -> None:
    with pytest.raises(PlannerError) as info:
        load(path)  # type: ignore[operator]
    assert (info.value.code, info.value.file) == (code, path)


@pytest.mark.parametrize("load", [load_task_instance, load_corridor_instance])
def test_a_byte_that_is_not_utf8_names_its_line(load: object, tmp_path: Path) -> None:
    path = write(tmp_path, "i.toml", b"# instance\n# caf\xe9\n")
    with pytest.raises(PlannerError) as info:
        load(path)  # type: ignore[operator]
    assert (info.value.code, info.value.line, info.value.column) == ("not_utf8", 2, 6)


def test_a_corridor_route_that_would_overflow_32_bits_is_refused(tmp_path: Path) -> None:
    far = CORRIDOR.replace("goal = [10.0, 0.0]", "goal = [99000.0, 99000.0]")
    far = far.replace("unknown_penalty = 1.5", "unknown_penalty = 10.0")
    instance = load_text(far, "corridor", tmp_path)
    with pytest.raises(PlannerError) as info:
        corridor_facts(instance)  # type: ignore[arg-type]
    assert info.value.code == "instance_too_large"


SHIPPED_TASKS = sorted(INSTANCES.glob("task_*.toml"))
SHIPPED_CORRIDORS = sorted(INSTANCES.glob("corridor_*.toml"))


@MUTATION_SETTINGS
@given(
    st.sampled_from([TASK, *(p.read_text(encoding="utf-8") for p in SHIPPED_TASKS)]).flatmap(
        mutated
    )
)
def test_mutated_task_instances_plan_or_are_refused(text: str) -> None:
    import tempfile

    try:
        instance = load_text(text, "task", Path(tempfile.mkdtemp()))
    except PlannerError as err:
        assert err.code in PLANNER_ERROR_CODES and err.line is not None and err.line >= 1
        return
    try:
        task_facts(instance, None)  # type: ignore[arg-type]
        plan_tasks(instance, time_limit=2.0)  # type: ignore[arg-type]
    except PlannerError as err:
        assert err.code in PLANNER_ERROR_CODES


@MUTATION_SETTINGS
@given(
    st.sampled_from(
        [CORRIDOR, *(p.read_text(encoding="utf-8") for p in SHIPPED_CORRIDORS)]
    ).flatmap(mutated)
)
def test_mutated_corridor_instances_give_facts_or_are_refused(text: str) -> None:
    import tempfile

    try:
        instance = load_text(text, "corridor", Path(tempfile.mkdtemp()))
    except PlannerError as err:
        assert err.code in PLANNER_ERROR_CODES and err.line is not None and err.line >= 1
        return
    try:
        corridor_facts(instance)  # type: ignore[arg-type]
    except PlannerError as err:
        assert err.code in PLANNER_ERROR_CODES


def test_a_map_with_more_boulders_than_the_planner_handles_is_refused_at_the_first_extra(
    tmp_path: Path,
) -> None:
    from atlantis.deliberative.corridors import MAX_ENTRIES

    most = MAX_ENTRIES["boulder"]
    boulders = "".join(
        f'\n[[boulder]]\nname = "x{i}"\nat = [{i % 50}.0, {i // 50}.0]\nradius = 0.1\n'
        for i in range(most + 1)
    )
    text = "start = [0.0, 0.0]\ngoal = [10.0, 0.0]\n" + boulders
    with pytest.raises(CorridorInstanceError) as info:
        load_text(text, "corridor", tmp_path)
    assert info.value.code == "instance_too_large"
    names_line(info.value, text.splitlines().index(f'name = "x{most}"'))
