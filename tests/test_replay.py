"""A run's replay.html: written by ``mission run`` and by every sweep run, self-contained, and
working in a real browser (headless Debian Chromium driven by Playwright)."""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from atlantis.cli_mission import main
from atlantis.missions.errors import MissionError
from atlantis.missions.replay import MAX_POINTS, REPLAY, SENSOR_POINTS, SensorSamples, render, thin

CHROMIUM = Path("/usr/bin/chromium")
WORLD = Path(__file__).parents[1] / "atlantis_py/atlantis/data/sim/worlds/office_floor.toml"
START = (13.2, 8.9)  # follow_wall.toml's start


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``atlantis mission run toto/follow_wall --out DIR``: the folder it wrote."""
    out = tmp_path_factory.mktemp("follow_wall")
    assert main(["mission", "run", "toto/follow_wall", "--out", str(out), "-q"]) == 0
    return out


# ---------------------------------------------------------------- the file itself


def test_the_run_writes_a_self_contained_replay(run_dir: Path) -> None:
    page = (run_dir / REPLAY).read_text(encoding="utf-8")
    # The only URL is the SVG namespace; nothing is loaded: no src, no link, no import.
    assert set(re.findall(r"https?://[^\s\"')]+", page)) == {"http://www.w3.org/2000/svg"}
    assert not re.search(r"<(link|img|iframe)\b|\bsrc=|@import|fetch\(", page)
    data = _data(page)
    assert data["mission"] == "toto-follow-wall"
    assert data["end"]["stopped_by"] == "done"
    assert len(data["cycles"]) == data["end"]["cycles"]
    assert data["poses"][0][1:3] == pytest.approx(START, abs=1e-3)
    assert data["world"]["world"]["bounds"] == [0.0, 0.0, 30.0, 13.0]
    # Every event but the cycle banners is kept whole, in order, with its transcript lines.
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    kept = [e for e in events if e["event"] not in ("cycle", "cycle-end", "mission-end")]
    assert [{k: v for k, v in e.items() if k != "_lines"} for e in data["events"]] == kept


def test_the_replay_shows_the_runs_collisions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Toto's office on seed 7 grazes a box at 37 s: one collision, of one touch, reported.
    out = tmp_path / "o"
    argv = ["mission", "run", "toto/office_to_office", "--seed", "7", "--until", "40"]
    assert main([*argv, "--out", str(out), "-q", "--no-plot"]) == 1  # stopped at 40 s: not done
    capsys.readouterr()
    collisions = json.loads((out / "metrics.json").read_text())["collisions"]
    assert [(c["touches"], c["detected"]) for c in collisions] == [(1, True)]
    assert _data((out / REPLAY).read_text(encoding="utf-8"))["collisions"] == collisions


def _data(page: str) -> dict[str, Any]:
    found = re.search(
        r'<script type="application/json" id="replay-data">(.*?)</script>', page, re.S
    )
    assert found is not None
    data: dict[str, Any] = json.loads(found.group(1))
    return data


def test_no_string_in_the_data_can_close_its_script() -> None:
    data = _minimal(say="</script><script>alert(1)</script>")
    page = render(data)
    assert page.count("</script>") == 2  # the data's and the code's own
    assert _data(page)["events"][0]["text"] == "</script><script>alert(1)</script>"
    assert render(data) == page  # same data, same bytes


def _minimal(say: str) -> dict[str, Any]:
    end = {"stopped_by": "done", "succeeded": True, "cycles": 1, "time": 0.5}
    event = {"event": "say", "text": say, "cycle": 1, "time": 0.5, "depth": 0, "_lines": [say]}
    return {
        "mission": "m<1>",
        "seed": 1,
        "period": 0.5,
        "end": end,
        "end_line": None,
        "world": {},
        "poses": [],
        "believed": [],
        "martians": [],
        "boulders": [],
        "goals": [],
        "cycles": [[1, 0.5, 0, 0]],
        "statuses": ["MOVING"],
        "events": [event],
        "failures": [],
        "collisions": [],
        "max_points": MAX_POINTS,
        "scan": {"fov": 0.5, "range": 10.0},
    }


@given(
    st.lists(st.floats(-1e4, 1e4), min_size=0, max_size=300).map(
        lambda xs: [[float(i), x, -x] for i, x in enumerate(xs)]
    ),
    st.integers(2, 50),
)
def test_thin_keeps_the_ends_in_order_within_the_bound(rows: list[list[float]], limit: int) -> None:
    kept = thin(rows, limit)
    assert len(kept) == min(len(rows), limit)
    if rows:
        assert kept[0] == pytest.approx(rows[0], abs=5e-4)
        assert kept[-1] == pytest.approx(rows[-1], abs=5e-4)
    times = [row[0] for row in kept]
    assert times == sorted(set(times))


def test_an_eight_hour_run_stays_under_the_documented_size() -> None:
    """57,600 cycles of 0.5 s, an event every 20 cycles, a true path sampled at 50 Hz, 16
    sensors sampled every second: the tracks are thinned to MAX_POINTS, the sensors to
    SENSOR_POINTS, and the page stays under 2.1 MB (docs/missions.md)."""
    cycles = 57_600
    data = _minimal(say="hello")
    data["cycles"] = [[k + 1, 0.5 * (k + 1), 0, 0] for k in range(cycles)]
    data["events"] = [
        {"event": "say", "text": f"at {k}", "cycle": k, "time": 0.5 * k, "depth": 0, "_lines": []}
        for k in range(1, cycles, 20)
    ]
    path = [
        (0.02 * i, 10.0 + math.cos(i / 9e4), 5.0 + math.sin(i / 9e4), i / 9e4)
        for i in range(cycles * 25)
    ]
    data["poses"] = thin(path)
    data["believed"] = thin([row[:3] for row in path[::50]])
    sampler = SensorSamples(None)
    sampler.times = [float(t) for t in range(28_800)]
    sampler.values = {
        f"_sonar_{k}": [5.0 + 0.001 * (t % 997) for t in range(28_800)] for k in range(16)
    }
    data["sensors"] = sampler.channels()
    assert len(data["sensors"]["_sonar_3"]) == SENSOR_POINTS
    assert len(data["poses"]) == len(data["believed"]) == MAX_POINTS
    assert data["poses"][-1][0] == pytest.approx(path[-1][0], abs=1e-3)
    assert len(render(data).encode("utf-8")) < 2_100_000


def test_thin_refuses_a_bound_below_two() -> None:
    with pytest.raises(MissionError):
        thin([[0.0], [1.0]], 1)


def test_every_sweep_run_writes_its_replay(tmp_path: Path) -> None:
    from atlantis.missions.sweep import run_one

    row = run_one("toto/follow_wall", 2, str(tmp_path / "seed2"), until=2.0, plot=False)
    assert not row.error
    data = _data((tmp_path / "seed2" / REPLAY).read_text(encoding="utf-8"))
    assert data["seed"] == 2 and data["end"]["stopped_by"] == "until"


# ---------------------------------------------------------------- atlantis replay


def test_replay_prints_the_path_where_no_browser_can_open(
    run_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["replay", str(run_dir)]) == 0
    assert capsys.readouterr().out.strip() == str((run_dir / REPLAY).resolve())


def test_replay_opens_the_page_in_a_browser(
    run_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    opened: list[str] = []
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr("webbrowser.open", lambda url: opened.append(url) or True)
    assert main(["replay", str(run_dir)]) == 0
    assert opened == [(run_dir / REPLAY).resolve().as_uri()]
    assert capsys.readouterr().out == ""


def test_replay_prints_the_path_when_the_browser_fails(
    run_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import webbrowser

    def refuse(url: str) -> bool:
        raise webbrowser.Error("could not locate runnable browser")

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr("webbrowser.open", refuse)
    assert main(["replay", str(run_dir / REPLAY)]) == 0
    assert capsys.readouterr().out.strip() == str((run_dir / REPLAY).resolve())


def test_replay_of_a_folder_without_one_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(tmp_path)]) == 1
    assert capsys.readouterr().err.startswith("atlantis: error: no replay.html in")


# ---------------------------------------------------------------- in a real browser


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Headless Chromium from Debian's package (Playwright's own download cannot work here)."""
    if os.environ.get("CI"):
        # CI installs both (.ci/run): there a missing browser is a failure, not a skip.
        assert CHROMIUM.exists(), "CI has no /usr/bin/chromium"
    sync_api = pytest.importorskip("playwright.sync_api")
    if not CHROMIUM.exists():
        pytest.skip("no /usr/bin/chromium (apt-get install -y chromium)")
    with sync_api.sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])
        yield chromium
        chromium.close()


