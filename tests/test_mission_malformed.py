"""Malformed mission files: each is refused with a MissionError naming the file, the line,
the table and key, and what was expected; never a traceback, never accepted. The variants are
data (``tests/mission_malformed/*.toml``, each headed by ``# error:`` and ``# line:``); the
files no text can hold (non-UTF-8, /dev/zero, a folder, a missing file) are made here; and
hypothesis mutates valid mission files, asserting only success or an AtlantisError."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atlantis.cli_mission import main
from atlantis.errors import AtlantisError
from atlantis.missions import Mission, MissionError, MissionFileError, start_run
from atlantis.missions.build import assemble

ROOT = Path(__file__).resolve().parent.parent
VARIANTS = sorted((Path(__file__).parent / "mission_malformed").glob("*.toml"))
SHIPPED = sorted((ROOT / "robots").glob("*/missions/*.toml"))


def _header(path: Path) -> tuple[str, int]:
    text = path.read_text()
    error = re.search(r"^# error: (.*)$", text, re.M)
    line = re.search(r"^# line: (\d+)$", text, re.M)
    assert error and line, f"{path.name} needs '# error:' and '# line:' headers"
    return error.group(1), int(line.group(1))


def test_there_are_at_least_15_variants() -> None:
    assert len(VARIANTS) >= 15


@pytest.mark.parametrize("path", VARIANTS, ids=lambda p: p.stem)
def test_each_variant_is_refused_with_its_place(path: Path) -> None:
    words, line = _header(path)
    with pytest.raises(MissionError) as info:
        assemble(Mission.from_file(path)).close()
    message = str(info.value)
    assert message.startswith(str(path) + (f":{line}: " if line else ": ")), message
    assert words in message
    if isinstance(info.value, MissionFileError):
        assert info.value.filename == str(path) and info.value.line == line


@pytest.mark.parametrize("path", VARIANTS[:6], ids=lambda p: p.stem)
def test_the_command_line_gives_one_error_line(
    path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["mission", "run", str(path), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"atlantis: error: {path}")


def test_files_that_are_not_mission_text(tmp_path: Path) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text('[mission]\nrobot = "toto"\nfacts = ' + "[" * 50_000 + "]" * 50_000 + "\n")
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'[mission]\nrobot = "toto"\nname = "caf\xe9"\n')
    cases = {
        bad: f"{bad}:3: byte 0xe9 is not UTF-8; expected a UTF-8 text file",
        deep: f"{deep}: not valid TOML: nested too deeply",
        Path("/dev/zero"): "/dev/zero: larger than 1048576 bytes",
        tmp_path: f"{tmp_path}: cannot read: Is a directory",
        tmp_path / "none.toml": f"{tmp_path / 'none.toml'}: cannot read: No such file",
    }
    for path, words in cases.items():
        with pytest.raises(MissionFileError) as info:
            Mission.from_file(path)
        assert str(info.value).startswith(words)


def test_a_separate_script_file_is_checked_too(tmp_path: Path) -> None:
    (tmp_path / "script.toml").write_text('[[primitive]]\nname = "p"\noutcomes = []\n')
    f = tmp_path / "m.toml"
    f.write_text(
        '[mission]\nrobot = "toto"\nscript = "script.toml"\n[[task]]\nname = "toto-count-doors"\n'
    )
    with pytest.raises(MissionFileError) as info:
        assemble(Mission.from_file(f))
    assert str(info.value).startswith(
        f"{tmp_path / 'script.toml'}:3: [[primitive]] #1 (p) outcomes"
    )


# ---- mutation -------------------------------------------------------------------------------

_VALUES = st.one_of(
    st.sampled_from(
        [
            '"fast"',
            "-1",
            "0",
            "nan",
            "inf",
            "1e308",
            "[]",
            "[[[[1]]]]",
            "{}",
            "true",
            '"dir"',
            "18446744073709551616",
            '"../../.."',
            '""',
        ]
    ),
    st.integers(-(2**70), 2**70).map(str),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.text(alphabet=st.characters(codec="utf-8", exclude_characters='"\\\n\r'), max_size=12).map(
        lambda s: f'"{s}"'
    ),
)


@st.composite
def _mutated(draw: st.DrawFn, sources: list[Path]) -> str:
    text = draw(st.sampled_from(sources)).read_text()
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, max(len(lines) - 1, 0)))
        kind = draw(st.sampled_from(["value", "drop", "duplicate", "rename", "truncate"]))
        line = lines[i] if lines else ""
        if kind == "value" and "=" in line:
            key = line.split("=", 1)[0]
            lines[i] = f"{key}= {draw(_VALUES)}"
        elif kind == "drop" and lines:
            del lines[i]
        elif kind == "duplicate" and lines:
            lines.insert(i, line)
        elif kind == "rename" and "=" in line:
            lines[i] = (
                draw(st.sampled_from(["x", "robto", "seed", "cycle"]))
                + " ="
                + line.split("=", 1)[1]
            )
        elif kind == "truncate":
            lines = lines[: i + 1]
            if lines:
                lines[-1] = lines[-1][: draw(st.integers(0, len(lines[-1])))]
    return "\n".join(lines) + "\n"


def _run_briefly(path: Path) -> None:
    mission = Mission.from_file(path)
    run = start_run(mission, until=min(mission.spec.mission.until or 5.0, 5.0))
    run.run()


SCRIPTED = [p for p in SHIPPED if 'backend = "scripted"' in p.read_text()]


@settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=_mutated(SCRIPTED))
def test_mutated_scripted_missions_run_or_are_refused(tmp_path: Path, text: str) -> None:
    # Written beside the shipped ones' relative paths: ../schemas must still resolve.
    schemas = ROOT / "robots" / "toto" / "schemas"
    f = tmp_path / "m.toml"
    f.write_text(
        text.replace('"../schemas', f'"{schemas.parent}/schemas').replace(
            '"../schemas/', f'"{schemas.parent}/schemas/'
        )
    )
    try:
        _run_briefly(f)
    except AtlantisError:
        pass


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=_mutated([p for p in SHIPPED if p not in SCRIPTED]))
def test_mutated_simulator_missions_are_built_or_refused(tmp_path: Path, text: str) -> None:
    f = tmp_path / "m.toml"
    f.write_text(text)
    try:
        assemble(Mission.from_file(f)).close()
    except AtlantisError:
        pass
