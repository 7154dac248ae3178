"""`atlantis plan`: the planners from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from atlantis.cli import main
from atlantis.deliberative.task_instance import load_task_instance
from atlantis.deliberative.task_planner import plan_tasks

ROOT = Path(__file__).resolve().parent.parent
INSTANCES = ROOT / "planners" / "asp" / "instances"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_plan_task_prints_the_plan_the_next_stop_and_the_statistics(
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = INSTANCES / "task_8_orders.toml"
    status, out, err = run(capsys, "plan", "task", str(path), "--stats")
    assert status == 0
    plan = plan_tasks(load_task_instance(path))
    assert out.startswith(plan.lines()[0])
    assert f"next: go to {plan.next.place} and {plan.next.action}" in out
    assert "result        optimum" in out and "choices" in out and "conflicts" in out
    assert "model: cost" in err  # each improving model reported as it is found


def test_plan_task_json_and_baseline_agree_on_small_instances(
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = str(INSTANCES / "task_5_orders.toml")
    status, out, _ = run(capsys, "plan", "task", path, "--json", "-q")
    assert status == 0
    asp = json.loads(out)
    # clingo proves the trip model's optimum (11 rocks); the exact search then finds more (15)
    # and, with the whole-trip count among its bounds, proves that optimal within its node
    # limit: the claim is for the problem, not the trip model.
    assert asp["optimal"] and asp["violations"] == []
    assert asp["delivered"] == 15 and asp["statistics"]["cost"][0] == -11
    assert asp["statistics"]["result"] == "optimum"
    status, out, _ = run(capsys, "plan", "task", path, "--baseline", "--json", "-q")
    assert status == 0
    base = json.loads(out)
    assert tuple(asp["cost"]) <= tuple(base["cost"])
    assert asp["delivered"] >= base["delivered"]


def test_plan_task_runs_a_shipped_encoding_by_name_and_checks_its_plan(
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = str(INSTANCES / "task_5_orders.toml")
    status, out, err = run(
        capsys, "plan", "task", path, "--encoding", "task_steps", "--time-limit", "0.5", "-q"
    )
    # The stop-by-stop answer is decoded into a plan and passes the independent checker.
    assert status == 0, err
    assert out.startswith("plan: ") and "trip 1 from" in out and "unload" in out
    assert "breaks the problem's rules" not in err


def test_plan_task_prints_the_atoms_of_an_encoding_of_its_own_vocabulary(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    enc = tmp_path / "own.lp"
    enc.write_text("pick(T) :- trip(T,first,_,_).\n#show pick/1.\n", encoding="utf-8")
    path = str(INSTANCES / "task_5_orders.toml")
    status, out, _ = run(capsys, "plan", "task", path, "--encoding", str(enc), "--stats", "-q")
    assert status == 0
    assert "pick(t1)" in out and "statistics:" in out


def test_plan_task_facts_and_plot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = str(INSTANCES / "task_martians.toml")
    status, out, _ = run(capsys, "plan", "task", path, "--facts")
    assert status == 0 and "trip(t1," in out and "travel(start,home," in out
    png = tmp_path / "plan.png"
    status, _, _ = run(capsys, "plan", "task", path, "-q", "--plot", str(png))
    assert status == 0 and png.read_bytes()[:4] == b"\x89PNG"


def test_errors_name_the_file_and_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    text = (INSTANCES / "task_5_orders.toml").read_text("utf-8")
    bad.write_text(text.replace('destination = "home"', 'destination = "mars"', 1), "utf-8")
    status, _, err = run(capsys, "plan", "task", str(bad))
    line = next(n for n, t in enumerate(bad.read_text("utf-8").splitlines(), 1) if '"mars"' in t)
    assert status == 1 and f"{bad}:{line}:" in err and "expected home or one of" in err
    enc = tmp_path / "broken.lp"
    enc.write_text("first(T) :- trip(T,first,_,_)\n", "utf-8")
    status, _, err = run(
        capsys, "plan", "task", str(INSTANCES / "task_5_orders.toml"), "--encoding", str(enc)
    )
    assert status == 1 and f"{enc}:2:" in err and "syntax error" in err
    status, _, err = run(capsys, "plan", "corridor", str(bad))
    assert status == 1 and str(bad) in err


def test_plan_corridor_prints_route_spins_and_facts(capsys: pytest.CaptureFixture[str]) -> None:
    path = str(INSTANCES / "corridor_detour.toml")
    status, out, _ = run(capsys, "plan", "corridor", path, "--stats", "--as-facts")
    assert status == 0
    assert "(spin g1 clockwise)" in out and "(corridor-route 1 c3 backward)" in out
    assert "result        optimum" in out


def test_generate_is_reproducible_and_plannable(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    for out in (a, b):
        status, _, _ = run(
            capsys,
            "plan",
            "generate",
            "task",
            "--orders",
            "6",
            "--seed",
            "9",
            "--martians",
            "1",
            "--out",
            str(out),
        )
        assert status == 0
    assert a.read_bytes() == b.read_bytes()
    assert "--orders 6 --seed 9" in a.read_text("utf-8").splitlines()[0]
    status, out, _ = run(capsys, "plan", "task", str(a), "-q")
    # 18 rocks: the exact search beats the trip model's optimum but cannot prove its plan within
    # the node limit, so it claims no optimum
    first = out.splitlines()[0]
    assert status == 0 and first.startswith("plan: 18 of 18") and first.endswith("(best so far)")
    status, out, _ = run(capsys, "plan", "generate", "corridor", "--seed", "4")
    assert status == 0 and "[[boulder]]" in out
    c = tmp_path / "c.toml"
    c.write_text(out, "utf-8")
    status, out, _ = run(capsys, "plan", "corridor", str(c))
    assert status == 0 and out.startswith("route cost") and "(optimal" in out


def test_the_shipped_task_instances_plan_and_check(capsys: pytest.CaptureFixture[str]) -> None:
    for path in sorted(INSTANCES.glob("task_*.toml")):
        if "15" in path.name or "12" in path.name:
            continue  # their proofs take seconds; the benchmark runs them
        status, out, err = run(capsys, "plan", "task", str(path), "-q")
        assert status == 0, (path, err)
        # Proven for the problem, or (the larger ones, within the exact search's node limit)
        # not: the trip model's optimum, or a better plan the search found.
        first = out.splitlines()[0]
        assert first.endswith(("(optimal)", "not proven for the problem)", "(best so far)"))
        if path.stem == "task_midway":
            assert "(optimal)" in first
    status, out, _ = run(
        capsys, "plan", "task", str(INSTANCES / "task_15_orders.toml"), "-q", "--time-limit", "3"
    )
    assert status == 0 and "(best so far)" in out.splitlines()[0]


def _interrupt_at_the_first_model(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the first reported model press Ctrl-C, as a user watching the search would."""
    import _thread

    import atlantis.cli_plan as cli_plan

    def progress(enabled: bool) -> object:
        pressed: list[bool] = []

        def report(cost: tuple[int, ...], seconds: float, note: str = "") -> None:
            if not pressed:
                pressed.append(True)
                _thread.interrupt_main()  # a KeyboardInterrupt in the main thread, as SIGINT

        return report

    monkeypatch.setattr(cli_plan, "_progress", progress)