@pytest.fixture
def page(browser: Any, run_dir: Path) -> Iterator[Any]:
    """The replay open in a 1200 x 800 page; fails on any page error, console error or any
    request but the file's own."""
    tab = browser.new_page(viewport={"width": 1200, "height": 800})
    errors: list[str] = []
    requests: list[str] = []
    url = (run_dir / REPLAY).resolve().as_uri()
    tab.on("pageerror", lambda err: errors.append(f"page error: {err}"))
    tab.on("console", lambda m: errors.append(f"console: {m.text}") if m.type == "error" else None)
    tab.on("request", lambda r: requests.append(r.url))
    tab.goto(url)
    tab.wait_for_function("window.replay !== undefined")
    yield tab
    assert errors == []
    assert set(requests) == {url}  # the file itself (again after a reload), nothing else
    tab.close()


def test_the_page_opens_at_the_first_cycle(page: Any) -> None:
    assert page.inner_text("#clock").startswith("cycle 1 ")
    assert "toto-follow-wall-task" in page.inner_text("#bin")
    assert "resources held: drive" in page.inner_text("#bin")
    assert page.inner_text("#transcript div.now").startswith("Beginning cycle 1.")
    assert page.locator("#plots canvas").count() == 4  # speed, heading, odometry, a sensor
    assert page.input_value("#sensor") == "_compass"  # the first that is not odometry


