"""``crosswind params export / import / doc``: the daemon's current values as files, and a file
import that checks every row before writing anything."""

from __future__ import annotations

import pathlib

import pytest
import yaml

from crosswind.mavlink.param_files import parse_mp_param, parse_qgc_params
from crosswind.mavlink.params import ParamStore, float32
from crosswind.service.cli import main
from crosswind.service.cmd_params import check_file, detect_format, load_context

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def cfg(tmp_path: pathlib.Path) -> pathlib.Path:
    path = tmp_path / "crosswind.yaml"
    path.write_text(yaml.safe_dump({
        "mavlink": {"connection": "udpout:127.0.0.1:14550", "component_id": 191},
        "landing": {"pattern": str(ROOT / "config" / "landing" / "paper_table6.yaml"),
                    "aircraft": str(ROOT / "config" / "aircraft.yaml")},
        "policies": {"hand_back": "rtl"},
        "state_dir": "state",
    }))
    return path


def _store(cfg: pathlib.Path) -> ParamStore:
    return ParamStore(cfg.parent / "state" / "params.json")


def _names(cfg: pathlib.Path) -> list[str]:
    return sorted(s.name for s in load_context(cfg).specs)


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(["params", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_export_without_a_store_prints_the_defaults_of_the_configuration_files(
        cfg: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _run(capsys, "export", "--config", str(cfg))
    assert (rc, err) == (0, "")
    values = parse_mp_param(out)
    assert sorted(values) == _names(cfg)  # the whole schema, nothing else
    # paper_table6.yaml window 6 / 4 / 3, flare 0.5, 3 attempts; aircraft.yaml 20 deg, 40 m;
    # the config's hand_back rtl is index 2 of leave / loiter / rtl.
    assert (values["CW_WIN_LAT"], values["CW_WIN_HGT"], values["CW_WIN_ASPD"]) == (6, 4, 3)
    assert (values["CW_FLARE_GAIN"], values["CW_MAX_ATTEMPT"]) == (0.5, 3)
    assert (values["CW_BANK_MAX"], values["CW_RADIUS_MIN"]) == (20, 40)
    assert values["CW_HANDBACK"] == 2


def test_export_overlays_the_store_and_warns_about_entries_the_daemon_would_ignore(
        cfg: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    _store(cfg).save({"CW_WIN_LAT": 8.0, "CW_BANK_MAX": 99.0, "CW_GONE": 1.0})
    rc, out, err = _run(capsys, "export", "--config", str(cfg))
    values = parse_mp_param(out)
    assert rc == 0
    assert (values["CW_WIN_LAT"], values["CW_BANK_MAX"]) == (8.0, 20.0)
    assert "CW_GONE" not in values
    assert "CW_BANK_MAX=99: CW_BANK_MAX: 99 outside [5, 45]" in err
    assert "CW_GONE=1: unknown parameter" in err


def test_export_qgc_writes_rows_for_the_configured_component(
        cfg: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(capsys, "export", "--config", str(cfg), "--format", "qgc")
    rows = [line.split("\t") for line in out.splitlines() if not line.startswith("#")]
    assert rc == 0 and sorted(r[2] for r in rows) == _names(cfg)
    assert {(r[0], r[1], r[4]) for r in rows} == {("1", "191", "9")}  # sysid 0 -> 1, REAL32
    assert parse_qgc_params(out, component_id=191)["CW_WIN_LAT"] == 6.0


@pytest.mark.parametrize("fmt", ["mp", "qgc"])
def test_export_then_import_into_a_fresh_state_dir_round_trips(
        cfg: pathlib.Path, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str],
        fmt: str) -> None:
    changed = {"CW_WIN_LAT": 7.25, "CW_VF_KLINE": 0.07, "CW_PAT_MODE": 1.0}
    _store(cfg).save(changed)
    exported = tmp_path / f"out.{fmt}"
    assert _run(capsys, "export", "--config", str(cfg), "--format", fmt, "-o",
                str(exported))[0] == 0
    fresh = tmp_path / "fresh"
    rc, out, _ = _run(capsys, "import", "--config", str(cfg), "--state-dir", str(fresh),
                      str(exported))
    assert rc == 0
    assert f"{len(_names(cfg))} parameters checked, 3 changed" in out
    stored = ParamStore(fresh / "params.json").load()
    assert {k: stored[k] for k in changed} == {k: float32(v) for k, v in changed.items()}
    # ... and exporting the imported store gives the same file back.
    again = tmp_path / f"again.{fmt}"
    assert _run(capsys, "export", "--config", str(cfg), "--state-dir", str(fresh), "--format",
                fmt, "-o", str(again))[0] == 0
    assert again.read_text() == exported.read_text()


BAD_FILE = """\
# crosswind parameters
CW_WIN_LAT,8
CW_BANK_MAX,99
CW_FOO,1
CW_V_TD,nan
this line is wrong
CW_WIN_LAT,7
CW_DB_ALT,abc
ARMING_CHECK,0
"""


def test_import_reports_every_problem_in_line_order_and_writes_nothing(
        cfg: pathlib.Path, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    _store(cfg).save({"CW_WIN_HGT": 5.0})
    before = _store(cfg).path.read_bytes()
    bad = tmp_path / "bad.param"
    bad.write_text(BAD_FILE)
    rc, out, err = _run(capsys, "import", "--config", str(cfg), str(bad))
    assert (rc, out) == (2, "")
    prefix = f"crosswind params import: {bad}:"
    assert err.splitlines() == [
        f"{prefix}3: CW_BANK_MAX=99: outside the allowed range [5, 45] deg",
        f"{prefix}4: CW_FOO=1: unknown parameter ('crosswind params doc' lists them)",
        f"{prefix}5: CW_V_TD=nan: not a finite number (NaN and infinity are refused)",
        f"{prefix}6: line 'this line is wrong': expected NAME,VALUE",
        f"{prefix}7: CW_WIN_LAT=7: already set on line 2; a parameter may appear once",
        f"{prefix}8: CW_DB_ALT=abc: the value is not a number",
        f"{prefix}9: ARMING_CHECK=0: unknown parameter (crosswind's names start with CW_)",
    ]
    assert _store(cfg).path.read_bytes() == before
    assert sorted(p.name for p in _store(cfg).path.parent.iterdir()) == ["params.json"]


def test_import_refuses_values_with_which_the_landing_cannot_be_planned(
        cfg: pathlib.Path, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    # L-L (CASE 2) with R = 5 m, below R_min of eq. (12): each value alone is in its range.
    f = tmp_path / "tight.param"
    f.write_text("CW_PAT_MODE,2\nCW_PAT_RADIUS,5\n")
    rc, _, err = _run(capsys, "import", "--config", str(cfg), str(f))
    assert rc == 2
    assert "cannot be planned" in err and "R_min" in err and "got R = 5.0 m" in err
    assert not _store(cfg).path.exists()


def test_import_of_a_whole_vehicle_qgc_file_takes_only_our_component(
        cfg: pathlib.Path, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "vehicle.params"
    f.write_text("# Onboard parameters for Vehicle 1\n"
                 "1\t1\tARMING_CHECK\t0\t6\n"
                 "1\t1\tCW_WIN_LAT\t40\t9\n"  # another component's row with our name
                 "1\t191\tCW_WIN_LAT\t9.5\t9\n"
                 "1\t191\tCW_HANDBACK\t0\t9\n")
    rc, out, _ = _run(capsys, "import", "--config", str(cfg), str(f))
    assert rc == 0 and "2 parameters checked, 2 changed" in out
    # Only what was imported is stored: the rest keeps following the configuration files.
    assert _store(cfg).load() == {"CW_WIN_LAT": 9.5, "CW_HANDBACK": 0.0}


def test_import_merges_into_the_existing_store(
        cfg: pathlib.Path, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    _store(cfg).save({"CW_WIN_HGT": 5.0, "CW_WIN_LAT": 7.0})
    f = tmp_path / "one.param"
    f.write_text("CW_WIN_LAT 8.5\n")  # Mission Planner also accepts a space
    rc, out, _ = _run(capsys, "import", "--config", str(cfg), str(f))
    assert rc == 0 and "1 parameters checked, 1 changed" in out
    assert _store(cfg).load() == {"CW_WIN_HGT": 5.0, "CW_WIN_LAT": 8.5}


def test_import_reads_a_mavproxy_param_save_file(
        cfg: pathlib.Path, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    # pymavlink mavparm.save writes "%-16.16s %f" rows (MAVProxy `param save cw.parm CW_*`).
    f = tmp_path / "cw.parm"
    f.write_text("CW_VF_KLINE      0.080000\nCW_WIN_LAT       5.500000\n")
    rc, out, _ = _run(capsys, "import", "--config", str(cfg), str(f))
    assert rc == 0 and "2 parameters checked, 2 changed" in out
    assert _store(cfg).load() == {"CW_VF_KLINE": float32(0.08), "CW_WIN_LAT": 5.5}


def test_import_of_a_qgc_file_without_our_component_is_refused(
        cfg: pathlib.Path, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "autopilot.params"
    f.write_text("1\t1\tARMING_CHECK\t0\t6\n")
    rc, _, err = _run(capsys, "import", "--config", str(cfg), str(f))
    assert rc == 2
    assert err.strip() == (f"crosswind params import: {f}: no rows for component 191; "
                           "nothing to import")


def test_a_corrupt_store_is_reported_and_left_for_the_daemon(
        cfg: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _store(cfg).path
    path.parent.mkdir(parents=True)
    path.write_text("{not json")
    rc, _, err = _run(capsys, "export", "--config", str(cfg))
    assert rc == 2
    assert f"{path}: unreadable (" in err and "fix or remove it" in err
    assert path.read_text() == "{not json"
    assert [p.name for p in path.parent.iterdir()] == ["params.json"]  # nothing moved aside


def test_a_store_that_cannot_be_read_is_reported(
        cfg: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    _store(cfg).path.mkdir(parents=True)  # a directory where the file should be: EISDIR
    rc, _, err = _run(capsys, "export", "--config", str(cfg))
    assert rc == 2
    assert f"{_store(cfg).path}: cannot read: Is a directory" in err


def test_a_bad_configuration_is_reported_with_file_field_and_value(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "c.yaml"
    bad.write_text("mavlink: {component_id: 300}\n")
    rc, _, err = _run(capsys, "export", "--config", str(bad))
    assert rc == 2
    assert f"{bad}: mavlink.component_id: 300: must be within [1, 255]" in err
    assert f"{bad}: landing.pattern: None: is required" in err


@pytest.mark.parametrize(("text", "fmt"), [
    ("# Onboard parameters\n#\n1\t191\tCW_ENABLE\t1\t9\n", "qgc"),
    ("CW_ENABLE,1\n", "mp"),
    ("# comment only\n\nCW_ENABLE\t1\n", "mp"),  # two tab fields: MP with a tab separator
    ("", "mp"),
])
def test_format_is_detected_from_the_first_data_row(text: str, fmt: str) -> None:
    assert detect_format(text) == fmt


def test_check_file_accepts_exactly_what_the_shared_reader_reads(cfg: pathlib.Path) -> None:
    specs = load_context(cfg).specs
    text = "CW_WIN_LAT,6.5  # comment\n\nCW_VF_KLINE\t0.08\n"
    values, problems = check_file(text, "f.param", specs, 191)
    assert problems == []
    assert values == {k: float32(v) for k, v in parse_mp_param(text).items()}


def test_doc_prints_the_parameter_reference(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(capsys, "doc")
    assert rc == 0
    assert out.startswith("# crosswind parameters\n")
    assert "| `CW_WIN_LAT` | 6 | 0.5 .. 50 | m | next pattern | window at G: lateral bias |" in out


def test_doc_configuration_prints_the_yaml_reference(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(capsys, "doc", "--configuration")
    assert rc == 0 and out.startswith("# crosswind daemon configuration\n")


def test_doc_with_an_unreadable_configuration_is_reported(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nope.yaml"
    rc, out, err = _run(capsys, "doc", "--config", str(missing))
    assert (rc, out) == (2, "")
    assert err.startswith(f"crosswind params doc: {missing}: cannot read")


def test_import_names_every_bad_integer_column_and_fractional_switches(
        cfg: pathlib.Path, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.params"
    bad.write_text("1\t191\tCW_BALK_ROLL\t5\tnotatype\n"
                   "abc\t191\tCW_WIN_LAT\t7\t9\n"
                   "1\t191\tCW_PAT_MODE\t2.5\t9\n"
                   "1\t191\tCW_BANK_MAX\t1e39\t9\n")
    rc, out, err = _run(capsys, "import", "--config", str(cfg), str(bad))
    assert (rc, out) == (2, "")  # reported, no traceback
    prefix = f"crosswind params import: {bad}:"
    assert err.splitlines() == [
        f"{prefix}1: CW_BALK_ROLL: type 'notatype' is not an integer",
        f"{prefix}2: CW_WIN_LAT: vehicle id 'abc' is not an integer",
        f"{prefix}3: CW_PAT_MODE=2.5: must be a whole number in [0, 3]",
        f"{prefix}4: CW_BANK_MAX=1e39: outside the allowed range [5, 45] deg",
    ]
    assert not _store(cfg).path.exists()


@pytest.mark.parametrize("sysid", ["-5", "0", "999", "x"])
def test_export_refuses_a_system_id_no_vehicle_can_have(
        cfg: pathlib.Path, capsys: pytest.CaptureFixture[str], sysid: str) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["params", "export", "--config", str(cfg), "--format", "qgc", "--sysid", sysid])
    assert exit_info.value.code == 2
    assert "--sysid" in capsys.readouterr().err
