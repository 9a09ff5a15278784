"""``crosswind log`` (service/flight_log.py, cmd_log.py): decision logs back into engagements,
their outcome, windows, balks and touchdown, and the command's errors on bad input."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from crosswind.service import cli
from crosswind.service.flight_log import FlightLogError, engagements, read_records


def rec(t: float, phase: str, *events: str, **extra: Any) -> dict[str, Any]:
    r: dict[str, Any] = {"t": t, "phase": phase, "leg": "x", "n": 10.0 * t, "e": 1.0,
                         "h": 30.0, "h_range": None, "airspeed": 12.0, "course": 0.0,
                         "cmd_course": 0.0, "cmd_alt": 30.0, "cmd_airspeed": 12.0,
                         "xtrack": -t / 10.0, "alt_err": 0.0, "aspd_err": 0.0, "sent": 1,
                         "roll": 0.001 * t, "events": list(events), "window": None}
    r.update(extra)
    return r


def window(passed: bool, lateral: float) -> dict[str, Any]:
    return {"lateral_m": lateral, "height_m": 0.5, "airspeed_mps": -0.2, "passed": passed}


def two_attempts() -> list[dict[str, Any]]:
    """Missed at G, around, met at G the second time, balked, handed back at the end."""
    return [
        rec(10.0, "pattern", "entry path flown: at A"),
        rec(10.1, "approach", "past E: approach"),
        rec(10.2, "go_around", "window missed at G (lateral 8.0 m > 6.0 m): go around to A",
            window=window(False, 8.0)),
        rec(10.3, "pattern", "back at A: attempt 2 of 2"),
        rec(10.4, "approach", "past E: approach"),
        rec(10.5, "land_no_return", "window met at G (...)", window=window(True, -1.5)),
        rec(10.6, "short_approach", "committed: short approach"),
        rec(10.7, "flaring", "flare height and speed reached", roll=-0.09),
        rec(10.8, "hand_back", "balked landing (roll -5.2 deg beyond 4.0 deg at 0.9 m) on "
            "attempt 2 of 2: climb straight ahead, hand back"),
    ]


def write(path: Path, records: list[dict[str, Any]], tail: str = "") -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in records) + tail)
    return path


def test_one_engagement_told_attempt_by_attempt(tmp_path: Path) -> None:
    (e,) = engagements([write(tmp_path / "d.jsonl", two_attempts())], [])
    assert e.attempts == 2
    assert [(w.passed, w.lateral_m) for w in e.windows] == [(False, 8.0), (True, -1.5)]
    assert e.outcome.startswith("handed back by the landing")
    assert [t for t, _ in e.balks] == [10.8]
    assert e.touchdown is None and e.stop is None
    assert e.max_abs("roll", ("flaring",)) == pytest.approx(0.09)
    assert e.commands_sent == 9
    assert list(e.phase_times()) == ["pattern", "approach", "go_around", "land_no_return",
                                     "short_approach", "flaring", "hand_back"]
    assert e.phase_times()["pattern"] == pytest.approx(0.2)


@pytest.mark.parametrize("second", [
    [rec(30.0, "pattern")],  # after a pause longer than GAP_S
    [rec(11.0, "entry")],  # entry can only begin one
    [rec(11.0, "pattern")],  # pattern after approach: only a new engagement
    [rec(2.0, "pattern")],  # time went back: the autopilot rebooted
])
def test_a_new_engagement_starts_where_the_records_say_so(
        tmp_path: Path, second: list[dict[str, Any]]) -> None:
    first = [rec(10.0, "pattern"), rec(10.5, "approach")]
    found = engagements([write(tmp_path / "d.jsonl", first + second)], [])
    assert [len(e.records) for e in found] == [2, 1]
    assert found[0].outcome.startswith("stopped commanding in phase approach")
    assert found[1].source.endswith("d.jsonl:3")


def test_a_go_around_and_a_terminal_record_split_as_they_should(tmp_path: Path) -> None:
    log = [*two_attempts(), rec(11.0, "pattern"), rec(11.1, "taxi"), rec(11.2, "stopped")]
    found = engagements([write(tmp_path / "d.jsonl", log)], [])
    assert [len(e.records) for e in found] == [9, 3]  # the pattern after go_around stays
    assert found[1].outcome == "landed and stopped"
    assert found[1].touchdown is not None and found[1].touchdown["t"] == 11.1
    assert found[1].stop is not None and found[1].stop["t"] == 11.2


def test_an_incomplete_last_line_is_skipped_with_a_warning(tmp_path: Path) -> None:
    path = write(tmp_path / "d.jsonl", two_attempts()[:3], tail='{"t": 10.3, "pha')
    warnings: list[str] = []
    assert len(read_records(path, warnings)) == 3
    assert warnings == [f"{path}:4: incomplete last record skipped (the daemon stopped while "
                        "writing it)"]


@pytest.mark.parametrize(("line", "problem"), [
    ('{"t": 1', "d.jsonl:2: not JSON"),
    ("[1, 2]", "d.jsonl:2: not a decision record (a JSON object), got list"),
    ('{"t": 1.0, "phase": "pattern"}', "d.jsonl:2: not a decision record: no n, e, h"),
    (json.dumps(rec(10.2, "pattern", h=float("nan"))).replace("NaN", '"x"'),
     "d.jsonl:2: h: 'x': must be a finite number"),
])
def test_a_bad_line_names_the_file_the_line_and_the_field(
        tmp_path: Path, line: str, problem: str) -> None:
    path = tmp_path / "d.jsonl"
    path.write_text(json.dumps(rec(10.0, "pattern")) + "\n" + line + "\n" +
                    json.dumps(rec(10.4, "pattern")) + "\n")
    with pytest.raises(FlightLogError, match=problem.replace("(", r"\(").replace(")", r"\)")):
        read_records(path, [])


def test_the_command_prints_plots_and_selects(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    write(logs / "decisions-20261201-080000.jsonl", two_attempts())
    write(logs / "decisions-20261202-080000.jsonl", [rec(5.0, "pattern"), rec(5.1, "taxi"),
                                                      rec(5.2, "stopped")])
    (logs / "crosswind-20261201-080000.tlog").write_bytes(b"not ours")
    assert cli.main(["log", str(logs), "--plot", str(tmp_path / "p")]) == 0
    out = capsys.readouterr().out
    assert "engagement 1 (" in out and "engagement 2 (" in out
    assert "window at G, t 10.2 s: MISSED (lateral +8.0 m" in out
    assert "largest |roll| from G to touchdown: 5.2 deg" in out
    assert "landed and stopped" in out
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert cli.main(["log", str(logs), "--json", "--engagement", "2"]) == 0
    (only,) = json.loads(capsys.readouterr().out)
    assert only["engagement"] == 2 and only["outcome"] == "landed and stopped"
    assert only["touchdown"]["t"] == 5.1 and only["windows"] == []


@pytest.mark.parametrize(("argv", "problem"), [
    (["nowhere.jsonl"], "nowhere.jsonl: no such file or directory"),
    (["DIR"], "no decision log (decisions-*.jsonl) in this directory"),
    (["GOOD", "--engagement", "2"], "--engagement: 2: the logs hold 1 engagement(s)"),
    (["GOOD", "--engagement", "0"], "--engagement: 0: must be >= 1"),
    (["GOOD", "--plot", "out.xyz"], "--plot: "),
])
def test_bad_input_is_exit_2_naming_it(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      argv: list[str], problem: str) -> None:
    good = write(tmp_path / "good.jsonl", two_attempts())
    args = [str(good) if a == "GOOD" else str(tmp_path) + "/empty" if a == "DIR"
            else str(tmp_path / a) if a.endswith((".jsonl", ".xyz")) else a for a in argv]
    (tmp_path / "empty").mkdir()
    assert cli.main(["log", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("crosswind log: ") and problem in err, err
    assert not (tmp_path / "out.xyz").exists()


def test_a_log_with_no_engagement_is_not_an_error(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "decisions-20261201-080000.jsonl"
    empty.write_text("")
    assert cli.main(["log", str(empty)]) == 0
    assert "no engagement" in capsys.readouterr().out