def test_the_sensors_are_sampled_and_one_is_plotted(page: Any, run_dir: Path) -> None:
    data = _data((run_dir / REPLAY).read_text(encoding="utf-8"))
    sonar = data["sensors"]["_sonar_0"]
    assert [row[0] for row in sonar[:3]] == pytest.approx([0.0, 1.0, 2.0])  # a sample a second
    assert sonar[-1][0] == pytest.approx(data["end"]["time"], abs=1.0)
    assert 0.0 < min(row[1] for row in sonar) <= max(row[1] for row in sonar) <= 6.0
    canvas = page.locator("#plots canvas").nth(3)
    assert canvas.get_attribute("title") == "sensor _compass"
    before = canvas.screenshot()
    page.select_option("#sensor", "_sonar_0")
    assert canvas.get_attribute("title") == "sensor _sonar_0"
    assert canvas.screenshot() != before  # another channel drawn
    # The program's actuator channels are plotted too: Toto's speed is what follow_wall drove.
    speed = data["sensors"]["speed"]
    assert len(speed) == len(sonar) and max(row[1] for row in speed) > 0.0
    page.select_option("#sensor", "speed")
    assert canvas.get_attribute("title") == "sensor speed"


def test_moving_the_slider_moves_the_robot_and_the_transcript(page: Any) -> None:
    before = _robot(page)
    assert before == pytest.approx(START, abs=1e-3)
    page.focus("#slider")
    page.keyboard.press("End")  # a real input event, as a person dragging to the end makes
    after = _robot(page)
    assert after[0] > before[0] + 1.0  # it followed the wall east
    now = page.locator("#transcript div.now")
    assert now.first.inner_text().startswith("Beginning cycle 44.")
    # Scrolled to: the highlighted line lies inside the transcript's visible box.
    inside = page.evaluate(
        """() => { const box = document.getElementById("transcript").getBoundingClientRect();
        const line = document.querySelector("#transcript div.now").getBoundingClientRect();
        return line.top >= box.top && line.bottom <= box.bottom; }"""
    )
    assert inside
    assert "Procedure TOTO-FOLLOW-WALL-TASK completed." in now.all_inner_texts()
    assert "resources held: none" in page.inner_text("#bin")


def _robot(page: Any) -> tuple[float, float]:
    found = re.match(
        r"translate\(([-\d.e]+),([-\d.e]+)\)", page.get_attribute("#robot", "transform")
    )
    assert found is not None
    return float(found.group(1)), float(found.group(2))