def test_ctrl_c_during_plan_task_prints_the_best_plan_and_exits_130(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    _interrupt_at_the_first_model(monkeypatch)
    status, out, err = run(capsys, "plan", "task", str(INSTANCES / "task_15_orders.toml"))
    assert status == 130, err
    assert out.startswith("plan: ") and "(best so far)" in out.splitlines()[0]
    assert "interrupted (Ctrl-C): this is the best plan found so far" in out
    assert "Traceback" not in err


def test_a_time_limit_that_runs_out_before_any_plan_says_what_it_stopped(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # 30 orders and room for 12 rocks: tens of thousands of candidate trips, megabytes of facts.
    status, _, err = run(
        capsys,
        "plan",
        "generate",
        "task",
        "--orders",
        "30",
        "--storage",
        "12",
        "--out",
        str(tmp_path / "big.toml"),
    )
    assert status == 0, err
    status, _, err = run(capsys, "plan", "task", str(tmp_path / "big.toml"), "--time-limit", "0.5")
    assert status == 1
    assert "the time limit of 0.5 s" in err
    assert "generating the candidate trips" in err or "grounding" in err


def test_plan_task_proof_nodes_sets_the_exact_searchs_budget(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from atlantis.deliberative.task_planner import DEFAULT_PROOF_NODES

    path = str(INSTANCES / "task_5_orders.toml")
    status, out, _ = run(capsys, "plan", "task", path, "--json", "-q", "--proof-nodes", "0")
    assert status == 0
    quick = json.loads(out)
    # No proof asked for: the trip model's plan, never called optimal for the problem.
    assert quick == {**quick, "optimal": False, "violations": []}
    assert tuple(quick["cost"]) == plan_tasks(load_task_instance(path), proof_nodes=0).cost
    status, out, _ = run(capsys, "plan", "task", "--help")
    helptext = " ".join(out.split())
    assert f"default {DEFAULT_PROOF_NODES}," in helptext
    status, _, err = run(capsys, "plan", "task", path, "--proof-nodes", "-1")
    assert status == 2 and "expected a number >= 0" in err
