"""Bad command-line input gets one clear line naming the option (or file and field) and the
value, exit status 2 and no traceback, before anything long runs (a flight, a campaign, the
demo's processes) and before anything is written."""

from __future__ import annotations

import pathlib
from typing import Any

import pytest

from crosswind.service.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEMO = ROOT / "config" / "scenarios" / "demo_ll_3ms.yaml"
CAMPAIGN = ["campaign", "--runs", "1", "--modes", "straight", "--crosswind", "0",
            "--duration", "10", "--quiet"]


def _must_not_run(*_args: Any, **_kwargs: Any) -> Any:
    raise AssertionError("ran although the command line was bad")


@pytest.fixture
def afile(tmp_path: pathlib.Path) -> pathlib.Path:
    path = tmp_path / "afile"
    path.write_text("hello\n")
    return path


def _err(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


# --- output directories that are files ---------------------------------------------------------


@pytest.mark.parametrize("sub", ["", "sub"])
def test_campaign_out_that_is_a_file_is_refused_before_flying(
        afile: pathlib.Path, sub: str, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import crosswind.sim.campaign as campaign

    monkeypatch.setattr(campaign, "check_plannable", _must_not_run)
    out = afile / sub if sub else afile
    assert main([*CAMPAIGN, "--out", str(out)]) == 2
    err = _err(capsys)
    assert f"--out: {str(out)!r}: " in err
    assert ("exists and is not a directory" if not sub
            else f"cannot be created: {afile} is not a directory") in err
    assert afile.read_text() == "hello\n"


@pytest.mark.parametrize("where", ["dir", "in-a-file"])
def test_campaign_doc_that_cannot_be_written_is_refused_before_flying(
        tmp_path: pathlib.Path, afile: pathlib.Path, where: str,
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import crosswind.sim.campaign as campaign

    monkeypatch.setattr(campaign, "check_plannable", _must_not_run)
    doc = tmp_path if where == "dir" else afile / "campaigns.md"
    assert main([*CAMPAIGN, "--out", str(tmp_path / "c"), "--doc", str(doc)]) == 2
    err = _err(capsys)
    assert f"--doc: {str(doc)!r}: " in err
    assert not (tmp_path / "c").exists()


def test_campaign_doc_that_is_not_text_is_refused(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = tmp_path / "campaigns.md"
    doc.write_bytes(b"\xff\xfe binary")
    assert main([*CAMPAIGN, "--out", str(tmp_path / "c"), "--doc", str(doc)]) == 2
    assert "cannot read: not UTF-8 text" in _err(capsys)
    assert doc.read_bytes() == b"\xff\xfe binary"


def test_demo_out_that_is_a_file_is_refused_before_starting(
        afile: pathlib.Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import crosswind.sim.demo as demo

    monkeypatch.setattr(demo, "run_demo", _must_not_run)
    assert main(["demo", "--out", str(afile)]) == 2
    assert f"crosswind demo: --out: {str(afile)!r}: exists and is not a directory" in _err(capsys)


def test_sim_plot_that_is_a_file_is_refused_before_flying(
        afile: pathlib.Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import crosswind.sim.runner as runner

    monkeypatch.setattr(runner, "run_scenario", _must_not_run)
    assert main(["sim", str(DEMO), "--plot", str(afile)]) == 2
    assert f"crosswind sim: --plot: {str(afile)!r}: exists and is not a directory" in _err(capsys)
    assert main(["sim", str(DEMO), "--plot", str(afile / "sub")]) == 2
    assert "cannot be created" in _err(capsys)


# --- campaign options and files ------------------------------------------------------------------


@pytest.mark.parametrize(("content", "why"), [
    ("{bad", "not valid JSON (line 1, column 2"),
    ("[1, 2]", "must hold a JSON object"),
    ("", "not valid JSON (line 1, column 1"),
])
def test_a_corrupt_campaign_json_on_resume_is_named(
        tmp_path: pathlib.Path, content: str, why: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    out.mkdir()
    (out / "campaign.json").write_text(content)
    assert main([*CAMPAIGN, "--out", str(out), "--resume"]) == 2
    err = _err(capsys)
    assert f"--resume: {out / 'campaign.json'}: {why}" in err
    assert (out / "campaign.json").read_text() == content  # not overwritten


@pytest.mark.parametrize(("spec", "message"), [
    ("0:1e9:1e-9", "--crosswind: '0:1e9:1e-9': 1e+18 speeds: at most 1000; use a larger step"),
    ("0:inf:1", "--crosswind: '0:inf:1': every number must be finite"),
    ("0:1000:1", "--crosswind: '0:1000:1': 1001 speeds: at most 1000"),
    (",".join(["1"] * 1001), "--crosswind: 1001 speeds: at most 1000"),
])
def test_a_crosswind_range_too_long_is_refused_at_once(
        tmp_path: pathlib.Path, spec: str, message: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    # Before the fix 0:1e9:1e-9 built a list of 1e18 speeds: a hang eating memory.
    assert main([*CAMPAIGN[:5], "--crosswind", spec, "--out", str(tmp_path / "c")]) == 2
    assert message in _err(capsys)
    assert not (tmp_path / "c").exists()


def test_the_longest_crosswind_range_allowed_is_built() -> None:
    from crosswind.sim.campaign_options import MAX_CROSSWINDS, parse_crosswinds

    assert len(parse_crosswinds(f"0:{MAX_CROSSWINDS - 1}:1")) == MAX_CROSSWINDS
    assert parse_crosswinds("0:1:0.1")[-1] == 1.0  # the stop, despite rounding


def test_set_cw_pat_mode_is_refused_pointing_to_modes(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*CAMPAIGN, "--set", "CW_PAT_MODE=1", "--out", str(tmp_path / "c")]) == 2
    assert ("--set: 'CW_PAT_MODE=1': the pattern mode is set by --modes" in _err(capsys))
    assert not (tmp_path / "c").exists()


# --- check-config and run: command-line overrides -------------------------------------------------


@pytest.fixture
def daemon_config(tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch) -> pathlib.Path:
    import crosswind.service.daemon as daemon

    monkeypatch.setattr(daemon, "Daemon", _must_not_run)  # a bad override never starts it
    config = tmp_path / "crosswind.yaml"
    config.write_text("\n".join([
        "mavlink:", "  connection: udpout:127.0.0.1:9",
        "landing:", f"  pattern: {ROOT / 'config' / 'landing' / 'paper_table6.yaml'}",
        f"  aircraft: {ROOT / 'config' / 'aircraft.yaml'}",
        "state_dir: state", "logging: {tlog: false, decisions: false}", ""]))
    return config


@pytest.mark.parametrize("command", ["check-config", "run"])
@pytest.mark.parametrize(("value", "why"), [
    ("bogus", "missing ':' after the link kind; expected one of udpin:HOST:PORT"),
    ("udpout:127.0.0.1:99999", "port 99999 is outside"),
    ("", "missing ':' after the link kind"),
])
def test_a_bad_connection_override_is_a_config_error(
        daemon_config: pathlib.Path, command: str, value: str, why: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    # Before: check-config said OK, then run died with a ConnectionStringError traceback.
    assert main([command, "--config", str(daemon_config), "--connection", value]) == 2
    err = _err(capsys)
    assert f"crosswind: --connection: {value!r}: {why}" in err
    assert "OK" not in capsys.readouterr().out


@pytest.mark.parametrize("command", ["check-config", "run"])
@pytest.mark.parametrize("sub", ["", "sub"])
def test_a_state_dir_override_that_is_a_file_is_a_config_error(
        daemon_config: pathlib.Path, afile: pathlib.Path, command: str, sub: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    # Before: check-config said OK, then run gave a FileExistsError traceback.
    state = afile / sub if sub else afile
    assert main([command, "--config", str(daemon_config), "--state-dir", str(state)]) == 2
    assert f"crosswind: --state-dir: {str(state)!r}: " in _err(capsys)
    assert afile.read_text() == "hello\n"


@pytest.mark.parametrize("command", ["check-config", "run"])
def test_a_state_dir_in_the_file_that_is_a_file_names_the_file_and_field(
        daemon_config: pathlib.Path, afile: pathlib.Path, command: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    daemon_config.write_text(daemon_config.read_text().replace("state_dir: state",
                                                               f"state_dir: {afile}"))
    assert main([command, "--config", str(daemon_config)]) == 2
    assert (f"crosswind: {daemon_config}: state_dir: {str(afile)!r}: exists and is not a "
            "directory") in _err(capsys)


def test_good_overrides_are_still_accepted(
        daemon_config: pathlib.Path, tmp_path: pathlib.Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check-config", "--config", str(daemon_config), "--connection",
                 "udpin:127.0.0.1:0", "--state-dir", str(tmp_path / "new" / "state")]) == 0
    out = capsys.readouterr().out
    assert "OK" in out and "connection udpin:127.0.0.1:0" in out
    assert not (tmp_path / "new").exists()  # check-config creates nothing


# --- scenarios ------------------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["sim", "demo"])
def test_a_negative_seed_is_refused_naming_seed(
        command: str, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str], tmp_path: pathlib.Path) -> None:
    import crosswind.sim.demo as demo
    import crosswind.sim.runner as runner

    monkeypatch.setattr(runner, "run_scenario", _must_not_run)
    monkeypatch.setattr(demo, "run_demo", _must_not_run)
    argv = ["sim", str(DEMO)] if command == "sim" else ["demo", "--out", str(tmp_path / "d")]
    assert main([*argv, "--seed", "-1"]) == 2  # before: a numpy ValueError traceback
    assert f"crosswind {command}: --seed: -1: must be an integer >= 0" in _err(capsys)


def test_seed_overrides_take_numpy_integers_and_refuse_fractions() -> None:
    import numpy as np

    from crosswind.sim.scenario import ScenarioError, load_scenario

    s = load_scenario(DEMO)
    assert s.with_overrides(seed=np.int64(7)).seed == 7  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r"--seed: 1\.5: must be an integer >= 0"):
        s.with_overrides(seed=1.5)  # type: ignore[arg-type]


SCENARIO = f"""
name: t
landing: {ROOT}/config/landing/paper_table6.yaml
aircraft: {ROOT}/config/aircraft.yaml
plant: {ROOT}/config/sitl
wind: {{speed_mps: 3.0, gust: GUST}}
initial: {{north_m: 0.0}}
"""


@pytest.mark.parametrize(("gust", "field", "why"), [
    ("{start_s: 1, duration_s: 2, colour: 3}", "wind.gust.colour", "unknown field"),
    ("{duration_s: 2}", "wind.gust.start_s", "required field is missing"),
    ("{start_s: 1, duration_s: 2, east_mps: 99}", "wind.gust.east_mps", "must be within"),
    ("[1, 2]", "wind.gust", "must be a mapping"),
])
def test_gust_errors_name_wind_gust(tmp_path: pathlib.Path, gust: str, field: str,
                                    why: str) -> None:
    from crosswind.sim.scenario import ScenarioError, load_scenario

    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.replace("GUST", gust))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: {field}: ") and why in str(err.value)


# --- plan -----------------------------------------------------------------------------------------

TABLE6 = ROOT / "config" / "landing" / "paper_table6.yaml"


@pytest.mark.parametrize(("name", "why"), [
    ("x.txt", "--plot: 'DIR/x.txt': unsupported figure format 'txt' (use one of "),
    ("x.xyz", "--plot: 'DIR/x.xyz': unsupported figure format 'xyz'"),
    ("afile/x.png", "--plot: 'DIR/afile/x.png': DIR/afile: exists and is not a directory"),
    ("adir.png", "--plot: 'DIR/adir.png': is a directory"),
])
def test_plan_refuses_a_plot_it_cannot_write_before_printing_anything(
        tmp_path: pathlib.Path, afile: pathlib.Path, name: str, why: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "adir.png").mkdir()
    assert main(["plan", "--config", str(TABLE6), "--plot", str(tmp_path / name)]) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert f"crosswind plan: {why.replace('DIR', str(tmp_path))}" in captured.err
    assert captured.out == ""  # before: the summary, then a ValueError traceback
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir.png", "afile"]


@pytest.mark.parametrize(("name", "written"), [("pdir", "pdir.png"), ("p.svg", "p.svg")])
def test_plan_says_where_the_plot_really_went(
        tmp_path: pathlib.Path, name: str, written: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--config", str(TABLE6), "--plot", str(tmp_path / name)]) == 0
    assert f"plot written to {tmp_path / written}\n" in capsys.readouterr().out
    assert (tmp_path / written).stat().st_size > 0


@pytest.mark.parametrize("option", ["--acceptance", "--radius"])
@pytest.mark.parametrize("value", ["inf", "nan", "-5", "0"])
def test_plan_refuses_a_distance_that_is_not_finite_and_positive(
        option: str, value: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--config", str(TABLE6), option, value]) == 2
    captured = capsys.readouterr()
    assert f"crosswind plan: {option}: {float(value)!r}: must be a finite number > 0" \
        in captured.err
    assert captured.out == ""


@pytest.mark.parametrize("kind", ["directory", "binary"])
def test_an_unreadable_results_file_is_named(
        tmp_path: pathlib.Path, kind: str, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    out.mkdir()
    results = out / "results.jsonl"
    if kind == "directory":
        results.mkdir()
    else:
        results.write_bytes(b"\xff\xfe\n")
    assert main([*CAMPAIGN, "--out", str(out), "--resume"]) == 2
    assert f"crosswind campaign: {results}: cannot read: " in _err(capsys)