def test_clicking_a_transcript_line_moves_the_slider(page: Any) -> None:
    page.locator("#transcript div", has_text="Beginning cycle 10.").first.click()
    assert page.input_value("#slider") == "9"
    assert page.inner_text("#clock").startswith("cycle 10 ")
    assert page.inner_text("#transcript div.now").startswith("Beginning cycle 10.")


def test_play_runs_at_the_chosen_speed(page: Any) -> None:
    """On the page's own (faked) clock: 5 s at 1x are 10 cycles of 0.5 s; then at 100x the
    run plays to its end and stops there."""
    page.clock.install()
    page.reload()
    page.wait_for_function("window.replay !== undefined")
    page.select_option("#speed", "1")
    page.click("#play")
    page.clock.run_for(5_000)
    assert int(page.input_value("#slider")) == pytest.approx(10, abs=1)
    assert page.inner_text("#play") == "pause"
    page.select_option("#speed", "100")
    page.clock.run_for(5_000)
    assert page.input_value("#slider") == "43"
    assert page.inner_text("#play") == "play"  # it stopped itself at the end


def test_the_wheel_zooms_and_a_drag_pans(page: Any) -> None:
    box = page.locator("#map").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    before = page.evaluate("replay.view()")
    page.mouse.wheel(0, -300)
    page.wait_for_function(f"replay.view()[2] < {before[2]}")
    zoomed = page.evaluate("replay.view()")
    assert zoomed[2] / zoomed[3] == pytest.approx(before[2] / before[3])
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] / 2 + 100, box["y"] + box["height"] / 2)
    page.mouse.up()
    panned = page.evaluate("replay.view()")
    assert panned[0] < zoomed[0] and panned[1:] == pytest.approx(zoomed[1:])


def test_the_world_is_where_the_runs_figure_has_it(
    page: Any, run_dir: Path, tmp_path: Path
) -> None:
    """The screenshot's world outline (the walled bounds, the only pure black there) has the
    world's extent and shape, and the robot starts where run.png's start marker is in it."""
    shot = tmp_path / "map.png"
    page.locator("#map").screenshot(path=str(shot))
    pixels = _rgb(shot)
    box = page.locator("#map").bounding_box()
    bounds = tomllib.loads(WORLD.read_text(encoding="utf-8"))["world"]["bounds"]
    # Where the view box maps the bounds (preserveAspectRatio: centred, scaled to fit).
    vx, vy, vw, vh = page.evaluate("replay.view()")
    scale = min(box["width"] / vw, box["height"] / vh)
    ox = (box["width"] - vw * scale) / 2
    oy = (box["height"] - vh * scale) / 2
    expected = (
        ox + (bounds[0] - vx) * scale,
        oy + (-bounds[3] - vy) * scale,
        ox + (bounds[2] - vx) * scale,
        oy + (-bounds[1] - vy) * scale,
    )
    ys, xs = np.nonzero(pixels.max(axis=2) < 20)
    found = (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    assert found == pytest.approx(expected, abs=3.0)
    # Against the run's own figure: the same shape, and the start at the same place in it.
    figure = _rgb(run_dir / "run.png")
    left, top, right, bottom = _figure_bounds(figure)
    shape = (right - left) / (bottom - top)
    assert (found[2] - found[0]) / (found[3] - found[1]) == pytest.approx(shape, rel=0.02)
    # The start marker ("go": pure green), inside the border (the legend has one outside).
    inside = figure[top:bottom, left:right]
    green = (inside[:, :, 0] < 30) & (inside[:, :, 1] > 100) & (inside[:, :, 2] < 30)
    gy, gx = np.nonzero(green)
    in_figure = (gx.mean() / (right - left), gy.mean() / (bottom - top))
    robot = page.locator("#robot circle").bounding_box()
    cx, cy = robot["x"] - box["x"] + robot["width"] / 2, robot["y"] - box["y"] + robot["height"] / 2
    in_page = ((cx - found[0]) / (found[2] - found[0]), (cy - found[1]) / (found[3] - found[1]))
    assert in_page == pytest.approx(in_figure, abs=0.02)


def _rgb(path: Path) -> np.ndarray[Any, Any]:
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB")).astype(int)


def _figure_bounds(pixels: np.ndarray[Any, Any]) -> tuple[int, int, int, int]:
    """The world's border in run.png: of the black rectangles (the axes' frame outside, the
    border 3 % inside it), the inner one; from the rows and columns of long black runs."""

    def lines(mask: np.ndarray[Any, Any]) -> list[int]:
        longest = np.array([_longest_run(row) for row in mask])
        rows = np.nonzero(longest > 0.5 * longest.max())[0]
        groups: list[list[int]] = []
        for r in rows:
            if groups and r - groups[-1][-1] <= 1:
                groups[-1].append(int(r))
            else:
                groups.append([int(r)])
        assert len(groups) == 4, groups  # frame, border, border, frame
        return [groups[1][0], groups[2][-1] + 1]

    black = pixels.max(axis=2) < 40
    top, bottom = lines(black)
    left, right = lines(black.T)
    return left, top, right, bottom


def _longest_run(row: np.ndarray[Any, Any]) -> int:
    padded = np.concatenate(([0], row.astype(int), [0]))
    edges = np.nonzero(np.diff(padded))[0]
    return int((edges[1::2] - edges[::2]).max()) if len(edges) else 0


def test_beliefs_at_the_sliders_time(browser: Any, tmp_path: Path) -> None:
    """robbie/look_and_plan's vision posts boulders and scanned views as it drives: none are
    drawn before the first, and at the end the page draws the boulders the run believed."""
    assert main(["mission", "run", "robbie/look_and_plan", "--out", str(tmp_path), "-q"]) == 0
    data = _data((tmp_path / REPLAY).read_text(encoding="utf-8"))
    tab = browser.new_page(viewport={"width": 1200, "height": 800})
    errors: list[str] = []
    tab.on("pageerror", lambda err: errors.append(str(err)))
    tab.goto((tmp_path / REPLAY).resolve().as_uri())
    tab.wait_for_function("window.replay !== undefined")
    assert tab.locator("#beliefs circle").count() == 0
    assert tab.locator("#scanned path").count() == 0
    tab.evaluate(f"replay.setCycle({len(data['cycles']) - 1})")
    drawn = tab.locator("#beliefs circle")
    assert drawn.count() == len(data["boulders"]) > 0
    centres = sorted(
        (float(drawn.nth(i).get_attribute("cx")), float(drawn.nth(i).get_attribute("cy")))
        for i in range(drawn.count())
    )
    believed = sorted((b[0], b[1]) for b in data["boulders"])
    assert [v for c in centres for v in c] == pytest.approx([v for c in believed for v in c])
    assert tab.locator("#scanned path").count() > 0
    assert errors == []
    tab.close()


def test_a_scripted_run_with_failures(browser: Any, tmp_path: Path) -> None:
    """toto/door_jamb (scripted: no world) fails twice on the way: both failures are marked on
    the timeline, their transcript lines stand out, and the map says there is no world."""
    main(["mission", "run", "toto/door_jamb", "--out", str(tmp_path), "-q"])
    metrics = json.loads((tmp_path / "metrics.json").read_text(encoding="utf-8"))
    assert len(metrics["failures"]) >= 1
    tab = browser.new_page(viewport={"width": 1200, "height": 800})
    errors: list[str] = []
    tab.on("pageerror", lambda err: errors.append(str(err)))
    tab.goto((tmp_path / REPLAY).resolve().as_uri())
    tab.wait_for_function("window.replay !== undefined")
    assert tab.locator(".failure-mark").count() == len(metrics["failures"])
    tab.evaluate("replay.setCycle(1e9)")
    failed = tab.locator("#transcript div.fail").all_inner_texts()
    assert failed and all("FAILED" in line for line in failed)
    assert "no world to draw" in tab.text_content("#no-world")
    assert not tab.locator("#robot").is_visible()
    assert errors == []
    tab.close()


def test_the_same_seed_gives_the_same_page(tmp_path: Path) -> None:
    from atlantis.missions.sweep import run_one

    pages = []
    for name in ("a", "b"):
        run_one("toto/follow_wall", 3, str(tmp_path / name), until=3.0, plot=False)
        pages.append((tmp_path / name / REPLAY).read_bytes())
    assert pages[0] == pages[1]
